// Built-in simulator scenarios and scenario files ("base: <builtin>" plus
// overrides, docs/simulator.md).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "src/core/text_util.h"
#include "src/io/yaml_io.h"
#include "src/sim/sim_internal.h"
#include "touchcal/board_print.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

constexpr double kDeg = kDegToRad;  // degrees -> radians

Rigid3 Pose(double x, double y, double z, double rx, double ry, double rz) {
  return Rigid3::FromRotationVector(Eigen::Vector3d(rx, ry, rz),
                                    Eigen::Vector3d(x, y, z));
}

SimArm MakeArm(const std::string& name, const Rigid3& T_board_arm,
               double touch_noise) {
  SimArm arm;
  arm.name = name;
  arm.T_board_arm = T_board_arm;
  arm.touch_sigma = touch_noise;
  arm.touch_noise = touch_noise;
  return arm;
}

// The seed paper's bench: 8 dots on a 50 mm circle around a 30 mm
// DICT_4X4_50 marker, PSM1 and PSM2 on either side, the ECM behind, a D435
// about 30 cm above the board tilted by about 15 degrees.
Scenario PaperFixedCamera() {
  Scenario s;
  s.name = "paper-fixed-camera";
  s.board = sim::CircleBoard(8, 0.050, 0.030);
  s.board.tolerance.in_plane = 1.0e-4;
  s.board.tolerance.flatness = 5.0e-5;
  s.camera.name = "d435";
  s.camera.mount = "fixed";
  s.camera.color = ColorIntrinsics{};  // 640x480, f 615, c (320, 240)
  s.camera.depth.scale = 0.001;
  s.camera.depth.subpixel = 0.08;
  s.camera.depth.baseline = 0.050;
  s.camera.corner_sigma_px = 0.3;
  s.has_camera = true;
  // Arm bases 0.2-0.3 m from the board, none aligned with it.
  s.arms.push_back(
      MakeArm("PSM1", Pose(0.17, -0.11, 0.13, 0.35, -0.42, 2.05), 0.5e-3));
  s.arms.push_back(
      MakeArm("PSM2", Pose(-0.16, -0.12, 0.15, -0.48, 0.21, -1.88), 0.5e-3));
  s.arms.push_back(
      MakeArm("ECM", Pose(0.02, 0.21, 0.24, 1.72, 0.31, 0.18), 1.0e-3));
  s.T_board_camera =
      sim::LookAtBoard(Eigen::Vector3d(0.03, -0.075, 0.29),
                       Eigen::Vector3d(0.004, 0.003, 0.0), 6.0 * kDeg);
  s.num_views = 3;
  s.camera_distance = 0.30;
  return s;
}

// The camera rides on the ECM: 8 views from different ECM tip poses; the ECM
// also touches the dots.
Scenario EcmMounted() {
  Scenario s = PaperFixedCamera();
  s.name = "ecm-mounted";
  s.camera.mount = "ECM";
  // Hand-eye: the camera a few mm off the tip, rotated about the shaft.
  s.T_tip_camera = Pose(0.004, -0.006, 0.012, 0.04, -0.03, 1.15);
  s.num_views = 8;
  s.camera_distance = 0.28;
  s.view_spread_deg = 20.0;
  s.arm_pose_noise_t = 1.0e-4;
  s.arm_pose_noise_r = 5.0e-4;
  return s;
}

// The dVRK's stereo endoscope on the ECM (issue 14): two HD eyes 5 mm
// apart with the focal length and barrel distortion of a 0-degree scope,
// 60-120 mm from a small board (10 mm marker, 8 dots on a 15 mm radius),
// no depth images; the ECM moves between views and records its tip pose
// with kinematic noise. The session declares the pair's stereo calibration
// with its covariance; its T_left_right is drawn from that covariance
// around the truth.
Scenario EndoscopeEcm() {
  Scenario s = PaperFixedCamera();
  s.name = "endoscope-ecm";
  s.board = sim::CircleBoard(8, 0.015, 0.010);
  s.board.tolerance.in_plane = 5.0e-5;
  s.board.tolerance.flatness = 2.5e-5;
  s.board_in_plane_error = 5.0e-5;
  s.board_flatness_error = 2.5e-5;
  s.board_half_size = 0.025;
  s.dot_diameter = 0.0015;
  s.printed_circle_radius = 0.015;
  s.printed_line_width = 2.0e-4;
  s.table_offset = 0.01;
  s.camera.name = "endoscope";
  s.camera.mount = "ECM";
  ColorIntrinsics eye;
  eye.width = 1280;
  eye.height = 1024;
  eye.fx = eye.fy = 1150.0;  // about 58 degrees horizontal field of view
  eye.cx = 641.5;
  eye.cy = 509.0;
  eye.distortion = {-0.32, 0.14, 2.0e-4, -1.0e-4, -0.03};
  s.camera.color = eye;
  s.camera.depth_source = DepthSource::kNone;
  s.camera.corner_sigma_px = 0.3;
  StereoPartner right;
  right.color = eye;
  right.color.fx = right.color.fy = 1148.0;
  right.color.cx = 636.0;
  right.color.cy = 512.5;
  right.color.distortion = {-0.31, 0.13, -1.0e-4, 2.0e-4, -0.03};
  right.T_left_right = Pose(0.0050, 1.0e-4, -5.0e-5, 2.0e-3, -3.0e-3, 1.0e-3);
  Matrix6d cov = Matrix6d::Zero();
  // A stereo calibration's 1-sigma: 0.02 mm per axis, 0.3 mrad per axis.
  cov.diagonal() << 4e-10, 4e-10, 4e-10, 9e-8, 9e-8, 9e-8;
  right.covariance = cov;
  s.camera.right = right;
  // Hand-eye: the optical centre of the left eye 3 mm off the ECM tip
  // axis, 8 mm behind the tip, rolled about the shaft.
  s.T_tip_camera = Pose(-0.0025, 0.0008, 0.008, 0.01, -0.02, 0.6);
  s.num_views = 10;
  s.camera_distance = 0.085;
  s.view_spread_deg = 25.0;
  s.arm_pose_noise_t = 1.0e-4;
  s.arm_pose_noise_r = 5.0e-4;
  s.blur_sigma_px = 1.2;  // focus blur
  s.image_noise = 2.0;
  s.supersample = 2;
  return s;
}

// The endoscope of EndoscopeEcm on the ECM (camera 0: its intrinsics,
// 5 mm baseline, ECM motion and tip-pose noise) and a fixed D435 ("d435",
// 1280x720 colour with measured depth, the depth model of
// PaperFixedCamera's) about 0.30 m from the board, looking down at about 25
// degrees from the normal. The board is larger (8 dots on a 25 mm radius, a
// 15 mm marker) so that the D435 sees it well; the endoscope works from
// 95-115 mm so that the board stays inside its view.
Scenario D435PlusEndoscope() {
  Scenario s = EndoscopeEcm();
  s.name = "d435-plus-endoscope";
  const Tolerance tolerance = s.board.tolerance;
  s.board = sim::CircleBoard(8, 0.025, 0.015);
  s.board.tolerance = tolerance;
  s.board_half_size = 0.035;
  s.dot_diameter = 0.0025;
  s.printed_circle_radius = 0.025;
  s.printed_line_width = 3.0e-4;
  s.camera_distance = 0.105;
  s.view_spread_deg = 20.0;

  SimExtraCamera d435;
  d435.camera.name = "d435";
  d435.camera.mount = "fixed";
  ColorIntrinsics k;
  k.width = 1280;
  k.height = 720;
  k.fx = k.fy = 910.0;
  k.cx = 643.0;
  k.cy = 362.5;
  d435.camera.color = k;
  d435.camera.depth = PaperFixedCamera().camera.depth;
  d435.camera.depth_source = DepthSource::kMeasured;
  d435.camera.corner_sigma_px = 0.3;
  // 0.29 m from the board centre, 25 degrees off its normal.
  d435.T_board_camera =
      sim::LookAtBoard(Eigen::Vector3d(0.055, -0.108, 0.262),
                       Eigen::Vector3d(0.002, -0.003, 0.0), 4.0 * kDeg);
  d435.blur_sigma_px = 0.8;
  d435.image_noise = 2.0;
  d435.supersample = 3;
  d435.depth_hole_fraction = 0.02;
  d435.depth_border_px = 8;
  s.more_cameras.push_back(d435);
  // A fixed D435's correlated depth error is the same in every frame
  // (issue 16; the endoscope has no depth, so this is the D435's).
  s.depth_error.is_static = true;
  return s;
}

Scenario Hard() {
  Scenario s = PaperFixedCamera();
  s.name = "hard";
  s.arms[0].outliers = 1;
  s.arms[0].outlier_size = 8.0e-3;
  for (SimArm& arm : s.arms) {
    arm.samples_per_touch = 3;
    arm.sample_jitter = 2.0e-4;
  }
  s.camera.color.distortion = {0.10, -0.20, 1.0e-3, -8.0e-4, 0.0};
  s.camera.depth.scale = 1.0e-4;
  s.depth_hole_fraction = 0.06;
  s.blur_sigma_px = 1.0;
  s.image_noise = 3.0;
  return s;
}

void MakeNoiseFree(Scenario* s) {
  for (SimArm& arm : s->arms) {
    arm.touch_noise = 0;
    arm.scale_error = 0;
    arm.sample_jitter = 0;
    arm.outliers = 0;
  }
  s->board_in_plane_error = 0;
  s->board_flatness_error = 0;
  s->image_noise = 0;
  s->corner_noise_px = 0;
  s->dot_noise_px = 0;
  s->depth_noise_factor = 0;
  s->correlated_depth = false;
  s->depth_hole_fraction = 0;
  s->depth_edge_holes = false;
  s->arm_pose_noise_t = 0;
  s->arm_pose_noise_r = 0;
  s->fast_quantize_depth = false;
}

}  // namespace

std::vector<std::string> BuiltinScenarioNames() {
  return {"paper-fixed-camera", "ecm-mounted",    "hard",
          "noise-free-fixed",   "noise-free-ecm", "endoscope-ecm",
          "d435-plus-endoscope"};
}

namespace {
std::string BuiltinNameList() {
  std::string names;
  for (const std::string& n : BuiltinScenarioNames())
    names += (names.empty() ? "" : ", ") + n;
  return names;
}
}  // namespace

Scenario BuiltinScenario(const std::string& name) {
  if (name == "paper-fixed-camera") return PaperFixedCamera();
  if (name == "ecm-mounted") return EcmMounted();
  if (name == "hard") return Hard();
  if (name == "endoscope-ecm") return EndoscopeEcm();
  if (name == "d435-plus-endoscope") return D435PlusEndoscope();
  if (name == "noise-free-fixed") {
    Scenario s = PaperFixedCamera();
    s.name = name;
    MakeNoiseFree(&s);
    return s;
  }
  if (name == "noise-free-ecm") {
    Scenario s = EcmMounted();
    s.name = name;
    MakeNoiseFree(&s);
    return s;
  }
  throw InputError(name, "scenario",
                   "not a built-in scenario (" + BuiltinNameList() +
                       ") and not an existing scenario YAML file");
}

// ---- scenario files -------------------------------------------------------

namespace {

using yaml_io::Join;
using yaml_io::Reader;

// Every key of map must be one of allowed (typos must not be ignored).
void CheckKeys(const Reader& rd, const YAML::Node& map, const std::string& path,
               const std::vector<std::string>& allowed) {
  rd.ExpectMap(map, path.empty() ? "(top level)" : path);
  rd.CheckKeys(map, path, allowed, path.empty() ? "a scenario" : path);
}

void ReadDouble(const Reader& rd, const YAML::Node& map,
                const std::string& path, const std::string& key, double* out) {
  if (Reader::Has(map, key)) *out = rd.Double(map[key], Join(path, key));
}
void ReadInt(const Reader& rd, const YAML::Node& map, const std::string& path,
             const std::string& key, int* out) {
  if (Reader::Has(map, key)) *out = rd.Int(map[key], Join(path, key));
}
void ReadBool(const Reader& rd, const YAML::Node& map, const std::string& path,
              const std::string& key, bool* out) {
  if (Reader::Has(map, key)) *out = rd.Bool(map[key], Join(path, key));
}
void ReadString(const Reader& rd, const YAML::Node& map,
                const std::string& path, const std::string& key,
                std::string* out) {
  if (Reader::Has(map, key)) *out = rd.String(map[key], Join(path, key));
}

// {xyz, quat_xyzw} or {look_at: {eye, target, roll_deg}}.
Rigid3 ReadCameraPose(const Reader& rd, const YAML::Node& node,
                      const std::string& path) {
  rd.ExpectMap(node, path);
  if (Reader::Has(node, "look_at")) {
    CheckKeys(rd, node, path, {"look_at"});
    const std::string p = Join(path, "look_at");
    const YAML::Node la = node["look_at"];
    CheckKeys(rd, la, p, {"eye", "target", "roll_deg"});
    const Eigen::Vector3d eye =
        rd.Vector3(rd.Required(la, p, "eye", "[x, y, z] in the board frame"),
                   Join(p, "eye"));
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    if (Reader::Has(la, "target"))
      target = rd.Vector3(la["target"], Join(p, "target"));
    double roll_deg = 0;
    ReadDouble(rd, la, p, "roll_deg", &roll_deg);
    if ((target - eye).norm() < 1e-6)
      rd.Fail(la, p, "eye and target must differ");
    return sim::LookAtBoard(eye, target, roll_deg * kDeg);
  }
  CheckKeys(rd, node, path, {"xyz", "quat_xyzw"});
  return rd.Pose(node, path);
}

const std::vector<std::string> kArmKeys = {
    "name",        "T_board_arm",       "touch_sigma",   "touch_noise",
    "scale_error", "samples_per_touch", "sample_jitter", "touched_dots",
    "touch_top",   "outliers",          "outlier_size"};

void ReadArmFields(const Reader& rd, const YAML::Node& node,
                   const std::string& path, SimArm* arm) {
  if (Reader::Has(node, "T_board_arm")) {
    CheckKeys(rd, node["T_board_arm"], Join(path, "T_board_arm"),
              {"xyz", "quat_xyzw"});
    arm->T_board_arm = rd.Pose(node["T_board_arm"], Join(path, "T_board_arm"));
  }
  ReadDouble(rd, node, path, "touch_sigma", &arm->touch_sigma);
  ReadDouble(rd, node, path, "touch_noise", &arm->touch_noise);
  ReadDouble(rd, node, path, "scale_error", &arm->scale_error);
  ReadInt(rd, node, path, "samples_per_touch", &arm->samples_per_touch);
  ReadDouble(rd, node, path, "sample_jitter", &arm->sample_jitter);
  ReadBool(rd, node, path, "touch_top", &arm->touch_top);
  ReadInt(rd, node, path, "outliers", &arm->outliers);
  ReadDouble(rd, node, path, "outlier_size", &arm->outlier_size);
  if (Reader::Has(node, "touched_dots")) {
    const std::string p = Join(path, "touched_dots");
    rd.ExpectSequence(node["touched_dots"], p);
    arm->touched_dots.clear();
    for (size_t i = 0; i < node["touched_dots"].size(); ++i)
      arm->touched_dots.push_back(
          rd.Int(node["touched_dots"][i], yaml_io::Index(p, i)));
  }
}

// board.divot: every dot becomes a divot, its xyz the apex (WithDivots).
void ReadDivot(const Reader& rd, const YAML::Node& node, Board* board) {
  const std::string p = "board.divot";
  CheckKeys(rd, node, p, {"cone_angle_deg", "depth_m"});
  Divot divot;
  for (const char* key : {"cone_angle_deg", "depth_m"})
    if (!Reader::Has(node, key))
      rd.Fail(node, Join(p, key), "is required (docs/session-format.md)");
  ReadDouble(rd, node, p, "cone_angle_deg", &divot.cone_angle_deg);
  ReadDouble(rd, node, p, "depth_m", &divot.depth_m);
  if (!(divot.cone_angle_deg >= 30 && divot.cone_angle_deg <= 150))
    rd.Fail(node["cone_angle_deg"], Join(p, "cone_angle_deg"),
            "expected a full cone angle in degrees in [30, 150]");
  if (!(divot.depth_m > 0 && divot.depth_m <= 0.01))
    rd.Fail(node["depth_m"], Join(p, "depth_m"),
            "expected the apex depth below the surface in metres, (0, 0.01]");
  *board = WithDivots(*board, divot, rd.file());
}

void ReadBoard(const Reader& rd, const YAML::Node& node, Board* board) {
  const std::string path = "board";
  CheckKeys(rd, node, path,
            {"marker", "dots", "dot_circle", "top", "tolerance", "divot"});
  if (Reader::Has(node, "marker")) {
    const std::string p = "board.marker";
    CheckKeys(rd, node["marker"], p, {"dictionary", "id", "size"});
    ReadString(rd, node["marker"], p, "dictionary", &board->marker.dictionary);
    ReadInt(rd, node["marker"], p, "id", &board->marker.id);
    ReadDouble(rd, node["marker"], p, "size", &board->marker.size);
  }
  if (Reader::Has(node, "dots") && Reader::Has(node, "dot_circle")) {
    rd.Fail(node, path, "give either dots or dot_circle, not both");
  }
  if (Reader::Has(node, "dot_circle")) {
    const std::string p = "board.dot_circle";
    CheckKeys(rd, node["dot_circle"], p, {"count", "radius"});
    int count = 8;
    double radius = 0.05;
    ReadInt(rd, node["dot_circle"], p, "count", &count);
    ReadDouble(rd, node["dot_circle"], p, "radius", &radius);
    if (count < 3 || radius <= 0)
      rd.Fail(node["dot_circle"], p, "expected count >= 3 and radius > 0 (m)");
    board->dots = sim::CircleBoard(count, radius, board->marker.size).dots;
  }
  if (Reader::Has(node, "dots")) {
    const std::string p = "board.dots";
    rd.ExpectSequence(node["dots"], p);
    board->dots.clear();
    for (size_t i = 0; i < node["dots"].size(); ++i) {
      const std::string pi = yaml_io::Index(p, i);
      const YAML::Node d = node["dots"][i];
      CheckKeys(rd, d, pi, {"id", "xyz"});
      Dot dot;
      dot.id =
          rd.Int(rd.Required(d, pi, "id", "an integer dot id"), Join(pi, "id"));
      dot.xyz = rd.Vector3(rd.Required(d, pi, "xyz", "[x, y, z] in metres"),
                           Join(pi, "xyz"));
      board->dots.push_back(dot);
    }
  }
  if (node["top"].IsDefined()) {
    if (node["top"].IsNull()) {
      board->top.reset();
    } else {
      CheckKeys(rd, node["top"], "board.top", {"xyz"});
      TopPoint top;
      if (Reader::Has(node["top"], "xyz"))
        top.xyz = rd.Vector3(node["top"]["xyz"], "board.top.xyz");
      board->top = top;
    }
  }
  if (Reader::Has(node, "tolerance")) {
    const std::string p = "board.tolerance";
    CheckKeys(rd, node["tolerance"], p, {"in_plane", "flatness"});
    ReadDouble(rd, node["tolerance"], p, "in_plane",
               &board->tolerance.in_plane);
    ReadDouble(rd, node["tolerance"], p, "flatness",
               &board->tolerance.flatness);
  }
  if (Reader::Has(node, "divot")) ReadDivot(rd, node["divot"], board);
}

void ReadColor(const Reader& rd, const YAML::Node& c, const std::string& p,
               ColorIntrinsics* color) {
  CheckKeys(rd, c, p,
            {"width", "height", "fx", "fy", "cx", "cy", "distortion"});
  ReadInt(rd, c, p, "width", &color->width);
  ReadInt(rd, c, p, "height", &color->height);
  ReadDouble(rd, c, p, "fx", &color->fx);
  ReadDouble(rd, c, p, "fy", &color->fy);
  ReadDouble(rd, c, p, "cx", &color->cx);
  ReadDouble(rd, c, p, "cy", &color->cy);
  if (Reader::Has(c, "distortion")) {
    const std::vector<double> k =
        rd.Doubles(c["distortion"], Join(p, "distortion"), 5);
    std::copy(k.begin(), k.end(), color->distortion.begin());
  }
}

// depth.source: measured (depth images rendered), stereo (computed by the
// front end from the rendered pair; subpixel kStereoDepthSubpixel unless
// given, read after) or none.
void ReadDepthSource(const Reader& rd, const YAML::Node& d,
                     const std::string& p, Camera* camera) {
  DepthSource* source = &camera->depth_source;
  if (!Reader::Has(d, "source")) return;
  const std::string name = rd.String(d["source"], Join(p, "source"));
  if (name == "measured") {
    *source = DepthSource::kMeasured;
  } else if (name == "stereo") {
    *source = DepthSource::kStereo;
    camera->depth.subpixel = kStereoDepthSubpixel;  // unless given
  } else if (name == "none") {
    *source = DepthSource::kNone;
  } else {
    rd.Fail(d["source"], Join(p, "source"),
            "expected measured, stereo (needs a right eye) or none");
  }
}

void ReadDepthModel(const Reader& rd, const YAML::Node& d, const std::string& p,
                    DepthModel* depth) {
  ReadDouble(rd, d, p, "scale", &depth->scale);
  ReadDouble(rd, d, p, "subpixel", &depth->subpixel);
  ReadDouble(rd, d, p, "baseline", &depth->baseline);
}

// One entry of more_cameras: an existing camera of the base (same name) gets
// the given fields, a new one needs its pose.
void ReadExtraCamera(const Reader& rd, const YAML::Node& node,
                     const std::string& path, Scenario* s) {
  CheckKeys(rd, node, path,
            {"name", "mount", "color", "depth", "corner_sigma_px", "pose",
             "right", "blur_sigma_px", "image_noise", "supersample",
             "depth_hole_fraction", "depth_border_px"});
  const std::string name = rd.String(
      rd.Required(node, path, "name", "the camera's name"), Join(path, "name"));
  auto it = std::find_if(
      s->more_cameras.begin(), s->more_cameras.end(),
      [&](const SimExtraCamera& x) { return x.camera.name == name; });
  if (it == s->more_cameras.end()) {
    rd.Required(node, path, "pose",
                "{xyz, quat_xyzw} or {look_at: ...} for a camera that is not "
                "in the base");
    SimExtraCamera x;
    x.camera.name = name;
    s->more_cameras.push_back(x);
    it = s->more_cameras.end() - 1;
  }
  SimExtraCamera& x = *it;
  Camera& cam = x.camera;
  ReadString(rd, node, path, "mount", &cam.mount);
  ReadDouble(rd, node, path, "corner_sigma_px", &cam.corner_sigma_px);
  if (Reader::Has(node, "color"))
    ReadColor(rd, node["color"], Join(path, "color"), &cam.color);
  if (Reader::Has(node, "depth")) {
    const std::string p = Join(path, "depth");
    const YAML::Node d = node["depth"];
    CheckKeys(rd, d, p, {"source", "scale", "subpixel", "baseline"});
    ReadDepthSource(rd, d, p, &cam);
    ReadDepthModel(rd, d, p, &cam.depth);
  }
  if (Reader::Has(node, "pose"))
    x.T_board_camera = ReadCameraPose(rd, node["pose"], Join(path, "pose"));
  if (node["right"].IsDefined() && node["right"].IsNull()) {
    cam.right.reset();
  } else if (Reader::Has(node, "right")) {
    const std::string p = Join(path, "right");
    const YAML::Node r = node["right"];
    CheckKeys(rd, r, p, {"color", "T_left_right"});
    if (!cam.right) {
      rd.Required(r, p, "T_left_right",
                  "{xyz, quat_xyzw}: the right eye in the left eye's frame");
      cam.right = StereoPartner();
      cam.right->color = cam.color;  // unless given
    }
    if (Reader::Has(r, "color"))
      ReadColor(rd, r["color"], Join(p, "color"), &cam.right->color);
    if (Reader::Has(r, "T_left_right")) {
      const std::string pt = Join(p, "T_left_right");
      CheckKeys(rd, r["T_left_right"], pt, {"xyz", "quat_xyzw"});
      cam.right->T_left_right = rd.Pose(r["T_left_right"], pt);
      cam.right->covariance.reset();  // held fixed: no declared covariance
    }
  }
  ReadDouble(rd, node, path, "blur_sigma_px", &x.blur_sigma_px);
  ReadDouble(rd, node, path, "image_noise", &x.image_noise);
  ReadInt(rd, node, path, "supersample", &x.supersample);
  ReadDouble(rd, node, path, "depth_hole_fraction", &x.depth_hole_fraction);
  ReadInt(rd, node, path, "depth_border_px", &x.depth_border_px);
}

void ReadCamera(const Reader& rd, const YAML::Node& node, Scenario* s) {
  const std::string path = "camera";
  if (node.IsNull()) {
    s->has_camera = false;
    return;
  }
  CheckKeys(rd, node, path,
            {"name", "mount", "color", "depth", "corner_sigma_px", "pose",
             "tip_pose"});
  s->has_camera = true;
  Camera& cam = s->camera;
  ReadString(rd, node, path, "name", &cam.name);
  ReadString(rd, node, path, "mount", &cam.mount);
  ReadDouble(rd, node, path, "corner_sigma_px", &cam.corner_sigma_px);
  if (Reader::Has(node, "color"))
    ReadColor(rd, node["color"], "camera.color", &cam.color);
  if (Reader::Has(node, "depth")) {
    const std::string p = "camera.depth";
    CheckKeys(rd, node["depth"], p,
              {"source", "scale", "subpixel", "baseline"});
    ReadDepthSource(rd, node["depth"], p, &cam);
    ReadDepthModel(rd, node["depth"], p, &cam.depth);
  }
  if (Reader::Has(node, "pose"))
    s->T_board_camera = ReadCameraPose(rd, node["pose"], "camera.pose");
  if (Reader::Has(node, "tip_pose")) {
    CheckKeys(rd, node["tip_pose"], "camera.tip_pose", {"xyz", "quat_xyzw"});
    s->T_tip_camera = rd.Pose(node["tip_pose"], "camera.tip_pose");
  }
}

}  // namespace

Scenario LoadScenario(const std::filesystem::path& file) {
  const std::string source = file.string();
  const std::string text = limits::ReadTextFile(
      file, "give a built-in scenario name (" + BuiltinNameList() +
                ") or an existing YAML file");
  const Reader rd(source);
  const YAML::Node root = rd.Parse(text);
  CheckKeys(rd, root, "",
            {"base",
             "name",
             "num_views",
             "camera_distance",
             "view_spread_deg",
             "board_in_plane_error",
             "board_flatness_error",
             "blur_sigma_px",
             "image_noise",
             "grey_images",
             "corner_noise_px",
             "supersample",
             "depth_hole_fraction",
             "depth_border_px",
             "depth_error",
             "depth_field",
             "correlated_depth",
             "depth_scale_bias",
             "depth_misregistration_px",
             "fast_depth_points",
             "board_half_size",
             "dot_diameter",
             "printed_circle_radius",
             "printed_line_width",
             "table_offset",
             "depth_noise_factor",
             "depth_edge_holes",
             "arm_pose_noise_t",
             "arm_pose_noise_r",
             "fast_quantize_depth",
             "fast_depth_radius",
             "fast_depth_margin",
             "fast_dot_centres",
             "dot_noise_px",
             "board",
             "camera",
             "more_cameras",
             "all_arms",
             "remove_arms",
             "arms"});

  std::string base = "paper-fixed-camera";
  ReadString(rd, root, "", "base", &base);
  const auto builtins = BuiltinScenarioNames();
  if (std::find(builtins.begin(), builtins.end(), base) == builtins.end()) {
    rd.Fail(root["base"], "base",
            "unknown base scenario '" + base + "'; expected one of " +
                BuiltinNameList());
  }
  Scenario s = BuiltinScenario(base);
  s.name = file.stem().string();
  ReadString(rd, root, "", "name", &s.name);

  ReadInt(rd, root, "", "num_views", &s.num_views);
  ReadDouble(rd, root, "", "camera_distance", &s.camera_distance);
  ReadDouble(rd, root, "", "view_spread_deg", &s.view_spread_deg);
  ReadDouble(rd, root, "", "board_in_plane_error", &s.board_in_plane_error);
  ReadDouble(rd, root, "", "board_flatness_error", &s.board_flatness_error);
  ReadDouble(rd, root, "", "blur_sigma_px", &s.blur_sigma_px);
  ReadDouble(rd, root, "", "image_noise", &s.image_noise);
  ReadBool(rd, root, "", "grey_images", &s.grey_images);
  ReadDouble(rd, root, "", "corner_noise_px", &s.corner_noise_px);
  ReadInt(rd, root, "", "supersample", &s.supersample);
  ReadDouble(rd, root, "", "depth_hole_fraction", &s.depth_hole_fraction);
  ReadInt(rd, root, "", "depth_border_px", &s.depth_border_px);
  ReadBool(rd, root, "", "correlated_depth", &s.correlated_depth);
  ReadInt(rd, root, "", "fast_depth_points", &s.fast_depth_points);
  ReadDouble(rd, root, "", "board_half_size", &s.board_half_size);
  ReadDouble(rd, root, "", "dot_diameter", &s.dot_diameter);
  ReadDouble(rd, root, "", "printed_circle_radius", &s.printed_circle_radius);
  ReadDouble(rd, root, "", "printed_line_width", &s.printed_line_width);
  ReadDouble(rd, root, "", "table_offset", &s.table_offset);
  ReadDouble(rd, root, "", "depth_noise_factor", &s.depth_noise_factor);
  ReadBool(rd, root, "", "depth_edge_holes", &s.depth_edge_holes);
  ReadDouble(rd, root, "", "arm_pose_noise_t", &s.arm_pose_noise_t);
  ReadDouble(rd, root, "", "arm_pose_noise_r", &s.arm_pose_noise_r);
  ReadBool(rd, root, "", "fast_quantize_depth", &s.fast_quantize_depth);
  ReadDouble(rd, root, "", "fast_depth_radius", &s.fast_depth_radius);
  ReadDouble(rd, root, "", "fast_depth_margin", &s.fast_depth_margin);
  ReadBool(rd, root, "", "fast_dot_centres", &s.fast_dot_centres);
  ReadDouble(rd, root, "", "dot_noise_px", &s.dot_noise_px);
  if (Reader::Has(root, "depth_error")) {
    const std::string p = "depth_error";
    const YAML::Node d = root["depth_error"];
    CheckKeys(rd, d, p,
              {"offset_sigma", "tilt_sigma", "wave_amplitude", "wave_length",
               "static"});
    ReadDouble(rd, d, p, "offset_sigma", &s.depth_error.offset_sigma);
    ReadDouble(rd, d, p, "tilt_sigma", &s.depth_error.tilt_sigma);
    ReadDouble(rd, d, p, "wave_amplitude", &s.depth_error.wave_amplitude);
    ReadDouble(rd, d, p, "wave_length", &s.depth_error.wave_length);
    ReadBool(rd, d, p, "static", &s.depth_error.is_static);
  }
  // depth_field: {static: true} is the same switch under the name of the
  // field (issue 16's spelling); both given must agree.
  if (Reader::Has(root, "depth_field")) {
    const std::string p = "depth_field";
    const YAML::Node d = root["depth_field"];
    CheckKeys(rd, d, p, {"static"});
    if (Reader::Has(d, "static")) {
      const bool value = rd.Bool(d["static"], Join(p, "static"));
      if (Reader::Has(root, "depth_error") &&
          Reader::Has(root["depth_error"], "static") &&
          value != s.depth_error.is_static)
        rd.Fail(d["static"], Join(p, "static"),
                "disagrees with depth_error.static; give the switch once");
      s.depth_error.is_static = value;
    }
  }
  ReadDouble(rd, root, "", "depth_scale_bias", &s.depth_scale_bias);
  if (Reader::Has(root, "depth_misregistration_px")) {
    const std::vector<double> d = rd.Doubles(root["depth_misregistration_px"],
                                             "depth_misregistration_px", 2);
    s.depth_misregistration_px = Eigen::Vector2d(d[0], d[1]);
  }
  if (Reader::Has(root, "board")) ReadBoard(rd, root["board"], &s.board);
  if (root["camera"].IsDefined()) ReadCamera(rd, root["camera"], &s);
  if (root["more_cameras"].IsDefined() && root["more_cameras"].IsNull()) {
    s.more_cameras.clear();  // more_cameras: null drops the base's
  } else if (Reader::Has(root, "more_cameras")) {
    rd.ExpectSequence(root["more_cameras"], "more_cameras");
    for (size_t i = 0; i < root["more_cameras"].size(); ++i)
      ReadExtraCamera(rd, root["more_cameras"][i],
                      yaml_io::Index("more_cameras", i), &s);
  }

  if (Reader::Has(root, "all_arms")) {
    std::vector<std::string> keys(kArmKeys.begin() + 2, kArmKeys.end());
    CheckKeys(rd, root["all_arms"], "all_arms", keys);
    for (SimArm& arm : s.arms)
      ReadArmFields(rd, root["all_arms"], "all_arms", &arm);
  }
  if (Reader::Has(root, "remove_arms")) {
    rd.ExpectSequence(root["remove_arms"], "remove_arms");
    for (size_t i = 0; i < root["remove_arms"].size(); ++i) {
      const std::string field = yaml_io::Index("remove_arms", i);
      const std::string name = rd.String(root["remove_arms"][i], field);
      const auto it =
          std::find_if(s.arms.begin(), s.arms.end(),
                       [&](const SimArm& a) { return a.name == name; });
      if (it == s.arms.end())
        rd.Fail(root["remove_arms"][i], field,
                "no arm named '" + name + "' in the base scenario");
      s.arms.erase(it);
    }
  }
  if (Reader::Has(root, "arms")) {
    rd.ExpectSequence(root["arms"], "arms");
    for (size_t i = 0; i < root["arms"].size(); ++i) {
      const std::string p = yaml_io::Index("arms", i);
      const YAML::Node a = root["arms"][i];
      CheckKeys(rd, a, p, kArmKeys);
      const std::string name = rd.String(
          rd.Required(a, p, "name", "the arm's name"), Join(p, "name"));
      auto it = std::find_if(s.arms.begin(), s.arms.end(),
                             [&](const SimArm& x) { return x.name == name; });
      if (it == s.arms.end()) {
        // A new arm needs its base pose; everything else has defaults.
        rd.Required(a, p, "T_board_arm",
                    "{xyz, quat_xyzw} for an arm that is not in the base");
        SimArm arm;
        arm.name = name;
        s.arms.push_back(arm);
        it = s.arms.end() - 1;
      }
      ReadArmFields(rd, a, p, &*it);
    }
  }
  ValidateScenario(s, source);
  return s;
}

Scenario ResolveScenario(const std::string& name_or_file) {
  const auto names = BuiltinScenarioNames();
  if (std::find(names.begin(), names.end(), name_or_file) != names.end())
    return BuiltinScenario(name_or_file);
  if (std::filesystem::exists(name_or_file)) return LoadScenario(name_or_file);
  return BuiltinScenario(name_or_file);  // throws, listing the names
}

void ValidateScenario(const Scenario& s, const std::string& source) {
  auto fail = [&](const std::string& field, const std::string& msg) {
    throw InputError(source, field, msg);
  };
  auto non_negative = [&](double v, const std::string& field) {
    if (!(v >= 0) || !std::isfinite(v))
      fail(field, "expected a finite value >= 0");
  };
  auto positive = [&](double v, const std::string& field) {
    if (!(v > 0) || !std::isfinite(v)) fail(field, "expected a value > 0");
  };
  const Board& b = s.board;
  positive(b.marker.size, "board.marker.size");
  sim::MarkerCells(b.marker, source);  // dictionary and id
  if (b.dots.size() < 3) fail("board.dots", "expected at least 3 dots");
  std::set<int> ids;
  double max_radius = 0;
  for (const Dot& d : b.dots) {
    if (!ids.insert(d.id).second)
      fail("board.dots", "dot id " + std::to_string(d.id) + " is repeated");
    if (!d.xyz.allFinite())
      fail("board.dots", "dot coordinates must be finite");
    max_radius = std::max(max_radius, d.xyz.head<2>().cwiseAbs().maxCoeff());
  }
  if (s.board_half_size <= std::max(max_radius, 0.5 * b.marker.size))
    fail("board_half_size",
         "the board square must contain the marker and every dot");
  non_negative(b.tolerance.in_plane, "board.tolerance.in_plane");
  non_negative(b.tolerance.flatness, "board.tolerance.flatness");
  non_negative(s.board_in_plane_error, "board_in_plane_error");
  non_negative(s.board_flatness_error, "board_flatness_error");
  positive(s.dot_diameter, "dot_diameter");
  non_negative(s.printed_circle_radius, "printed_circle_radius");
  positive(s.printed_line_width, "printed_line_width");
  non_negative(s.table_offset, "table_offset");

  std::set<std::string> names;
  for (size_t i = 0; i < s.arms.size(); ++i) {
    const SimArm& a = s.arms[i];
    const std::string p = "arms[" + std::to_string(i) + "]";
    if (a.name.empty()) fail(p + ".name", "an arm needs a name");
    if (!names.insert(a.name).second)
      fail(p + ".name", "arm name '" + a.name + "' is repeated");
    positive(a.touch_sigma, p + ".touch_sigma");
    non_negative(a.touch_noise, p + ".touch_noise");
    non_negative(a.sample_jitter, p + ".sample_jitter");
    non_negative(a.outlier_size, p + ".outlier_size");
    if (!std::isfinite(a.scale_error) || std::abs(a.scale_error) >= 0.5)
      fail(p + ".scale_error", "expected a relative error |e| < 0.5");
    if (a.samples_per_touch < 1 || a.samples_per_touch > 100)
      fail(p + ".samples_per_touch", "expected 1..100");
    size_t touched = b.dots.size();
    if (!a.touched_dots.empty()) {
      touched = a.touched_dots.size();
      std::set<int> seen;
      for (int id : a.touched_dots) {
        if (!ids.count(id))
          fail(p + ".touched_dots",
               "dot id " + std::to_string(id) + " is not on the board");
        if (!seen.insert(id).second)
          fail(p + ".touched_dots",
               "dot id " + std::to_string(id) + " is listed twice");
      }
    }
    if (a.outliers < 0 || static_cast<size_t>(a.outliers) > touched)
      fail(p + ".outliers", "expected 0.." + std::to_string(touched) +
                                " (the number of touched dots)");
  }
  if (!s.has_camera) {
    if (!s.more_cameras.empty())
      fail("more_cameras", "extra cameras need the first camera (camera)");
    return;
  }
  auto intrinsics = [&](const ColorIntrinsics& K, const std::string& p) {
    if (K.width < 16 || K.height < 16 || K.width > 8192 || K.height > 8192)
      fail(p, "expected an image size of 16..8192 pixels");
    positive(K.fx, p + ".fx");
    positive(K.fy, p + ".fy");
    // The same plausibility bounds as a session's (src/io/session.cc).
    if (K.fx > 1e5 || K.fy > 1e5)
      fail(p + (K.fx > 1e5 ? ".fx" : ".fy"),
           "not a plausible focal length (at most 1e5 pixels)");
    if (!(K.cx > 0 && K.cx < K.width && K.cy > 0 && K.cy < K.height))
      fail(p, "the principal point (cx, cy) must lie inside the image");
    for (size_t i = 0; i < K.distortion.size(); ++i) {
      const double k = K.distortion[i];
      const std::string field = p + ".distortion[" + std::to_string(i) + "]";
      if (!std::isfinite(k)) fail(field, "must be finite");
      if (std::abs(k) > 100)
        fail(field,
             "not a plausible distortion coefficient (|value| at most 100)");
    }
  };
  auto depth_model = [&](const Camera& c, const std::string& p) {
    positive(c.depth.scale, p + ".depth.scale");
    positive(c.depth.subpixel, p + ".depth.subpixel");
    positive(c.depth.baseline, p + ".depth.baseline");
    positive(c.corner_sigma_px, p + ".corner_sigma_px");
  };
  const ColorIntrinsics& K = s.camera.color;
  intrinsics(K, "camera.color");
  depth_model(s.camera, "camera");
  if (!s.camera.IsFixed() && !names.count(s.camera.mount))
    fail("camera.mount",
         "'" + s.camera.mount + "' is neither 'fixed' nor the name of an arm");
  if (s.camera.depth_source == DepthSource::kStereo && !s.camera.right)
    fail("camera.depth.source", "is stereo but the camera has no right eye");
  if (s.num_views < 1 || s.num_views > 200)
    fail("num_views", "expected 1..200 views");
  if (s.supersample < 1 || s.supersample > 16)
    fail("supersample", "expected 1..16");
  positive(s.camera_distance, "camera_distance");
  non_negative(s.view_spread_deg, "view_spread_deg");
  non_negative(s.blur_sigma_px, "blur_sigma_px");
  non_negative(s.image_noise, "image_noise");
  non_negative(s.corner_noise_px, "corner_noise_px");
  non_negative(s.dot_noise_px, "dot_noise_px");
  if (!(s.depth_hole_fraction >= 0 && s.depth_hole_fraction <= 0.5))
    fail("depth_hole_fraction", "expected 0..0.5");
  if (s.depth_border_px < 0 || s.depth_border_px >= K.width)
    fail("depth_border_px", "expected 0..image width");
  non_negative(s.depth_noise_factor, "depth_noise_factor");
  non_negative(s.depth_error.offset_sigma, "depth_error.offset_sigma");
  non_negative(s.depth_error.tilt_sigma, "depth_error.tilt_sigma");
  non_negative(s.depth_error.wave_amplitude, "depth_error.wave_amplitude");
  positive(s.depth_error.wave_length, "depth_error.wave_length");
  // Refused: no depth camera reads half as long or short, and a shift of
  // tens of pixels is a different camera, not a misregistration.
  if (!std::isfinite(s.depth_scale_bias) || std::abs(s.depth_scale_bias) >= 0.5)
    fail("depth_scale_bias",
         "expected a relative depth scale error |b| < 0.5 (a fraction: 0.015 "
         "= 1.5 %)");
  if (!s.depth_misregistration_px.allFinite() ||
      s.depth_misregistration_px.cwiseAbs().maxCoeff() > 50)
    fail("depth_misregistration_px",
         "expected a finite shift [du, dv] of at most 50 px per axis");
  non_negative(s.arm_pose_noise_t, "arm_pose_noise_t");
  non_negative(s.arm_pose_noise_r, "arm_pose_noise_r");
  if (s.fast_depth_points < 3 || s.fast_depth_points > 10000000)
    fail("fast_depth_points", "expected 3..1e7");
  positive(s.fast_depth_radius, "fast_depth_radius");
  non_negative(s.fast_depth_margin, "fast_depth_margin");
  if (s.fast_depth_radius <=
      0.5 * std::sqrt(2.0) * b.marker.size + s.fast_depth_margin)
    fail("fast_depth_radius",
         "must reach beyond the marker's corners plus fast_depth_margin");

  // Extra cameras: names that are folder names and clash with no frame.
  std::vector<Eigen::Vector3d> dots;
  for (const Dot& d : b.dots) dots.push_back(d.xyz);
  std::set<std::string> camera_names = {s.camera.name};
  for (size_t k = 0; k < s.more_cameras.size(); ++k) {
    const SimExtraCamera& x = s.more_cameras[k];
    const Camera& c = x.camera;
    const std::string p = "more_cameras[" + std::to_string(k) + "]";
    const bool plain = !c.name.empty() && c.name[0] != '.' &&
                       std::all_of(c.name.begin(), c.name.end(), [](char ch) {
                         return std::isalnum(static_cast<unsigned char>(ch)) ||
                                ch == '_' || ch == '-' || ch == '.';
                       });
    if (!plain)
      fail(p + ".name",
           "expected a name of letters, digits, '_', '-' and '.' (it names "
           "the camera's image folder and frame)");
    for (const char* reserved :
         {"board", "camera", "camera_right", "color", "depth", "right"})
      if (c.name == reserved)
        fail(p + ".name", "'" + c.name +
                              "' is reserved (a frame or image folder of the "
                              "first camera)");
    if (names.count(c.name))
      fail(p + ".name", "'" + c.name + "' is also the name of an arm");
    if (!camera_names.insert(c.name).second)
      fail(p + ".name", "camera name '" + c.name + "' is repeated");
    if (!c.IsFixed())
      fail(p + ".mount",
           "'" + c.mount + "': extra cameras are fixed (mount: fixed)");
    intrinsics(c.color, p + ".color");
    depth_model(c, p);
    if (c.depth_source == DepthSource::kStereo && !c.right)
      fail(p + ".depth.source", "is stereo but the camera has no right eye");
    if (!x.T_board_camera.t.allFinite() ||
        !x.T_board_camera.q.coeffs().allFinite())
      fail(p + ".pose", "must be finite");
    if (x.supersample < 1 || x.supersample > 16)
      fail(p + ".supersample", "expected 1..16");
    non_negative(x.blur_sigma_px, p + ".blur_sigma_px");
    non_negative(x.image_noise, p + ".image_noise");
    if (!(x.depth_hole_fraction >= 0 && x.depth_hole_fraction <= 0.5))
      fail(p + ".depth_hole_fraction", "expected 0..0.5");
    if (x.depth_border_px < 0 || x.depth_border_px >= c.color.width)
      fail(p + ".depth_border_px", "expected 0..image width");
    const Rigid3 T_camera_board = x.T_board_camera.inverse();
    if (!sim::BoardVisibleIn(b.marker.size, x.depth_border_px, c.color,
                             T_camera_board, dots))
      fail(p + ".pose",
           "the camera does not see the whole board (marker and dots)");
    if (c.right) {
      intrinsics(c.right->color, p + ".right.color");
      const double baseline = c.right->Baseline();
      if (!(baseline > 1e-4) || baseline > 1.0)
        fail(p + ".right.T_left_right",
             "a stereo pair's baseline is 0.1 mm to 1 m");
      if (!sim::BoardVisibleIn(b.marker.size, x.depth_border_px, c.right->color,
                               c.right->T_left_right.inverse() * T_camera_board,
                               dots))
        fail(p + ".right",
             "the right eye does not see the whole board (marker and dots)");
    }
  }
}

std::vector<std::string> ScenarioWarnings(const Scenario& s,
                                          const std::string& source) {
  std::vector<std::string> out;
  auto number = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  // Metres: above `most` (or below `least`) suggests millimetres.
  auto metres = [&](double v, const std::string& field, double least,
                    double most, const std::string& what) {
    if (!std::isfinite(v)) return;
    if (v > most) {
      out.push_back(source + ": " + field + ": " + number(v) + " m is " +
                    "implausible for " + what + " (more than " +
                    number(most * 1e3) +
                    " mm); scenario lengths are in metres: was it meant in "
                    "mm (" +
                    number(v) + " mm = " + number(v * 1e-3) + " m)?");
    } else if (v > 0 && v < least) {
      out.push_back(source + ": " + field + ": " + number(v) + " m is " +
                    "implausible for " + what + " (less than " + number(least) +
                    " m); scenario lengths are in metres");
    }
  };
  auto pixels = [&](double v, const std::string& field, double most) {
    if (std::isfinite(v) && v > most) {
      out.push_back(source + ": " + field + ": " + number(v) + " px is " +
                    "implausible (more than " + number(most) +
                    " px); it is in pixels: was it meant as a fraction of a "
                    "pixel?");
    }
  };
  auto radians = [&](double v, const std::string& field, double most) {
    if (std::isfinite(v) && v > most) {
      out.push_back(source + ": " + field + ": " + number(v) + " rad (" +
                    number(v / kDeg) + " deg) is implausible (more than " +
                    number(most / kDeg) +
                    " deg); it is in radians: was it meant in degrees (" +
                    number(v) + " deg = " + number(v * kDeg) + " rad)?");
    }
  };
  for (size_t i = 0; i < s.arms.size(); ++i) {
    const SimArm& a = s.arms[i];
    const std::string p = "arms[" + std::to_string(i) + "].";
    const std::string arm = " (arm " + a.name + ")";
    metres(a.touch_noise, p + "touch_noise" + arm, 0, 0.010, "touch noise");
    metres(a.touch_sigma, p + "touch_sigma" + arm, 0, 0.010, "a touch sigma");
    metres(a.sample_jitter, p + "sample_jitter" + arm, 0, 0.010,
           "the jitter of repeated readings");
    if (a.outliers > 0) {
      metres(a.outlier_size, p + "outlier_size" + arm, 0, 0.200, "a mis-touch");
    }
    metres(a.T_board_arm.t.norm(), p + "T_board_arm.xyz" + arm, 0.05, 5.0,
           "an arm base's distance from the board");
  }
  const Board& b = s.board;
  metres(b.marker.size, "board.marker.size", 0.005, 0.5, "a marker");
  metres(s.dot_diameter, "dot_diameter", 0, 0.050, "a dot");
  metres(s.board_half_size, "board_half_size", 0.01, 1.0, "a board");
  metres(s.board_in_plane_error, "board_in_plane_error", 0, 0.005,
         "a printing error");
  metres(s.board_flatness_error, "board_flatness_error", 0, 0.005,
         "a flatness error");
  if (!s.has_camera) return out;
  metres(s.camera_distance, "camera_distance", 0.05, 5.0,
         "the camera's distance from the board");
  pixels(s.camera.corner_sigma_px, "camera.corner_sigma_px", 5);
  pixels(s.corner_noise_px, "corner_noise_px", 5);
  pixels(s.dot_noise_px, "dot_noise_px", 5);
  pixels(s.blur_sigma_px, "blur_sigma_px", 10);
  pixels(s.camera.depth.subpixel, "camera.depth.subpixel", 1);
  metres(s.camera.depth.scale, "camera.depth.scale", 0, 0.01, "a depth unit");
  metres(s.camera.depth.baseline, "camera.depth.baseline", 0.005, 1.0,
         "a stereo baseline");
  metres(s.arm_pose_noise_t, "arm_pose_noise_t", 0, 0.010,
         "an arm pose's translation noise");
  radians(s.arm_pose_noise_r, "arm_pose_noise_r", 5 * kDeg);
  if (std::isfinite(s.depth_scale_bias) &&
      std::abs(s.depth_scale_bias) > 0.10) {
    out.push_back(source + ": depth_scale_bias: " + number(s.depth_scale_bias) +
                  " is implausible (more than 10 % = 0.10; a D435 reads within "
                  "about 2 %); it is a fraction: was it meant in percent (" +
                  number(s.depth_scale_bias) +
                  " % = " + number(s.depth_scale_bias / 100) + ")?");
  }
  if (s.depth_misregistration_px.allFinite()) {
    const double shift = s.depth_misregistration_px.norm();
    if (shift > 10) {
      out.push_back(source + ": depth_misregistration_px: a shift of " +
                    number(shift) +
                    " px is implausible (more than 10 px; typical depth-to-"
                    "colour misregistration is 0.3..2 px); it is in pixels");
    }
  }
  for (size_t k = 0; k < s.more_cameras.size(); ++k) {
    const SimExtraCamera& x = s.more_cameras[k];
    const std::string p = "more_cameras[" + std::to_string(k) + "].";
    metres(x.T_board_camera.t.norm(), p + "pose", 0.05, 5.0,
           "the camera's distance from the board");
    pixels(x.camera.corner_sigma_px, p + "corner_sigma_px", 5);
    pixels(x.blur_sigma_px, p + "blur_sigma_px", 10);
    pixels(x.camera.depth.subpixel, p + "depth.subpixel", 1);
    metres(x.camera.depth.scale, p + "depth.scale", 0, 0.01, "a depth unit");
    metres(x.camera.depth.baseline, p + "depth.baseline", 0.005, 1.0,
           "a stereo baseline");
  }
  if (std::isfinite(s.view_spread_deg) && s.view_spread_deg > 90) {
    out.push_back(source + ": view_spread_deg: " + number(s.view_spread_deg) +
                  " deg is implausible (more than 90 deg); it is in "
                  "degrees: was it meant in radians?");
  }
  return out;
}

}  // namespace touchcal
