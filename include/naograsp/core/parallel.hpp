#pragma once
// A small parallel loop for the independent checks inside one run (grasp candidates, the final check's
// states): the work is split over a few threads that take indices in turn, and the results are the same as
// the serial loop's because each index writes only its own output.
#include <cstddef>

#include <functional>
#include <system_error>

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

namespace naograsp {

/// A batch of `n` items (captures, frames) processed `workers` at a time with their writes kept off the
/// workers: prepare(k) runs on worker threads, which take the items in index order from one counter (so the
/// items started always form a prefix of 0..n-1); when prepare(k) returns true, commit(k) runs on one writer
/// thread (at most `workers` prepared items wait for it, which bounds the memory), else the item is done at
/// once. stop() is polled before each item: once it is true no more items start, and those running finish.
/// progress(done, item) is called on the calling thread whenever the count of finished items changes, `item`
/// naming the last of the finished prefix (npos: none yet); stop() is also polled while waiting. With one
/// worker everything runs in order on the calling thread, progress(k, k) before item k. prepare and commit
/// must not throw and may only touch what item k owns. Returns the number of items started. Throws
/// std::system_error only when not one worker thread could be made.
std::size_t runBatch(std::size_t n, std::size_t workers, const std::function<bool(std::size_t)>& prepare,
                     const std::function<void(std::size_t)>& commit, const std::function<bool()>& stop,
                     const std::function<void(std::size_t done, std::size_t item)>& progress);

}  // namespace naograsp
