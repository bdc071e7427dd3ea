// The simulated Kinect: per-pixel ray casting against boxes, cylinders and spheres, then the sensor's
// noise model. See simulate.hpp.
#include "naograsp/perception/simulate.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>

#include "naograsp/core/error.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"

namespace naograsp::perception {

const char* toString(Shape s) { return enumName(s); }

int SceneTruth::targetIndex() const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].target) return int(i);
  return -1;
}

Pose lookAtCamera(const Vec3& position, const Vec3& look_at) {
  const Vec3 z = (look_at - position).normalized();
  Vec3 x = z.cross(Vec3::UnitZ());
  if (x.norm() < 1e-9) x = Vec3::UnitY().cross(z);
  x.normalize();
  const Vec3 y = z.cross(x);
  Pose T = Pose::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = position;
  return T;
}

namespace {

Vec3 toVec(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }

void readRgb(YamlMap& m, std::array<std::uint8_t, 3>& rgb) {
  std::array<double, 3> c{double(rgb[0]), double(rgb[1]), double(rgb[2])};
  if (!m.get("rgb", c)) return;
  for (int k = 0; k < 3; ++k) {
    m.check("rgb", c[k] >= 0 && c[k] <= 255 && c[k] == std::floor(c[k]), c[k], "must be integers 0..255");
    rgb[std::size_t(k)] = std::uint8_t(c[k]);
  }
}

SceneObject readObject(YamlMap m, const std::string& role) {
  SceneObject o;
  o.role = role;
  m.require("name", o.name);
  std::string shape = "box";
  if (role != "table") m.get("shape", shape);
  if (!tryParseEnum(shape, o.shape)) m.fail("shape", "= " + printableLine(shape, 80) + " (must be " + enumChoices<Shape>() + ")");
  std::array<double, 3> c{0, 0, 0}, rpy{0, 0, 0};
  m.require("center_m", c);
  m.get("rpy_rad", rpy);
  o.T_torso_object = Pose::Identity();
  o.T_torso_object.linear() = rotationFromRpy(rpy[0], rpy[1], rpy[2]);
  o.T_torso_object.translation() = toVec(c);
  if (o.shape == Shape::kBox) {
    std::array<double, 3> s{0, 0, 0};
    m.require("size_m", s);
    for (double v : s) m.check("size_m", v > 0, v, "must be > 0");
    o.size_m = toVec(s);
  } else {
    double r = 0, h = 0;
    m.require("radius_m", r);
    m.check("radius_m", r > 0, r, "must be > 0");
    if (o.shape == Shape::kCylinder) {
      m.require("height_m", h);
      m.check("height_m", h > 0, h, "must be > 0");
    } else {
      h = 2 * r;
    }
    o.size_m = Vec3(2 * r, 2 * r, h);
  }
  readRgb(m, o.rgb);
  if (role == "object") m.get("target", o.target);
  m.finish();
  return o;
}

}  // namespace

Scene loadScene(const std::string& path) {
  const YAML::Node root = loadYamlFile(path);
  YamlMap top(root, path);
  Scene s;
  top.require("name", s.name);
  {
    YamlMap cam = top.map("camera");
    YamlMap pose = cam.map("T_torso_camera");
    std::array<double, 3> pos{0, 0, 0}, look{0, 0, 0}, rpy{0, 0, 0};
    pose.require("position_m", pos);
    const bool has_look = pose.get("look_at_m", look);
    const bool has_rpy = pose.get("rpy_rad", rpy);
    if (has_look == has_rpy) pose.fail("look_at_m", "or rpy_rad: give exactly one");
    if (has_look) {
      pose.check("look_at_m", (toVec(look) - toVec(pos)).norm() > 1e-6, 0, "must differ from position_m");
      s.T_torso_camera = lookAtCamera(toVec(pos), toVec(look));
    } else {
      s.T_torso_camera = Pose::Identity();
      s.T_torso_camera.linear() = rotationFromRpy(rpy[0], rpy[1], rpy[2]);
      s.T_torso_camera.translation() = toVec(pos);
    }
    pose.finish();
    KinectModel& k = s.camera;
    cam.get("lateral_sigma_px", k.lateral_sigma_px);
    cam.check("lateral_sigma_px", k.lateral_sigma_px >= 0, k.lateral_sigma_px, "must be >= 0");
    cam.get("axial_sigma0_m", k.axial_sigma0_m);
    cam.check("axial_sigma0_m", k.axial_sigma0_m >= 0, k.axial_sigma0_m, "must be >= 0");
    cam.get("axial_k", k.axial_k);
    cam.check("axial_k", k.axial_k >= 0, k.axial_k, "must be >= 0");
    cam.get("disparity_step_px", k.disparity_step_px);
    cam.check("disparity_step_px", k.disparity_step_px >= 0, k.disparity_step_px, "must be >= 0");
    cam.get("color_sigma", k.color_sigma);
    cam.check("color_sigma", k.color_sigma >= 0, k.color_sigma, "must be >= 0");
    cam.finish();
  }
  s.objects.push_back(readObject(top.map("table"), "table"));
  for (const char* section : {"objects", "obstacles"}) {
    if (!top.has(section)) continue;
    const YAML::Node list = top.node(section);
    if (!list.IsSequence()) top.fail(section, "must be a list");
    for (std::size_t i = 0; i < list.size(); ++i)
      s.objects.push_back(readObject(YamlMap(list[i], path, std::string(section) + "[" + std::to_string(i) + "]."),
                                     section == std::string("objects") ? "object" : "obstacle"));
  }
  int targets = 0;
  for (const auto& o : s.objects) targets += o.target ? 1 : 0;
  if (targets > 1) throw ConfigError(path + ": objects: " + std::to_string(targets) + " have target: true (at most 1)");
  for (std::size_t i = 0; i < s.objects.size(); ++i)
    for (std::size_t j = i + 1; j < s.objects.size(); ++j)
      if (s.objects[i].name == s.objects[j].name)
        throw ConfigError(path + ": object name '" + s.objects[i].name + "' is used twice");
  top.finish();
  return s;
}

namespace {

// Ray (origin o, direction d, local frame) against a primitive centred at the origin. Returns the smallest
// t > 0 and the local normal there, or t = inf.
double intersect(const SceneObject& ob, const Vec3& o, const Vec3& d, Vec3& normal) {
  const double inf = std::numeric_limits<double>::infinity();
  const Vec3 h = 0.5 * ob.size_m;
  if (ob.shape == Shape::kBox) {
    double t0 = -inf, t1 = inf;
    int axis0 = 0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        if (o[k] < -h[k] || o[k] > h[k]) return inf;
        continue;
      }
      double a = (-h[k] - o[k]) / d[k], b = (h[k] - o[k]) / d[k];
      if (a > b) std::swap(a, b);
      if (a > t0) t0 = a, axis0 = k;
      t1 = std::min(t1, b);
    }
    if (t0 > t1 || t0 <= 0) return inf;
    normal = Vec3::Zero();
    normal[axis0] = d[axis0] > 0 ? -1 : 1;
    return t0;
  }
  if (ob.shape == Shape::kSphere) {
    const double r = h.x();
    const double b = o.dot(d), c = o.squaredNorm() - r * r, a = d.squaredNorm();
    const double disc = b * b - a * c;
    if (disc < 0) return inf;
    const double t = (-b - std::sqrt(disc)) / a;
    if (t <= 0) return inf;
    normal = (o + t * d).normalized();
    return t;
  }
  // Cylinder along local z: side, then the two caps.
  const double r = h.x(), hz = h.z();
  double best = inf;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-14) {
    const double b = o.x() * d.x() + o.y() * d.y(), c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const double z = o.z() + t * d.z();
      if (t > 0 && std::abs(z) <= hz) {
        best = t;
        const Vec3 p = o + t * d;
        normal = Vec3(p.x(), p.y(), 0).normalized();
      }
    }
  }
  if (std::abs(d.z()) > 1e-12) {
    for (double zc : {hz, -hz}) {
      const double t = (zc - o.z()) / d.z();
      if (t <= 0 || t >= best) continue;
      const Vec3 p = o + t * d;
      if (p.x() * p.x() + p.y() * p.y() <= r * r) best = t, normal = Vec3(0, 0, zc > 0 ? 1 : -1);
    }
  }
  return best;
}

}  // namespace

Capture renderScene(const Scene& scene, Rng& rng) {
  const KinectModel& k = scene.camera;
  Capture cap;
  cap.cloud.resize(std::uint32_t(k.width), std::uint32_t(k.height), true);
  cap.object_of_pixel.assign(cap.cloud.size(), -1);
  const Mat3 R = scene.T_torso_camera.linear();
  const Vec3 origin = scene.T_torso_camera.translation();
  // Each object's inverse pose, and the camera origin in its frame.
  std::vector<Mat3> R_obj_torso;
  std::vector<Vec3> o_local;
  for (const auto& ob : scene.objects) {
    R_obj_torso.push_back(ob.T_torso_object.linear().transpose());
    o_local.push_back(R_obj_torso.back() * (origin - ob.T_torso_object.translation()));
  }
  const double bf = k.baseline_m * k.fx;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const double ju = k.lateral_sigma_px > 0 ? rng.normal(0, k.lateral_sigma_px) : 0.0;
      const double jv = k.lateral_sigma_px > 0 ? rng.normal(0, k.lateral_sigma_px) : 0.0;
      // Direction with unit optical z, so the ray parameter is the depth.
      const Vec3 dc((u + ju - k.cx) / k.fx, (v + jv - k.cy) / k.fy, 1.0);
      const Vec3 dt = R * dc;
      double best = std::numeric_limits<double>::infinity();
      int hit = -1;
      Vec3 n_best = Vec3::UnitZ();
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        Vec3 n;
        const double t = intersect(scene.objects[i], o_local[i], R_obj_torso[i] * dt, n);
        if (t < best) best = t, hit = int(i), n_best = scene.objects[i].T_torso_object.linear() * n;
      }
      const std::size_t pix = std::size_t(v) * k.width + u;
      if (hit < 0) continue;
      double z = best;
      const double sigma = k.axial_sigma0_m + k.axial_k * (z - k.axial_z0_m) * (z - k.axial_z0_m);
      z += rng.normal(0, sigma);
      if (k.disparity_step_px > 0 && z > 0) {
        const double disp = std::round(bf / z / k.disparity_step_px) * k.disparity_step_px;
        z = disp > 0 ? bf / disp : std::numeric_limits<double>::infinity();
      }
      if (!(z >= k.min_range_m && z <= k.max_range_m)) continue;
      // The measured point sits on the pixel's own ray (the sensor reports depth per pixel).
      cap.cloud.xyz[pix] = Xyz{float((u - k.cx) * z / k.fx), float((v - k.cy) * z / k.fy), float(z)};
      cap.object_of_pixel[pix] = hit;
      const double shade = 0.55 + 0.45 * std::abs(n_best.dot(dt.normalized()));
      const auto& rgb = scene.objects[std::size_t(hit)].rgb;
      std::uint8_t c[3];
      for (int ch = 0; ch < 3; ++ch) {
        const double val = rgb[std::size_t(ch)] * shade + (k.color_sigma > 0 ? rng.normal(0, k.color_sigma) : 0.0);
        c[ch] = std::uint8_t(std::clamp(std::lround(val), 0L, 255L));
      }
      cap.cloud.rgba[pix] = packRgba(c[0], c[1], c[2]);
    }
  }
  (void)nan;
  SceneTruth& t = cap.truth;
  t.scene = scene.name;
  t.seed = rng.seed();
  t.T_torso_camera = scene.T_torso_camera;
  t.camera = k;
  const Pose T_camera_torso = scene.T_torso_camera.inverse();
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& ob = scene.objects[i];
    ObjectTruth o;
    o.name = ob.name, o.role = ob.role, o.shape = ob.shape, o.target = ob.target, o.size_m = ob.size_m;
    o.center_torso = ob.T_torso_object.translation();
    o.center_camera = T_camera_torso * o.center_torso;
    o.R_torso_object = ob.T_torso_object.linear();
    o.R_camera_object = T_camera_torso.linear() * o.R_torso_object;
    for (int h : cap.object_of_pixel) o.visible_pixels += h == int(i) ? 1 : 0;
    t.objects.push_back(o);
    if (ob.role == "table") {
      // Top face: local +z.
      const Vec3 n_t = ob.T_torso_object.linear().col(2);
      const Vec3 top = o.center_torso + 0.5 * ob.size_m.z() * n_t;
      Vec3 n_c = T_camera_torso.linear() * n_t;
      double d = -n_c.dot(T_camera_torso * top);
      if (d < 0) n_c = -n_c, d = -d;
      t.table_normal_camera = n_c;
      t.table_d = d;
    }
  }
  return cap;
}

std::string truthToJson(const SceneTruth& t) {
  using nlohmann::json;
  auto v3 = [](const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  auto m3 = [](const Mat3& m) {
    json j = json::array();
    for (int r = 0; r < 3; ++r) j.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
    return j;
  };
  json j;
  j["scene"] = t.scene;
  j["seed"] = t.seed;
  Eigen::Matrix4d T = t.T_torso_camera.matrix();
  json tm = json::array();
  for (int r = 0; r < 4; ++r) tm.push_back(json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  j["T_torso_camera"] = tm;
  j["camera"] = {{"width", t.camera.width}, {"height", t.camera.height}, {"fx", t.camera.fx}, {"fy", t.camera.fy},
                 {"cx", t.camera.cx}, {"cy", t.camera.cy}, {"min_range_m", t.camera.min_range_m},
                 {"max_range_m", t.camera.max_range_m}, {"frame", "camera optical (x right, y down, z forward)"}};
  j["table_plane_camera"] = {{"normal", v3(t.table_normal_camera)}, {"d", t.table_d}};
  json objs = json::array();
  for (const auto& o : t.objects) {
    objs.push_back({{"name", o.name}, {"role", o.role}, {"shape", toString(o.shape)}, {"target", o.target},
                    {"center_torso_m", v3(o.center_torso)}, {"center_camera_m", v3(o.center_camera)},
                    {"size_m", v3(o.size_m)},
                    {"box_torso", {{"center_m", v3(o.center_torso)}, {"R", m3(o.R_torso_object)}, {"size_m", v3(o.size_m)}}},
                    {"box_camera", {{"center_m", v3(o.center_camera)}, {"R", m3(o.R_camera_object)}, {"size_m", v3(o.size_m)}}},
                    {"visible_pixels", o.visible_pixels}});
  }
  j["objects"] = objs;
  const int ti = t.targetIndex();
  j["target"] = ti >= 0 ? json(t.objects[std::size_t(ti)].name) : json(nullptr);
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace naograsp::perception
