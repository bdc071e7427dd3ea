// naograsp: Kinect-guided grasping for the NAO humanoid. A small main; each subcommand lives in
// apps/cmd_<name>.cpp and registers itself through the generated naograsp_commands.inc.
#include <CLI/CLI.hpp>

#include <csignal>
#include <iostream>

#include "naograsp/core/validate.hpp"

#include "app_common.hpp"

namespace naograsp::app {
#define NAOGRASP_COMMAND(name) void register_##name(CLI::App& root);
#include "naograsp_commands.inc"
#undef NAOGRASP_COMMAND
}  // namespace naograsp::app

int main(int argc, char** argv) {
  using namespace naograsp::app;
  // A closed pipe makes writes fail (EPIPE), checked and reported, instead of killing the process silently.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App root{"naograsp: NAO arm kinematics, Kinect perception and calibration, occupancy mapping, "
                "RRT* planning and grasp trajectories"};
  root.set_version_flag("--version", std::string("naograsp ") + NAOGRASP_VERSION);
  root.require_subcommand(1);
#define NAOGRASP_COMMAND(name) register_##name(root);
#include "naograsp_commands.inc"
#undef NAOGRASP_COMMAND
  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return root.exit(e);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // the command already printed its one-line message
  } catch (const CLI::ParseError& e) {
    // One line naming the option, exit status 2 (CLI11's own codes are not ours).
    std::cerr << "naograsp: " << naograsp::printableLine(e.what()) << " (see naograsp --help)\n";
    return kExitBadInput;
  } catch (const CommandError& e) {
    std::cerr << "naograsp: " << naograsp::printableLine(e.what()) << "\n";
    return e.code();
  }
  return 0;
}
