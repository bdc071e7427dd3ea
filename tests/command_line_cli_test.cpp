// Tests of the command line as a whole, through the real program: unknown commands and options named
// before any "required" complaint, `help <command>` equal to `<command> --help`, an example and the exit
// statuses in every help, --version with the build's commit, -q and -v, the generated bash completion and
// man page covering every command and option, the OMPL benchmark log of `bench planners` read back by a
// parser written from OMPL's reader, and files written only when an option asks for them.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <sys/wait.h>

#include "naograsp/core/atomic_file.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;
using test::runApp;

std::string q(const std::string& s) { return "'" + s + "'"; }

/// The commands, from the file names apps/cmd_<name>.cpp (cmd_bench_planners is "bench planners"), plus
/// the bench group: independent of the program's own listing.
std::vector<std::string> commandsFromSources() {
  std::vector<std::string> out = {"bench"};
  for (const auto& e : fs::directory_iterator(test::sourceDir() + "/apps")) {
    const std::string n = e.path().filename().string();
    if (n.rfind("cmd_", 0) != 0 || e.path().extension() != ".cpp") continue;
    std::string c = n.substr(4, n.size() - 8);
    if (c.rfind("bench_", 0) == 0) c = "bench " + c.substr(6);
    out.push_back(c);
  }
  std::sort(out.begin(), out.end());
  EXPECT_GE(out.size(), 12u);
  return out;
}

/// The long options a help text lists (words "--name" at the start of an option line).
std::set<std::string> optionsInHelp(const std::string& help) {
  std::set<std::string> out;
  static const std::regex re(R"((?:^|[ ,])(--[a-z][a-z0-9-]*))");
  std::istringstream in(help);
  std::string line;
  bool in_options = false;
  while (std::getline(in, line)) {
    if (line.rfind("Options:", 0) == 0 || line.rfind("Positionals:", 0) == 0) in_options = true;
    else if (line.rfind("Subcommands:", 0) == 0 || line.rfind("Examples:", 0) == 0) in_options = false;
    if (!in_options || line.size() < 3 || line[0] != ' ' || line[2] != '-') continue;
    const std::string names = line.substr(0, line.find("  ", 2));
    for (std::sregex_iterator it(names.begin(), names.end(), re), end; it != end; ++it) out.insert((*it)[1]);
  }
  return out;
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

/// `naograsp args` fails with exit status 2 and one line on stderr holding `message`, before any
/// "required" complaint, with nothing on stdout.
void expectRefusedNaming(const std::string& args, const std::string& message) {
  const auto r = runApp(args);
  EXPECT_EQ(r.exit_code, 2) << args;
  EXPECT_NE(r.err.find(message), std::string::npos) << args << ": " << r.err;
  EXPECT_EQ(r.err.find("required"), std::string::npos) << args << ": " << r.err;
  EXPECT_EQ(lines(r.err), 1u) << args << ": " << r.err;
  EXPECT_TRUE(r.out.empty()) << args << ": " << r.out;
}

TEST(CommandLine, AnUnknownCommandIsNamedWithTheCommandList) {
  expectRefusedNaming("nosuch", "naograsp: unknown command 'nosuch' (commands: ");
  const auto r = runApp("nosuch");
  for (const char* c : {"fk", "cloud", "bench", "grasp"}) EXPECT_NE(r.err.find(c), std::string::npos) << c << ": " << r.err;
  expectRefusedNaming("bench nosuch --scenario x.yaml", "naograsp bench: unknown command 'nosuch' (commands: planners)");
  const auto none = runApp("");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("a command is required (commands: "), std::string::npos) << none.err;
}

TEST(CommandLine, AnUnknownOptionIsNamedBeforeMissingRequiredOnes) {
  expectRefusedNaming("fk --bogus", "naograsp fk: unknown option '--bogus'");
  // A near miss is suggested, an option value given with = is still the same option.
  expectRefusedNaming("fk --deg 0 -20 0 30 --arn=left", "unknown option '--arn' (did you mean --arm?)");
  expectRefusedNaming("bench planners --runs 2 --bogus-flag", "naograsp bench planners: unknown option '--bogus-flag'");
  // Negative numbers are values, not options; the global flags are accepted after the command.
  const auto ok = runApp("fk --deg 0 -20 0 30 -q");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("hand position"), std::string::npos) << ok.out;
  // A required option that is really missing is still reported as such.
  const auto missing = runApp("fk --json");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--deg"), std::string::npos) << missing.err;
}

TEST(CommandLine, HelpCommandEqualsDashDashHelpForEveryCommand) {
  for (const std::string& c : commandsFromSources()) {
    const auto a = runApp("help " + c);
    const auto b = runApp(c + " --help");
    ASSERT_EQ(a.exit_code, 0) << c << ": " << a.err;
    ASSERT_EQ(b.exit_code, 0) << c << ": " << b.err;
    EXPECT_EQ(a.out, b.out) << c;
    EXPECT_NE(a.out.find("naograsp " + c), std::string::npos) << c << ": " << a.out;
  }
  EXPECT_EQ(runApp("help").out, runApp("--help").out);
  const auto bad = runApp("help nosuch");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("unknown command 'nosuch'"), std::string::npos) << bad.err;
}

TEST(CommandLine, EveryHelpHasAnExampleOfItsOwnAndItsExitStatuses) {
  std::vector<std::string> all = commandsFromSources();
  all.push_back("");  // the top level lists every status
  for (const std::string& c : all) {
    const auto r = runApp(c + " --help");
    ASSERT_EQ(r.exit_code, 0) << c;
    if (!c.empty()) {
      EXPECT_NE(r.out.find("Examples:\n  naograsp " + c + " "), std::string::npos) << c << ":\n" << r.out;
    }
    EXPECT_NE(r.out.find("Exit status:\n  0    success\n"), std::string::npos) << c << ":\n" << r.out;
    EXPECT_NE(r.out.find("\n  2    bad option, file or value"), std::string::npos) << c << ":\n" << r.out;
    const bool plans = c.empty() || c == "plan" || c == "grasp";
    EXPECT_EQ(r.out.find("\n  3    no collision-free path") != std::string::npos, plans) << c << ":\n" << r.out;
    EXPECT_EQ(r.out.find("\n  4    a computed motion failed") != std::string::npos, c.empty() || c == "grasp") << c;
  }
  // The kinematics examples run as printed (from the repository root).
  for (const std::string& c : {std::string("fk"), std::string("ik")}) {
    const std::string help = runApp(c + " --help").out;
    std::istringstream in(help.substr(help.find("Examples:")));
    std::string line;
    int ran = 0;
    while (std::getline(in, line))
      if (line.rfind("  naograsp " + c + " ", 0) == 0) {
        const auto r = runApp(line.substr(11));
        EXPECT_EQ(r.exit_code, 0) << line << ": " << r.err;
        ++ran;
      }
    EXPECT_GE(ran, 2) << c;
  }
}

TEST(CommandLine, VersionNamesTheBuildsCommit) {
  const auto r = runApp("--version");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_match(r.out, m, std::regex(R"(naograsp \d+\.\d+\.\d+ \(commit ([0-9a-f]{7,40}(-dirty)?|unknown)\)\n)")))
      << r.out;
  // In a git checkout it is this checkout's HEAD (CI builds and tests the same clean commit).
  const std::string tmp = test::makeTempDir("version") + "/head";
  const std::string cmd = "git -C " + q(test::sourceDir()) + " rev-parse HEAD >" + q(tmp) + " 2>/dev/null";
  if (std::system(cmd.c_str()) == 0 && m[1] != "unknown") {
    const std::string head = readFile(tmp);
    const std::string commit = m[1].str().substr(0, m[1].str().find('-'));
    EXPECT_EQ(head.rfind(commit, 0), 0u) << "HEAD " << head << " vs " << commit;
  }
  fs::remove_all(fs::path(tmp).parent_path());
  EXPECT_EQ(runApp("fk --version").out, r.out);
}

TEST(CommandLine, QuietKeepsOnlyResultsAndVerboseAddsDetails) {
  const std::string dir = test::makeTempDir("quiet");
  const std::string scen = q(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml");
  const auto normal = runApp("plan --scenario " + scen + " --iterations 3000 --out " + q(dir + "/a"));
  ASSERT_EQ(normal.exit_code, 0) << normal.err;
  EXPECT_NE(normal.out.find("\nwrote "), std::string::npos) << normal.out;
  EXPECT_TRUE(normal.err.empty()) << normal.err;
  const auto quiet = runApp("-q plan --scenario " + scen + " --iterations 3000 --out " + q(dir + "/b"));
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_TRUE(quiet.err.empty()) << quiet.err;
  // The result is printed alike (up to the measured times).
  EXPECT_EQ(quiet.out.substr(0, quiet.out.find(", first path")), normal.out.substr(0, normal.out.find(", first path")));
  EXPECT_NE(quiet.out.find("cost "), std::string::npos) << quiet.out;
  EXPECT_EQ(quiet.out.find("wrote "), std::string::npos) << quiet.out;
  EXPECT_TRUE(fs::exists(dir + "/b/result.json"));

  // Workspace progress: lines on a non-terminal stderr with -v, nothing with -q; the result either way.
  const auto v = runApp("workspace --method geometric --spacing-mm 40 --out " + q(dir + "/w.pcd") + " -v");
  ASSERT_EQ(v.exit_code, 0) << v.err;
  EXPECT_NE(v.err.find("workspace: "), std::string::npos) << v.err;
  EXPECT_GE(lines(v.err), 3u) << v.err;
  EXPECT_NE(v.err.find("finished in "), std::string::npos) << v.err;
  const auto wq = runApp("workspace --method geometric --spacing-mm 40 --out " + q(dir + "/w2.pcd") + " -q");
  ASSERT_EQ(wq.exit_code, 0) << wq.err;
  EXPECT_TRUE(wq.err.empty()) << wq.err;
  EXPECT_NE(wq.out.find("hand points"), std::string::npos) << wq.out;

  const auto both = runApp("-q -v fk --deg 0 -20 0 30");
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_EQ(lines(both.err), 1u) << both.err;
  fs::remove_all(dir);
}

TEST(CommandLine, CompletionAndManPageCoverEveryCommandAndOption) {
  const auto comp = runApp("completion bash");
  const auto man = runApp("man");
  ASSERT_EQ(comp.exit_code, 0) << comp.err;
  ASSERT_EQ(man.exit_code, 0) << man.err;
  EXPECT_NE(man.out.find(".TH NAOGRASP 1"), std::string::npos);
  for (const std::string& c : commandsFromSources()) {
    const std::string last = c.substr(c.rfind(' ') + 1);
    EXPECT_NE(comp.out.find("|" + last + "\")"), std::string::npos) << c;
    EXPECT_NE(man.out.find(".SS \"naograsp " + c + "\""), std::string::npos) << c;
    for (const std::string& o : optionsInHelp(runApp(c + " --help").out)) {
      EXPECT_NE(comp.out.find(" " + o), std::string::npos) << c << " " << o;
      std::string escaped;
      for (char ch : o) escaped += ch == '-' ? std::string("\\-") : std::string(1, ch);
      EXPECT_NE(man.out.find("\\fB" + escaped + "\\fR"), std::string::npos) << c << " " << o;
    }
  }
  // The script works in bash: options of the command being typed, commands where one is expected.
  const std::string dir = test::makeTempDir("completion");
  writeFileAtomic(dir + "/naograsp.bash", comp.out);
  const std::string script =
      "source " + q(dir + "/naograsp.bash") + "\n"
      "COMP_WORDS=(naograsp cloud --ca); COMP_CWORD=2; _naograsp; echo \"${COMPREPLY[*]}\"\n"
      "COMP_WORDS=(naograsp bench pl); COMP_CWORD=2; _naograsp; echo \"${COMPREPLY[*]}\"\n"
      "COMP_WORDS=(naograsp w); COMP_CWORD=1; _naograsp; echo \"${COMPREPLY[*]}\"\n";
  writeFileAtomic(dir + "/t.sh", script);
  const std::string cmd = "bash " + q(dir + "/t.sh") + " >" + q(dir + "/o.txt") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << readFile(dir + "/o.txt");
  EXPECT_EQ(readFile(dir + "/o.txt"), "--calib\nplanners\nworkspace\n");
  // The build wrote the same files (apps/CMakeLists.txt, target naograsp_docs), unless only the program
  // was rebuilt since (then the files are older than it).
  const std::string built = std::string(NAOGRASP_BINARY_DIR) + "/apps/";
  if (fs::exists(built + "naograsp.1") && fs::last_write_time(built + "naograsp.1") >= fs::last_write_time(NAOGRASP_APP)) {
    EXPECT_EQ(readFile(built + "naograsp.bash"), comp.out);
    EXPECT_EQ(readFile(built + "naograsp.1"), man.out);
  }
  // groff reads the page without a warning, where it is installed.
  writeFileAtomic(dir + "/naograsp.1", man.out);
  if (std::system("command -v groff >/dev/null 2>&1") == 0) {
    const std::string g = "groff -man -Tutf8 -ww -z " + q(dir + "/naograsp.1") + " >" + q(dir + "/groff.txt") + " 2>&1";
    EXPECT_EQ(std::system(g.c_str()), 0);
    EXPECT_EQ(readFile(dir + "/groff.txt"), "");
  }
  const auto bad = runApp("completion zsh");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("zsh"), std::string::npos) << bad.err;
  const auto unwritable = runApp("man --out " + q(dir + "/no/such/dir/naograsp.1"));
  EXPECT_EQ(unwritable.exit_code, 2);
  EXPECT_NE(unwritable.err.find(dir + "/no/such/dir/naograsp.1"), std::string::npos) << unwritable.err;
  fs::remove_all(dir);
}

/// One planner's section of an OMPL benchmark log.
struct LogPlanner {
  std::string name;
  std::vector<std::pair<std::string, std::string>> properties;  ///< name, type
  std::vector<std::vector<std::string>> runs;                   ///< values ("" = none)
  std::vector<std::vector<std::vector<std::string>>> progress;  ///< per run, per sample, values
};
struct Log {
  std::string library, version, experiment, host;
  int seed = -1, runs_per_planner = -1;
  double time_limit = -1, total_time = -1;
  std::map<std::string, std::vector<std::string>> enums;
  std::vector<LogPlanner> planners;
};

std::vector<std::string> split(const std::string& s, const std::string& sep) {
  std::vector<std::string> out;
  std::size_t at = 0;
  for (std::size_t k; (k = s.find(sep, at)) != std::string::npos; at = k + sep.size()) out.push_back(s.substr(at, k - at));
  out.push_back(s.substr(at));
  return out;
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

/// Reads a log the way ompl_benchmark_statistics.py's readBenchmarkLog does (OMPL 1.6): each fixed line
/// checked by its trailing words; throws std::runtime_error naming what did not match.
Log parseOmplLog(const std::string& text) {
  std::istringstream in(text);
  std::string l;
  auto next = [&](const char* what) {
    if (!std::getline(in, l)) throw std::runtime_error(std::string("log ends before ") + what);
    return l;
  };
  auto expectTail = [&](const char* what, std::vector<std::string> tail) {
    const auto w = words(next(what));
    if (w.size() < tail.size() + 1) throw std::runtime_error(std::string("bad ") + what + " line: " + l);
    for (std::size_t i = 0; i < tail.size(); ++i)
      if (w[w.size() - tail.size() + i] != tail[i]) throw std::runtime_error(std::string("bad ") + what + " line: " + l);
    return w[0];
  };
  Log log;
  auto w = words(next("version"));
  if (w.size() < 3 || w[1] != "version") throw std::runtime_error("no version line: " + l);
  log.library = w[0], log.version = w.back();
  w = words(next("experiment"));
  if (w.empty() || w[0] != "Experiment") throw std::runtime_error("no Experiment line: " + l);
  log.experiment = w.back();
  w = words(next("host"));
  if (w.size() < 3 || w[0] != "Running") throw std::runtime_error("no Running on line: " + l);
  log.host = w.back();
  if (next("start").rfind("Starting at ", 0) != 0) throw std::runtime_error("no Starting at line: " + l);
  if (next("setup") != "<<<|") throw std::runtime_error("no <<<| line: " + l);
  while (next("setup end") != "|>>>") {
  }
  log.seed = std::stoi(expectTail("seed", {"is", "the", "random", "seed"}));
  log.time_limit = std::stod(expectTail("time limit", {"seconds", "per", "run"}));
  std::stod(expectTail("memory limit", {"MB", "per", "run"}));
  log.runs_per_planner = std::stoi(expectTail("run count", {"runs", "per", "planner"}));
  log.total_time = std::stod(expectTail("total time", {"spent", "to", "collect", "the", "data"}));
  const int n_enums = std::stoi(expectTail("enum count", {"enum", "type"}));
  for (int i = 0; i < n_enums; ++i) {
    auto parts = split(next("enum"), "|");
    log.enums[parts[0]] = std::vector<std::string>(parts.begin() + 1, parts.end());
  }
  const int n_planners = std::stoi(expectTail("planner count", {"planners"}));
  for (int p = 0; p < n_planners; ++p) {
    LogPlanner pl;
    pl.name = next("planner name");
    const int common = std::stoi(expectTail("common properties", {"common", "properties"}));
    for (int i = 0; i < common; ++i) next("common property");
    const int props = std::stoi(expectTail("property count", {"properties", "for", "each", "run"}));
    for (int i = 0; i < props; ++i) {
      auto f = words(next("property"));
      if (f.size() < 2) throw std::runtime_error("bad property line: " + l);
      std::string name = f[0];
      for (std::size_t k = 1; k + 1 < f.size(); ++k) name += "_" + f[k];
      pl.properties.push_back({name, f.back()});
    }
    const int runs = std::stoi(expectTail("run count", {"runs"}));
    for (int r = 0; r < runs; ++r) {
      auto v = split(next("run"), "; ");
      if (v.empty() || !v.back().empty()) throw std::runtime_error("run line does not end in '; ': " + l);
      v.pop_back();
      if (v.size() != pl.properties.size()) throw std::runtime_error("run line has " + std::to_string(v.size()) + " values: " + l);
      pl.runs.push_back(v);
    }
    std::string after = next("end of planner");
    if (after != ".") {
      const int pprops = std::stoi(words(after).at(0));
      for (int i = 0; i < pprops; ++i) next("progress property");
      const int pruns = std::stoi(expectTail("progress run count", {"runs"}));
      for (int r = 0; r < pruns; ++r) {
        std::vector<std::vector<std::string>> samples;
        auto series = split(next("progress run"), ";");
        series.pop_back();
        for (const auto& s : series) {
          auto v = split(s, ",");
          v.pop_back();
          if (static_cast<int>(v.size()) != pprops) throw std::runtime_error("bad progress sample: " + s);
          samples.push_back(v);
        }
        pl.progress.push_back(samples);
      }
      if (next("planner end") != ".") throw std::runtime_error("no '.' after the progress data: " + l);
    }
    log.planners.push_back(pl);
  }
  return log;
}

TEST(CommandLine, BenchPlannersWritesAnOmplBenchmarkLogThatAgreesWithItsJson) {
  const std::string dir = test::makeTempDir("arena");
  const auto r = runApp("bench planners --scenario " + q(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml") +
                        " --runs 3 --time-s 0.05 --no-ompl --seed 7 --json --out " + q(dir + "/b"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  Log log;
  try {
    log = parseOmplLog(readFile(dir + "/b/bench.log"));
  } catch (const std::exception& e) {
    FAIL() << e.what();
  }
  EXPECT_EQ(log.library, "naograsp");
  EXPECT_EQ(log.experiment, j["scenario"].get<std::string>());
  EXPECT_EQ(log.seed, 7);
  EXPECT_EQ(log.runs_per_planner, 3);
  EXPECT_DOUBLE_EQ(log.time_limit, 0.05);
  EXPECT_GT(log.total_time, 0.0);
  ASSERT_EQ(log.enums.count("status"), 1u);
  ASSERT_EQ(log.planners.size(), j["planners"].size());
  ASSERT_EQ(log.planners.size(), 3u);
  for (std::size_t p = 0; p < log.planners.size(); ++p) {
    const LogPlanner& pl = log.planners[p];
    const auto& jp = j["planners"][p];
    ASSERT_EQ(pl.runs.size(), 3u) << pl.name;
    EXPECT_EQ(pl.progress.size(), 3u) << pl.name;
    std::map<std::string, std::size_t> col;
    for (std::size_t k = 0; k < pl.properties.size(); ++k) {
      col[pl.properties[k].first] = k;
      const std::string& t = pl.properties[k].second;
      EXPECT_TRUE(t == "REAL" || t == "INTEGER" || t == "BOOLEAN" || t == "ENUM" || t == "STRING") << t;
    }
    ASSERT_TRUE(col.count("time") && col.count("solved") && col.count("status") && col.count("solution_length"));
    double solved = 0, cost = 0;
    std::set<std::string> seeds;
    for (const auto& run : pl.runs) {
      const std::string& s = run[col["solved"]];
      ASSERT_TRUE(s == "0" || s == "1") << s;
      const int status = std::stoi(run[col["status"]]);
      ASSERT_LT(static_cast<std::size_t>(status), log.enums["status"].size());
      EXPECT_EQ(log.enums["status"][std::size_t(status)] == "Exact solution", s == "1");
      EXPECT_LE(std::stod(run[col["time"]]), 0.05 * 1.5 + 0.05);
      if (s == "1") solved += 1, cost += std::stod(run[col["solution_length"]]);
      seeds.insert(run[col["seed"]]);
    }
    EXPECT_EQ(seeds, (std::set<std::string>{"7", "8", "9"})) << pl.name;
    EXPECT_NEAR(solved / 3.0, jp["success_rate"].get<double>(), 1e-12) << pl.name;
    if (solved > 0) {
      EXPECT_NEAR(cost / solved, jp["mean_cost"].get<double>(), 1e-6) << pl.name;
    }
    // Progress samples: best cost never rises along a run.
    for (const auto& series : pl.progress)
      for (std::size_t k = 1; k < series.size(); ++k) EXPECT_LE(std::stod(series[k][0]), std::stod(series[k - 1][0]));
  }
  EXPECT_NE(log.planners[2].name.find("improved_RRT*"), std::string::npos) << log.planners[2].name;
  // ompl_benchmark_statistics.py, where installed, reads it too.
  const std::string script = "command -v ompl_benchmark_statistics.py >/dev/null";
  if (std::system(script.c_str()) == 0) {
    const std::string cmd = "cd " + q(dir) + " && ompl_benchmark_statistics.py b/bench.log -d b.db >/dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
  }
  fs::remove_all(dir);
}

/// Runs `naograsp args` with `cwd` as the working folder; its exit status.
int runIn(const std::string& cwd, const std::string& args, const std::string& out_file) {
  const std::string cmd = "cd " + q(cwd) + " && " + q(NAOGRASP_APP) + " " + args + " >" + q(out_file) + " 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

TEST(CommandLine, FilesAreWrittenOnlyWhenAnOptionAsksForThem) {
  const std::string dir = test::makeTempDir("nowrite");
  const std::string work = dir + "/cwd";
  fs::create_directory(work);
  const std::string src = test::sourceDir();
  ASSERT_EQ(runIn(work, "cloud " + q(src + "/clouds/grasp_clear.pcd") + " --json", dir + "/cloud.json"), 0)
      << readFile(dir + "/cloud.json");
  const auto j = nlohmann::json::parse(readFile(dir + "/cloud.json"));
  EXPECT_EQ(j["color"]["mode"], "auto");
  EXPECT_TRUE(j["color"]["hsv"].is_string()) << j["color"].dump();
  ASSERT_EQ(runIn(work, "cloud " + q(src + "/clouds/grasp_clear.pcd"), dir + "/cloud.txt"), 0);
  // The text says which colour range was chosen: the same as the report's.
  EXPECT_NE(readFile(dir + "/cloud.txt").find("colour " + j["color"]["hsv"].get<std::string>() + " (chosen automatically)"),
            std::string::npos)
      << readFile(dir + "/cloud.txt");
  ASSERT_EQ(runIn(work, "cloud " + q(src + "/clouds") + " --jobs 2", dir + "/folder.txt"), 0) << readFile(dir + "/folder.txt");
  EXPECT_NE(readFile(dir + "/folder.txt").find("hsv chosen automatically"), std::string::npos);
  ASSERT_EQ(runIn(work, "bench planners --scenario " + q(src + "/tests/data/scenarios/plane2d_two_quads.yaml") +
                            " --runs 1 --time-s 0.02 --no-ompl",
                  dir + "/bench.txt"),
            0)
      << readFile(dir + "/bench.txt");
  EXPECT_TRUE(fs::is_empty(work)) << "a command without --out wrote into the working folder";
  // With --out the files are there.
  ASSERT_EQ(runIn(work, "cloud " + q(src + "/clouds/grasp_clear.pcd") + " --out o", dir + "/o.txt"), 0);
  EXPECT_TRUE(fs::exists(work + "/o/grasp_clear/report.json"));
  EXPECT_TRUE(fs::exists(work + "/o/perception_config.yaml"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace naograsp
