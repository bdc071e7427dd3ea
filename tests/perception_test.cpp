// Tests of the perception module: our PCD reader/writer (cross-checked against PCL on the shared real
// captures), and the pipeline's accuracy on simulated and real (mOSD) scenes.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "../src/perception/lzf.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/eval.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pcl_convert.hpp"
#include "naograsp/peers/pcl_reference.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/perception/png.hpp"
#include "test_support.hpp"

namespace naograsp::perception {
namespace {

using peers::loadPcdWithPcl;

std::string shared(const std::string& rel) { return test::sharedDir() + "/" + rel; }

bool sameFloat(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void expectSameClouds(const Cloud& a, const Cloud& b, bool labels) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_TRUE(a.hasColor() && b.hasColor());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(sameFloat(a.xyz[i].x, b.xyz[i].x) && sameFloat(a.xyz[i].y, b.xyz[i].y) &&
                sameFloat(a.xyz[i].z, b.xyz[i].z))
        << "point " << i;
    // PCL forces alpha to 255 for packed-float rgb, so compare the colour channels only.
    ASSERT_EQ(a.rgba[i] & 0xffffffu, b.rgba[i] & 0xffffffu) << "point " << i;
    if (labels) { ASSERT_EQ(a.label[i], b.label[i]) << "point " << i; }
  }
}

Cloud randomCloud(Rng& rng, std::uint32_t w, std::uint32_t h, bool color, bool labels) {
  Cloud c;
  c.resize(w, h, color, labels);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (rng.uniform01() < 0.2) continue;  // keep some NaN
    // Smooth-ish data (like a depth image) so that LZF finds repeats, plus noise so it does not find all.
    c.xyz[i] = Xyz{float(i % w) * 0.001f, float(i / w) * 0.001f, float(0.8 + rng.uniform(-0.01, 0.01))};
    if (color) c.rgba[i] = packRgba(std::uint8_t(rng.uniformInt(0, 255)), 40, 200);
    if (labels) c.label[i] = std::uint32_t(rng.uniformInt(0, 50));
  }
  return c;
}

TEST(Lzf, RoundTripsRandomAndRepetitiveBuffers) {
  Rng rng(11);
  for (int t = 0; t < 30; ++t) {
    const std::size_t n = std::size_t(rng.uniformInt(0, 20000));
    std::string buf(n, '\0');
    const int alphabet = int(rng.uniformInt(1, 256));
    for (auto& ch : buf) ch = static_cast<char>(rng.uniformInt(0, alphabet - 1));
    const std::string comp = detail::lzfCompress(reinterpret_cast<const unsigned char*>(buf.data()), n);
    std::string back(n, '\0');
    ASSERT_TRUE(detail::lzfDecompress(reinterpret_cast<const unsigned char*>(comp.data()), comp.size(),
                                      reinterpret_cast<unsigned char*>(back.data()), n))
        << "trial " << t;
    ASSERT_EQ(back, buf) << "trial " << t;
    if (alphabet == 1 && n > 1000) { EXPECT_LT(comp.size(), n / 20); }
  }
}

// Every buffer of up to 16 bytes, flat and random: the end of the input (where the encoder stops searching
// for matches) comes back exactly.
TEST(Lzf, RoundTripsTinyBuffers) {
  Rng rng(13);
  for (std::size_t n = 0; n <= 16; ++n)
    for (int alphabet : {1, 2, 256}) {
      std::string buf(n, '\0');
      for (auto& ch : buf) ch = static_cast<char>(rng.uniformInt(0, alphabet - 1));
      const std::string comp = detail::lzfCompress(reinterpret_cast<const unsigned char*>(buf.data()), n);
      std::string back(n, '\0');
      ASSERT_TRUE(detail::lzfDecompress(reinterpret_cast<const unsigned char*>(comp.data()), comp.size(),
                                        reinterpret_cast<unsigned char*>(back.data()), n))
          << "n " << n << " alphabet " << alphabet;
      ASSERT_EQ(back, buf) << "n " << n << " alphabet " << alphabet;
    }
}

// Runs of short patterns (periods 1 to 40, as NaN coordinates make in a capture's field blocks) between random
// bytes: the compressor emits back references that overlap their own output, which the decoder copies in
// doubling chunks; every period and run length must come back exactly.
TEST(Lzf, RoundTripsOverlappingPatternRuns) {
  Rng rng(12);
  for (int period = 1; period <= 40; ++period) {
    std::string buf;
    for (int run = 0; run < 12; ++run) {
      for (int k = int(rng.uniformInt(0, 40)); k > 0; --k) buf.push_back(static_cast<char>(rng.uniformInt(0, 255)));
      std::string pattern(std::size_t(period), '\0');
      for (auto& ch : pattern) ch = static_cast<char>(rng.uniformInt(0, 255));
      const std::size_t len = std::size_t(rng.uniformInt(1, 700));
      for (std::size_t k = 0; k < len; ++k) buf.push_back(pattern[k % std::size_t(period)]);
    }
    const std::string comp =
        detail::lzfCompress(reinterpret_cast<const unsigned char*>(buf.data()), buf.size());
    EXPECT_LT(comp.size(), buf.size()) << "period " << period;  // the runs were found
    std::string back(buf.size(), '\0');
    ASSERT_TRUE(detail::lzfDecompress(reinterpret_cast<const unsigned char*>(comp.data()), comp.size(),
                                      reinterpret_cast<unsigned char*>(back.data()), back.size()))
        << "period " << period;
    ASSERT_EQ(back, buf) << "period " << period;
  }
}

// Our encoder's files decode, with OpenCV's (libpng's) decoder, to exactly the pixels given: grey, BGR and
// BGRA, odd sizes, random and flat content, and rows of a sub-image (a stride longer than the row).
TEST(Png, RandomImagesDecodeToTheSamePixels) {
  naograsp::Rng rng(17);
  for (int trial = 0; trial < 60; ++trial) {
    const int ch = trial % 3 == 0 ? 1 : trial % 3 == 1 ? 3 : 4;
    const int w = int(rng.uniformInt(1, 97)), h = int(rng.uniformInt(1, 61));
    cv::Mat big(h + 3, w + 5, CV_8UC(ch));
    for (int y = 0; y < big.rows; ++y)
      for (int x = 0; x < big.cols * ch; ++x)
        big.ptr<std::uint8_t>(y)[x] = trial % 5 == 0 ? std::uint8_t(200) : std::uint8_t(rng.uniformInt(0, 255));
    const cv::Mat img = big(cv::Rect(2, 1, w, h));  // not continuous: the stride is the big image's
    const std::string png = encodePng(w, h, ch, img.ptr<std::uint8_t>(0), img.step[0]);
    const std::vector<std::uint8_t> bytes(png.begin(), png.end());
    const cv::Mat back = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(back.rows, h) << "trial " << trial;
    ASSERT_EQ(back.cols, w);
    ASSERT_EQ(back.channels(), ch);
    ASSERT_EQ(back.depth(), CV_8U);
    EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0.0) << "trial " << trial << ": " << w << " x " << h << " x " << ch;
  }
  EXPECT_THROW(encodePng(0, 5, 3, nullptr, 0), std::invalid_argument);
  const std::uint8_t px[8] = {};
  EXPECT_THROW(encodePng(2, 1, 2, px, 4), std::invalid_argument);  // two channels: not a layout we encode
  EXPECT_THROW(encodePng(2, 1, 3, px, 4), std::invalid_argument);  // rows shorter than 2 x 3 bytes
}

TEST(Pcd, RoundTripsAllEncodingsOrganizedAndNot) {
  Rng rng(5);
  for (PcdEncoding enc : {PcdEncoding::kAscii, PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    for (bool color : {false, true}) {
      for (bool labels : {false, true}) {
        const Cloud c = randomCloud(rng, 37, labels ? 1 : 11, color, labels);
        const Cloud d = parsePcd(encodePcd(c, enc), "mem.pcd");
        ASSERT_EQ(d.width, c.width);
        ASSERT_EQ(d.height, c.height);
        ASSERT_EQ(d.hasColor(), color);
        ASSERT_EQ(d.hasLabel(), labels);
        for (std::size_t i = 0; i < c.size(); ++i) {
          ASSERT_TRUE(sameFloat(c.xyz[i].x, d.xyz[i].x) && sameFloat(c.xyz[i].z, d.xyz[i].z)) << i;
          if (color) { ASSERT_EQ(c.rgba[i], d.rgba[i]); }
          if (labels) { ASSERT_EQ(c.label[i], d.label[i]); }
        }
      }
    }
  }
}

TEST(Pcd, OurWriterIsReadByPcl) {
  Rng rng(8);
  const Cloud c = randomCloud(rng, 64, 48, true, false);
  const std::string dir = test::makeTempDir("pcdw");
  for (PcdEncoding enc : {PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    const std::string p = dir + "/c.pcd";
    savePcd(p, c, enc);
    const Cloud back = loadPcdWithPcl(p);
    expectSameClouds(c, back, false);
  }
  std::filesystem::remove_all(dir);
}

TEST(Pcd, ReadsAsciiWithPackedFloatRgbAndExtraFields) {
  float rgbf;
  const std::uint32_t rgb = packRgba(10, 20, 30, 0);
  std::memcpy(&rgbf, &rgb, 4);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", double(rgbf));
  const std::string text = std::string("# comment\nVERSION 0.7\nFIELDS x y z rgb normal_x\nSIZE 4 4 4 4 4\nTYPE F F F F F\n"
                                       "COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 ") +
                           buf + " 0.5\nnan nan nan " + buf + " 0\n";
  const Cloud c = parsePcd(text, "a.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.xyz[0].y, 2.0f);
  EXPECT_TRUE(std::isnan(c.xyz[1].x));
  EXPECT_EQ(red(c.rgba[0]), 10);
  EXPECT_EQ(green(c.rgba[0]), 20);
  EXPECT_EQ(blue(c.rgba[0]), 30);
}

std::string errorOf(const std::string& bytes) {
  try {
    parsePcd(bytes, "bad.pcd");
  } catch (const IoError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Pcd, RejectsBadFilesWithAMessageNamingTheFile) {
  Rng rng(3);
  const Cloud c = randomCloud(rng, 40, 30, true, false);
  const std::string good_b = encodePcd(c, PcdEncoding::kBinary);
  const std::string good_c = encodePcd(c, PcdEncoding::kBinaryCompressed);
  std::vector<std::string> bad = {
      "", "hello world\n", "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA binary\n12345678",
      good_b.substr(0, good_b.size() - 5), good_c.substr(0, good_c.size() - 5),
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000\nHEIGHT 1\nPOINTS 1000000000\nDATA binary\n",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA binary\n",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F X\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 zz\n",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA lzma\n"};
  // A binary_compressed header claiming a huge uncompressed size over a tiny block.
  {
    std::string lie = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000\nHEIGHT 1\nDATA binary_compressed\n";
    const std::uint32_t cs = 4, us = 1200000000u;
    lie.append(reinterpret_cast<const char*>(&cs), 4).append(reinterpret_cast<const char*>(&us), 4).append("abcd");
    bad.push_back(lie);
  }
  // Corrupt LZF stream: flip bytes inside the block.
  {
    std::string corrupt = good_c;
    for (std::size_t i = corrupt.size() - 200; i < corrupt.size(); i += 7) corrupt[i] = char(0xff);
    bad.push_back(corrupt);
  }
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const std::string m = errorOf(bad[i]);
    EXPECT_EQ(m.rfind("bad.pcd: ", 0), 0u) << "case " << i << ": " << m;
  }
}

TEST(Pcd, RandomTruncationsAndByteFlipsNeverCrash) {
  Rng rng(21);
  const Cloud c = randomCloud(rng, 20, 10, true, true);
  for (PcdEncoding enc : {PcdEncoding::kAscii, PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    const std::string good = encodePcd(c, enc);
    for (int t = 0; t < 300; ++t) {
      std::string b = good;
      if (t % 2) {
        b.resize(std::size_t(rng.uniformInt(0, std::int64_t(b.size()) - 1)));
      } else {
        for (int k = 0; k < 3; ++k) b[std::size_t(rng.uniformInt(0, std::int64_t(b.size()) - 1))] = char(rng.uniformInt(0, 255));
      }
      try {
        const Cloud d = parsePcd(b, "f.pcd");
        ASSERT_EQ(std::size_t(d.width) * d.height, d.size());
      } catch (const IoError&) {
      }
    }
  }
}

TEST(PcdShared, MatchesPclOnEverySharedCloud) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn2.pcd");
  for (const char* f : {"mosd_learn2.pcd", "mosd_learn43.pcd", "milk_cartoon_all_small_clorox.pcd",
                        "industrial_training_table.pcd"}) {
    SCOPED_TRACE(f);
    const bool labels = std::string(f).rfind("mosd", 0) == 0;
    const Cloud ours = loadPcd(shared(std::string("clouds/") + f));
    const Cloud ref = loadPcdWithPcl(shared(std::string("clouds/") + f), labels);
    expectSameClouds(ours, ref, labels);
  }
  const Cloud m = loadPcd(shared("clouds/mosd_learn2.pcd"));
  EXPECT_EQ(m.width, 640u);
  EXPECT_EQ(m.height, 480u);
  EXPECT_EQ(m.countFinite(), 206423u);  // from the shared README
  EXPECT_EQ(loadPcd(shared("clouds/industrial_training_table.pcd")).height, 1u);
}



// The shared truth CSVs mix a file-name column with numbers (core's readNumericCsv takes numbers only):
// every cell is kept as a number (NaN when not numeric) and the first cell as the file name.
struct TruthCsv {
  std::vector<std::string> header, path_of_row;
  std::vector<std::vector<double>> rows;
  int column(const std::string& n) const {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == n) return int(k);
    ADD_FAILURE() << "no column " << n;
    return 0;
  }
};

TruthCsv readNumericCsvWithFileColumn(const std::string& path) {
  std::ifstream in(path);
  TruthCsv t;
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream ss(l);
    while (std::getline(ss, cell, ',')) out.push_back(cell);
    return out;
  };
  if (!std::getline(in, line)) return t;
  t.header = split(line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto cells = split(line);
    t.path_of_row.push_back(cells[0]);
    std::vector<double> row;
    for (const auto& c : cells) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      row.push_back(end && *end == '\0' && !c.empty() ? v : std::nan(""));
    }
    t.rows.push_back(row);
  }
  return t;
}

// --- Pipeline on the real mOSD captures, against the label-derived truth in mosd_tables/objects.csv ---

struct MosdCase {
  const char* file;
  int object;       // object number in mosd_objects.csv (labels object*10+10 .. +19)
};

class MosdAccuracy : public ::testing::TestWithParam<MosdCase> {};

TEST_P(MosdAccuracy, PlaneCentroidAndSegmentationMatchTheLabels) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_objects.csv");
  const MosdCase mc = GetParam();
  const TruthCsv tables = readNumericCsvWithFileColumn(shared("clouds/mosd_tables.csv"));
  const TruthCsv objects = readNumericCsvWithFileColumn(shared("clouds/mosd_objects.csv"));
  const Cloud cloud = loadPcd(shared(std::string("clouds/") + mc.file));
  // The colour range comes from the CSV's median hue of the object (+- 12, wrapping), not from our code.
  const std::vector<double>* obj = nullptr;
  for (std::size_t r = 0; r < objects.rows.size(); ++r)
    if (objects.path_of_row[r] == mc.file && int(objects.rows[r][std::size_t(objects.column("object"))]) == mc.object) obj = &objects.rows[r];
  ASSERT_NE(obj, nullptr);
  const int hue = int((*obj)[std::size_t(objects.column("median_hue_cv"))]);
  PerceptionConfig cfg;
  cfg.color.mode = perception::ColorMode::kRange;
  cfg.color.range = HsvRange{(hue - 12 + 180) % 180, (hue + 12) % 180, 70, 255, 40, 255};
  const auto r = runPipeline(cloud, cfg);
  ASSERT_TRUE(r.ok()) << r.message();
  // Plane within 2 degrees and 1 cm.
  const std::vector<double>* tab = nullptr;
  for (std::size_t k = 0; k < tables.rows.size(); ++k)
    if (tables.path_of_row[k] == mc.file) tab = &tables.rows[k];
  ASSERT_NE(tab, nullptr);
  const Vec3 n_truth((*tab)[std::size_t(tables.column("a"))], (*tab)[std::size_t(tables.column("b"))], (*tab)[std::size_t(tables.column("c"))]);
  const double d_truth = (*tab)[std::size_t(tables.column("d"))];
  const double ang = radToDeg(std::acos(std::clamp(r->plane.normal.dot(n_truth.normalized()), -1.0, 1.0)));
  EXPECT_LT(ang, 2.0);
  EXPECT_NEAR(r->plane.d, d_truth, 0.01);
  // Visible centroid within 2 cm.
  const Vec3 c_truth((*obj)[std::size_t(objects.column("cx"))], (*obj)[std::size_t(objects.column("cy"))], (*obj)[std::size_t(objects.column("cz"))]);
  EXPECT_LT((r->target.centroid - c_truth).norm(), 0.02) << r->target.centroid.transpose() << " vs " << c_truth.transpose();
  // Segmentation IoU against the labels.
  std::size_t inter = 0, labelled = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) labelled += int(cloud.label[i] / 10) == mc.object + 1 ? 1 : 0;
  for (int i : r->target.indices) inter += int(cloud.label[std::size_t(i)] / 10) == mc.object + 1 ? 1 : 0;
  const double iou = double(inter) / double(labelled + r->target.indices.size() - inter);
  EXPECT_GE(iou, 0.8) << "inter " << inter << " labelled " << labelled << " ours " << r->target.indices.size();
}

INSTANTIATE_TEST_SUITE_P(Shared, MosdAccuracy,
                         ::testing::Values(MosdCase{"mosd_learn2.pcd", 2}, MosdCase{"mosd_learn43.pcd", 1}),
                         [](const auto& info) { return std::string(info.param.file).substr(0, 11); });

TEST(PipelineShared, AutomaticHsvPicksTheOrangeTubeInLearn43) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn43.pcd");
  const Cloud cloud = loadPcd(shared("clouds/mosd_learn43.pcd"));
  const auto r = runPipeline(cloud, PerceptionConfig{});
  ASSERT_TRUE(r.ok()) << r.message();
  // mosd_objects.csv: object 1 (the tube) centroid.
  EXPECT_LT((r->target.centroid - Vec3(-0.1519, 0.1711, 0.6891)).norm(), 0.03);
}

TEST(PipelineShared, UnorganizedIndustrialTableWorks) {
  NAOGRASP_REQUIRE_SHARED("clouds/industrial_training_table.pcd");
  const Cloud cloud = loadPcd(shared("clouds/industrial_training_table.pcd"));
  ASSERT_FALSE(cloud.organized());
  PerceptionConfig cfg;
  cfg.color.mode = perception::ColorMode::kNone;  // the tutorial's goal: the largest object on the table
  const auto r = runPipeline(cloud, cfg);
  ASSERT_TRUE(r.ok()) << r.message();
  // The shared README: plane about (-0.010, 0.025, 1.000, -0.034) in the table frame (z up).
  const Vec3 n_ref = Vec3(-0.010, 0.025, 1.000).normalized();
  EXPECT_LT(radToDeg(std::acos(std::clamp(r->plane.normal.dot(n_ref), -1.0, 1.0))), 2.0);
  EXPECT_NEAR(r->plane.d, -0.034, 0.01);
  EXPECT_GT(r->target.indices.size(), 50u);
  EXPECT_GT(r->target.height_m, 0.01);
  for (int i : r->target.indices) ASSERT_GT(r->plane.height(cloud.xyz[std::size_t(i)].vec()), 0.0);
  // Colour segmentation directly on points works too (auto range).
  const auto rc = runPipeline(cloud, PerceptionConfig{});
  EXPECT_TRUE(rc.ok()) << rc.message();
}

// Brute-force reference for euclideanClusters: breadth-first search over every pair of members, connected
// when closer than the tolerance and (organized) within the pixel window. O(n^2), for small clouds only.
std::vector<std::vector<int>> bruteClusters(const Cloud& c, const std::vector<int>& idx, const ClusterParams& p) {
  const int W = int(c.width);
  auto linked = [&](int a, int b) {
    if (c.organized() && (std::abs(a % W - b % W) > p.window_px || std::abs(a / W - b / W) > p.window_px))
      return false;
    return (c.xyz[std::size_t(a)].vec() - c.xyz[std::size_t(b)].vec()).norm() <= p.tolerance_m;
  };
  std::vector<int> members = idx;
  std::sort(members.begin(), members.end());
  std::vector<bool> seen(members.size(), false);
  std::vector<std::vector<int>> out;
  for (std::size_t s = 0; s < members.size(); ++s) {
    if (seen[s]) continue;
    std::vector<std::size_t> queue{s};
    seen[s] = true;
    for (std::size_t q = 0; q < queue.size(); ++q)
      for (std::size_t t = 0; t < members.size(); ++t)
        if (!seen[t] && linked(members[queue[q]], members[t])) seen[t] = true, queue.push_back(t);
    std::vector<int> cl;
    for (std::size_t k : queue) cl.push_back(members[k]);
    std::sort(cl.begin(), cl.end());
    if (int(cl.size()) >= p.min_points && int(cl.size()) <= p.max_points) out.push_back(cl);
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return out;
}

TEST(Clusters, OrganizedAndUnorganizedEqualBruteForceOnRandomClouds) {
  Rng rng(2024);
  for (int trial = 0; trial < 40; ++trial) {
    const bool organized = trial % 2 == 0;
    const std::uint32_t w = organized ? 48 : 900, h = organized ? 30 : 1;
    Cloud c;
    c.resize(w, h, false);
    // A few blobs at random depths plus scattered points: components of all sizes, some touching.
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (rng.uniform01() < 0.15) continue;
      const double x = organized ? double(i % w) * 0.004 : rng.uniform(0.0, 0.3);
      const double y = organized ? double(i / w) * 0.004 : rng.uniform(0.0, 0.3);
      const double z = organized ? 0.8 + 0.05 * std::floor(rng.uniform(0.0, 3.0)) + rng.uniform(-0.003, 0.003)
                                 : rng.uniform(0.0, 0.05);
      c.xyz[i] = Xyz{float(x), float(y), float(z)};
    }
    std::vector<int> idx = removeNaN(c);
    std::vector<int> sub;
    for (int i : idx)
      if (rng.uniform01() < 0.8) sub.push_back(i);
    ClusterParams p;
    p.tolerance_m = organized ? 0.01 : 0.015;
    p.window_px = 1 + trial % 3;
    p.min_points = 1 + int(rng.uniformInt(0, 5));
    p.max_points = 400;
    const auto expect = bruteClusters(c, sub, p);
    EXPECT_EQ(euclideanClusters(c, sub, p), expect) << "trial " << trial;
    // The same members in a shuffled order: the same clusters, each still in ascending order.
    std::vector<int> shuffled = sub;
    for (std::size_t k = shuffled.size(); k > 1; --k)
      std::swap(shuffled[k - 1], shuffled[std::size_t(rng.uniformInt(0, std::int64_t(k) - 1))]);
    auto got = euclideanClusters(c, shuffled, p);
    auto key = [](std::vector<std::vector<int>> v) {
      std::sort(v.begin(), v.end());
      return v;
    };
    EXPECT_EQ(key(got), key(expect)) << "trial " << trial << " (shuffled input)";
  }
}

TEST(Plane, OnePassAboveBandEqualsAbovePlaneInBothOrientations) {
  Rng rng(77);
  for (int trial = 0; trial < 12; ++trial) {
    const bool organized = trial % 2 == 0;
    Cloud c;
    c.resize(organized ? 80 : 4000, organized ? 50 : 1, false);
    // A tilted table with boxes on one side (or both, so the majority decides the objects orientation).
    const Vec3 n = Vec3(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 1.0).normalized();
    const Vec3 u = n.unitOrthogonal(), v = n.cross(u);
    const double side = trial % 4 < 2 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double a = rng.uniform(-0.5, 0.5), b = rng.uniform(-0.5, 0.5);
      double h = rng.uniform(-0.002, 0.002);
      const double r = rng.uniform01();
      if (r < 0.25) h = side * rng.uniform(0.0, 0.5);
      else if (r < 0.3) h = -side * rng.uniform(0.0, 0.5);
      const Vec3 p = Vec3(0, 0, 1.2) + a * u + b * v + h * n;
      c.xyz[i] = Xyz{float(p.x()), float(p.y()), float(p.z())};
    }
    const std::vector<int> idx = removeNaN(c);
    PlaneParams pp;
    pp.normal_toward = trial % 3 == 0 ? NormalToward::kAuto : (trial % 3 == 1 ? NormalToward::kSensor : NormalToward::kObjects);
    AboveParams ap;
    ap.min_height_m = 0.01 + 0.01 * trial;
    ap.max_height_m = 0.3;
    Rng r1(5), r2(5);
    auto plain = fitPlane(c, idx, pp, r1);
    auto fused = fitPlaneAndAbove(c, idx, pp, ap, r2);
    ASSERT_TRUE(plain && fused) << "trial " << trial;
    EXPECT_EQ(plain.value().inliers, fused.value().plane.inliers);
    EXPECT_EQ(plain.value().normal, fused.value().plane.normal);
    const auto expect = abovePlane(c, idx, fused.value().plane, ap);
    EXPECT_EQ(fused.value().above, expect) << "trial " << trial << " orientation " << toString(pp.normal_toward);
    if (pp.normal_toward == NormalToward::kAuto && !organized) {
      // The origin (a camera-frame capture's sensor) lies 1.2 m off the plane: auto faces it, whichever
      // side holds more points.
      EXPECT_GT(fused.value().plane.d, 0.2) << "trial " << trial;
    } else {
      EXPECT_GT(expect.size(), 100u) << "trial " << trial;
    }
  }
}

TEST(Pipeline, ExpectedFailuresNameTheStage) {
  Cloud all_nan;
  all_nan.resize(64, 48, true);
  auto r = runPipeline(all_nan, PerceptionConfig{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("stage nan_removal"), std::string::npos) << r.message();
  // Scattered points: no plane.
  Cloud scatter;
  scatter.resize(200, 1, true);
  Rng srng(4);
  for (auto& p : scatter.xyz) p = Xyz{float(srng.uniform(-1, 1)), float(srng.uniform(-1, 1)), float(srng.uniform(1, 3))};
  PerceptionConfig strict;
  strict.plane.min_inlier_fraction = 0.5;
  r = runPipeline(scatter, strict);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("stage plane: no plane"), std::string::npos) << r.message();
  // A cloud without colour when colour segmentation is asked.
  Cloud flat;
  flat.resize(64, 48, false);
  Rng rng(2);
  for (std::size_t i = 0; i < flat.size(); ++i)
    flat.xyz[i] = Xyz{float(i % 64) * 0.01f, float(i / 64) * 0.01f, float(1.0 + rng.normal(0, 0.001))};
  for (int y = 10; y < 20; ++y)
    for (int x = 10; x < 20; ++x) flat.xyz[std::size_t(y * 64 + x)].z = 0.95f;
  r = runPipeline(flat, PerceptionConfig{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("stage color"), std::string::npos) << r.message();
  // Without colour segmentation the block in front of the plane is the target.
  PerceptionConfig none;
  none.color.mode = perception::ColorMode::kNone;
  r = runPipeline(flat, none);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->target.indices.size(), 100u);
  // Two equal blocks: ambiguous.
  for (int y = 30; y < 40; ++y)
    for (int x = 40; x < 50; ++x) flat.xyz[std::size_t(y * 64 + x)].z = 0.95f;
  r = runPipeline(flat, none);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("several equal candidates"), std::string::npos) << r.message();
  // ... and a hint resolves it.
  none.target.use_hint = true;
  none.target.hint_m = {0.45, 0.35, 0.95};
  r = runPipeline(flat, none);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_NEAR(r->target.centroid.x(), 0.445, 0.01);
}

TEST(Pipeline, HsvRangeParsingAndWrapAround) {
  const HsvRange red = parseHsvRange("170:10,100:255,50:255", "opt");
  EXPECT_TRUE(red.contains(175, 200, 200));
  EXPECT_TRUE(red.contains(5, 200, 200));
  EXPECT_FALSE(red.contains(90, 200, 200));
  EXPECT_FALSE(red.contains(5, 50, 200));
  for (const char* bad : {"", "1:2,3:4", "1:2,3:4,5:x", "0:200,0:255,0:255", "0:10,200:100,0:255", "0:10;0:255,0:255"})
    EXPECT_THROW(parseHsvRange(bad, "opt"), ConfigError) << bad;
}

TEST(Pipeline, ShippedExampleConfigIsTheDefaults) {
  const PerceptionConfig c = loadPerceptionConfig(test::sourceDir() + "/clouds/perception.yaml");
  EXPECT_EQ(toYaml(c), toYaml(PerceptionConfig{}));
}

TEST(Pipeline, ConfigIsStrictAndRoundTrips) {
  PerceptionConfig c;
  c.plane.iterations = 77;
  c.color.mode = perception::ColorMode::kRange;
  c.color.range = HsvRange{160, 20, 90, 250, 30, 240};
  c.target.use_hint = true;
  c.target.hint_m = {0.1, 0.2, 0.7};
  const PerceptionConfig d = perceptionConfigFromYaml(parseYaml(toYaml(c), "rt.yaml"), "rt.yaml");
  EXPECT_EQ(d.plane.iterations, 77);
  EXPECT_EQ(d.color.range.toString(), "160:20,90:250,30:240");
  EXPECT_TRUE(d.target.use_hint);
  EXPECT_DOUBLE_EQ(d.target.hint_m[2], 0.7);
  auto msg = [](const std::string& y) {
    try {
      perceptionConfigFromYaml(parseYaml(y, "p.yaml"), "p.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("plane: {iterationz: 3}\n").find("plane.iterationz"), std::string::npos);
  EXPECT_NE(msg("plane: {distance_threshold_m: -1}\n").find("p.yaml: plane.distance_threshold_m = -1"), std::string::npos);
  EXPECT_NE(msg("mask: {median_ksize: 4}\n").find("mask.median_ksize"), std::string::npos);
  EXPECT_NE(msg("color: {mode: rainbow}\n").find("color.mode"), std::string::npos);
  EXPECT_NE(msg("color: {range: \"1:2\"}\n").find("color.range"), std::string::npos);
}


TEST(Pipeline, EveryWrittenNumberIsCheckedAndEveryWrittenNameIsParsed) {
  // The field tables drive writing, reading and checking: every number toYaml writes is refused, naming its
  // key, when set far below any valid value (a value of the right type), and every name (an enum) when set to a word that is none.
  const std::string written = toYaml(PerceptionConfig{});
  const YAML::Node base = parseYaml(written, "w.yaml");
  auto loadError = [](const YAML::Node& n) {
    YAML::Emitter out;
    out << n;
    try {
      perceptionConfigFromYaml(parseYaml(out.c_str(), "p.yaml"), "p.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  int numbers = 0, names = 0;
  for (const auto& section : base) {
    const std::string sec = section.first.as<std::string>();
    if (!section.second.IsMap()) continue;
    for (const auto& field : section.second) {
      const std::string key = field.first.as<std::string>();
      if (!field.second.IsScalar()) continue;
      const std::string value = field.second.as<std::string>();
      if (value == "true" || value == "false") continue;
      YAML::Node n = YAML::Clone(base);
      double v = 0;
      const bool number = YAML::convert<double>::decode(field.second, v);
      if (!number && sec == "color" && key == "range") continue;  // checked by HsvRangeParsingAndWrapAround
      n[sec][key] = number ? "-1000000000" : "bogus";  // an integer, so valid for int and double fields alike
      const std::string msg = loadError(n);
      EXPECT_NE(msg.find("p.yaml: " + sec + "." + key), std::string::npos) << sec << "." << key << ": " << msg;
      (number ? numbers : names) += 1;
    }
  }
  EXPECT_GE(numbers, 30);  // every numeric field of the eleven sections
  EXPECT_EQ(names, 2);     // plane.normal_toward, color.mode
  // What is written loads back to itself.
  EXPECT_EQ(toYaml(perceptionConfigFromYaml(base, "w.yaml")), written);
}


// --- Object boundaries, growth, centre models, evaluation ---

// An organized cloud of a depth-image surface z(x, y) seen by a pinhole camera (fx = fy = 525), so that
// creases can be placed exactly.
template <class Depth>
Cloud surfaceCloud(int w, int h, const Depth& depth) {
  Cloud c;
  c.resize(std::uint32_t(w), std::uint32_t(h), true);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double u = (x - 0.5 * w) / 525.0, v = (y - 0.5 * h) / 525.0;
      const double z = depth(u, v);
      c.xyz[std::size_t(y * w + x)] = Xyz{float(u * z), float(v * z), float(z)};
      c.rgba[std::size_t(y * w + x)] = packRgba(200, 200, 200);
    }
  return c;
}

TEST(Boundaries, ConcaveValleysAreCreasesConvexRidgesAndPlanesAreNot) {
  // Property over seeded random folds: a surface folded along the column x = x0 by +-angle. A valley (the
  // fold away from the camera) is a crease line near x0 and nowhere else; a ridge and a tilted plane have
  // no crease at all.
  Rng rng(31);
  GrowParams p;
  for (int trial = 0; trial < 12; ++trial) {
    const int w = 160, h = 60;
    const double slope = rng.uniform(0.6, 1.5);  // each half's depth slope (a 60-110 degree fold)
    const double z0 = rng.uniform(0.6, 1.0);
    const int x0 = int(rng.uniformInt(50, 110));
    const double u0 = (x0 - 0.5 * w) / 525.0;
    for (int kind = 0; kind < 3; ++kind) {
      const Cloud c = surfaceCloud(w, h, [&](double u, double) {
        const double du = u - u0;
        // Valley (concave, as inside a corner): the fold is the farthest point; ridge: the nearest.
        if (kind == 0) return z0 - slope * std::abs(du) * z0;
        if (kind == 1) return z0 + slope * std::abs(du) * z0;
        return z0 + slope * du * z0;  // a tilted plane
      });
      std::vector<int> all(c.size());
      for (std::size_t i = 0; i < c.size(); ++i) all[i] = int(i);
      const std::vector<std::uint8_t> cr = concaveCreases(c, all, p);
      int on_line = 0, off_line = 0;
      for (int y = 10; y < h - 10; ++y)
        for (int x = 10; x < w - 10; ++x) {
          if (!cr[std::size_t(y * w + x)]) continue;
          (std::abs(x - x0) <= 2 ? on_line : off_line)++;
        }
      if (kind == 0) {
        ASSERT_GE(on_line, h - 20) << "trial " << trial << ": the valley at x = " << x0 << " is not a full crease line";
        ASSERT_EQ(off_line, 0) << "trial " << trial << ": crease pixels away from the valley";
      } else {
        ASSERT_EQ(on_line + off_line, 0) << "trial " << trial << (kind == 1 ? ": a ridge" : ": a plane") << " has creases";
      }
    }
  }
}

// The crease test written pixel by pixel, straight from its definition (GrowParams, concaveCreases): 3x3
// means of finite pixels (at least 5), the squared valley ratio in four directions with the occluding-edge
// test, non-maximum suppression along the direction, one-pixel dilation. The library computes it by tiles.
std::vector<std::uint8_t> referenceCreases(const Cloud& c, const GrowParams& p) {
  const int W = int(c.width), H = int(c.height), s = p.baseline_px;
  auto mean = [&](int x, int y, float* m) {
    if (x < 0 || y < 0 || x >= W || y >= H) return false;
    float a[3] = {0, 0, 0};
    int n = 0;
    for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
      for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
        const Xyz& q = c.xyz[std::size_t(yy) * W + xx];
        if (!q.finite()) continue;
        a[0] += q.x, a[1] += q.y, a[2] += q.z, ++n;
      }
    if (n < 5) return false;
    for (int k = 0; k < 3; ++k) m[k] = a[k] / float(n);
    return true;
  };
  static const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  auto valley = [&](int x, int y, int dk) {
    float cc[3], a[3], b[3];
    if (!mean(x, y, cc) || !mean(x - s * dirs[dk][0], y - s * dirs[dk][1], a) ||
        !mean(x + s * dirs[dk][0], y + s * dirs[dk][1], b))
      return 0.0f;
    float behind = 0, e2 = 0, c2 = 0, la2 = 0, lb2 = 0;
    for (int k = 0; k < 3; ++k) {
      behind -= (0.5f * (a[k] + b[k]) - cc[k]) * cc[k];
      e2 += (b[k] - a[k]) * (b[k] - a[k]), c2 += cc[k] * cc[k];
      la2 += (a[k] - cc[k]) * (a[k] - cc[k]), lb2 += (b[k] - cc[k]) * (b[k] - cc[k]);
    }
    const float chord2 = e2 * c2;
    if (behind <= 0 || !(chord2 > 0) || la2 > 9 * lb2 || lb2 > 9 * la2) return 0.0f;
    return behind * behind / chord2;
  };
  const float ratio = float(p.concave_ratio * p.concave_ratio);
  std::vector<std::uint8_t> thin(c.size(), 0), out(c.size(), 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int dk = 0; dk < 4; ++dk) {
        const float v = valley(x, y, dk);
        if (v > ratio && v >= valley(x - dirs[dk][0], y - dirs[dk][1], dk) &&
            v >= valley(x + dirs[dk][0], y + dirs[dk][1], dk)) {
          thin[std::size_t(y) * W + x] = 1;
          break;
        }
      }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
        for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx)
          out[std::size_t(y) * W + x] |= thin[std::size_t(yy) * W + xx];
  return out;
}

TEST(Boundaries, TiledCreaseTestAgreesWithThePixelByPixelDefinition) {
  // Property over seeded random clouds whose size is not a multiple of the tile (16): random folds and
  // boxes of random depth with NaN holes, so that creases, occluding edges and missing pixels cross tile
  // borders and the image border; every pixel's answer must equal the reference's. The crease values of
  // the tiled code and of the reference differ in summation order only where a cancellation would show,
  // so a handful of disagreements would be tolerable; none are expected.
  Rng rng(77);
  for (int trial = 0; trial < 6; ++trial) {
    const int w = int(rng.uniformInt(40, 90)), h = int(rng.uniformInt(30, 70));
    const double z0 = rng.uniform(0.6, 1.2), slope = rng.uniform(0.5, 1.5);
    const double u0 = rng.uniform(-0.03, 0.03);
    Cloud c = surfaceCloud(w, h, [&](double u, double v) {
      double z = z0 - slope * std::abs(u - u0) * z0;  // a valley
      if (v > 0.01 && std::abs(u + 0.02) < 0.02) z -= 0.05;  // a box in front (occluding edges)
      return z;
    });
    for (int k = 0; k < w * h / 15; ++k) {  // NaN holes
      const std::size_t i = std::size_t(rng.uniformInt(0, std::int64_t(c.size()) - 1));
      c.xyz[i] = Xyz{std::nanf(""), std::nanf(""), std::nanf("")};
    }
    GrowParams p;
    p.baseline_px = int(rng.uniformInt(2, 7));
    std::vector<int> all(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) all[i] = int(i);
    const std::vector<std::uint8_t> got = concaveCreases(c, all, p), want = referenceCreases(c, p);
    int differ = 0, creases = 0;
    for (std::size_t i = 0; i < c.size(); ++i) differ += (got[i] != 0) != (want[i] != 0), creases += want[i] != 0;
    EXPECT_EQ(differ, 0) << "trial " << trial << " (" << w << " x " << h << ", baseline " << p.baseline_px << ")";
    EXPECT_GT(creases, h / 2) << "trial " << trial << ": the valley should give a crease line";
  }
}

TEST(Boundaries, TiledCreaseTestAgreesWithTheDefinitionOnARealCapture) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn/learn22.pcd");
  const Cloud c = loadPcd(naograsp::test::sharedDir() + "/clouds/mosd_learn/learn22.pcd");
  GrowParams p;
  std::vector<int> all(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) all[i] = int(i);
  const std::vector<std::uint8_t> got = concaveCreases(c, all, p), want = referenceCreases(c, p);
  int differ = 0, creases = 0;
  for (std::size_t i = 0; i < c.size(); ++i) differ += (got[i] != 0) != (want[i] != 0), creases += want[i] != 0;
  EXPECT_EQ(differ, 0);
  EXPECT_GT(creases, 1000) << "learn22 (stacked boxes) has long creases";
}

// A simulated scene with objects given here: table, target and other objects around it.
Scene sceneWith(const std::vector<SceneObject>& objects, const Vec3& camera_at, const Vec3& look_at) {
  Scene s;
  s.name = "test";
  s.T_torso_camera = lookAtCamera(camera_at, look_at);
  SceneObject table;
  table.name = "table", table.role = "table";
  table.T_torso_object.translation() = Vec3(0.2, 0, -0.045);
  table.size_m = Vec3(0.5, 0.7, 0.05);
  table.rgb = {205, 200, 190};
  s.objects.push_back(table);
  for (const auto& o : objects) s.objects.push_back(o);
  return s;
}

SceneObject object(const std::string& name, Shape shape, const Vec3& centre, const Vec3& size, std::array<std::uint8_t, 3> rgb,
                   bool target, double yaw = 0) {
  SceneObject o;
  o.name = name, o.shape = shape, o.size_m = size, o.rgb = rgb, o.target = target;
  o.T_torso_object.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  o.T_torso_object.translation() = centre;
  return o;
}

TEST(Boundaries, TargetStopsAtAWhiteBoxStackedOnItAndAtATouchingNeighbour) {
  // A red cereal-box-sized box with a white box standing on its top and a lower grey box touching its side,
  // set 3 cm back: colour growth alone (no saturated conflict) swallows both. Seeded camera positions and
  // yaws. (Known limit, see the issue note: a neighbour whose face is flush and coplanar with the target's
  // -- equal heights side by side -- has no geometric boundary; only colour separates it.)
  Rng pose_rng(5);
  for (int trial = 0; trial < 4; ++trial) {
    const double yaw = pose_rng.uniform(-0.3, 0.3);
    const Scene s = sceneWith({object("red", Shape::kBox, Vec3(0.18, -0.08, 0.04), Vec3(0.12, 0.14, 0.12), {200, 30, 30}, true, yaw),
                               object("white_on_top", Shape::kBox, Vec3(0.18, -0.08, 0.15), Vec3(0.09, 0.09, 0.10), {235, 235, 235}, false, yaw),
                               object("grey_side", Shape::kBox, Vec3(0.15, 0.05, 0.02), Vec3(0.12, 0.12, 0.08), {150, 150, 150}, false)},
                              Vec3(0.85, -0.1 + pose_rng.uniform(-0.05, 0.05), 0.5), Vec3(0.18, -0.03, 0.05));
    Rng rng(100 + std::uint64_t(trial));
    const Capture cap = renderScene(s, rng);
    PerceptionConfig cfg;
    cfg.color.mode = perception::ColorMode::kRange;
    cfg.color.range = parseHsvRange("170:10,100:255,50:255", "test");
    const auto r = runPipeline(cap.cloud, cfg);
    ASSERT_TRUE(r.ok()) << r.message();
    const int target = cap.truth.targetIndex();
    std::size_t own = 0;
    for (int i : r->target.indices) own += cap.object_of_pixel[std::size_t(i)] == target ? 1 : 0;
    std::vector<std::size_t> per(s.objects.size(), 0);
    for (int i : r->target.indices)
      if (cap.object_of_pixel[std::size_t(i)] >= 0) per[std::size_t(cap.object_of_pixel[std::size_t(i)])]++;
    ASSERT_GT(double(own), 0.97 * double(r->target.indices.size()))
        << "trial " << trial << ": the target swallowed a neighbour (points of table, red, white on top, grey at the side: "
        << per[0] << ", " << per[1] << ", " << per[2] << ", " << per[3] << ")";
    ASSERT_GT(double(own), 0.85 * double(cap.truth.objects[std::size_t(target)].visible_pixels)) << "trial " << trial;
  }
}

TEST(Centre, BoxesAndCylindersKeepTheirModelAndCentreOnTheSimulator) {
  // Property over seeded random sizes and yaws: the centre is near the truth and the model names the shape
  // (a cylinder standing upright is "cylinder", a box "box").
  Rng rng(77);
  int cylinders_named = 0, cylinder_trials = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const bool cyl = trial % 2 == 1;
    const double d = rng.uniform(0.05, 0.08), hgt = rng.uniform(0.06, 0.12);
    const Vec3 size = cyl ? Vec3(d, d, hgt) : Vec3(d, rng.uniform(0.04, 0.08), hgt);
    const Vec3 centre(0.18 + rng.uniform(-0.03, 0.03), -0.05 + rng.uniform(-0.05, 0.05), -0.02 + hgt / 2);
    const Scene s = sceneWith({object("t", cyl ? Shape::kCylinder : Shape::kBox, centre, size, {200, 30, 30}, true,
                                      rng.uniform(-0.6, 0.6))},
                              Vec3(0.8, -0.1, 0.4), Vec3(0.17, -0.05, -0.02));
    Rng r2(200 + std::uint64_t(trial));
    const Capture cap = renderScene(s, r2);
    PerceptionConfig cfg;
    cfg.color.mode = perception::ColorMode::kRange;
    cfg.color.range = parseHsvRange("170:10,100:255,50:255", "test");
    const auto r = runPipeline(cap.cloud, cfg);
    ASSERT_TRUE(r.ok()) << r.message();
    const auto& t = cap.truth.objects[std::size_t(cap.truth.targetIndex())];
    // Cylinders within 3 mm; boxes at random yaws within 8 mm (the box model takes the footprint along the
    // viewing direction; the shipped scenes keep 5 mm, SimulatedAccuracy in simulate_test).
    EXPECT_LT((r->target.center - t.center_camera).norm(), cyl ? 0.003 : 0.008)
        << "trial " << trial << " " << toString(r->target.center_model) << ": " << r->target.center_reason;
    if (cyl) {
      ++cylinder_trials;
      cylinders_named += r->target.center_model == CenterModel::kCylinder ? 1 : 0;
    } else {
      ASSERT_EQ(r->target.center_model, CenterModel::kBox) << r->target.center_reason;
    }
  }
  EXPECT_GE(cylinders_named, cylinder_trials - 1) << "upright cylinders not recognised as cylinders";
}

TEST(Centre, UnorganizedCaptureGivesASaneCentreAndHeight) {
  // The organized capture re-stored as W x 1 (as some mOSD frames are): the centre stays within 1 cm of the
  // truth and the height within 1 cm of the object's (the failure seen: 8 cm off, 27.6 cm for a can).
  Rng rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    const bool cyl = trial % 2 == 0;
    const double hgt = rng.uniform(0.07, 0.12);
    const Scene s = sceneWith({object("t", cyl ? Shape::kCylinder : Shape::kBox, Vec3(0.18, -0.06, -0.02 + hgt / 2),
                                      Vec3(0.066, 0.066, hgt), {200, 30, 30}, true),
                               object("w", Shape::kBox, Vec3(0.2, 0.06, 0.01), Vec3(0.06, 0.06, 0.06), {230, 230, 230}, false)},
                              Vec3(0.8, -0.1, 0.4), Vec3(0.17, -0.05, -0.02));
    Rng r2(300 + std::uint64_t(trial));
    const Capture cap = renderScene(s, r2);
    const Cloud flat = extractIndices(cap.cloud, removeNaN(cap.cloud));
    ASSERT_FALSE(flat.organized());
    PerceptionConfig cfg;
    cfg.color.mode = perception::ColorMode::kRange;
    cfg.color.range = parseHsvRange("170:10,100:255,50:255", "test");
    const auto r = runPipeline(flat, cfg);
    ASSERT_TRUE(r.ok()) << r.message();
    const auto& t = cap.truth.objects[std::size_t(cap.truth.targetIndex())];
    EXPECT_LT((r->target.center - t.center_camera).norm(), 0.01) << "trial " << trial << " " << r->target.center_reason;
    EXPECT_NEAR(r->target.height_m, hgt, 0.01) << "trial " << trial;
  }
}

TEST(Eval, LabelsFromTheRendererGiveSmallErrorsAndTheUniquenessRuleHolds) {
  // Labels made from the renderer's object-of-pixel map (table 1, object k -> 10 k + 20): the red target is
  // colour-unique, the white box is not, and the target's centroid error and IoU are what the pipeline's own
  // target gives (checked independently here).
  const Scene s = sceneWith({object("red", Shape::kBox, Vec3(0.18, -0.06, 0.01), Vec3(0.05, 0.06, 0.06), {200, 30, 30}, true),
                             object("white", Shape::kBox, Vec3(0.2, 0.06, 0.01), Vec3(0.06, 0.06, 0.06), {230, 230, 230}, false)},
                            Vec3(0.8, -0.1, 0.4), Vec3(0.17, -0.0, -0.02));
  Rng rng(8);
  Capture cap = renderScene(s, rng);
  cap.cloud.label.assign(cap.cloud.size(), 0);
  for (std::size_t i = 0; i < cap.cloud.size(); ++i) {
    const int o = cap.object_of_pixel[i];
    // Table: its top only (as in mOSD), not the sides of the table slab.
    if (o == 0 && cap.cloud.xyz[i].finite() &&
        std::abs(cap.truth.table_normal_camera.dot(cap.cloud.xyz[i].vec()) + cap.truth.table_d) < 0.005)
      cap.cloud.label[i] = 1;
    else if (o > 0) cap.cloud.label[i] = std::uint32_t(10 * o + 10);  // red -> 20 (object 2), white -> 30
  }
  const FrameTruth truth = truthFromLabels(cap.cloud, "sim");
  ASSERT_EQ(truth.objects.size(), 2u);
  EXPECT_TRUE(truth.objects[0].colour_unique);
  EXPECT_FALSE(truth.objects[1].colour_unique);
  ASSERT_TRUE(truth.table_normal.has_value());
  EXPECT_LT(std::acos(std::min(1.0, std::abs(truth.table_normal->dot(cap.truth.table_normal_camera)))), 0.01);
  const FrameEval f = evaluateFrame(cap.cloud, "sim/frame.pcd", truth, PerceptionConfig{});
  ASSERT_EQ(f.scores.size(), 1u);
  const ObjectScore& sc = f.scores[0];
  ASSERT_TRUE(sc.found) << sc.message;
  Vec3 m = Vec3::Zero();
  std::size_t n = 0, inter = 0;
  for (std::size_t i = 0; i < cap.cloud.size(); ++i)
    if (cap.object_of_pixel[i] == 1 && cap.cloud.xyz[i].finite()) m += cap.cloud.xyz[i].vec(), ++n;
  m /= double(n);
  for (int i : sc.found_indices) inter += cap.object_of_pixel[std::size_t(i)] == 1 ? 1 : 0;
  EXPECT_NEAR(sc.centroid_error_mm, 1000 * (sc.centroid - m).norm(), 1e-6);
  EXPECT_LT(sc.centroid_error_mm, 5.0);
  EXPECT_NEAR(sc.iou, double(inter) / double(n + sc.found_indices.size() - inter), 1e-9);
  EXPECT_GT(sc.iou, 0.9);
  EXPECT_LT(sc.plane_angle_deg, 0.5);
  const EvalSummary sum = summarize({f});
  EXPECT_EQ(sum.targets, 1u);
  EXPECT_EQ(sum.within_10mm, 1u);
  // The PNG decodes (a PNG signature and an IHDR of the promised width).
  const std::string png = renderEvalPng({f});
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
}

TEST(Eval, UnlabelledAndBadLabelsAreIoErrorsNamingTheSource) {
  Cloud c;
  c.resize(8, 8, true);
  auto msg = [](const Cloud& cl) {
    try {
      truthFromLabels(cl, "x.pcd");
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg(c).find("x.pcd: no label field"), std::string::npos) << msg(c);
  c.label.assign(c.size(), 1);  // table only
  for (auto& p : c.xyz) p = Xyz{0, 0, 1};
  EXPECT_NE(msg(c).find("marks no object"), std::string::npos) << msg(c);
  EXPECT_EQ(sceneCategory("learn0.pcd"), "boxes");
  EXPECT_EQ(sceneCategory("learn24.pcd"), "stacked");
  EXPECT_EQ(sceneCategory("learn25.pcd"), "occluded");
  EXPECT_EQ(sceneCategory("learn44.pcd"), "cylindric");
  EXPECT_EQ(sceneCategory("mine.pcd"), "uncategorised");
}

TEST(EvalShared, LearnSetGoalsOfIssue12) {
  // All 45 mOSD learn frames: the colour-unique targets (our rule, that of objects.csv) at least all but one
  // within 10 mm, all within 20 mm, median IoU >= 0.92. The real frames were never used to pick constants
  // beyond a check that the defaults sit on a plateau (see the issue note).
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn/learn0.pcd");
  std::vector<FrameEval> frames;
  for (int k = 0; k < 45; ++k) {
    const std::string f = shared("clouds/mosd_learn/learn" + std::to_string(k) + ".pcd");
    const Cloud c = loadPcd(f);
    frames.push_back(evaluateFrame(c, f, truthFromLabels(c, f), PerceptionConfig{}));
  }
  const EvalSummary s = summarize(frames);
  EXPECT_GE(s.targets, 14u);
  EXPECT_EQ(s.found, s.targets);
  EXPECT_GE(s.within_10mm + 1, s.targets);
  EXPECT_EQ(s.within_20mm, s.targets);
  EXPECT_GE(s.median_iou, 0.92);
  EXPECT_LT(s.median_plane_deg, 1.0);
}

// ---- PCL interop: every point type users hold, both ways -------------------------------------------------

/// An organized 3 x 2 cloud with a NaN pixel, distinct colours and labels, and a viewpoint.
Cloud interopCloud() {
  Cloud c;
  c.resize(3, 2, true, true);
  for (std::uint32_t i = 0; i < 6; ++i) {
    if (i != 4) c.xyz[i] = Xyz{0.1f * float(i), -0.2f * float(i), 0.5f + float(i)};
    c.rgba[i] = packRgba(std::uint8_t(10 * i), std::uint8_t(200 - i), std::uint8_t(7 * i), std::uint8_t(255 - i));
    c.label[i] = 1000 + i;
  }
  const double vp[7] = {0.1, -0.2, 0.3, 0.5, 0.5, -0.5, 0.5};
  std::copy(vp, vp + 7, c.viewpoint);
  return c;
}

template <class PointT>
void expectInteropRoundTrip(bool colour, bool label) {
  const Cloud c = interopCloud();
  const pcl::PointCloud<PointT> pc = toPcl<PointT>(c);
  ASSERT_EQ(pc.width, 3u);
  ASSERT_EQ(pc.height, 2u);
  ASSERT_EQ(pc.size(), 6u);
  EXPECT_TRUE(pc.isOrganized());
  EXPECT_FALSE(pc.is_dense);  // pixel 4 is NaN
  // PCL's own accessors see the same pixels: (column, row) = (1, 1) is index 4.
  EXPECT_TRUE(std::isnan(pc.at(1, 1).x));
  EXPECT_EQ(pc.at(2, 0).z, c.xyz[2].z);
  EXPECT_FLOAT_EQ(pc.sensor_origin_.y(), -0.2f);
  // viewpoint is (tx ty tz qw qx qy qz); PCL's quaternion is (w, x, y, z).
  EXPECT_FLOAT_EQ(pc.sensor_orientation_.w(), 0.5f);
  EXPECT_FLOAT_EQ(pc.sensor_orientation_.y(), -0.5f);
  EXPECT_FLOAT_EQ(pc.sensor_orientation_.z(), 0.5f);
  const Cloud back = fromPcl(pc);
  ASSERT_EQ(back.width, 3u);
  ASSERT_EQ(back.height, 2u);
  EXPECT_EQ(back.hasColor(), colour);
  EXPECT_EQ(back.hasLabel(), label);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_TRUE(sameFloat(back.xyz[i].x, c.xyz[i].x) && sameFloat(back.xyz[i].y, c.xyz[i].y) &&
                sameFloat(back.xyz[i].z, c.xyz[i].z)) << i;
    if constexpr (!std::is_same_v<PointT, pcl::PointXYZ>) {
      ASSERT_TRUE(colour);
      EXPECT_EQ(back.rgba[i], c.rgba[i]) << i;
      // PCL's named channels agree with our packing (0xAARRGGBB).
      EXPECT_EQ(pc.points[i].r, red(c.rgba[i]));
      EXPECT_EQ(pc.points[i].g, green(c.rgba[i]));
      EXPECT_EQ(pc.points[i].b, blue(c.rgba[i]));
      EXPECT_EQ(pc.points[i].a, c.rgba[i] >> 24);
    }
    if (label) {
      EXPECT_EQ(back.label[i], c.label[i]) << i;
    }
  }
  for (int k = 0; k < 7; ++k) EXPECT_NEAR(back.viewpoint[k], c.viewpoint[k], 1e-7) << k;
}

TEST(PclInterop, EveryPointTypeRoundTripsOrganizedCloudsWithNaNsColoursAndLabels) {
  expectInteropRoundTrip<pcl::PointXYZ>(false, false);
  expectInteropRoundTrip<pcl::PointXYZRGB>(true, false);
  expectInteropRoundTrip<pcl::PointXYZRGBA>(true, false);
  expectInteropRoundTrip<pcl::PointXYZRGBL>(true, true);
}

TEST(PclInterop, PclCloudsComeInWithTheirChannelsAndShape) {
  // Built the way PCL users build them: push_back (unorganized, width = size), named channels.
  pcl::PointCloud<pcl::PointXYZRGBL> pc;
  for (int i = 0; i < 4; ++i) {
    pcl::PointXYZRGBL p;
    p.x = float(i), p.y = 2.0f * float(i), p.z = 1.0f;
    p.r = std::uint8_t(50 + i), p.g = 60, p.b = std::uint8_t(70 - i), p.a = 255;
    p.label = std::uint32_t(i % 2);
    pc.push_back(p);
  }
  const Cloud c = fromPcl(pc);
  ASSERT_EQ(c.width, 4u);
  ASSERT_EQ(c.height, 1u);
  EXPECT_FALSE(c.organized());
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c.xyz[i].y, 2.0f * float(i));
    EXPECT_EQ(c.rgba[i], packRgba(std::uint8_t(50 + i), 60, std::uint8_t(70 - i), 255));
    EXPECT_EQ(c.label[i], std::uint32_t(i % 2));
  }
  // Our cloud without colour or labels: opaque black and label 0 in PCL's types; XYZ keeps only coordinates.
  Cloud plain;
  plain.resize(2, 1, false);
  plain.xyz[0] = Xyz{1, 2, 3};
  plain.xyz[1] = Xyz{4, 5, 6};
  const auto rgbl = toPcl<pcl::PointXYZRGBL>(plain);
  EXPECT_TRUE(rgbl.is_dense);
  EXPECT_EQ(rgbl.points[1].rgba, 0xff000000u);
  EXPECT_EQ(rgbl.points[1].label, 0u);
  EXPECT_FALSE(fromPcl(toPcl<pcl::PointXYZ>(plain)).hasColor());
  EXPECT_EQ(fromPcl(toPcl<pcl::PointXYZ>(plain)).xyz[1].z, 6.0f);
}

TEST(PclInterop, InconsistentShapesAreRefusedBothWays) {
  pcl::PointCloud<pcl::PointXYZ> pc;
  pc.points.resize(5);
  pc.width = 2;
  pc.height = 2;  // 4 != 5 points
  try {
    fromPcl(pc);
    ADD_FAILURE() << "a 2 x 2 PCL cloud of 5 points was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("2 x 2"), std::string::npos) << e.what();
  }
  Cloud c;
  c.xyz.resize(3);  // width 0 x height 1
  EXPECT_THROW(toPcl<pcl::PointXYZRGB>(c), ConfigError);
  Cloud bad_colour = interopCloud();
  bad_colour.rgba.pop_back();
  EXPECT_THROW(toPcl<pcl::PointXYZRGBA>(bad_colour), ConfigError);
}

}  // namespace
}  // namespace naograsp::perception
