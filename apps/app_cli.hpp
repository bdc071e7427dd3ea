#pragma once
/// \file The command line as a whole: the global -q/-v flags, a check of the words and options against the
/// command tree before CLI11 parses (so an unknown command or option is named before any "required"
/// complaint), `naograsp help <command>`, and the bash completion script and man page generated from the
/// same CLI11 definitions (hidden commands `naograsp completion bash` and `naograsp man`).

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace naograsp::app {

/// Adds -q/--quiet and -v/--verbose to `root` (setting g_verbosity; they may follow the subcommand too).
void addVerbosityFlags(CLI::App& root);

/// Checks `args` (argv without the program name) against `root`'s tree: the first word that is not a
/// command where one is expected, or an option the chosen command (and its parents) does not have, gives
/// one printable line ("naograsp: unknown command 'x' (commands: ...)", "naograsp fk: unknown option
/// '--x' (...)"); "" when the line is fine as far as names go (CLI11 checks the rest). A missing command
/// (no word at all, no --help or --version) is reported the same way.
std::string checkCommandLine(const CLI::App& root, const std::vector<std::string>& args);

/// "naograsp fk" for the deepest command given on the parsed (or partly parsed) line, for messages.
std::string parsedCommandPath(const CLI::App& root);

/// Adds `naograsp help [COMMAND...]`: the same text as `naograsp COMMAND... --help`.
void addHelpCommand(CLI::App& root);

/// A bash completion script for `root`: commands, then each command's options (files otherwise).
std::string bashCompletion(const CLI::App& root);
/// A man page (troff, section 1) for `root`: every visible command with its options, examples and exit
/// statuses. `version` goes into the page's footer.
std::string manPage(const CLI::App& root, const std::string& version);
/// Adds the hidden `naograsp completion bash [--out FILE]` and `naograsp man [--out FILE]` (stdout without
/// --out; a file is written atomically).
void addGeneratedDocsCommands(CLI::App& root, const std::string& version);

/// The visible commands of `app` (no hidden ones, no `help`), in the order they were added.
std::vector<const CLI::App*> visibleCommands(const CLI::App& app);

}  // namespace naograsp::app
