// Tests of the core module: angle helpers, CSV and YAML strictness, atomic writes.
#include <gtest/gtest.h>

#include <atomic>
#include <vector>
#include <sys/wait.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <filesystem>
#include <fstream>

#include "naograsp/core/parallel.hpp"
#include "naograsp/core/ply.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

TEST(Types, RpyRoundTripOnRandomRotations) {
  Rng rng(7);
  for (int i = 0; i < 10000; ++i) {
    const Vec3 rpy(rng.uniform(-kPi, kPi), rng.uniform(-kPi / 2 + 1e-6, kPi / 2 - 1e-6), rng.uniform(-kPi, kPi));
    const Mat3 R = rotationFromRpy(rpy.x(), rpy.y(), rpy.z());
    const Mat3 R2 = rotationFromRpy(rpyFromRotation(R).x(), rpyFromRotation(R).y(), rpyFromRotation(R).z());
    ASSERT_LT((R - R2).norm(), 1e-9) << "rpy " << rpy.transpose();
  }
}

TEST(Types, WrapAngleStaysInHalfOpenInterval) {
  Rng rng(3);
  for (int i = 0; i < 10000; ++i) {
    const double a = rng.uniform(-50, 50);
    const double w = wrapAngle(a);
    ASSERT_GT(w, -kPi);
    ASSERT_LE(w, kPi);
    ASSERT_NEAR(std::remainder(a - w, 2 * kPi), 0.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(wrapAngle(-kPi), kPi);
}

TEST(Csv, ParsesRequiredAndOptionalColumns) {
  const auto t = parseNumericCsv("a,b,w\n1,2,0.5\n# comment\n\n3,4e-3,1\n", "x.csv", {"a", "b"}, {"w"});
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.column("w"), 2);
  EXPECT_DOUBLE_EQ(t.rows[1][1], 4e-3);
  EXPECT_EQ(t.line_of_row[1], 5);
}

TEST(Csv, ErrorsNameFileLineAndColumn) {
  auto msg = [](const std::string& text) {
    try {
      parseNumericCsv(text, "p.csv", {"a", "b"});
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("a,b\n1,x\n").find("p.csv:2:2"), std::string::npos);
  EXPECT_NE(msg("a,b\n1,nan\n").find("not a finite number"), std::string::npos);
  EXPECT_NE(msg("a,b\n1\n").find("p.csv:2: 1 columns"), std::string::npos);
  EXPECT_NE(msg("1,2\n").find("header column"), std::string::npos);
  EXPECT_NE(msg("").find("empty file"), std::string::npos);
  EXPECT_NE(msg("a,b\n1,1e999\n").find("finite"), std::string::npos);
}

TEST(Yaml, RejectsUnknownKeysWrongTypesAndNonFinite) {
  auto load = [](const std::string& text) {
    YamlMap m(parseYaml(text, "c.yaml"), "c.yaml");
    double step = 1.0;
    int n = 0;
    m.get("step_m", step);
    m.get("n", n);
    if (m.has("sub")) {
      YamlMap s = m.map("sub");
      double r = 0;
      s.require("r", r);
      s.finish();
    }
    m.finish();
    return step;
  };
  EXPECT_DOUBLE_EQ(load("step_m: 2.5"), 2.5);
  EXPECT_DOUBLE_EQ(load("{}"), 1.0);
  auto err = [&](const std::string& text) {
    try {
      load(text);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err("stepp: 1"), "c.yaml: stepp is an unknown key");
  EXPECT_NE(err("step_m: abc").find("c.yaml: step_m = 'abc' (must be a number)"), std::string::npos);
  EXPECT_NE(err("step_m: .nan").find("must be finite"), std::string::npos);
  EXPECT_NE(err("n: 1.5").find("must be an integer"), std::string::npos);
  EXPECT_NE(err("sub: {q: 1}").find("c.yaml: sub.r is missing"), std::string::npos);
  EXPECT_NE(err("sub: {r: 1, q: 2}").find("c.yaml: sub.q is an unknown key"), std::string::npos);
  EXPECT_NE(err("[1, 2]").find("top level must be a mapping"), std::string::npos);
  EXPECT_NE(err("a: [").find("c.yaml: line"), std::string::npos);
  // Regression (scenario fuzzer): a complex key is a ConfigError, not an escaping YAML exception.
  EXPECT_NE(err("? [1, 2]\n: 3\n").find("is not a plain name"), std::string::npos);
  EXPECT_NE(err("sub: {r: 1, ? {a: 1} : 2}").find("a key under sub is not a plain name"), std::string::npos);
}

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  namespace fs = std::filesystem;
  const std::string dir = test::makeTempDir("atomic");
  const std::string p = dir + "/out.json";
  writeFileAtomic(p, "first");
  writeFileAtomic(p, "second");
  EXPECT_EQ(readFile(p), "second");
  // A failing writer leaves the previous file untouched and no temporary behind.
  EXPECT_THROW(writeAtomicVia(p, [](const std::string& tmp) {
                 std::ofstream(tmp) << "partial";
                 return false;
               }),
               IoError);
  EXPECT_EQ(readFile(p), "second");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_THROW(readFile(dir + "/missing"), IoError);
  // A file whose size the system does not know in advance (st_size 0) is read whole all the same.
  EXPECT_NE(readFile("/proc/self/status").find("\nPid:"), std::string::npos);
  EXPECT_THROW(readFile(dir), IoError);
  EXPECT_THROW(writeFileAtomic(dir + "/no/such/dir/x", "x"), IoError);
  fs::remove_all(dir);
}

TEST(AtomicFile, FileSetCreatesReplacesAndFailsWithoutTemporaries) {
  namespace fs = std::filesystem;
  const std::string dir = test::makeTempDir("atomicset") + "/new/set";
  // A missing folder is created; every file gets exactly its bytes (binary, empty and large too).
  std::string big(3 << 20, '\0');
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = char((i * 2654435761u) >> 13);
  writeFileSetAtomic(dir, {{"a.bin", std::string("x\0y", 3)}, {"empty.txt", ""}, {"big.pcd", big}});
  EXPECT_EQ(readFile(dir + "/a.bin"), std::string("x\0y", 3));
  EXPECT_EQ(readFile(dir + "/empty.txt"), "");
  EXPECT_EQ(readFile(dir + "/big.pcd"), big);
  // Replacing: new contents, and nothing but the named files in the folder.
  writeFileSetAtomic(dir, {{"a.bin", "second"}, {"big.pcd", "small"}});
  EXPECT_EQ(readFile(dir + "/a.bin"), "second");
  EXPECT_EQ(readFile(dir + "/big.pcd"), "small");
  auto names = [&] {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  };
  EXPECT_EQ(names(), (std::vector<std::string>{"a.bin", "big.pcd", "empty.txt"}));
  // A file that cannot be written (its name is a sub-folder that does not exist): IoError naming it, the
  // earlier files of the set are not renamed into place and no temporary is left.
  try {
    writeFileSetAtomic(dir, {{"a.bin", "third"}, {"no/such/x.txt", "x"}});
    ADD_FAILURE() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("x.txt"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readFile(dir + "/a.bin"), "second");
  EXPECT_EQ(names(), (std::vector<std::string>{"a.bin", "big.pcd", "empty.txt"}));
  // A folder path that is a file.
  EXPECT_THROW(writeFileSetAtomic(dir + "/a.bin", {{"x", "y"}}), IoError);
  fs::remove_all(fs::path(dir).parent_path().parent_path());
}

}  // namespace
}  // namespace naograsp

namespace naograsp {
namespace {

TEST(PrintableLine, KeepsUtf8EscapesControlAndInvalidBytesAndCutsLongText) {
  EXPECT_EQ(printableLine("plain text"), "plain text");
  EXPECT_EQ(printableLine("caf\xC3\xA9 \xE2\x82\xAC"), "caf\xC3\xA9 \xE2\x82\xAC");  // UTF-8 kept
  EXPECT_EQ(printableLine(std::string("a\nb\0c\x1b", 6)), "a\\x0Ab\\x00c\\x1B");
  EXPECT_EQ(printableLine("\xFF\xC3"), "\\xFF\\xC3");  // not UTF-8, truncated sequence
  EXPECT_EQ(printableLine("\xC0\xAF"), "\\xC0\\xAF");  // overlong encoding
  const std::string big(10'000'000, 'x');
  const std::string cut = printableLine(big, 400);
  EXPECT_LT(cut.size(), 450u);
  EXPECT_NE(cut.find("more bytes"), std::string::npos);
  // Property: the result is always printable ASCII or valid UTF-8, never a control byte.
  Rng rng(3);
  for (int t = 0; t < 2000; ++t) {
    std::string s;
    const int n = static_cast<int>(rng.uniform(0, 40));
    for (int i = 0; i < n; ++i) s.push_back(static_cast<char>(static_cast<int>(rng.uniform(0, 256))));
    for (const unsigned char c : printableLine(s)) EXPECT_FALSE(c < 0x20 || c == 0x7F) << int(c);
  }
}

TEST(Streams, AFullStdoutIsAnErrorWithOneLine) {
#ifdef NAOGRASP_APP
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  const std::string dir = test::makeTempDir("full");
  const std::string cmd = std::string("'") + NAOGRASP_APP + "' fk --deg 0 0 0 30 --json >/dev/full 2>'" + dir + "/err'";
  const int st = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 2);
  std::ifstream in(dir + "/err");
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("cannot write standard output"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
#else
  GTEST_SKIP() << "the naograsp app was not built";
#endif
}

TEST(Streams, OctoMapPrintsNothingOfItsOwn) {
  const std::string dir = test::makeTempDir("quiet_map");
  const auto r = test::runApp("map '" + test::sourceDir() + "/clouds/grasp_clear.pcd' --calib '" + test::sourceDir() +
                              "/calib/calib.yaml' --out '" + dir + "/m.bt'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "") << "stderr: " << r.err;
}

// Every index once, on one thread and on several, whatever the split; the setting is kept within 1..64.
TEST(ParallelFor, VisitsEveryIndexExactlyOnce) {
  const int before = innerThreads();
  for (int threads : {1, 2, 5}) {
    setInnerThreads(threads);
    EXPECT_EQ(innerThreads(), threads);
    for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{1000}}) {
      std::vector<std::atomic<int>> seen(n);
      parallelFor(n, [&](std::size_t i) { seen[i].fetch_add(1); }, 1);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i].load(), 1) << "index " << i << " of " << n << ", " << threads << " threads";
    }
  }
  setInnerThreads(0);
  EXPECT_EQ(innerThreads(), 1);
  setInnerThreads(1000);
  EXPECT_EQ(innerThreads(), 64);
  setInnerThreads(before);
}

// A batch: every item prepared once; the committed ones exactly those whose prepare said so, each after
// its own prepare and once; the started ones a prefix; a stop honoured; progress counts never going back.
TEST(RunBatch, PreparesEachItemOnceCommitsThePreparedOnesAndStartsAPrefix) {
  for (std::size_t workers : {std::size_t{1}, std::size_t{2}, std::size_t{4}}) {
    for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{5}, std::size_t{200}}) {
      std::vector<std::atomic<int>> prepared(n), committed(n);
      std::atomic<std::size_t> last_done{0};
      std::atomic<bool> backwards{false};
      const std::size_t started = runBatch(
          n, workers,
          [&](std::size_t k) {
            prepared[k].fetch_add(1);
            return k % 3 != 0;  // every third item fails before its write
          },
          [&](std::size_t k) {
            if (prepared[k].load() != 1) backwards = true;  // committed before (or without) its prepare
            committed[k].fetch_add(1);
          },
          [] { return false; },
          [&](std::size_t done, std::size_t) {
            if (done < last_done.load()) backwards = true;
            last_done = done;
          });
      EXPECT_EQ(started, n);
      EXPECT_FALSE(backwards.load()) << workers << " workers, " << n << " items";
      for (std::size_t k = 0; k < n; ++k) {
        ASSERT_EQ(prepared[k].load(), 1) << k;
        ASSERT_EQ(committed[k].load(), k % 3 != 0 ? 1 : 0) << k;
      }
    }
    // A stop after the 10th start: no item starts after it, the started ones are a prefix and all finish.
    const std::size_t n = 100;
    std::vector<std::atomic<int>> prepared(n), committed(n);
    std::atomic<int> starts{0};
    const std::size_t started = runBatch(
        n, workers,
        [&](std::size_t k) {
          starts.fetch_add(1);
          prepared[k].fetch_add(1);
          return true;
        },
        [&](std::size_t k) { committed[k].fetch_add(1); }, [&] { return starts.load() >= 10; },
        [](std::size_t, std::size_t) {});
    EXPECT_GE(started, 10u) << workers;
    EXPECT_LE(started, 10u + workers) << workers;
    for (std::size_t k = 0; k < n; ++k) {
      ASSERT_EQ(prepared[k].load(), k < started ? 1 : 0) << k;
      ASSERT_EQ(committed[k].load(), k < started ? 1 : 0) << k;
    }
  }
}

// The PLY writer: the ASCII and binary forms hold the same points, colours and edges (each decoded here
// from its own format), and a colour list of the wrong length or an edge to a missing point is refused.
TEST(Ply, AsciiAndBinaryHoldTheSamePointsColoursAndEdges) {
  PlyCloud c;
  c.comment = "test";
  Rng rng(3);
  for (int i = 0; i < 50; ++i)
    c.add(Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)), std::uint8_t(i), std::uint8_t(2 * i),
          std::uint8_t(255 - i));
  for (std::size_t i = 1; i < 50; i += 2) c.edges.emplace_back(i - 1, i);
  const std::string ascii = encodePly(c, PlyFormat::kAscii), binary = encodePly(c, PlyFormat::kBinary);
  auto body = [](const std::string& f) { return f.substr(f.find("end_header\n") + 11); };
  for (const std::string& f : {ascii, binary}) {
    EXPECT_NE(f.find("element vertex 50\n"), std::string::npos);
    EXPECT_NE(f.find("element edge 25\n"), std::string::npos);
    EXPECT_NE(f.find("property uchar red\n"), std::string::npos);
  }
  std::istringstream in(body(ascii));
  const std::string bin = body(binary);
  ASSERT_EQ(bin.size(), 50u * 15u + 25u * 8u);
  for (std::size_t i = 0; i < 50; ++i) {
    double x, y, z;
    int r, g, b;
    in >> x >> y >> z >> r >> g >> b;
    float f[3];
    std::memcpy(f, bin.data() + 15 * i, 12);
    const auto* rgb = reinterpret_cast<const unsigned char*>(bin.data() + 15 * i + 12);
    EXPECT_NEAR(x, c.points[i].x(), 1e-6);
    EXPECT_NEAR(z, c.points[i].z(), 1e-6);
    EXPECT_EQ(double(f[1]), double(float(c.points[i].y())));
    EXPECT_EQ(r, int(c.colours[i][0]));
    EXPECT_EQ(int(rgb[1]), int(c.colours[i][1]));
    EXPECT_EQ(b, int(rgb[2]));
  }
  for (std::size_t e = 0; e < 25; ++e) {
    std::size_t a = 0, b = 0;
    in >> a >> b;
    std::int32_t v[2];
    std::memcpy(v, bin.data() + 50 * 15 + 8 * e, 8);
    EXPECT_EQ(a, c.edges[e].first);
    EXPECT_EQ(std::size_t(v[1]), c.edges[e].second);
    EXPECT_EQ(b, std::size_t(v[1]));
  }
  PlyCloud bad = c;
  bad.colours.pop_back();
  EXPECT_THROW(encodePly(bad, PlyFormat::kAscii), std::invalid_argument);
  bad = c;
  bad.edges.emplace_back(0, 50);
  EXPECT_THROW(encodePly(bad, PlyFormat::kBinary), std::invalid_argument);
}

}  // namespace
}  // namespace naograsp
