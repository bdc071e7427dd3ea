#pragma once
// A small parallel loop for the independent checks inside one run (grasp candidates, the final check's
// states): the work is split over a few threads that take indices in turn, and the results are the same as
// the serial loop's because each index writes only its own output.
#include <cstddef>

#include <functional>

namespace naograsp {

/// Threads a parallelFor may use (>= 1). Defaults to the machine's cores, at most 8. Callers that already
/// run several jobs at once (the `cloud` command's --jobs) set it to 1 so the cores are not oversubscribed.
int innerThreads();
void setInnerThreads(int n);

/// Calls fn(i) for every i in [0, n), on up to innerThreads() threads (the calling one among them) when n is
/// at least `min_per_thread` per extra thread, else serially. fn must not throw; each call may only write
/// what index i owns. Returns when all are done.
void parallelFor(std::size_t n, const std::function<void(std::size_t)>& fn, std::size_t min_per_thread = 8);

}  // namespace naograsp
