#include "run_inputs.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::physics::detail {

namespace {

using nlohmann::json;

json parseJson(const std::string& path) {
  const std::string text = readFile(path);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw IoError(path + ": not JSON (" + std::string(e.what()) + ")");
  }
}

/// The value at `key` (a path "a/b/c") of `j`; ConfigError "<file>: <key> missing" or of the wrong kind.
const json& field(const json& j, const std::string& file, const std::string& key) {
  const json* cur = &j;
  std::string walked;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '/')) {
    walked += (walked.empty() ? "" : "/") + part;
    if (!cur->is_object() || !cur->contains(part)) throw ConfigError(file + ": " + walked + " missing");
    cur = &(*cur)[part];
  }
  return *cur;
}

double number(const json& j, const std::string& file, const std::string& key) {
  if (!j.is_number()) throw ConfigError(file + ": " + key + " is not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw ConfigError(file + ": " + key + " = " + std::to_string(v) + " (must be finite)");
  return v;
}

double numberAt(const json& j, const std::string& file, const std::string& key) {
  return number(field(j, file, key), file, key);
}

Vec3 vec3At(const json& j, const std::string& file, const std::string& key) {
  const json& a = field(j, file, key);
  if (!a.is_array() || a.size() != 3) throw ConfigError(file + ": " + key + " must be a list of 3 numbers");
  return Vec3(number(a[0], file, key + "[0]"), number(a[1], file, key + "[1]"), number(a[2], file, key + "[2]"));
}

/// A row-major 3x3 rotation (9 numbers), checked orthonormal.
Mat3 axesAt(const json& j, const std::string& file, const std::string& key) {
  const json& a = field(j, file, key);
  if (!a.is_array() || a.size() != 9) throw ConfigError(file + ": " + key + " must be a list of 9 numbers");
  Mat3 R;
  for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = number(a[std::size_t(i)], file, key);
  if (!(R * R.transpose()).isApprox(Mat3::Identity(), 1e-6) || R.determinant() < 0.0)
    throw ConfigError(file + ": " + key + " is not a rotation (orthonormal, right-handed)");
  return R;
}

/// The box {center_m, axes, size_m} at `key`.
mapping::Box boxAt(const json& j, const std::string& file, const std::string& key) {
  mapping::Box b;
  b.T_torso_box.translation() = vec3At(j, file, key + "/center_m");
  b.T_torso_box.linear() = axesAt(j, file, key + "/axes");
  const Vec3 size = vec3At(j, file, key + "/size_m");
  if (!(size.minCoeff() > 0.0) || size.maxCoeff() > 5.0)
    throw ConfigError(file + ": " + key + "/size_m must be in (0, 5] m");
  b.half_extents = 0.5 * size;
  return b;
}

std::vector<double> numbers(const json& a, const std::string& file, const std::string& key) {
  if (!a.is_array()) throw ConfigError(file + ": " + key + " is not a list");
  std::vector<double> v;
  for (std::size_t i = 0; i < a.size(); ++i) v.push_back(number(a[i], file, key + "[" + std::to_string(i) + "]"));
  return v;
}

/// The tracks of trajectory.json's "bezier" {names, times, controlPoints}.
std::vector<BezierTrack> readTracks(const json& t, const std::string& file, const kinematics::ArmModel& arm,
                                    double& duration) {
  const json& names = field(t, file, "bezier/names");
  const json& times = field(t, file, "bezier/times");
  const json& cps = field(t, file, "bezier/controlPoints");
  if (!names.is_array() || !times.is_array() || !cps.is_array() || names.size() != times.size() ||
      names.size() != cps.size())
    throw ConfigError(file + ": bezier/names, times and controlPoints must be lists of the same length");
  const auto start = numbers(field(t, file, "start_joints_rad"), file, "start_joints_rad");
  if (start.size() != 4) throw ConfigError(file + ": start_joints_rad has " + std::to_string(start.size()) + " entries, expected 4");
  // The model's order: the four arm joints, the wrist yaw, the hand.
  const auto arm5 = kinematics::ArmModel::nao(arm.side(), 5);
  std::vector<std::string> want = arm5.jointNames();
  want.push_back(arm.side() == kinematics::Side::kRight ? "RHand" : "LHand");
  std::vector<BezierTrack> out;
  duration = 0.0;
  for (std::size_t w = 0; w < want.size(); ++w) {
    std::size_t k = 0;
    while (k < names.size() && !(names[k].is_string() && names[k].get<std::string>() == want[w])) ++k;
    if (k == names.size()) throw ConfigError(file + ": bezier/names has no " + want[w]);
    const std::string key = "bezier (" + want[w] + ")";
    BezierTrack tr;
    tr.name = want[w];
    tr.times_s = numbers(times[k], file, key + " times");
    if (tr.times_s.empty() || tr.times_s.size() != cps[k].size())
      throw ConfigError(file + ": " + key + ": times and controlPoints must be non-empty lists of the same length");
    for (std::size_t i = 0; i < tr.times_s.size(); ++i) {
      if (!(tr.times_s[i] > (i ? tr.times_s[i - 1] : 0.0)))
        throw ConfigError(file + ": " + key + " times[" + std::to_string(i) + "] = " + std::to_string(tr.times_s[i]) +
                          " (must be > 0 and increasing)");
      const json& c = cps[k][i];
      const std::string ck = key + " controlPoints[" + std::to_string(i) + "]";
      if (!c.is_array() || c.size() != 3 || !c[1].is_array() || c[1].size() != 3 || !c[2].is_array() || c[2].size() != 3)
        throw ConfigError(file + ": " + ck + " must be [value, [3, dt, dv], [3, dt, dv]]");
      tr.values.push_back(number(c[0], file, ck));
      tr.before_dt.push_back(number(c[1][1], file, ck));
      tr.before_dv.push_back(number(c[1][2], file, ck));
      tr.after_dt.push_back(number(c[2][1], file, ck));
      tr.after_dv.push_back(number(c[2][2], file, ck));
      if (tr.before_dt.back() > 0.0 || tr.after_dt.back() < 0.0)
        throw ConfigError(file + ": " + ck + ": the handles' time offsets must be <= 0 before and >= 0 after the key");
    }
    if (w < 4) {
      tr.from_start = true;
      tr.start_value = start[w];
    }
    duration = std::max(duration, tr.times_s.back());
    out.push_back(std::move(tr));
  }
  return out;
}

/// The obstacle voxels of scene.ply (the map's occupied leaves above the table, coloured 150 90 50).
std::vector<mapping::Box> readObstacleVoxels(const std::string& file, double voxel_m) {
  std::istringstream in(readFile(file));
  std::string line;
  std::size_t vertices = 0;
  bool header_done = false;
  if (!std::getline(in, line) || line != "ply") throw IoError(file + ": not a PLY file");
  while (std::getline(in, line)) {
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
    if (line == "end_header") {
      header_done = true;
      break;
    }
  }
  if (!header_done) throw IoError(file + ": no end_header");
  std::vector<mapping::Box> boxes;
  for (std::size_t i = 0; i < vertices; ++i) {
    double x, y, z;
    int r, g, b;
    if (!std::getline(in, line)) throw IoError(file + ": " + std::to_string(vertices) + " vertices declared, " + std::to_string(i) + " found");
    std::istringstream ls(line);
    if (!(ls >> x >> y >> z >> r >> g >> b)) throw IoError(file + ": vertex " + std::to_string(i) + " is not 'x y z r g b'");
    if (r == 150 && g == 90 && b == 50) {
      mapping::Box v;
      v.T_torso_box.translation() = Vec3(x, y, z);
      v.half_extents = Vec3::Constant(0.5 * voxel_m);
      boxes.push_back(v);
    }
  }
  return boxes;
}

double waypointTime(const json& t, const std::string& file, const std::string& label) {
  const json& w = field(t, file, "waypoints");
  if (!w.is_array()) throw ConfigError(file + ": waypoints is not a list");
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w[i].is_object() && w[i].contains("label") && w[i]["label"] == label)
    {
      const std::string key = "waypoints[" + std::to_string(i) + "]/time_s";
      if (!w[i].contains("time_s")) throw ConfigError(file + ": " + key + " missing");
      return number(w[i]["time_s"], file, key);
    }
  throw ConfigError(file + ": waypoints has no '" + label + "'");
}

}  // namespace

void BezierTrack::at(double t, double& q, double& dq) const {
  dq = 0.0;
  if (t >= times_s.back()) {
    q = values.back();
    return;
  }
  // The segment [t0, t1] and its four control points (time, value).
  double t0, v0, t1, v1, c1t, c1v, c2t, c2v;
  std::size_t i = 0;
  while (i < times_s.size() && times_s[i] <= t) ++i;  // times_s[i] > t
  if (i == 0) {
    if (!from_start) {
      q = values.front();
      return;
    }
    // From the start at rest: the first key's "before" handle, a flat one at time 0.
    t0 = 0.0, v0 = start_value, t1 = times_s[0], v1 = values[0];
    c1t = t1 / 3.0, c1v = v0;
  } else {
    t0 = times_s[i - 1], v0 = values[i - 1], t1 = times_s[i], v1 = values[i];
    c1t = t0 + after_dt[i - 1], c1v = v0 + after_dv[i - 1];
  }
  c2t = t1 + before_dt[i], c2v = v1 + before_dv[i];
  // Bezier in (time, value): find s with x(s) = t (x is monotone for handles within the segment), bisection.
  auto bez = [](double a, double b, double c, double d, double s) {
    const double u = 1.0 - s;
    return u * u * u * a + 3 * u * u * s * b + 3 * u * s * s * c + s * s * s * d;
  };
  auto dbez = [](double a, double b, double c, double d, double s) {
    const double u = 1.0 - s;
    return 3 * u * u * (b - a) + 6 * u * s * (c - b) + 3 * s * s * (d - c);
  };
  double lo = 0.0, hi = 1.0;
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    (bez(t0, c1t, c2t, t1, mid) < t ? lo : hi) = mid;
  }
  const double s = 0.5 * (lo + hi);
  q = bez(v0, c1v, c2v, v1, s);
  const double dx = dbez(t0, c1t, c2t, t1, s);
  dq = dx > 1e-12 ? dbez(v0, c1v, c2v, v1, s) / dx : 0.0;
}

RunInputs readRunInputs(const std::string& dir) {
  RunInputs in;
  in.dir = dir;
  const std::string tfile = dir + "/trajectory.json", rfile = dir + "/report.json", cfile = dir + "/config.yaml";
  const json report = parseJson(rfile);
  const json traj = parseJson(tfile);
  const grasp::GraspConfig config = grasp::loadGraspConfig(cfile);
  if (field(report, rfile, "arm") != kinematics::toString(config.side))
    throw ConfigError(rfile + ": arm is not the arm of " + cfile + " (" + kinematics::toString(config.side) + ")");
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  in.tracks = readTracks(traj, tfile, arm, in.duration_s);
  in.t_p0 = waypointTime(traj, tfile, "first_move");
  in.t_p1 = waypointTime(traj, tfile, "p1");
  in.t_p2 = waypointTime(traj, tfile, "p2");
  in.t_p2_closed = waypointTime(traj, tfile, "p2_closed");
  in.t_p3 = waypointTime(traj, tfile, "p3");
  in.t_p4 = waypointTime(traj, tfile, "p4");
  in.t_p4_open = waypointTime(traj, tfile, "p4_open");
  if (!(in.t_p1 < in.t_p2 && in.t_p2 < in.t_p2_closed && in.t_p2_closed <= in.t_p3 && in.t_p3 < in.t_p4 &&
        in.t_p4 < in.t_p4_open))
    throw ConfigError(tfile + ": waypoints' times are not in the order p1 < p2 < p2_closed <= p3 < p4 < p4_open");

  const json& g = field(report, rfile, "grasp/mode");
  if (!g.is_string()) throw ConfigError(rfile + ": grasp/mode is not a string");
  in.grasp_mode = g.get<std::string>();
  in.payload_kg = report.contains("payload_torque") ? numberAt(report, rfile, "payload_torque/payload_kg")
                                                    : config.grasp.payload_kg;
  if (!(in.payload_kg > 0.0 && in.payload_kg <= 5.0))
    throw ConfigError(rfile + ": payload_torque/payload_kg = " + std::to_string(in.payload_kg) + " (must be in (0, 5] kg)");

  SceneSpec& sc = in.scene;
  sc.side = config.side;
  // The table: the top face of its solid, as a plane.
  const mapping::Box table = boxAt(report, rfile, "table/solid");
  sc.has_table = true;
  sc.T_torso_tabletop = table.T_torso_box;
  sc.T_torso_tabletop.translation() += table.T_torso_box.linear().col(2) * table.half_extents.z();
  sc.table_half_m = table.half_extents;
  const Vec3 up = table.T_torso_box.linear().col(2);
  if (up.z() < 0.9) throw ConfigError(rfile + ": table/solid/axes: the table's normal is not up (z = " + std::to_string(up.z()) + ")");
  // The body.
  sc.has_body = true;
  sc.torso = config.collision.torso;
  sc.head = config.collision.head;
  sc.other_shoulder = config.collision.other_shoulder;
  // The object: the candidates mode's shape, or the centre mode's target box; resting on the table top.
  SceneObject& o = sc.object;
  sc.has_object = true;
  o.mass_kg = in.payload_kg;
  if (in.grasp_mode == "candidates") {
    const json& model = field(report, rfile, "grasp/shape/model");
    if (!model.is_string() || (model != "cylinder" && model != "box"))
      throw ConfigError(rfile + ": grasp/shape/model must be \"cylinder\" or \"box\"");
    o.cylinder = model == "cylinder";
    o.size_m = vec3At(report, rfile, "grasp/shape/size_m");
    if (!(o.size_m.minCoeff() > 0.0 && o.size_m.maxCoeff() < 1.0))
      throw ConfigError(rfile + ": grasp/shape/size_m must be in (0, 1) m");
    o.T_torso_object.translation() = vec3At(report, rfile, "grasp/shape/center_m");
    // The shape stands on the table (its axis along the table's normal); a box's yaw is the target box's.
    const mapping::Box tb = boxAt(report, rfile, "target/box_torso");
    o.T_torso_object.linear() = tb.T_torso_box.linear();
  } else if (in.grasp_mode == "centre") {
    const mapping::Box tb = boxAt(report, rfile, "target/box_torso");
    o.cylinder = false;
    o.size_m = 2.0 * tb.half_extents;
    o.T_torso_object = tb.T_torso_box;
  } else {
    throw ConfigError(rfile + ": grasp/mode = '" + in.grasp_mode + "' (must be centre or candidates)");
  }
  // Rest it on the table: its lowest point 0.1 mm above the top (the perceived bottom is within a few mm).
  {
    const Mat3& R = o.T_torso_object.linear();
    double low = 0.0;  // lowest extent along the table normal below the centre
    for (int a = 0; a < 3; ++a) low += std::abs(up.dot(R.col(a))) * 0.5 * o.size_m[a];
    const double height = up.dot(o.T_torso_object.translation() - sc.T_torso_tabletop.translation());
    o.T_torso_object.translation() += up * (low + 1e-4 - height);
  }
  // Obstacles: the map's voxels above the table.
  const double voxel = numberAt(report, rfile, "map/resolution_m");
  if (!(voxel > 0.0 && voxel <= 1.0)) throw ConfigError(rfile + ": map/resolution_m must be in (0, 1] m");
  sc.obstacles = readObstacleVoxels(dir + "/scene.ply", voxel);
  return in;
}

}  // namespace naograsp::physics::detail
