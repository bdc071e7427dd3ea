#pragma once
/// \file The physics rehearsal of a written grasp run as the commands do it (`naograsp rehearse RUN_DIR` and
/// `naograsp grasp --rehearse`): replay, the verdict line on stdout (unless --json), then report.json's
/// "rehearsal" entry and rehearsal.png written.

#include <string>

#include "naograsp/physics/rehearsal.hpp"

namespace naograsp::app {

/// Throws CommandError (exit 2) "<prefix>not built with MuJoCo (install ...)<suffix>" when the build has no
/// MuJoCo.
void requireMujoco(const std::string& prefix, const std::string& suffix);

/// What rehearseAndWrite prints on stdout before it writes: the verdict line (and then the "wrote" note), the
/// result as JSON, or nothing.
enum class RehearsalPrint { kLine, kJson, kNothing };

/// Rehearses `run_dir` and writes the result beside the run, once stdout took what `print` asks. A rehearsal
/// that cannot run throws CommandError (exit 2) "<prefix><run_dir>: <why><suffix>"; `stopped` is what a stop
/// request during the simulation says (a string literal: installAbortOnStop keeps the pointer).
void rehearseAndWrite(const std::string& run_dir, const physics::RehearsalOptions& options, RehearsalPrint print,
                      const std::string& prefix, const std::string& suffix, const char* stopped);

}  // namespace naograsp::app
