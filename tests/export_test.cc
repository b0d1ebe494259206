// Exports: hand-checked numbers (90 deg about z as rpy, quaternion and
// 4x4), the dVRK camera flip applied exactly once, round trips of every
// format (written, parsed back, equal to 1e-9), rpy near the gimbal lock,
// parser errors, and the export-calibration tool's exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/exports.h"
#include "touchcal/geometry.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
// Round trips: numbers are written with round-trip-exact digits; what is
// left is the quaternion <-> matrix <-> rpy arithmetic, ~1e-15.
constexpr double kRoundTrip = 1e-9;

Eigen::Matrix3d Rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

double MaxDiff(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

Rigid3 RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return Rigid3(q, Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.2);
}

TransformEstimate Estimate(const std::string& parent, const std::string& child,
                           const Rigid3& T) {
  TransformEstimate e;
  e.parent = parent;
  e.child = child;
  e.T_parent_child = T;
  return e;
}

// ----- rpy
// --------------------------------------------------------------------

TEST(RpyTest, NinetyDegreesAboutZByHand) {
  const Eigen::Matrix3d R = Rz(kPi / 2);
  const Eigen::Vector3d rpy = RotationToRpy(R);
  EXPECT_NEAR(rpy.x(), 0.0, 1e-15);
  EXPECT_NEAR(rpy.y(), 0.0, 1e-15);
  EXPECT_NEAR(rpy.z(), kPi / 2, 1e-15);
  Eigen::Matrix3d expected;
  expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((RpyToRotation(rpy) - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(RpyTest, FixedAxisOrderByHand) {
  // R = Rz(yaw) Ry(pitch) Rx(roll), written out entry by entry.
  const double r = 0.3, p = -0.7, y = 2.1;
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p),
               sp = std::sin(p), cy = std::cos(y), sy = std::sin(y);
  Eigen::Matrix3d expected;
  expected << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,          //
      -sp, cp * sr, cp * cr;
  EXPECT_LT((RpyToRotation({r, p, y}) - expected).cwiseAbs().maxCoeff(), 1e-15);
  const Eigen::Vector3d back = RotationToRpy(expected);
  EXPECT_NEAR(back.x(), r, 1e-14);
  EXPECT_NEAR(back.y(), p, 1e-14);
  EXPECT_NEAR(back.z(), y, 1e-14);
}

TEST(RpyTest, RoundTripIncludingGimbalLock) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::vector<Eigen::Matrix3d> rotations;
  for (int i = 0; i < 200; ++i) {
    rotations.push_back(RandomPose(rng).rotation());
  }
  // Pitch at and next to +-pi/2: roll and yaw are (nearly) degenerate there.
  for (const double eps : {0.0, 1e-15, 1e-12, 1e-9, 1e-6}) {
    for (const double sign : {1.0, -1.0}) {
      const double pitch = sign * (kPi / 2 - eps);
      rotations.push_back(RpyToRotation({angle(rng), pitch, angle(rng)}));
      rotations.push_back(RpyToRotation({0.0, pitch, 0.0}));
    }
  }
  for (const Eigen::Matrix3d& R : rotations) {
    const Eigen::Vector3d rpy = RotationToRpy(R);
    EXPECT_LE(std::abs(rpy.y()), kPi / 2 + 1e-15);
    // Reproduces R to rounding error everywhere (1e-13: a few ulps of the
    // trigonometry, far below the 1e-9 round-trip budget).
    EXPECT_LT((RpyToRotation(rpy) - R).cwiseAbs().maxCoeff(), 1e-13)
        << "rpy " << rpy.transpose();
  }
}

// ----- dVRK -----------------------------------------------------------------

TEST(DvrkTest, FlipIsDiagMinusOneMinusOneOne) {
  Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
  expected(0, 0) = -1;
  expected(1, 1) = -1;
  EXPECT_LT(MaxDiff(DvrkCameraFlip().matrix(), expected), 1e-15);
  // Its own inverse: applying it twice gives back the input.
  std::mt19937 rng(3);
  const Rigid3 T = RandomPose(rng);
  const Rigid3 twice =
      ApplyDvrkCameraFlip(ApplyDvrkCameraFlip(T, true, false), true, false);
  EXPECT_LT(MaxDiff(twice.matrix(), T.matrix()), 1e-15);
}

TEST(DvrkTest, CameraParentIsFlippedOnceByHand) {
  // T_camera_PSM1: 90 deg about the optical axis, t = (0.1, 0.2, 0.3).
  Calibration cal;
  cal.transforms.push_back(Estimate(
      "camera", "PSM1", Rigid3(Rz(kPi / 2), Eigen::Vector3d(0.1, 0.2, 0.3))));
  ExportOptions options;
  options.format = "dvrk-json";
  const std::string json = ExportCalibration(cal, options);
  EXPECT_NE(json.find("\"base-frame\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"reference-frame\": \"camera\""), std::string::npos)
      << json;
  const DvrkBaseFrame parsed = DvrkBaseFrameFromJson(json);
  EXPECT_EQ(parsed.reference_frame, "camera");
  // diag(-1, -1, 1) * [Rz(90) t]: rows 0 and 1 negated, once.
  Eigen::Matrix4d expected;
  expected << 0, 1, 0, -0.1,  //
      -1, 0, 0, -0.2,         //
      0, 0, 1, 0.3,           //
      0, 0, 0, 1;
  EXPECT_LT(MaxDiff(parsed.transform, expected), 1e-15) << json;
}

TEST(DvrkTest, CameraChildIsFlippedOnTheRight) {
  std::mt19937 rng(11);
  const Rigid3 T_ECMtip_camera = RandomPose(rng);
  Calibration cal;
  cal.transforms.push_back(Estimate("ECM_tip", "camera", T_ECMtip_camera));
  ExportOptions options;
  options.format = "dvrk-json";
  const DvrkBaseFrame parsed =
      DvrkBaseFrameFromJson(ExportCalibration(cal, options));
  const Eigen::Matrix4d expected =
      T_ECMtip_camera.matrix() * DvrkCameraFlip().matrix();
  EXPECT_LT(MaxDiff(parsed.transform, expected), 1e-12);
  // Columns 0 and 1 of the rotation negated, translation unchanged.
  EXPECT_LT((parsed.transform.col(3) - T_ECMtip_camera.matrix().col(3))
                .cwiseAbs()
                .maxCoeff(),
            1e-15);
}

TEST(DvrkTest, ChainThroughTheCameraIsNotFlipped) {
  // PSM2 -> PSM1 through the camera: the camera is only an intermediate
  // frame, so the export is exactly T_PSM2_PSM1.
  std::mt19937 rng(5);
  const Rigid3 T_camera_PSM1 = RandomPose(rng);
  const Rigid3 T_camera_PSM2 = RandomPose(rng);
  Calibration cal;
  cal.transforms.push_back(Estimate("camera", "PSM1", T_camera_PSM1));
  cal.transforms.push_back(Estimate("camera", "PSM2", T_camera_PSM2));
  ExportOptions options;
  options.format = "dvrk-json";
  options.parent = "PSM2";
  options.child = "PSM1";
  const DvrkBaseFrame parsed =
      DvrkBaseFrameFromJson(ExportCalibration(cal, options));
  EXPECT_EQ(parsed.reference_frame, "PSM2");
  const Eigen::Matrix4d expected =
      (T_camera_PSM2.inverse() * T_camera_PSM1).matrix();
  EXPECT_LT(MaxDiff(parsed.transform, expected), 1e-12);
}

TEST(DvrkTest, FixedCameraFromBoardChain) {
  // The usual result of a fixed-camera session: board -> camera and
  // board -> PSM1; the dVRK base frame of PSM1 in the camera.
  std::mt19937 rng(13);
  const Rigid3 T_board_camera = RandomPose(rng);
  const Rigid3 T_board_PSM1 = RandomPose(rng);
  Calibration cal;
  cal.transforms.push_back(Estimate("board", "camera", T_board_camera));
  cal.transforms.push_back(Estimate("board", "PSM1", T_board_PSM1));
  ExportOptions options;
  options.format = "dvrk-json";
  options.parent = "camera";
  options.child = "PSM1";
  options.parent_name = "jhu_daVinci_left";
  const std::string json = ExportCalibration(cal, options);
  const DvrkBaseFrame parsed = DvrkBaseFrameFromJson(json);
  EXPECT_EQ(parsed.reference_frame, "jhu_daVinci_left");
  const Rigid3 T_camera_PSM1 = T_board_camera.inverse() * T_board_PSM1;
  const Eigen::Matrix4d expected =
      DvrkCameraFlip().matrix() * T_camera_PSM1.matrix();
  EXPECT_LT(MaxDiff(parsed.transform, expected), 1e-12);
  // Undoing the flip gives the calibration's transform back (round trip).
  const Rigid3 back =
      ApplyDvrkCameraFlip(Rigid3::FromMatrix(parsed.transform), true, false);
  EXPECT_LT(MaxDiff(back.matrix(), T_camera_PSM1.matrix()), kRoundTrip);
}

TEST(DvrkTest, RoundTripBothKeySpellings) {
  std::mt19937 rng(17);
  for (int i = 0; i < 20; ++i) {
    DvrkBaseFrame frame;
    frame.reference_frame = i % 2 ? "ECM" : "camera \"left\"";
    frame.transform = RandomPose(rng).matrix();
    for (const DvrkKeys keys : {DvrkKeys::kConsole, DvrkKeys::kSystem}) {
      const std::string json = DvrkBaseFrameToJson(frame, keys);
      const bool console = keys == DvrkKeys::kConsole;
      EXPECT_NE(json.find(console ? "\"base-frame\"" : "\"base_frame\""),
                std::string::npos);
      EXPECT_NE(
          json.find(console ? "\"reference-frame\"" : "\"reference_frame\""),
          std::string::npos);
      const DvrkBaseFrame back = DvrkBaseFrameFromJson(json);
      EXPECT_EQ(back.reference_frame, frame.reference_frame);
      // Numbers are written round-trip exact: equal bit for bit.
      EXPECT_EQ(MaxDiff(back.transform, frame.transform), 0.0) << json;
    }
  }
}

TEST(DvrkTest, ParsesPastedMemberWithComments) {
  const std::string text =
      "// copied from PSM1-registration-dVRK.json\n"
      "\"base-frame\": {\"reference-frame\": \"camera\", /* ISI */\n"
      "  \"transform\": [[-1.0, 0.0, 0.0, 0.18], [0.0, -1.0, 0.0, 0.4],\n"
      "                [0.0, 0.0, 1.0, 0.475], [0.0, 0.0, 0.0, 1.0]]}\n";
  const DvrkBaseFrame f = DvrkBaseFrameFromJson(text);
  EXPECT_EQ(f.reference_frame, "camera");
  EXPECT_DOUBLE_EQ(f.transform(0, 3), 0.18);
  EXPECT_DOUBLE_EQ(f.transform(1, 1), -1.0);
  EXPECT_DOUBLE_EQ(f.transform(2, 3), 0.475);
}

void ExpectDvrkError(const std::string& text, const std::string& words) {
  try {
    DvrkBaseFrameFromJson(text, "bad.json");
    ADD_FAILURE() << "no error for " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.json");
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(DvrkTest, ParserErrors) {
  const std::string rows = "[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]}}";
  ExpectDvrkError("{\"arms\": []}", "base-frame");
  ExpectDvrkError(
      "{\"base-frame\": {\"transform\": [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, "
      "0.0, 0.0], " +
          rows,
      "reference-frame");
  ExpectDvrkError(
      "{\"base-frame\": {\"reference-frame\": \"c\", \"transform\": [[1.0, "
      "0.0, 0.0], [0.0, 1.0, 0.0, 0.0], " +
          rows,
      "transform[0]");
  ExpectDvrkError(
      "{\"base-frame\": {\"reference-frame\": \"c\", \"transform\": [[1.1, "
      "0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], " +
          rows,
      "not a rotation");
  ExpectDvrkError(
      "{\"base-frame\": {\"reference-frame\": \"c\", \"transform\": [[1.0, "
      "0.0, 0.0, 180.0], [0.0, 1.0, 0.0, 0.0], " +
          rows,
      "millimetres");
  ExpectDvrkError(
      "{\"base-frame\": {\"component\": \"ECM\", \"interface\": \"Arm\"}}",
      "moving base frame");
  ExpectDvrkError("{\"base-frame\": {", "JSON");
}

// ----- ROS
// --------------------------------------------------------------------

TEST(RosTest, Ros1ArgsOrderByHand) {
  NamedTransform t;
  t.parent = "PSM1";
  t.child = "camera_color_optical_frame";
  t.T_parent_child = Rigid3(Rz(kPi / 2), Eigen::Vector3d(0.1, -0.2, 0.3));
  const std::string launch =
      RosStaticTransformLaunch(t, RosVersion::kRos1, "cam");
  // x y z qx qy qz qw frame_id child_frame_id, publishing T_parent_child.
  const std::string s = std::to_string(std::sqrt(0.5));
  EXPECT_NE(launch.find("type=\"static_transform_publisher\""),
            std::string::npos);
  EXPECT_NE(launch.find("name=\"cam\""), std::string::npos);
  const size_t a = launch.find("args=\"");
  ASSERT_NE(a, std::string::npos);
  std::istringstream args(
      launch.substr(a + 6, launch.find('"', a + 6) - a - 6));
  std::vector<std::string> tok;
  std::string w;
  while (args >> w) tok.push_back(w);
  ASSERT_EQ(tok.size(), 9u) << launch;
  EXPECT_DOUBLE_EQ(std::stod(tok[0]), 0.1);
  EXPECT_DOUBLE_EQ(std::stod(tok[1]), -0.2);
  EXPECT_DOUBLE_EQ(std::stod(tok[2]), 0.3);
  EXPECT_NEAR(std::stod(tok[3]), 0.0, 1e-16);
  EXPECT_NEAR(std::stod(tok[4]), 0.0, 1e-16);
  EXPECT_NEAR(std::stod(tok[5]), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(std::stod(tok[6]), std::sqrt(0.5), 1e-15);
  EXPECT_EQ(tok[7], "PSM1");
  EXPECT_EQ(tok[8], "camera_color_optical_frame");
}

TEST(RosTest, RoundTripRos1AndRos2) {
  std::mt19937 rng(19);
  for (int i = 0; i < 20; ++i) {
    NamedTransform t;
    t.parent = "board";
    t.child = "PSM" + std::to_string(i);
    t.T_parent_child = RandomPose(rng);
    for (const RosVersion v : {RosVersion::kRos1, RosVersion::kRos2}) {
      const std::string launch = RosStaticTransformLaunch(t, v);
      EXPECT_NE(launch.find(v == RosVersion::kRos1 ? "type=" : "exec="),
                std::string::npos);
      const NamedTransform back = ParseRosStaticTransformLaunch(launch);
      EXPECT_EQ(back.parent, t.parent);
      EXPECT_EQ(back.child, t.child);
      EXPECT_LT(
          MaxDiff(back.T_parent_child.matrix(), t.T_parent_child.matrix()),
          kRoundTrip)
          << launch;
    }
  }
}

TEST(RosTest, ParsesOtherArgumentForms) {
  // tf's form with a period, and yaw pitch roll (ROS 1 order).
  const NamedTransform a = ParseRosStaticTransformLaunch(
      "<launch><node pkg=\"tf\" type=\"static_transform_publisher\" "
      "name=\"n\" args=\"1 0 0 0 0 0 1 link1_parent link1 100\"/></launch>");
  EXPECT_EQ(a.parent, "link1_parent");
  EXPECT_EQ(a.child, "link1");
  EXPECT_DOUBLE_EQ(a.T_parent_child.t.x(), 1.0);
  const NamedTransform b = ParseRosStaticTransformLaunch(
      "<node pkg='tf2_ros' type='static_transform_publisher' "
      "args='0 0 0 1.5707963267948966 0 0 a b'/>");
  EXPECT_LT((b.T_parent_child.rotation() - Rz(kPi / 2)).cwiseAbs().maxCoeff(),
            1e-15);
  const NamedTransform c = ParseRosStaticTransformLaunch(
      "<node pkg=\"tf2_ros\" exec=\"static_transform_publisher\" args=\"--x "
      "0.5 --yaw 1.5707963267948966 --frame-id a --child-frame-id b\"/>");
  EXPECT_DOUBLE_EQ(c.T_parent_child.t.x(), 0.5);
  EXPECT_LT((c.T_parent_child.rotation() - Rz(kPi / 2)).cwiseAbs().maxCoeff(),
            1e-15);
  EXPECT_THROW(ParseRosStaticTransformLaunch("<launch/>"), InputError);
  EXPECT_THROW(
      ParseRosStaticTransformLaunch(
          "<node type=\"static_transform_publisher\" args=\"0 0 0 0 0 0 2 a "
          "b\"/>"),
      InputError);  // non-unit quaternion
}

// ----- URDF
// -------------------------------------------------------------------

TEST(UrdfTest, NinetyDegreesAboutZByHand) {
  NamedTransform t;
  t.parent = "world";
  t.child = "PSM1_base";
  t.T_parent_child = Rigid3(Rz(kPi / 2), Eigen::Vector3d(0.25, 0.0, -0.5));
  const std::string urdf = UrdfFixedJoint(t);
  EXPECT_NE(urdf.find("type=\"fixed\""), std::string::npos);
  EXPECT_NE(urdf.find("<parent link=\"world\"/>"), std::string::npos);
  EXPECT_NE(urdf.find("<child link=\"PSM1_base\"/>"), std::string::npos);
  EXPECT_NE(urdf.find("xyz=\"0.25 0.0 -0.5\""), std::string::npos) << urdf;
  // rpy = (0, 0, pi/2), to the last few ulps (the transform stores a
  // quaternion, so pi/2 comes back through atan2 of its matrix).
  const size_t a = urdf.find("rpy=\"");
  ASSERT_NE(a, std::string::npos);
  std::istringstream rpy(urdf.substr(a + 5, urdf.find('"', a + 5) - a - 5));
  double r = 1, p = 1, y = 0;
  rpy >> r >> p >> y;
  EXPECT_NEAR(r, 0.0, 1e-15);
  EXPECT_NEAR(p, 0.0, 1e-15);
  EXPECT_NEAR(y, kPi / 2, 1e-15) << urdf;
}

TEST(UrdfTest, RoundTripIncludingGimbalLock) {
  std::mt19937 rng(23);
  std::vector<Rigid3> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(RandomPose(rng));
  for (const double pitch : {kPi / 2, -kPi / 2, kPi / 2 - 1e-10}) {
    poses.push_back(
        Rigid3(RpyToRotation({0.4, pitch, -1.1}), Eigen::Vector3d(1, 2, 3)));
  }
  for (const Rigid3& T : poses) {
    NamedTransform t{"a", "b", T};
    const NamedTransform back = ParseUrdfFixedJoint(UrdfFixedJoint(t));
    EXPECT_EQ(back.parent, "a");
    EXPECT_EQ(back.child, "b");
    EXPECT_LT(MaxDiff(back.T_parent_child.matrix(), T.matrix()), kRoundTrip);
  }
  // Defaults: no origin is the identity.
  const NamedTransform id = ParseUrdfFixedJoint(
      "<robot><joint name=\"j\" type=\"fixed\"><parent link=\"p\"/><child "
      "link=\"c\"/></joint></robot>");
  EXPECT_LT(MaxDiff(id.T_parent_child.matrix(), Eigen::Matrix4d::Identity()),
            1e-15);
  EXPECT_THROW(ParseUrdfFixedJoint("<joint name=\"j\"><child link=\"c\"/>"
                                   "</joint>"),
               InputError);
}

TEST(ExportTest, RosAndUrdfAreNeverFlipped) {
  std::mt19937 rng(29);
  const Rigid3 T_camera_PSM1 = RandomPose(rng);
  Calibration cal;
  cal.transforms.push_back(Estimate("camera", "PSM1", T_camera_PSM1));
  ExportOptions options;
  for (const std::string format : {"ros-launch", "ros2-launch", "urdf"}) {
    options.format = format;
    const std::string text = ExportCalibration(cal, options);
    const NamedTransform back = format == "urdf"
                                    ? ParseUrdfFixedJoint(text)
                                    : ParseRosStaticTransformLaunch(text);
    EXPECT_EQ(back.parent, "camera");
    EXPECT_LT(MaxDiff(back.T_parent_child.matrix(), T_camera_PSM1.matrix()),
              kRoundTrip)
        << format;
  }
}

TEST(ExportTest, FrameErrors) {
  Calibration cal;
  cal.transforms.push_back(Estimate("board", "camera", Rigid3()));
  cal.transforms.push_back(Estimate("board", "PSM1", Rigid3()));
  cal.transforms.push_back(Estimate("ECM", "ECM_tip", Rigid3()));
  ExportOptions options;
  options.format = "urdf";
  EXPECT_THROW(ExportCalibration(cal, options, "c.yaml"), InputError);
  options.parent = "camera";
  options.child = "PSM3";
  try {
    ExportCalibration(cal, options, "c.yaml");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("PSM3"), std::string::npos);
  }
  options.child = "ECM_tip";  // a separate component: no chain
  EXPECT_THROW(ExportCalibration(cal, options, "c.yaml"), InputError);
  options.child = "PSM1";
  options.format = "yaml";
  EXPECT_THROW(ExportCalibration(cal, options, "c.yaml"), InputError);
  options.format = "urdf";
  options.child_name = "bad name";
  EXPECT_THROW(ExportCalibration(cal, options, "c.yaml"), InputError);
}

// ----- the tool
// ---------------------------------------------------------------

int RunTool(const std::string& command) {
  const int status = std::system((command + " 2>/dev/null >/dev/null").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadAll(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Issue 25, U8: the dVRK camera flip changes numbers, so the tool says so
// (one line on stderr), and only when it is applied.
TEST(ExportToolTest, SaysWhenItAppliesTheCameraFlip) {
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/export-calibration";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not built";
  TempDir dir;
  std::mt19937 rng(32);
  Calibration cal;
  cal.method = "refined";
  cal.transforms.push_back(Estimate("board", "camera", RandomPose(rng)));
  cal.transforms.push_back(Estimate("board", "PSM1", RandomPose(rng)));
  cal.transforms.push_back(Estimate("board", "PSM2", RandomPose(rng)));
  const fs::path cal_file = dir.path() / "cal.yaml";
  SaveCalibration(cal, cal_file);
  auto run = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"--calibration", cal_file.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return touchcal::RunTool("export-calibration", args, dir.path());
  };
  const RunResult flipped =
      run({"--format", "dvrk-json", "--parent", "camera", "--child", "PSM1"});
  ASSERT_EQ(flipped.code, 0) << flipped.err;
  EXPECT_NE(flipped.err.find("note: dvrk-json: the parent frame, camera, is "
                             "written in the dVRK's camera convention"),
            std::string::npos)
      << flipped.err;
  EXPECT_NE(flipped.err.find("diag(-1, -1, 1)"), std::string::npos);
  const RunResult child =
      run({"--format", "dvrk-json", "--parent", "PSM1", "--child", "camera"});
  ASSERT_EQ(child.code, 0) << child.err;
  EXPECT_NE(child.err.find("the child frame, camera,"), std::string::npos)
      << child.err;
  // No camera end, no flip, no note.
  const RunResult arms =
      run({"--format", "dvrk-json", "--parent", "PSM2", "--child", "PSM1"});
  ASSERT_EQ(arms.code, 0) << arms.err;
  EXPECT_EQ(arms.err.find("camera convention"), std::string::npos) << arms.err;
  const RunResult urdf =
      run({"--format", "urdf", "--parent", "camera", "--child", "PSM1"});
  ASSERT_EQ(urdf.code, 0) << urdf.err;
  EXPECT_EQ(urdf.err.find("camera convention"), std::string::npos) << urdf.err;
  // suj-fixed without an ECM frame is referenced to the camera: flipped.
  const RunResult suj = run({"--format", "suj-fixed"});
  ASSERT_EQ(suj.code, 0) << suj.err;
  EXPECT_NE(suj.err.find("note: suj-fixed: the camera reference"),
            std::string::npos)
      << suj.err;
}

TEST(ExportToolTest, ExitCodesAndOutput) {
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/export-calibration";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not built";
  TempDir dir;
  std::mt19937 rng(31);
  Calibration cal;
  cal.method = "refined";
  const Rigid3 T_board_camera = RandomPose(rng);
  const Rigid3 T_board_PSM1 = RandomPose(rng);
  cal.transforms.push_back(Estimate("board", "camera", T_board_camera));
  cal.transforms.push_back(Estimate("board", "PSM1", T_board_PSM1));
  const fs::path cal_file = dir.path() / "cal.yaml";
  SaveCalibration(cal, cal_file);
  const fs::path out = dir.path() / "psm1.json";
  const std::string base = tool + " --calibration " + cal_file.string();
  EXPECT_EQ(RunTool(base +
                    " --format dvrk-json --parent camera --child PSM1 "
                    "--output " +
                    out.string()),
            0);
  const DvrkBaseFrame f = DvrkBaseFrameFromJson(ReadAll(out));
  const Eigen::Matrix4d expected =
      DvrkCameraFlip().matrix() *
      (T_board_camera.inverse() * T_board_PSM1).matrix();
  // Through the calibration file, whose numbers are also exact.
  EXPECT_LT(MaxDiff(f.transform, expected), kRoundTrip);
  const std::string before = ReadAll(out);
  EXPECT_EQ(
      RunTool(base + " --format urdf --parent camera --child PSM1 --output " +
              out.string()),
      2);  // exists, no --force
  EXPECT_EQ(ReadAll(out), before);
  EXPECT_EQ(RunTool(base +
                    " --format urdf --parent camera --child PSM1 --force "
                    "--output " +
                    out.string()),
            0);
  EXPECT_NE(ReadAll(out).find("<joint"), std::string::npos);
  // Every text format round-trips through the binary and the calibration
  // file: written by the tool, parsed back, equal to the chained transform;
  // the names written are --parent_name / --child_name.
  const Rigid3 T_camera_PSM1 = T_board_camera.inverse() * T_board_PSM1;
  for (const std::string format : {"ros-launch", "ros2-launch", "urdf"}) {
    const fs::path file = dir.path() / ("psm1." + format);
    ASSERT_EQ(RunTool(base + " --format " + format +
                      " --parent camera --child PSM1 --parent_name "
                      "camera_color_optical_frame --child_name PSM1_base "
                      "--output " +
                      file.string()),
              0)
        << format;
    const std::string text = ReadAll(file);
    const NamedTransform back = format == "urdf"
                                    ? ParseUrdfFixedJoint(text)
                                    : ParseRosStaticTransformLaunch(text);
    EXPECT_EQ(back.parent, "camera_color_optical_frame") << format;
    EXPECT_EQ(back.child, "PSM1_base") << format;
    EXPECT_LT(MaxDiff(back.T_parent_child.matrix(), T_camera_PSM1.matrix()),
              kRoundTrip)
        << format << "\n"
        << text;
  }
  // Without --output the export goes to stdout, the same text.
  const fs::path captured = dir.path() / "stdout.urdf";
  const int status = std::system(
      (base +
       " --format urdf --parent camera --child PSM1 --parent_name "
       "camera_color_optical_frame --child_name PSM1_base 2>/dev/null >" +
       captured.string())
          .c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(ReadAll(captured), ReadAll(dir.path() / "psm1.urdf"));
  // Two transforms, no --parent: which one is the command line's choice, a
  // usage error (issue 25, U10).
  EXPECT_EQ(RunTool(base + " --format urdf"), 2);
  EXPECT_EQ(RunTool(base + " --format xml"), 2);
  EXPECT_EQ(RunTool(base + " --format urdf --bogus"), 2);
  // Never replaces its input, even with --force.
  const std::string cal_before = ReadAll(cal_file);
  EXPECT_EQ(RunTool(base +
                    " --format urdf --parent camera --child PSM1 "
                    "--force --output " +
                    cal_file.string()),
            2);
  EXPECT_EQ(ReadAll(cal_file), cal_before);
  EXPECT_EQ(RunTool(tool + " --format urdf"), 2);
  EXPECT_EQ(RunTool(tool + " --calibration " +
                    (dir.path() / "none.yaml").string() + " --format urdf"),
            3);
}

// ----- complete URDF, check_urdf
// ----------------------------------------------

// The path of check_urdf (liburdfdom-tools), or "" when it is not installed.
std::string CheckUrdfPath() {
  for (const char* p : {"/usr/bin/check_urdf", "/usr/local/bin/check_urdf"}) {
    if (fs::exists(p)) return p;
  }
  return "";
}

// Runs command, returns its exit status and puts stdout+stderr in *output.
int RunCapture(const std::string& command, std::string* output) {
  TempDir dir;
  const fs::path log = dir.path() / "log.txt";
  const int status =
      std::system((command + " >" + log.string() + " 2>&1").c_str());
  *output = ReadAll(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The three numbers of attribute key="a b c" of the first tag named tag.
Eigen::Vector3d AttributeTriple(const std::string& xml, const std::string& tag,
                                const std::string& key) {
  const size_t at = xml.find("<" + tag);
  EXPECT_NE(at, std::string::npos) << xml;
  const size_t a = xml.find(key + "=\"", at);
  EXPECT_NE(a, std::string::npos) << xml;
  const size_t begin = a + key.size() + 2;
  std::istringstream in(xml.substr(begin, xml.find('"', begin) - begin));
  Eigen::Vector3d v;
  in >> v.x() >> v.y() >> v.z();
  EXPECT_TRUE(static_cast<bool>(in)) << xml;
  return v;
}

// R = Rz(yaw) Ry(pitch) Rx(roll), written out here (not the library's).
Eigen::Matrix3d FixedAxisRpy(const Eigen::Vector3d& rpy) {
  const double cr = std::cos(rpy.x()), sr = std::sin(rpy.x());
  const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
  const double cy = std::cos(rpy.z()), sy = std::sin(rpy.z());
  Eigen::Matrix3d Rx, Ry, Rzm;
  Rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  Ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  Rzm << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  return Rzm * Ry * Rx;
}

TEST(UrdfTest, RobotIsCompleteAndTheOriginRoundTrips) {
  std::mt19937 rng(37);
  for (int i = 0; i < 10; ++i) {
    const Rigid3 T = RandomPose(rng);
    const std::string urdf = UrdfRobot({"world", "PSM1_base", T});
    EXPECT_EQ(urdf.rfind("<?xml version=\"1.0\"?>\n", 0), 0u) << urdf;
    EXPECT_NE(urdf.find("<robot name=\"touchcal_world_to_PSM1_base\">"),
              std::string::npos)
        << urdf;
    EXPECT_NE(urdf.find("<link name=\"world\"/>"), std::string::npos);
    EXPECT_NE(urdf.find("<link name=\"PSM1_base\"/>"), std::string::npos);
    EXPECT_NE(urdf.find("</robot>"), std::string::npos);
    // The written numbers, read back as text, reproduce the transform.
    const Eigen::Vector3d xyz = AttributeTriple(urdf, "origin", "xyz");
    const Eigen::Vector3d rpy = AttributeTriple(urdf, "origin", "rpy");
    EXPECT_LT((xyz - T.t).cwiseAbs().maxCoeff(), kRoundTrip) << urdf;
    EXPECT_LT((FixedAxisRpy(rpy) - T.rotation()).cwiseAbs().maxCoeff(),
              kRoundTrip)
        << urdf;
    const NamedTransform back = ParseUrdfFixedJoint(urdf);
    EXPECT_LT(MaxDiff(back.T_parent_child.matrix(), T.matrix()), kRoundTrip);
  }
  EXPECT_NE(UrdfRobot({"a", "b", Rigid3()}, "j", "my robot")
                .find("<robot name=\"my_robot\">"),
            std::string::npos);
  EXPECT_THROW(UrdfRobot({"a", "a", Rigid3()}), InputError);
}

TEST(UrdfTest, CheckUrdfAcceptsTheExport) {
  const std::string check_urdf = CheckUrdfPath();
  if (check_urdf.empty()) {
    GTEST_SKIP() << "check_urdf is not installed (Debian: liburdfdom-tools, "
                    "scripts/install-deps)";
  }
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/export-calibration";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not built";
  TempDir dir;
  std::mt19937 rng(41);
  Calibration cal;
  const Rigid3 T_board_camera = RandomPose(rng);
  const Rigid3 T_board_PSM1 = RandomPose(rng);
  cal.transforms.push_back(Estimate("board", "camera", T_board_camera));
  cal.transforms.push_back(Estimate("board", "PSM1", T_board_PSM1));
  const fs::path cal_file = dir.path() / "cal.yaml";
  SaveCalibration(cal, cal_file);
  const fs::path urdf = dir.path() / "psm1.urdf";
  ASSERT_EQ(RunTool(tool + " --calibration " + cal_file.string() +
                    " --format urdf --parent camera --child PSM1 "
                    "--child_name PSM1_base --output " +
                    urdf.string()),
            0);
  std::string out;
  EXPECT_EQ(RunCapture(check_urdf + " " + urdf.string(), &out), 0) << out;
  EXPECT_NE(out.find("robot name is: touchcal_camera_to_PSM1_base"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("root Link: camera has 1 child(ren)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("child(1):  PSM1_base"), std::string::npos) << out;
  // The origin check_urdf would load is T_camera_PSM1.
  const std::string text = ReadAll(urdf);
  const Rigid3 T = T_board_camera.inverse() * T_board_PSM1;
  EXPECT_LT(
      (AttributeTriple(text, "origin", "xyz") - T.t).cwiseAbs().maxCoeff(),
      kRoundTrip);
  EXPECT_LT(
      (FixedAxisRpy(AttributeTriple(text, "origin", "rpy")) - T.rotation())
          .cwiseAbs()
          .maxCoeff(),
      kRoundTrip);
  // The fragment alone (the old export) is what check_urdf rejects.
  const fs::path fragment = dir.path() / "fragment.urdf";
  std::ofstream(fragment) << UrdfFixedJoint({"camera", "PSM1_base", T});
  EXPECT_NE(RunCapture(check_urdf + " " + fragment.string(), &out), 0) << out;

  // urdf-xacro: the macro, expanded by hand with its defaults and with
  // other link names, is the same joint and a valid robot around it.
  const fs::path xacro = dir.path() / "psm1.urdf.xacro";
  ASSERT_EQ(RunTool(tool + " --calibration " + cal_file.string() +
                    " --format urdf-xacro --parent camera --child PSM1 "
                    "--output " +
                    xacro.string()),
            0);
  const std::string macro = ReadAll(xacro);
  EXPECT_NE(macro.find("<xacro:macro name=\"touchcal_camera_to_PSM1\" "
                       "params=\"parent:=camera child:=PSM1\">"),
            std::string::npos)
      << macro;
  const size_t j0 = macro.find("<joint"), j1 = macro.find("</joint>");
  ASSERT_TRUE(j0 != std::string::npos && j1 != std::string::npos) << macro;
  std::string joint = macro.substr(j0, j1 + 8 - j0);
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"${parent}", "world"},
        {"${child}", "cam"}}) {
    for (size_t at; (at = joint.find(from)) != std::string::npos;) {
      joint.replace(at, from.size(), to);
    }
  }
  const NamedTransform expanded = ParseUrdfFixedJoint(joint);
  EXPECT_EQ(expanded.parent, "world");
  EXPECT_EQ(expanded.child, "cam");
  EXPECT_LT(MaxDiff(expanded.T_parent_child.matrix(), T.matrix()), kRoundTrip);
  const fs::path wrapped = dir.path() / "expanded.urdf";
  std::ofstream(wrapped) << "<robot name=\"r\"><link name=\"world\"/><link "
                            "name=\"cam\"/>"
                         << joint << "</robot>\n";
  EXPECT_EQ(RunCapture(check_urdf + " " + wrapped.string(), &out), 0) << out;
}

// ----- suj-fixed
// -----------------------------------------------------------

const SujFixedArm* FindArm(const std::vector<SujFixedArm>& arms,
                           const std::string& name) {
  for (const SujFixedArm& a : arms) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

TEST(SujFixedTest, EcmHeldCameraMatchesDvrkJsonOfTheEcm) {
  // An ecm-mounted calibration: board -> PSM1, PSM2, ECM and the hand-eye.
  std::mt19937 rng(43);
  Calibration cal;
  for (const char* f : {"PSM1", "PSM2", "ECM"}) {
    cal.transforms.push_back(Estimate("board", f, RandomPose(rng)));
  }
  cal.transforms.push_back(Estimate("ECM_tip", "camera", RandomPose(rng)));
  ExportOptions options;
  options.format = "suj-fixed";
  const std::string text = ExportCalibration(cal, options);
  const std::vector<SujFixedArm> arms = SujFixedFromJson(text);
  ASSERT_EQ(arms.size(), 4u) << text;
  const char* order[] = {"ECM", "PSM1", "PSM2", "PSM3"};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(arms[i].name, order[i]);
  EXPECT_EQ(MaxDiff(arms[0].measured_cp, Eigen::Matrix4d::Identity()), 0.0);
  EXPECT_EQ(MaxDiff(arms[3].measured_cp, Eigen::Matrix4d::Identity()), 0.0);
  for (const std::string psm : {"PSM1", "PSM2"}) {
    // By hand: T_ECM_PSM = T_board_ECM^-1 T_board_PSM, no flip (neither
    // end is the camera) ...
    const Eigen::Matrix4d expected =
        (cal.Find("board", "ECM")->T_parent_child.inverse() *
         cal.Find("board", psm)->T_parent_child)
            .matrix();
    EXPECT_LT(MaxDiff(FindArm(arms, psm)->measured_cp, expected), kRoundTrip)
        << psm;
    // ... and the same 4x4 as the dvrk-json export --parent ECM.
    ExportOptions dvrk;
    dvrk.format = "dvrk-json";
    dvrk.parent = "ECM";
    dvrk.child = psm;
    EXPECT_EQ(
        MaxDiff(FindArm(arms, psm)->measured_cp,
                DvrkBaseFrameFromJson(ExportCalibration(cal, dvrk)).transform),
        0.0)
        << psm;
  }
  EXPECT_EQ(SujFixedPlaceholders(cal, options),
            std::vector<std::string>{"PSM3"});
  // One arm under another name.
  options.child = "PSM2";
  options.child_name = "PSM3";
  const std::vector<SujFixedArm> one =
      SujFixedFromJson(ExportCalibration(cal, options));
  EXPECT_EQ(MaxDiff(FindArm(one, "PSM3")->measured_cp,
                    FindArm(arms, "PSM2")->measured_cp),
            0.0);
  EXPECT_EQ(
      MaxDiff(FindArm(one, "PSM2")->measured_cp, Eigen::Matrix4d::Identity()),
      0.0);
  EXPECT_EQ(SujFixedPlaceholders(cal, options),
            (std::vector<std::string>{"PSM1", "PSM2"}));
  options.child_name = "arm";  // not a SUJ arm
  EXPECT_THROW(ExportCalibration(cal, options), InputError);
  options.child_name = "";
  options.child = "";
  options.parent = "board";  // not a SUJ reference
  EXPECT_THROW(ExportCalibration(cal, options), InputError);
}

// dvrk-ecm-tooltip: the ECM tooltip offset that makes the ECM tip the
// measured camera (dVRK convention), by hand, through the reader, and along
// the console's chain: with it, a PSM's pose in the ECM tip (the SUJ's
// T_ECMtip_ECMbase T_ECM_PSM) is the PSM in the dVRK camera frame.
TEST(EcmTooltipTest, ByHandRoundTripAndTheConsoleChain) {
  std::mt19937 rng(44);
  Calibration cal;
  for (const char* f : {"PSM1", "ECM"}) {
    cal.transforms.push_back(Estimate("board", f, RandomPose(rng)));
  }
  cal.transforms.push_back(Estimate("ECM_tip", "camera", RandomPose(rng)));
  const Rigid3 T_tip_camera = cal.Find("ECM_tip", "camera")->T_parent_child;
  const Rigid3 current = RandomPose(rng);  // the scope's tooltip-offset
  ExportOptions options;
  options.format = "dvrk-ecm-tooltip";
  options.current_tooltip_offset = current.matrix();
  const std::string text = ExportCalibration(cal, options);
  EXPECT_NE(text.find("\"tooltip-offset\": [["), std::string::npos) << text;
  const Eigen::Matrix4d written = DvrkTooltipOffsetFromJson(text);
  // By hand: tooltip-offset * T_ECMtip_camera * diag(-1, -1, 1, 1).
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(0, 0) = flip(1, 1) = -1;
  const Eigen::Matrix4d expected =
      current.matrix() * T_tip_camera.matrix() * flip;
  EXPECT_LT(MaxDiff(written, expected), 1e-15) << text;
  // The console's chain at some ECM pose: tip' = DH * tooltip-offset' =
  // A * current^-1 * tooltip-offset', A = the recorded tip T_ECM_ECMtip.
  const Rigid3 A = RandomPose(rng);
  const Eigen::Matrix4d tip_new =
      A.matrix() * current.inverse().matrix() * written;
  const Rigid3 T_ECM_PSM = cal.Find("board", "ECM")->T_parent_child.inverse() *
                           cal.Find("board", "PSM1")->T_parent_child;
  const Rigid3 T_camera_PSM =
      (A * T_tip_camera).inverse() * T_ECM_PSM;  // the truth, OpenCV frame
  EXPECT_LT(MaxDiff(tip_new.inverse() * T_ECM_PSM.matrix(),
                    flip * T_camera_PSM.matrix()),
            1e-12);
  // Without a current offset: T_ECMtip_camera R_flip, the dvrk-json export
  // --parent ECM_tip --child camera.
  options.current_tooltip_offset = Eigen::Matrix4d::Identity();
  ExportOptions dvrk;
  dvrk.format = "dvrk-json";
  dvrk.parent = "ECM_tip";
  dvrk.child = "camera";
  EXPECT_EQ(
      MaxDiff(DvrkTooltipOffsetFromJson(ExportCalibration(cal, options)),
              DvrkBaseFrameFromJson(ExportCalibration(cal, dvrk)).transform),
      0.0);
  // A pasted member with a comment reads too.
  EXPECT_EQ(
      MaxDiff(DvrkTooltipOffsetFromJson(
                  "// ECM\n" + text.substr(text.find('"'),
                                           text.rfind('}') - text.find('"'))),
              written),
      0.0);
}

TEST(EcmTooltipTest, RefusesAFixedCameraAndBadFiles) {
  std::mt19937 rng(45);
  Calibration fixed;
  fixed.transforms.push_back(Estimate("camera", "PSM1", RandomPose(rng)));
  ExportOptions options;
  options.format = "dvrk-ecm-tooltip";
  try {
    ExportCalibration(fixed, options, "fixed.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "fixed.yaml: transforms: has no T_<arm>_tip_camera: the "
                  "camera is not carried by an arm"),
              std::string::npos)
        << e.what();
  }
  Calibration ecm;
  ecm.transforms.push_back(Estimate("ECM_tip", "camera", RandomPose(rng)));
  options.child = "PSM1";
  EXPECT_THROW(ExportCalibration(ecm, options), InputError);
  options.child = "";
  options.parent = "PSM1_tip";  // not in the calibration
  EXPECT_THROW(ExportCalibration(ecm, options), InputError);
  EXPECT_THROW(DvrkTooltipOffsetFromJson("{\"base-frame\": {}}"), InputError);
  EXPECT_THROW(DvrkTooltipOffsetFromJson(
                   "{\"tooltip-offset\": [[2, 0, 0, 0], [0, 1, 0, 0], "
                   "[0, 0, 1, 0], [0, 0, 0, 1]]}"),
               InputError);
}

TEST(SujFixedTest, FixedCameraIsFlippedLikeDvrkJson) {
  std::mt19937 rng(47);
  Calibration cal;
  cal.transforms.push_back(Estimate("board", "camera", RandomPose(rng)));
  cal.transforms.push_back(Estimate("board", "PSM1", RandomPose(rng)));
  ExportOptions options;
  options.format = "suj-fixed";  // no ECM: referenced to the camera
  const std::vector<SujFixedArm> arms =
      SujFixedFromJson(ExportCalibration(cal, options));
  const Rigid3 T_camera_PSM1 =
      cal.Find("board", "camera")->T_parent_child.inverse() *
      cal.Find("board", "PSM1")->T_parent_child;
  // By hand: the dVRK camera frame is Rz(pi) of OpenCV's: rows 0 and 1 of
  // T_camera_PSM1 change sign.
  Eigen::Matrix4d expected = T_camera_PSM1.matrix();
  expected.row(0) *= -1;
  expected.row(1) *= -1;
  EXPECT_LT(MaxDiff(FindArm(arms, "PSM1")->measured_cp, expected), kRoundTrip);
  ExportOptions dvrk;
  dvrk.format = "dvrk-json";
  dvrk.parent = "camera";
  dvrk.child = "PSM1";
  EXPECT_EQ(
      MaxDiff(FindArm(arms, "PSM1")->measured_cp,
              DvrkBaseFrameFromJson(ExportCalibration(cal, dvrk)).transform),
      0.0);
  // A calibration without PSMs has nothing to export.
  Calibration none;
  none.transforms.push_back(Estimate("board", "camera", Rigid3()));
  EXPECT_THROW(ExportCalibration(none, options), InputError);
}

TEST(SujFixedTest, ParserErrors) {
  const std::string id =
      "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
  auto arm = [&](const std::string& name, const std::string& m) {
    return "{\"name\": \"" + name + "\", \"measured_cp\": " + m + "}";
  };
  const std::string good = "/* suj */ {\"arms\": [" + arm("ECM", id) + ", " +
                           arm("PSM1", id) + ", // PSM1\n" + arm("PSM2", id) +
                           ", " + arm("PSM3", id) + "]}";
  EXPECT_EQ(SujFixedFromJson(good).size(), 4u);
  auto message = [](const std::string& text) {
    try {
      SujFixedFromJson(text, "suj-fixed.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("{\"arms\": [" + arm("ECM", id) + "]}").find("arms"),
            std::string::npos);
  EXPECT_NE(message("{\"arms\": [" + arm("ECM", id) + ", " + arm("PSM1", id) +
                    ", " + arm("PSM1", id) + ", " + arm("PSM3", id) + "]}")
                .find("twice"),
            std::string::npos);
  EXPECT_NE(message("{\"arms\": [" + arm("ECM", id) + ", " + arm("PSM1", id) +
                    ", " + arm("PSM4", id) + ", " + arm("PSM3", id) + "]}")
                .find("arms[2].name"),
            std::string::npos);
  const std::string mm =
      "[[1, 0, 0, 100], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
  EXPECT_NE(message("{\"arms\": [" + arm("ECM", id) + ", " + arm("PSM1", mm) +
                    ", " + arm("PSM2", id) + ", " + arm("PSM3", id) + "]}")
                .find("arms[1].measured_cp"),
            std::string::npos);
  EXPECT_NE(message("{\"base-frame\": {}}").find("arms"), std::string::npos);
}

TEST(SujFixedTest, Tool) {
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/export-calibration";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not built";
  // The bundled ecm-mounted ground truth, through the binary.
  const fs::path truth =
      fs::path(TOUCHCAL_SOURCE_DIR) / "datasets/ecm-mounted/ground_truth.yaml";
  const Calibration cal = LoadCalibration(truth);
  TempDir dir;
  const fs::path out = dir.path() / "suj-fixed.json";
  std::string log;
  ASSERT_EQ(RunCapture(tool + " --calibration " + truth.string() +
                           " --format suj-fixed --output " + out.string(),
                       &log),
            0)
      << log;
  EXPECT_NE(log.find("PSM3 is not exported"), std::string::npos) << log;
  const std::vector<SujFixedArm> arms = SujFixedFromJson(ReadAll(out));
  const Eigen::Matrix4d expected =
      ResolveTransform(cal, "ECM", "PSM1").matrix();
  EXPECT_LT(MaxDiff(FindArm(arms, "PSM1")->measured_cp, expected), kRoundTrip);
  EXPECT_EQ(RunTool(tool + " --calibration " + truth.string() +
                    " --format suj-fixed --parent board"),
            3);
  // The camera rides on the ECM: no fixed chain joins it to the PSMs.
  EXPECT_EQ(RunTool(tool + " --calibration " + truth.string() +
                    " --format suj-fixed --parent camera --child PSM2"),
            3);
  EXPECT_EQ(RunTool(tool + " --calibration " + truth.string() +
                    " --format suj-fixed --child PSM2"),
            0);
}

}  // namespace
}  // namespace touchcal
