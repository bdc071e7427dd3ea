#include "naograsp/core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <system_error>
#include <thread>
#include <vector>

namespace naograsp {

namespace {
std::atomic<int>& threadsSetting() {
  static std::atomic<int> n{static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u))};
  return n;
}
}  // namespace

int innerThreads() { return threadsSetting().load(std::memory_order_relaxed); }
void setInnerThreads(int n) { threadsSetting().store(std::clamp(n, 1, 64), std::memory_order_relaxed); }

void parallelFor(std::size_t n, const std::function<void(std::size_t)>& fn, std::size_t min_per_thread) {
  const std::size_t per = std::max<std::size_t>(1, min_per_thread);
  const std::size_t threads = std::min<std::size_t>(static_cast<std::size_t>(innerThreads()), n / per);
  if (threads <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next.fetch_add(1, std::memory_order_relaxed); i < n; i = next.fetch_add(1, std::memory_order_relaxed))
      fn(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  try {
    for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  } catch (const std::system_error&) {
    // No more threads to be had: the ones started (and this one) do the work.
  }
  work();
  for (auto& t : pool) t.join();
}

}  // namespace naograsp
