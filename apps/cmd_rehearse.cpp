// naograsp rehearse RUN_DIR: the physics rehearsal (MuJoCo) of a written grasp run: replays trajectory.json's
// sent motion on the project's own model of the arm, hand, table, target and obstacles and reports the two
// tiers (dynamics; grasp, indicative) on one line and in RUN_DIR/report.json, with RUN_DIR/rehearsal.png.
#include "app_common.hpp"
#include "app_rehearse.hpp"

namespace naograsp::app {
namespace {

struct RehearseOptions {
  std::string run_dir;
  bool json = false;
  bool ideal_tracking = false;
};

int runRehearse(const RehearseOptions& o) {
  requireMujoco("", "");
  const std::string& d = o.run_dir;
  // report.json is read and updated in place (its "rehearsal" key; written to a temporary name and renamed);
  // rehearsal.png is new. Every other file of the run is only read.
  requireOutputsSafe({{"RUN_DIR (trajectory.json)", d + "/trajectory.json"}, {"RUN_DIR (config.yaml)", d + "/config.yaml"},
                      {"RUN_DIR (scene.ply)", d + "/scene.ply"}},
                     {{"RUN_DIR (rehearsal.png)", d + "/rehearsal.png"}});
  physics::RehearsalOptions ro;
  ro.ideal_tracking = o.ideal_tracking;
  rehearseAndWrite(d, ro, o.json ? RehearsalPrint::kJson : RehearsalPrint::kLine, "", " (nothing written)",
                   "rehearse: stopped during the simulation, nothing written");
  return kExitOk;
}

}  // namespace

void register_rehearse(CLI::App& root) {
  auto opts = std::make_shared<RehearseOptions>();
  CLI::App* sub = root.add_subcommand(
      "rehearse", "Rehearse a written grasp run in physics (MuJoCo): servo tracking, saturation, contacts, the grasp; the "
      "verdicts (pass/fail per tier) on stdout and in RUN_DIR/report.json (a failed tier keeps exit status 0)");
  sub->add_option("run_dir", opts->run_dir, "A grasp run's output folder (naograsp grasp --out)")->required();
  sub->add_flag("--json", opts->json, "Print the rehearsal as JSON on stdout");
  sub->add_flag("--ideal-tracking", opts->ideal_tracking,
                "Diagnosis: the arm joints exactly on the commanded motion (no servo lag), to tell the plan's own "
                "contacts from the servos'");
  describeCommand(sub,
                  {{"naograsp rehearse grasp_out",
                    "replay grasp_out/trajectory.json in MuJoCo; the verdicts on stdout, grasp_out/rehearsal.png"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitInterrupted});
  setCommand(sub, "rehearse", [opts] { return runRehearse(*opts); });
}

}  // namespace naograsp::app
