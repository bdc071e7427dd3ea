#include "app_rehearse.hpp"

#include <iostream>

#include "app_common.hpp"

namespace naograsp::app {

void requireMujoco(const std::string& prefix, const std::string& suffix) {
  if (!physics::available())
    throw CommandError(kExitBadInput, prefix + "not built with MuJoCo (install libmujoco-dev, e.g. "
                                               "scripts/install-deps.sh --optional, and rebuild)" + suffix);
}

void rehearseAndWrite(const std::string& run_dir, const physics::RehearsalOptions& options, RehearsalPrint print,
                      const std::string& prefix, const std::string& suffix, const char* stopped) {
  installAbortOnStop(stopped);
  auto result = physics::rehearseRun(run_dir, options);
  if (!result.ok()) throw CommandError(kExitBadInput, prefix + run_dir + ": " + result.message() + suffix);
  if (print == RehearsalPrint::kLine) std::cout << physics::rehearsalLine(*result) << "\n";
  if (print == RehearsalPrint::kJson) std::cout << physics::rehearsalJson(*result) << "\n";
  installStopHandlers();
  requireStdoutWritten();
  physics::writeRehearsal(run_dir, *result);
  if (print == RehearsalPrint::kLine)
    note("wrote " + run_dir + "/rehearsal.png and the \"rehearsal\" entry of " + run_dir + "/report.json");
}

}  // namespace naograsp::app
