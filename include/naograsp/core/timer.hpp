#pragma once
/// \file Wall-clock stopwatch for reports (never for test assertions).

#include <chrono>
#include <string>

namespace naograsp {

/// Starts on construction; elapsed time in milliseconds or seconds.
class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  void restart() { start_ = Clock::now(); }
  double elapsedMs() const { return std::chrono::duration<double, std::milli>(Clock::now() - start_).count(); }
  double elapsedS() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

/// One stage's wall time, as the perception pipeline and the grasp run report them.
struct StageTime {
  std::string stage;
  double ms = 0.0;
};

}  // namespace naograsp
