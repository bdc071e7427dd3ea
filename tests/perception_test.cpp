// Tests of the perception module: our PCD reader/writer (cross-checked against PCL on the shared real
// captures), and the pipeline's accuracy on simulated and real (mOSD) scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "naograsp/core/csv.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pcl_reference.hpp"
#include "test_support.hpp"

namespace naograsp::perception {
namespace {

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
    if (labels) ASSERT_EQ(a.label[i], b.label[i]) << "point " << i;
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
    if (alphabet == 1 && n > 1000) EXPECT_LT(comp.size(), n / 20);
  }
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
          if (color) ASSERT_EQ(c.rgba[i], d.rgba[i]);
          if (labels) ASSERT_EQ(c.label[i], d.label[i]);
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

}  // namespace
}  // namespace naograsp::perception
