// naograsp: Kinect-guided grasping for the NAO humanoid. A small main; each subcommand lives in
// apps/cmd_<name>.cpp and registers itself through the generated naograsp_commands.inc.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <string>
#include <vector>
#include <iostream>

#include "naograsp/core/validate.hpp"

#include "app_cli.hpp"
#include "app_common.hpp"
#include "naograsp_build_info.hpp"

namespace naograsp::app {
#define NAOGRASP_COMMAND(name) void register_##name(CLI::App& root);
#include "naograsp_commands.inc"
#undef NAOGRASP_COMMAND
}  // namespace naograsp::app

int main(int argc, char** argv) {
  using namespace naograsp::app;
  // A closed pipe makes writes fail (EPIPE), checked and reported, instead of killing the process silently.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App root{"NAO arm kinematics, Kinect perception and calibration, occupancy mapping, "
                "RRT* planning and grasp trajectories", "naograsp"};
  const std::string version = std::string("naograsp ") + NAOGRASP_VERSION + " (commit " + NAOGRASP_COMMIT + ")";
  root.set_version_flag("--version", version, "print the version and the commit it was built from");
  root.require_subcommand(1);
  root.fallthrough();  // -q, -v and --version may follow the command too
  addVerbosityFlags(root);
#define NAOGRASP_COMMAND(name) register_##name(root);
#include "naograsp_commands.inc"
#undef NAOGRASP_COMMAND
  addHelpCommand(root);
  addGeneratedDocsCommands(root, version);
  root.footer("\nRun naograsp help COMMAND (or naograsp COMMAND --help) for a command's options, examples and exit "
              "statuses.\n\n" + exitStatusText(allExitCodes()));
  // Unknown commands and options are named before CLI11 would complain about a missing required option.
  const std::string problem = checkCommandLine(root, std::vector<std::string>(argv + 1, argv + argc));
  if (!problem.empty()) {
    std::cerr << naograsp::printableLine(problem) << "\n";
    return kExitBadInput;
  }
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
    const std::string who = parsedCommandPath(root);
    std::cerr << who << ": " << naograsp::printableLine(e.what()) << " (see " << who << " --help)\n";
    return kExitBadInput;
  } catch (const CommandError& e) {
    std::cerr << "naograsp: " << naograsp::printableLine(e.what()) << "\n";
    return e.code();
  }
  return 0;
}
