#include "naograsp/core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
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

namespace naograsp {

std::size_t runBatch(std::size_t n, std::size_t workers, const std::function<bool(std::size_t)>& prepare,
                     const std::function<void(std::size_t)>& commit, const std::function<bool()>& stop,
                     const std::function<void(std::size_t, std::size_t)>& progress) {
  workers = std::min(std::max<std::size_t>(workers, 1), n);
  if (workers <= 1) {
    std::size_t k = 0;
    for (; k < n && !stop(); ++k) {
      progress(k, k);
      if (prepare(k)) commit(k);
    }
    return k;
  }
  // Everything below is guarded by `mu`; item k belongs to one thread at a time.
  std::mutex mu;
  std::condition_variable changed;
  std::deque<std::size_t> to_write;
  std::vector<char> finished(n, 0);
  std::size_t started = 0, done = 0;
  bool workers_done = false;
  auto work = [&] {
    for (;;) {
      std::size_t k;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (started == n || stop()) return;
        k = started++;
      }
      const bool to_be_written = prepare(k);
      std::unique_lock<std::mutex> lock(mu);
      if (to_be_written) {
        to_write.push_back(k);
      } else {
        finished[k] = 1;
        ++done;
      }
      changed.notify_all();
      changed.wait(lock, [&] { return to_write.size() <= workers; });
    }
  };
  auto write = [&] {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      changed.wait(lock, [&] { return !to_write.empty() || workers_done; });
      if (to_write.empty()) return;
      const std::size_t k = to_write.front();
      to_write.pop_front();
      changed.notify_all();
      lock.unlock();
      commit(k);
      lock.lock();
      finished[k] = 1;
      ++done;
      changed.notify_all();
    }
  };
  auto endWriter = [&](std::thread& writer) {
    {
      std::lock_guard<std::mutex> lock(mu);
      workers_done = true;
    }
    changed.notify_all();
    writer.join();
  };
  std::thread writer(write);
  std::vector<std::thread> pool;
  try {
    for (std::size_t w = 0; w < workers; ++w) pool.emplace_back(work);
  } catch (const std::system_error&) {  // no more threads to be had: the ones started do the work
    if (pool.empty()) {
      endWriter(writer);
      throw;
    }
  }
  std::unique_lock<std::mutex> lock(mu);
  std::size_t shown = std::size_t(-1), prefix = 0;
  for (;;) {
    while (prefix < n && finished[prefix]) ++prefix;
    if (done != shown) {
      progress(done, prefix ? prefix - 1 : std::size_t(-1));
      shown = done;
    }
    if (done == started && (started == n || stop())) break;
    // Woken by a finished item; the timeout notices a stop while the workers are busy.
    changed.wait_for(lock, std::chrono::milliseconds(100));
  }
  lock.unlock();
  for (auto& t : pool) t.join();
  endWriter(writer);
  return started;
}

}  // namespace naograsp
