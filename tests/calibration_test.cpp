// Tests of the calibration module: the similarity type and its file, the pre-rotation, eq. 2.26, and the
// accuracy of LTLS / Ceres / Umeyama on synthetic common points with a known transform (issue 4).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/calibration/static_transform.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "test_support.hpp"

namespace naograsp::calibration {
namespace {

Eigen::Quaterniond randomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 1));
  return q.normalized();
}

Similarity randomSimilarity(Rng& rng) {
  return Similarity::fromParts(rng.uniform(0.5, 2.0), randomRotation(rng),
                               Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)));
}

// The Kinect depth-noise model the tests simulate (independent of the library's defaults on purpose).
double kinectSigma(double z) { return 0.0012 + 0.0019 * std::pow(std::max(z - 0.4, 0.0), 2); }

struct Synthetic {
  PointPairs pairs;
  Similarity T_true;
  std::vector<bool> outlier;
  std::vector<Vec3> targets_torso;  // held-out points of the workspace (ground truth)
};

// Per-axis noise = kNoiseFactor * kinectSigma(z). The factor is pinned to the reference for the closed
// form (Umeyama: median about 0.09 deg and 1.5 mm over random sets of 15 points); the test below checks that
// the generated sets really reproduce it, so the goals are judged in the setting.
constexpr double kNoiseFactor = 0.32;

// A random calibration set: common points spread over NAO's two-arm workspace (torso frame), a Kinect with an
// arbitrary orientation looking at the workspace centre from 0.8-1.3 m, depth-dependent noise on the camera
// points, 0.3 mm per axis on the torso points, and optional gross outliers of 5-20 cm.
Synthetic makeSet(Rng& rng, int n, double outlier_fraction, bool noisy, double noise_factor = kNoiseFactor) {
  Synthetic s;
  const Eigen::Quaterniond R = randomRotation(rng);
  const double scale = rng.uniform(0.98, 1.02);
  const Vec3 centre(0.125, 0.0, 0.125);
  const double dist = rng.uniform(0.8, 1.3);
  const Vec3 origin = centre - dist * (R * Vec3::UnitZ());  // camera looks along its optical z
  s.T_true = Similarity::fromParts(scale, R, origin);
  const Similarity T_camera_torso = s.T_true.inverse();
  auto workspacePoint = [&] {
    return Vec3(rng.uniform(-0.05, 0.30), rng.uniform(-0.30, 0.30), rng.uniform(-0.10, 0.35));
  };
  const int n_out = static_cast<int>(std::lround(outlier_fraction * n));
  for (int i = 0; i < n; ++i) {
    const Vec3 p_torso = workspacePoint();
    Vec3 p_cam = T_camera_torso.apply(p_torso);
    Vec3 p_t = p_torso;
    if (noisy) {
      const double sg = kinectSigma(p_cam.z()) * noise_factor;
      p_cam += Vec3(rng.normal(0, sg), rng.normal(0, sg), rng.normal(0, sg));
      p_t += Vec3(rng.normal(0, 3e-4), rng.normal(0, 3e-4), rng.normal(0, 3e-4));
    }
    const bool out = i < n_out;
    if (out) {
      const Vec3 dir = Vec3(rng.normal(0, 1), rng.normal(0, 1), rng.normal(0, 1)).normalized();
      p_t += rng.uniform(0.05, 0.20) * dir;
    }
    s.pairs.camera.push_back(p_cam);
    s.pairs.torso.push_back(p_t);
    s.outlier.push_back(out);
  }
  for (int i = 0; i < 20; ++i) s.targets_torso.push_back(workspacePoint());
  return s;
}

struct Errors {
  double rot_deg, trans_mm, scale, target_rms_mm;
};

Errors errorsOf(const Similarity& est, const Synthetic& s) {
  Errors e;
  e.rot_deg = radToDeg(rotationDistance(est.rotation, s.T_true.rotation));
  e.trans_mm = 1e3 * (est.translation - s.T_true.translation).norm();
  e.scale = std::abs(est.scale - s.T_true.scale);
  // Held-out targets seen by the camera (noise-free) and mapped to the torso by the estimate.
  const Similarity T_camera_torso = s.T_true.inverse();
  double sum2 = 0;
  for (const Vec3& p : s.targets_torso) sum2 += (est.apply(T_camera_torso.apply(p)) - p).squaredNorm();
  e.target_rms_mm = 1e3 * std::sqrt(sum2 / s.targets_torso.size());
  return e;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

struct MethodStats {
  std::vector<double> rot, trans, scale, target;
  void add(const Errors& e) {
    rot.push_back(e.rot_deg);
    trans.push_back(e.trans_mm);
    scale.push_back(e.scale);
    target.push_back(e.target_rms_mm);
  }
  std::string summary(const char* name) const {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%-8s median rot %.4f deg, trans %.3f mm, scale %.2e, targets RMS %.3f mm", name,
                  median(rot), median(trans), median(scale), median(target));
    return buf;
  }
};

// ------------------------------------------------------------------------------------- similarity

TEST(Similarity, ApplyInverseComposeRoundTrips) {
  Rng rng(11);
  for (int i = 0; i < 2000; ++i) {
    const Similarity A = randomSimilarity(rng), B = randomSimilarity(rng);
    const Vec3 p(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    ASSERT_LT((A.inverse().apply(A.apply(p)) - p).norm(), 1e-12 * (1 + p.norm()) * 10);
    ASSERT_LT(((A * B).apply(p) - A.apply(B.apply(p))).norm(), 1e-11);
    ASSERT_LT(((A * A.inverse()).apply(p) - p).norm(), 1e-11);
    const Eigen::Vector4d h = A.matrix() * p.homogeneous();
    ASSERT_LT((h.head<3>() - A.apply(p)).norm(), 1e-11);
    ASSERT_LT((Similarity::fromMatrix(A.matrix()).apply(p) - A.apply(p)).norm(), 1e-10);
    // Distances scale by `scale`: a similarity, not just any affine map.
    const Vec3 p2(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    ASSERT_NEAR((A.apply(p) - A.apply(p2)).norm(), A.scale * (p - p2).norm(), 1e-10);
  }
}

TEST(Similarity, YamlRoundTripThroughCalibrationFile) {
  Rng rng(5);
  const std::string dir = test::makeTempDir("calib_yaml");
  for (int i = 0; i < 50; ++i) {
    const Similarity T = randomSimilarity(rng);
    YAML::Emitter out;
    out.SetDoublePrecision(17);
    out << YAML::BeginMap << YAML::Key << "T_torso_camera" << YAML::Value << YAML::BeginMap;
    emitSimilarity(out, T);
    out << YAML::EndMap << YAML::EndMap;
    const std::string path = dir + "/c.yaml";
    std::ofstream(path) << out.c_str();
    const Similarity L = loadCalibration(path);
    ASSERT_NEAR(L.scale, T.scale, 1e-14);
    ASSERT_LT(rotationDistance(L.rotation, T.rotation), 1e-12);
    ASSERT_LT((L.translation - T.translation).norm(), 1e-14);
  }
  std::filesystem::remove_all(dir);
}

std::string loadError(const std::string& text) {
  const std::string dir = test::makeTempDir("calib_bad");
  const std::string path = dir + "/bad.yaml";
  std::ofstream(path) << text;
  std::string msg = "no error";
  try {
    loadCalibration(path);
  } catch (const ConfigError& e) {
    msg = e.what();
  }
  std::filesystem::remove_all(dir);
  return msg;
}

TEST(Similarity, LoadRejectsMissingWrongTypedAndInconsistentFields) {
  const std::string ok_t = "  translation_m: [0.1, 0.2, 0.3]\n  rotation_quaternion_xyzw: [0, 0, 0, 1]\n";
  EXPECT_EQ(loadError("T_torso_camera:\n  scale: 1\n" + ok_t), "no error");
  EXPECT_NE(loadError("T_torso_camera:\n" + ok_t).find("T_torso_camera.scale is missing"), std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: abc\n" + ok_t).find("T_torso_camera.scale"), std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: -1\n" + ok_t).find("must be > 0"), std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: 1\n  translation_m: [0.1, 0.2]\n  rotation_quaternion_xyzw: [0,0,0,1]\n")
                .find("T_torso_camera.translation_m has 2 values"),
            std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: 1\n  translation_m: [0, 0, 0]\n").find("rotation_quaternion_xyzw is missing"),
            std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: 1\n  translation_m: [0, 0, 0]\n  rotation_quaternion_xyzw: [0, 0, 0, 2]\n")
                .find("norm must be 1"),
            std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: 1\n" + ok_t + "  rotation_rpy_rad: [0.1, 0, 0]\n").find("disagrees"),
            std::string::npos);
  EXPECT_NE(loadError("T_torso_camera:\n  scale: 1\n" + ok_t + "  shear: 2\n").find("T_torso_camera.shear is an unknown key"),
            std::string::npos);
  EXPECT_NE(loadError("scale: 1\n").find("T_torso_camera is missing"), std::string::npos);
  EXPECT_NE(loadError("T_torso_camera: 3\n").find("T_torso_camera must be a mapping"), std::string::npos);
  EXPECT_NE(loadError("format: other\nT_torso_camera:\n  scale: 1\n" + ok_t).find("format"), std::string::npos);
  // rpy alone is enough
  EXPECT_EQ(loadError("T_torso_camera:\n  scale: 1\n  translation_m: [0, 0, 0]\n  rotation_rpy_rad: [0.1, 0.2, 0.3]\n"),
            "no error");
}

// ----------------------------------------------------------------------------------- pre-rotation

TEST(PreRotation, OpticalFrameMapsToTorsoAxes) {
  const Mat3 T = preRotationOptical();
  // camera x right -> torso -y (right), camera y down -> torso -z, camera z forward -> torso +x.
  EXPECT_LT((T * Vec3::UnitX() - (-Vec3::UnitY())).norm(), 1e-15);
  EXPECT_LT((T * Vec3::UnitY() - (-Vec3::UnitZ())).norm(), 1e-15);
  EXPECT_LT((T * Vec3::UnitZ() - Vec3::UnitX()).norm(), 1e-15);
  EXPECT_NEAR(T.determinant(), 1.0, 1e-15);
}

TEST(PreRotation, PaperDeviceFrameMatchesEquation224) {
  const Mat3 T = preRotationPaperDevice();
  const Vec3 p(0.3, -0.7, 1.9);
  // eq. 2.24: [X' Y' Z'] = [-Z -X Y]
  EXPECT_LT((T * p - Vec3(-p.z(), -p.x(), p.y())).norm(), 1e-14);
  // and eq. 2.23's product applied to coordinates is not that map (the reading documented in the header).
  const Mat3 product =
      (Eigen::AngleAxisd(-kPi / 2, Vec3::UnitX()) * Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ())).toRotationMatrix();
  EXPECT_GT((product * p - Vec3(-p.z(), -p.x(), p.y())).norm(), 0.1);
  EXPECT_THROW(preRotationByName("sideways", "option --pre-rotation"), ConfigError);
}

// ------------------------------------------------------------------------------------- eq. 2.26

TEST(Ltls, DesignMatrixIsTheFirstOrderModel) {
  // A dx must equal the first-order change of (1 + lambda) exp(-[eps]x) p + dT - p (to O(|dx|^2)).
  Rng rng(3);
  for (int k = 0; k < 200; ++k) {
    const Vec3 p(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.5, 2));
    Eigen::Matrix<double, 7, 1> dx;
    for (int i = 0; i < 7; ++i) dx[i] = rng.uniform(-1, 1);
    const double h = 1e-6;
    const Vec3 eps = h * dx.segment<3>(3);
    const Vec3 exact =
        (1 + h * dx[6]) * (Eigen::AngleAxisd(eps.norm(), -eps.normalized()) * p) + h * dx.head<3>() - p;
    const Vec3 lin = ltlsDesignMatrix({p}) * (h * dx);
    ASSERT_LT((exact - lin).norm(), 1e-10) << "at point " << p.transpose();
  }
}

// -------------------------------------------------------------------------------- degeneracy

TEST(Degeneracy, DetectedWithAClearReason) {
  PointPairs p;
  p.camera = {Vec3(0, 0, 1), Vec3(0.1, 0, 1)};
  p.torso = p.camera;
  EXPECT_NE(findDegeneracy(p).value_or("").find("fewer than 3"), std::string::npos);
  p.camera.push_back(Vec3(0.2, 0, 1));  // collinear
  p.torso.push_back(Vec3(0.2, 0, 1));
  EXPECT_NE(findDegeneracy(p).value_or("").find("camera points are collinear"), std::string::npos);
  p.camera = {Vec3(0, 0, 1), Vec3(0, 0, 1), Vec3(0, 0, 1)};
  EXPECT_NE(findDegeneracy(p).value_or("").find("coincide"), std::string::npos);
  p.camera = {Vec3(0, 0, 1), Vec3(0.1, 0, 1), Vec3(0, 0.1, 1)};
  p.torso = p.camera;
  EXPECT_FALSE(findDegeneracy(p).has_value());
  p.torso = {Vec3(0, 0, 1), Vec3(0.1, 0, 1), Vec3(0.2, 0, 1)};
  EXPECT_NE(findDegeneracy(p).value_or("").find("torso points are collinear"), std::string::npos);
  p.torso = {Vec3(0, 0, 1), Vec3(0.1, 0, 1)};
  EXPECT_NE(findDegeneracy(p).value_or("").find("counts differ"), std::string::npos);
  p.torso = {Vec3(0, 0, 1), Vec3(0.1, 0, std::nan("")), Vec3(0, 0.1, 1)};
  EXPECT_NE(findDegeneracy(p).value_or("").find("point 2: a coordinate is not a finite number"), std::string::npos);
  p.torso = p.camera;
  p.weight = {1, 0, 1};
  EXPECT_NE(findDegeneracy(p).value_or("").find("weight"), std::string::npos);
  p.weight.clear();
  p.camera = {Vec3(0, 0, 1), Vec3(0.1, 0, 1), Vec3(0.2, 0, 1)};
  auto l = solveLtls(p);
  EXPECT_FALSE(l.ok());
  EXPECT_EQ(l.status(), Status::kInvalidInput);
  EXPECT_FALSE(solveUmeyama(p).ok());
  EXPECT_FALSE(calibrate(p).ok());
  EXPECT_FALSE(refineCeres(p, Similarity::identity(), {}).ok());
}

// ----------------------------------------------------------------------------------- accuracy

TEST(Accuracy, NoiseFreeDataRecoveredTo1e9ByAllThreeMethods) {
  Rng rng(2024);
  for (int k = 0; k < 100; ++k) {
    const Synthetic s = makeSet(rng, 3 + static_cast<int>(rng.uniformInt(0, 17)), 0.0, false);
    auto ltls = solveLtls(s.pairs);
    ASSERT_TRUE(ltls.ok()) << ltls.message();
    ASSERT_TRUE(ltls->converged) << "set " << k << " (" << s.pairs.size() << " points) after " << ltls->iterations
                                 << " iterations, last step " << ltls->last_step << ", " << ltls->ls_fallbacks
                                 << " LS fallbacks";
    auto um = solveUmeyama(s.pairs);
    ASSERT_TRUE(um.ok());
    auto ref = refineCeres(s.pairs, ltls->T_torso_camera, {});
    ASSERT_TRUE(ref.ok()) << ref.message();
    EXPECT_TRUE(ref->rejected.empty());
    for (const Similarity* est : {&ltls->T_torso_camera, &um.value(), &ref->T_torso_camera}) {
      const Errors e = errorsOf(*est, s);
      ASSERT_LT(degToRad(e.rot_deg), 1e-9) << "set " << k;
      ASSERT_LT(e.trans_mm * 1e-3, 1e-9) << "set " << k;
      ASSERT_LT(e.scale, 1e-9) << "set " << k;
    }
  }
}

TEST(Accuracy, LtlsConvergesFromThePreRotationForLargeAngles) {
  // True rotations up to 180 deg away from the pre-rotation, which the small-angle model alone cannot reach.
  Rng rng(99);
  for (int k = 0; k < 200; ++k) {
    Synthetic s = makeSet(rng, 12, 0.0, false);
    const double angle = radToDeg(rotationDistance(s.T_true.rotation, Eigen::Quaterniond(preRotationOptical())));
    auto ltls = solveLtls(s.pairs);
    ASSERT_TRUE(ltls.ok());
    ASSERT_TRUE(ltls->converged) << "start " << angle << " deg away";
    ASSERT_LT(rotationDistance(ltls->T_torso_camera.rotation, s.T_true.rotation), 1e-9) << angle << " deg";
  }
}

TEST(Accuracy, KinectNoiseMediansMeetGoalsAndWeightedBeatsUmeyama) {
  Rng rng(42);
  MethodStats ltls_s, ceres_s, um_s;
  int rejected = 0, total = 0;
  for (int k = 0; k < 1000; ++k) {
    const Synthetic s = makeSet(rng, 15, 0.0, true);
    auto rep = calibrate(s.pairs);
    ASSERT_TRUE(rep.ok()) << rep.message();
    ltls_s.add(errorsOf(rep->ltls.T_torso_camera, s));
    ceres_s.add(errorsOf(rep->T_torso_camera, s));
    um_s.add(errorsOf(rep->umeyama, s));
    rejected += static_cast<int>(rep->refine->rejected.size());
    total += static_cast<int>(s.pairs.size());
  }
  std::printf("%s\n%s\n%s\nrejected %d of %d noise-only points\n", ltls_s.summary("ltls").c_str(),
              ceres_s.summary("ceres").c_str(), um_s.summary("umeyama").c_str(), rejected, total);
  // The setting reproduces the Umeyama reference (0.09 deg, 1.5 mm) ...
  EXPECT_NEAR(median(um_s.rot), 0.09, 0.015);
  EXPECT_NEAR(median(um_s.trans), 1.5, 0.25);
  // ... and the goals.
  EXPECT_LE(median(ceres_s.rot), 0.1);
  EXPECT_LE(median(ceres_s.trans), 2.0);
  EXPECT_LE(median(ceres_s.scale), 1e-3);
  EXPECT_LE(median(ceres_s.target), 2.0);
  EXPECT_LE(median(ceres_s.rot), median(um_s.rot));
  EXPECT_LE(median(ceres_s.trans), median(um_s.trans));
  // Unweighted LTLS converges to the same least-squares optimum as Umeyama.
  for (std::size_t i = 0; i < ltls_s.rot.size(); ++i) ASSERT_NEAR(ltls_s.rot[i], um_s.rot[i], 1e-6);
  EXPECT_LT(rejected, total / 100);  // a 4-sigma threshold keeps almost every honest point
}

// The caveat of the tests above: their per-axis noise is 0.32 sigma(z), pinned to the Umeyama
// reference. At the full Kinect sigma(z) per axis (what the simulator puts on the depth axis of one pixel)
// every method's error grows about in proportion: 3.1x the noise gave 2.8x the error (200 sets, seed 4242:
// Ceres 0.25 deg / 4.1 mm, Umeyama 0.27 deg / 4.5 mm), so the absolute goals (0.1 deg, 2 mm for 15
// points) are not met there; weighting still beats Umeyama. This test documents that behaviour on the same
// random sets. A marker centre fitted over hundreds of pixels is far better than one pixel: on the shipped
// capture set (calib_captures_test) each centre is within 0.04-0.32 mm and the pose within 0.01 deg, 0.24 mm.
TEST(Accuracy, AtFullKinectSigmaErrorsScaleWithTheNoiseAndWeightingStillWins) {
  MethodStats ceres_lo, um_lo, ceres_hi, um_hi;
  for (const double factor : {kNoiseFactor, 1.0}) {
    Rng rng(4242);  // the same sets (same draws) at both noise levels
    for (int k = 0; k < 200; ++k) {
      const Synthetic s = makeSet(rng, 15, 0.0, true, factor);
      auto rep = calibrate(s.pairs);
      ASSERT_TRUE(rep.ok()) << rep.message();
      (factor == 1.0 ? ceres_hi : ceres_lo).add(errorsOf(rep->T_torso_camera, s));
      (factor == 1.0 ? um_hi : um_lo).add(errorsOf(rep->umeyama, s));
    }
  }
  std::printf("0.32 sigma: %s\n            %s\n1.00 sigma: %s\n            %s\n", ceres_lo.summary("ceres").c_str(),
              um_lo.summary("umeyama").c_str(), ceres_hi.summary("ceres").c_str(), um_hi.summary("umeyama").c_str());
  const double ratio = median(um_hi.trans) / median(um_lo.trans);
  EXPECT_GT(ratio, 2.5);
  EXPECT_LT(ratio, 3.8);
  EXPECT_LE(median(ceres_hi.rot), median(um_hi.rot));
  EXPECT_LE(median(ceres_hi.trans), median(um_hi.trans));
  EXPECT_GT(median(um_hi.trans), 2.0);  // the 2 mm goal is a 0.32-sigma figure
}

TEST(Accuracy, TwentyPercentOutliersSideBySideWithUmeyama) {
  Rng rng(7);
  MethodStats ceres_s, um_s;
  int true_rejections = 0, false_rejections = 0, outliers = 0;
  for (int k = 0; k < 200; ++k) {
    const Synthetic s = makeSet(rng, 15, 0.2, true);
    CalibrationSettings settings;
    settings.refine.loss = Loss::kCauchy;
    auto rep = calibrate(s.pairs, settings);
    ASSERT_TRUE(rep.ok()) << rep.message();
    ceres_s.add(errorsOf(rep->T_torso_camera, s));
    um_s.add(errorsOf(rep->umeyama, s));
    for (const Rejection& r : rep->refine->rejected) (s.outlier[r.index] ? true_rejections : false_rejections)++;
    outliers += static_cast<int>(std::count(s.outlier.begin(), s.outlier.end(), true));
  }
  std::printf("%s\n%s\nrejected %d of %d outliers, %d inliers wrongly\n", ceres_s.summary("ceres").c_str(),
              um_s.summary("umeyama").c_str(), true_rejections, outliers, false_rejections);
  EXPECT_LE(median(ceres_s.rot), 0.2);
  EXPECT_LE(median(ceres_s.trans), 3.0);
  EXPECT_LE(median(ceres_s.target), 2.0);
  EXPECT_GT(median(um_s.rot), 5 * median(ceres_s.rot));  // the outliers really do hurt the closed form
  EXPECT_GE(true_rejections, outliers * 95 / 100);
  EXPECT_LE(false_rejections, outliers / 20);
}

TEST(Accuracy, RejectionReportNamesThePointAndThreshold) {
  Rng rng(8);
  Synthetic s = makeSet(rng, 12, 0.0, true);
  s.pairs.torso[4] += Vec3(0.1, 0, 0);
  s.pairs.line = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
  auto rep = calibrate(s.pairs);
  ASSERT_TRUE(rep.ok());
  ASSERT_EQ(rep->refine->rejected.size(), 1u);
  const Rejection& r = rep->refine->rejected[0];
  EXPECT_EQ(r.index, 4u);
  EXPECT_GT(r.residual_m, r.threshold_m);
  EXPECT_NE(r.reason.find("line 6: residual"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("sigma threshold"), std::string::npos) << r.reason;
  EXPECT_FALSE(rep->refine->inlier[4]);
}

TEST(Accuracy, CovarianceStdDevsMatchTheEmpiricalSpread) {
  // One fixed geometry, many noise draws: the reported std devs must match the observed scatter.
  Rng geo(17);
  const Synthetic base = makeSet(geo, 15, 0.0, false);
  Rng rng(18);
  std::vector<Vec3> rot_err, trans_err;
  std::vector<double> scale_err;
  StdDevs predicted;
  for (int k = 0; k < 300; ++k) {
    PointPairs p = base.pairs;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double sg = kinectSigma(p.camera[i].z()) * kNoiseFactor;
      p.camera[i] += Vec3(rng.normal(0, sg), rng.normal(0, sg), rng.normal(0, sg));
      p.torso[i] += Vec3(rng.normal(0, 3e-4), rng.normal(0, 3e-4), rng.normal(0, 3e-4));
    }
    RefineSettings rs;
    rs.outlier_sigmas = 0;
    rs.loss = Loss::kNone;
    auto ref = refineCeres(p, base.T_true, rs);
    ASSERT_TRUE(ref.ok());
    ASSERT_TRUE(ref->std_dev.available) << ref->std_dev.note;
    if (k == 0) predicted = ref->std_dev;
    const Eigen::AngleAxisd d(ref->T_torso_camera.rotation * base.T_true.rotation.conjugate());
    rot_err.push_back(d.angle() * d.axis());
    trans_err.push_back(ref->T_torso_camera.translation - base.T_true.translation);
    scale_err.push_back(ref->T_torso_camera.scale - base.T_true.scale);
  }
  auto rms = [](const std::vector<Vec3>& v, int axis) {
    double s = 0;
    for (const Vec3& x : v) s += x[axis] * x[axis];
    return std::sqrt(s / v.size());
  };
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(rms(rot_err, a) / predicted.rotation_rad[a], 1.0, 0.35) << "rotation axis " << a;
    EXPECT_NEAR(rms(trans_err, a) / predicted.translation_m[a], 1.0, 0.35) << "translation axis " << a;
  }
  double ss = 0;
  for (double x : scale_err) ss += x * x;
  EXPECT_NEAR(std::sqrt(ss / scale_err.size()) / predicted.scale, 1.0, 0.35);
}

TEST(Pipeline, AcceptanceAndResidualsAreConsistent) {
  Rng rng(31);
  const Synthetic s = makeSet(rng, 15, 0.0, true);
  auto rep = calibrate(s.pairs);
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep->method_chain, (std::vector<std::string>{"ltls", "ceres"}));
  EXPECT_TRUE(rep->accepted);
  ASSERT_EQ(rep->residuals.per_point_m.size(), s.pairs.size());
  double sum2 = 0, mx = 0;
  for (std::size_t i = 0; i < s.pairs.size(); ++i) {
    const double e = (s.pairs.torso[i] - rep->T_torso_camera.apply(s.pairs.camera[i])).norm();
    EXPECT_NEAR(rep->residuals.per_point_m[i], e, 1e-15);
    sum2 += e * e;
    mx = std::max(mx, e);
  }
  EXPECT_NEAR(rep->residuals.rms_m, std::sqrt(sum2 / s.pairs.size()), 1e-15);
  EXPECT_NEAR(rep->residuals.max_m, mx, 1e-15);
  CalibrationSettings only_ltls;
  only_ltls.refine_with_ceres = false;
  auto rep2 = calibrate(s.pairs, only_ltls);
  ASSERT_TRUE(rep2.ok());
  EXPECT_EQ(rep2->method_chain, std::vector<std::string>{"ltls"});
  EXPECT_FALSE(rep2->refine.has_value());
}

TEST(Pipeline, CalibrationYamlIsReadBackByLoadCalibration) {
  Rng rng(32);
  const Synthetic s = makeSet(rng, 15, 0.1, true);
  auto rep = calibrate(s.pairs);
  ASSERT_TRUE(rep.ok());
  const std::string dir = test::makeTempDir("calib_file");
  const std::string path = dir + "/calib.yaml";
  std::ofstream(path) << calibrationYaml(rep.value(), s.pairs, CalibrationSettings{}, {"pairs.csv"});
  const Similarity L = loadCalibration(path);
  EXPECT_LT(rotationDistance(L.rotation, rep->T_torso_camera.rotation), 1e-12);
  EXPECT_LT((L.translation - rep->T_torso_camera.translation).norm(), 1e-12);
  EXPECT_NEAR(L.scale, rep->T_torso_camera.scale, 1e-12);
  const YAML::Node y = YAML::LoadFile(path);
  EXPECT_EQ(y["rejected"].size(), rep->refine->rejected.size());
  EXPECT_EQ(y["residuals"]["per_point_m"].size(), s.pairs.size());
  EXPECT_EQ(y["inputs"][0].as<std::string>(), "pairs.csv");
  std::filesystem::remove_all(dir);
}

TEST(PairsCsv, ErrorsNameFileLineAndColumn) {
  const std::string dir = test::makeTempDir("calib_csv");
  auto err = [&](const std::string& text) {
    const std::string path = dir + "/p.csv";
    std::ofstream(path) << text;
    try {
      readPairsCsv(path);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string h = "kx,ky,kz,rx,ry,rz\n";
  const std::string good = "0,0,1,1,0,0\n0.1,0,1,1,-0.1,0\n0,0.1,1,1,0,-0.1\n";
  EXPECT_EQ(err(h + good), "no error");
  EXPECT_NE(err(h + good + "0,0.1,x,1,0,-0.1\n").find("p.csv:5:3"), std::string::npos);
  EXPECT_NE(err(h + good + "0,0.1,1,1,0\n").find("p.csv:5"), std::string::npos);
  EXPECT_NE(err(good).find("p.csv:1"), std::string::npos);
  EXPECT_NE(err("kx,ky,kz,rx,ry,rz,weight\n0,0,1,1,0,0,1\n0.1,0,1,1,-0.1,0,-2\n0,0.1,1,1,0,-0.1,1\n").find("p.csv:3:7: weight"),
            std::string::npos);
  EXPECT_NE(err(h + "0,0,1,1,0,0\n0.1,0,1,1,-0.1,0\n").find("fewer than 3"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(ShippedCalibration, MatchesTheCanonicalSimulatedCameraPose) {
  // calib/calib.yaml (scripts/make-calib-set.sh) against the pose written in clouds/README.md.
  const Similarity L = loadCalibration(test::sourceDir() + "/calib/calib.yaml");
  Mat3 R;
  R << 0.0, 0.554700, -0.832050, 1.0, 0.0, 0.0, 0.0, -0.832050, -0.554700;
  EXPECT_LT(radToDeg(rotationDistance(L.rotation, Eigen::Quaterniond(R))), 0.5);
  EXPECT_LT((L.translation - Vec3(0.80, -0.10, 0.40)).norm(), 0.005);
  EXPECT_NEAR(L.scale, 1.0, 5e-3);
}

// ---- the static tf ----------------------------------------------------------------------------------------

/// The transform a TFMessage YAML document holds, read back with yaml-cpp.
struct ReadTf {
  std::string parent, child;
  Vec3 t;
  Eigen::Quaterniond q;
};
ReadTf readTfYaml(const std::string& text) {
  const YAML::Node tf = YAML::Load(text)["transforms"][0];
  ReadTf r;
  r.parent = tf["header"]["frame_id"].as<std::string>();
  r.child = tf["child_frame_id"].as<std::string>();
  const YAML::Node t = tf["transform"]["translation"], q = tf["transform"]["rotation"];
  r.t = Vec3(t["x"].as<double>(), t["y"].as<double>(), t["z"].as<double>());
  r.q = Eigen::Quaterniond(q["w"].as<double>(), q["x"].as<double>(), q["y"].as<double>(), q["z"].as<double>());
  return r;
}

TEST(StaticTransform, QuaternionRecoversTheRotationAndPointsMapAlike) {
  Rng rng(77);
  for (int i = 0; i < 200; ++i) {
    // A rigid calibration (scale 1) with a quaternion of either sign and any norm.
    const Eigen::Quaterniond q0 = randomRotation(rng);
    Similarity T = Similarity::fromParts(1.0, q0, Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)));
    T.rotation.coeffs() *= (i % 2 ? -1.0 : 1.0);  // -q is the same rotation
    const StaticTransform tf = staticTransformOf(T, "torso", "camera_rgb_optical_frame");
    ASSERT_NEAR(tf.rotation.norm(), 1.0, 1e-15);
    ASSERT_GE(tf.rotation.w(), 0.0);
    ASSERT_LT((tf.rotation.toRotationMatrix() - q0.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_TRUE(tf.warning.empty());
    // Through the file: the same transform, to the last bit of every number.
    const ReadTf r = readTfYaml(staticTransformYaml(tf, "x.yaml"));
    ASSERT_EQ(r.t, tf.translation_m);
    ASSERT_EQ(r.q.coeffs(), tf.rotation.coeffs());
    for (int k = 0; k < 3; ++k) {
      const Vec3 p(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.4, 3));
      ASSERT_LT((r.q * p + r.t - T.apply(p)).norm(), 1e-12);
    }
  }
}

TEST(StaticTransform, KnownTransformRoundTripsWithItsFramesAndPublisherArguments) {
  // The canonical camera pose of clouds/README.md: optical z toward the workspace, image x = torso +y.
  Mat3 R;
  R << 0.0, 0.5547001962252291, -0.8320502943378437, 1.0, 0.0, 0.0, 0.0, -0.8320502943378437, -0.5547001962252291;
  const Similarity T = Similarity::fromParts(1.0, R, Vec3(0.8, -0.1, 0.4));
  const StaticTransform tf = staticTransformOf(T, "nao/torso", "kinect_rgb_optical_frame");
  const std::string text = staticTransformYaml(tf, "calib/calib.yaml");
  const ReadTf r = readTfYaml(text);
  EXPECT_EQ(r.parent, "nao/torso");
  EXPECT_EQ(r.child, "kinect_rgb_optical_frame");
  EXPECT_LT((r.q.toRotationMatrix() - R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.t - Vec3(0.8, -0.1, 0.4)).norm(), 1e-15);
  // The optical axis (z) in torso coordinates: toward the table, down and back toward the robot.
  EXPECT_LT((r.q * Vec3::UnitZ() - Vec3(-0.8320502943378437, 0.0, -0.5547001962252291)).norm(), 1e-12);
  // static_transform_publisher's order: x y z qx qy qz qw parent child.
  std::istringstream args(staticTransformArgs(tf));
  double v[7];
  for (double& x : v) ASSERT_TRUE(args >> x);
  std::string parent, child, extra;
  args >> parent >> child;
  EXPECT_FALSE(args >> extra);
  EXPECT_EQ(parent, "nao/torso");
  EXPECT_EQ(child, "kinect_rgb_optical_frame");
  EXPECT_EQ(Vec3(v[0], v[1], v[2]), r.t);
  EXPECT_EQ(Eigen::Quaterniond(v[6], v[3], v[4], v[5]).coeffs(), r.q.coeffs());
  // The same numbers in the ROS 2 command line of the comment.
  EXPECT_NE(text.find("--frame-id nao/torso --child-frame-id kinect_rgb_optical_frame"), std::string::npos) << text;
  EXPECT_EQ(text.find("WARNING"), std::string::npos);
  // 90 degrees about z: (0, 0, sin 45, cos 45).
  const auto z90 = staticTransformOf(Similarity::fromParts(1.0, Mat3(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ())), Vec3::Zero()), "a", "b");
  EXPECT_NEAR(z90.rotation.z(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(z90.rotation.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(z90.rotation.x(), 0.0, 1e-15);
}

TEST(StaticTransform, ScaleAwayFromOneIsWarnedAboutWithItsEffect) {
  const auto q = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  // Within the tolerance: no warning (the shipped calibration's 1.0004 is such a case).
  EXPECT_TRUE(staticTransformOf(Similarity::fromParts(1.0 + 0.9e-3, q, Vec3::Zero()), "torso", "cam").warning.empty());
  EXPECT_TRUE(staticTransformOf(Similarity::fromParts(1.0 - 0.9e-3, q, Vec3::Zero()), "torso", "cam").warning.empty());
  for (const double scale : {1.012, 0.988}) {
    const auto tf = staticTransformOf(Similarity::fromParts(scale, q, Vec3(0.1, 0.2, 0.3)), "torso", "cam");
    ASSERT_FALSE(tf.warning.empty()) << scale;
    EXPECT_NE(tf.warning.find(scale > 1 ? "1.012" : "0.988"), std::string::npos) << tf.warning;
    EXPECT_NE(tf.warning.find("12 mm off per metre"), std::string::npos) << tf.warning;
    const std::string text = staticTransformYaml(tf, "c.yaml");
    EXPECT_NE(text.find("# WARNING: " + tf.warning), std::string::npos);
    // The rigid part is kept exactly: R and t of the calibration.
    const ReadTf r = readTfYaml(text);
    EXPECT_LT((r.q.toRotationMatrix() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_EQ(r.t, Vec3(0.1, 0.2, 0.3));
  }
}

TEST(StaticTransform, FrameIdsAreChecked) {
  for (const char* good : {"torso", "nao/torso", "camera_rgb_optical_frame", "Cam2"})
    EXPECT_NO_THROW(checkFrameId(good, "option --tf-child")) << good;
  for (const char* bad : {"", "/torso", "torso/", "a//b", "cam era", "1cam", "_x", "cam-1", "caf\xc3\xa9"}) {
    try {
      checkFrameId(bad, "option --tf-child");
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("option --tf-child: '", 0), 0u) << e.what();
    }
  }
  EXPECT_THROW(checkFrameId(std::string(257, 'a'), "x"), ConfigError);
  EXPECT_THROW(staticTransformOf(Similarity::identity(), "torso", "torso"), ConfigError);
}

}  // namespace
}  // namespace naograsp::calibration
