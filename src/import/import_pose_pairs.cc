// Pose-pair recordings (docs/pose-pairs.md): MoveIt Calibration's JSON
// samples and easy_handeye's saved samples -> a session of views with a
// measured target_pose and the robot's arm_pose, no images.
//
// - moveit: a JSON list of [eef_wrt_world 4x4, obj_wrt_sensor 4x4] pairs
//   (moveit_calibration's handeye_solver_test pose_samples.json): the
//   robot's T_base_eef and the detector's T_camera_target, row-major.
// - easy-handeye: easy_handeye2's samples file, {samples: [{robot:
//   {translation: {x, y, z}, rotation: {x, y, z, w}}, tracking: {...}}]},
//   and ROS 1 easy_handeye's saved samples (the same list at the top level
//   or under samples; tracking may be called optical). tracking is
//   T_camera_marker. robot is what easy_handeye looks up in tf: base ->
//   effector for eye-on-hand, but effector -> base for eye-on-base (its
//   handeye_sampler.py inverts the robot transform there), so for
//   target-on-arm it is inverted back to T_base_effector.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "src/core/text_util.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"
#include "touchcal/limits.h"
#include "touchcal/session.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

std::string ReadAll(const fs::path& file) {
  return limits::ReadTextFile(file, "give the pose-pair file");
}

YAML::Node ParseText(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1),
                     "not valid JSON/YAML: " + e.msg);
  }
}

double Number(const YAML::Node& n, const std::string& file,
              const std::string& field) {
  double v = 0;
  if (!n.IsScalar() || !text::ParseDouble(n.Scalar(), &v) || !std::isfinite(v))
    throw InputError(file, field, "expected a finite number");
  return v;
}

// A rigid 4x4 (rotation orthonormal to 1e-3, last row 0 0 0 1).
Rigid3 Matrix4(const YAML::Node& m, const std::string& file,
               const std::string& field) {
  if (!m.IsSequence() || m.size() != 4)
    throw InputError(file, field,
                     "expected a 4x4 matrix (4 rows of 4 numbers)");
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    const std::string rf = field + "[" + std::to_string(r) + "]";
    if (!m[r].IsSequence() || m[r].size() != 4)
      throw InputError(file, rf, "expected a row of 4 numbers");
    for (int c = 0; c < 4; ++c)
      T(r, c) = Number(m[r][c], file, rf + "[" + std::to_string(c) + "]");
  }
  const std::string problem = RigidMatrixProblem(T);
  if (!problem.empty()) throw InputError(file, field, problem);
  Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
  return Rigid3(q.normalized(), T.topRightCorner<3, 1>());
}

// {translation: {x, y, z}, rotation: {x, y, z, w}} (a geometry_msgs
// Transform as easy_handeye writes it), or lists [x, y, z], [x, y, z, w].
Rigid3 Transform(const YAML::Node& n, const std::string& file,
                 const std::string& field) {
  if (!n.IsMap())
    throw InputError(file, field, "expected {translation: ..., rotation: ...}");
  auto vec = [&](const char* key, int size) {
    const YAML::Node v = n[key];
    const std::string f = field + "." + key;
    if (!v) throw InputError(file, f, "missing");
    std::vector<double> out;
    static const char* kNames[] = {"x", "y", "z", "w"};
    if (v.IsSequence()) {
      if (static_cast<int>(v.size()) != size)
        throw InputError(file, f,
                         "expected " + std::to_string(size) + " numbers");
      for (int k = 0; k < size; ++k)
        out.push_back(Number(v[k], file, f + "[" + std::to_string(k) + "]"));
    } else if (v.IsMap()) {
      for (int k = 0; k < size; ++k) {
        if (!v[kNames[k]])
          throw InputError(file, f + "." + kNames[k], "missing");
        out.push_back(Number(v[kNames[k]], file, f + "." + kNames[k]));
      }
    } else {
      throw InputError(file, f, "expected a map {x, y, z...} or a list");
    }
    return out;
  };
  const auto t = vec("translation", 3);
  const auto q = vec("rotation", 4);
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1) > 1e-3)
    throw InputError(
        file, field + ".rotation",
        "is not a unit quaternion (norm " + text::Sig(quat.norm(), 6) + ")");
  return Rigid3(quat.normalized(), Eigen::Vector3d(t[0], t[1], t[2]));
}

Session PosePairSession(const std::vector<std::pair<Rigid3, Rigid3>>& pairs,
                        const PosePairImportOptions& o,
                        const std::string& file) {
  if (o.mount != "camera-on-arm" && o.mount != "target-on-arm")
    throw InputError(
        file, "--mount",
        "'" + o.mount + "': expected camera-on-arm or target-on-arm");
  if (pairs.size() < 3)
    throw InputError(file, "",
                     std::to_string(pairs.size()) +
                         " samples; a hand-eye calibration needs at least 3 "
                         "(better 10 or more, with rotations about different "
                         "axes)");
  Session s;
  s.name = o.name;
  s.board.target.type = "external";
  Arm arm;
  arm.name = o.arm;
  s.arms.push_back(arm);
  Camera c;
  c.name = "camera";
  c.has_color = false;
  c.target_pose_sigma = o.target_pose_sigma;
  if (o.mount == "camera-on-arm")
    c.mount = o.arm;
  else
    s.board.mount = o.arm;
  s.camera = c;
  for (const auto& [robot, target] : pairs) {
    View v;
    v.arm_pose = robot;
    v.target_pose = target;
    s.views.push_back(v);
  }
  try {
    ValidateSession(s);
  } catch (const InputError& e) {
    throw InputError(
        file, "",
        std::string("the samples do not make a valid session: ") + e.what());
  }
  return s;
}

}  // namespace

Session ReadMoveItSamples(const fs::path& file,
                          const PosePairImportOptions& o) {
  const std::string f = file.string();
  const YAML::Node root = ParseText(ReadAll(file), f);
  if (!root.IsSequence())
    throw InputError(
        f, "", "expected a JSON list of [eef_wrt_world, obj_wrt_sensor] pairs");
  std::vector<std::pair<Rigid3, Rigid3>> pairs;
  for (size_t i = 0; i < root.size(); ++i) {
    const std::string field = "[" + std::to_string(i) + "]";
    if (!root[i].IsSequence() || root[i].size() != 2)
      throw InputError(
          f, field, "expected a pair [eef_wrt_world 4x4, obj_wrt_sensor 4x4]");
    pairs.push_back({Matrix4(root[i][0], f, field + "[0] (eef_wrt_world)"),
                     Matrix4(root[i][1], f, field + "[1] (obj_wrt_sensor)")});
  }
  PosePairImportOptions opts = o;
  if (opts.name.empty()) opts.name = file.stem().string();
  return PosePairSession(pairs, opts, f);
}

Session ReadEasyHandeyeSamples(const fs::path& file,
                               const PosePairImportOptions& o) {
  const std::string f = file.string();
  const YAML::Node root = ParseText(ReadAll(file), f);
  YAML::Node list = root;
  std::string base;
  if (root.IsMap() && root["samples"]) {
    list = root["samples"];
    base = "samples";
  }
  if (!list.IsSequence())
    throw InputError(
        f, base,
        "expected a list of samples {robot: {translation, rotation}, "
        "tracking: {translation, rotation}}");
  std::vector<std::pair<Rigid3, Rigid3>> pairs;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string field = base + "[" + std::to_string(i) + "]";
    const YAML::Node s = list[i];
    if (!s.IsMap() || !s["robot"])
      throw InputError(f, field, "expected {robot: ..., tracking: ...}");
    const char* tracking = s["tracking"] ? "tracking" : "optical";
    if (!s[tracking])
      throw InputError(
          f, field + ".tracking",
          "missing (the tracking system's camera->marker transform)");
    Rigid3 robot = Transform(s["robot"], f, field + ".robot");
    if (o.mount == "target-on-arm") robot = robot.inverse();  // eye-on-base
    pairs.push_back({robot, Transform(s[tracking], f, field + "." + tracking)});
  }
  PosePairImportOptions opts = o;
  if (opts.name.empty()) opts.name = file.stem().string();
  return PosePairSession(pairs, opts, f);
}

}  // namespace touchcal
