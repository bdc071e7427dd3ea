// Fuzzes the joint-angle log of a calibration capture set (naograsp calibrate --captures DIR --joints FILE.csv):
// header with unit suffixes, capture names, angles. Besides "no escape", checks what a parsed log promises:
// 4 or 5 joints, at least one entry, every angle finite, every capture name non-empty and unique.
#include <cmath>
#include <cstdlib>
#include <set>
#include <string_view>

#include "fuzz_support.hpp"
#include "naograsp/calibration/joint_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace naograsp;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const calibration::JointLog log = calibration::parseJointLog(text, "fuzz.csv");
    if (log.dof() != 4 && log.dof() != 5) std::abort();
    if (log.entries.empty() || log.degrees.size() != log.joint_names.size()) std::abort();
    std::set<std::string> names;
    for (const auto& e : log.entries) {
      if (e.capture.empty() || !names.insert(e.capture).second) std::abort();
      if (e.joints_rad.size() != log.dof()) std::abort();
      for (int i = 0; i < log.dof(); ++i)
        if (!std::isfinite(e.joints_rad[i])) std::abort();
    }
  } catch (const ConfigError&) {
  } catch (const IoError&) {
  }
  return 0;
}
