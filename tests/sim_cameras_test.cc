// Several cameras in the simulator (issue 14): extra fixed cameras with
// measured depth or a right eye, the d435-plus-endoscope scenario, the
// more_cameras scenario key, and that a scenario without extra cameras is
// exactly as before.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "src/sim/sim_internal.h"
#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/output_folder.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         cv::countNonZero(cv::Mat(a != b).reshape(1)) == 0;
}

// A small extra camera (fast to render) with a right eye, 0.3 m above the
// board of paper-fixed-camera.
SimExtraCamera SmallCamera() {
  SimExtraCamera x;
  x.camera.name = "top";
  x.camera.color.width = 320;
  x.camera.color.height = 240;
  x.camera.color.fx = x.camera.color.fy = 300;
  x.camera.color.cx = 161;
  x.camera.color.cy = 119;
  StereoPartner right;
  right.color = x.camera.color;
  right.T_left_right = Rigid3::FromRotationVector(Eigen::Vector3d(0, 0.01, 0),
                                                  Eigen::Vector3d(0.02, 0, 0));
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << 1e-8, 1e-8, 1e-8, 1e-6, 1e-6, 1e-6;
  right.covariance = cov;
  x.camera.right = right;
  x.T_board_camera = sim::LookAtBoard(Eigen::Vector3d(-0.04, 0.06, 0.28),
                                      Eigen::Vector3d::Zero(), 0.3);
  x.supersample = 2;
  return x;
}

// paper-fixed-camera with two views of a 320x240 camera.
Scenario SmallFixed() {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.num_views = 2;
  sc.supersample = 1;
  ColorIntrinsics& K = sc.camera.color;
  K.width = 320;
  K.height = 240;
  K.fx = K.fy = 307.5;
  K.cx = 160;
  K.cy = 120;
  return sc;
}

// Adding an extra camera changes nothing of the first camera's session,
// images and truth (its draws come after all of them); the extra camera's
// images have its size, its views name them, and the truth holds its pose
// and its right eye.
TEST(SimCameras, ExtraCameraLeavesTheFirstUnchanged) {
  const Scenario plain = SmallFixed();
  Scenario rig = plain;
  rig.more_cameras.push_back(SmallCamera());
  std::mt19937 rng_a(9), rng_b(9);
  const SimulatedSession a = SimulateSession(plain, rng_a);
  const SimulatedSession b = SimulateSession(rig, rng_b);
  ASSERT_EQ(a.color.size(), 2u);
  ASSERT_EQ(b.color.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(SameImage(a.color[i], b.color[i])) << i;
    EXPECT_TRUE(SameImage(a.depth[i], b.depth[i])) << i;
  }
  EXPECT_TRUE(a.session.more_cameras.empty());
  EXPECT_FALSE(a.session.cameras_list);
  for (const View& v : a.session.views) EXPECT_TRUE(v.more.empty());
  Session first = b.session;
  first.more_cameras.clear();
  first.cameras_list = false;
  for (View& v : first.views) v.more.clear();
  EXPECT_EQ(SessionToYaml(first), SessionToYaml(a.session));
  EXPECT_EQ(b.truth.true_dots, a.truth.true_dots);

  // The extra camera.
  ASSERT_EQ(b.session.more_cameras.size(), 1u);
  const Camera& top = b.session.more_cameras[0];
  EXPECT_EQ(top.name, "top");
  ASSERT_EQ(b.more_color.size(), 1u);
  ASSERT_EQ(b.more_color[0].size(), 2u);
  ASSERT_EQ(b.more_right[0].size(), 2u);
  EXPECT_EQ(b.more_depth[0].size(), 2u);  // measured by default
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(b.more_color[0][i].cols, 320);
    EXPECT_EQ(b.more_color[0][i].rows, 240);
    EXPECT_EQ(b.more_depth[0][i].type(), CV_16U);
    EXPECT_EQ(b.more_depth[0][i].cols, 320);
    ASSERT_EQ(b.session.views[i].more.size(), 1u);
    const ViewImages& im = b.session.views[i].more[0];
    EXPECT_EQ(im.color, "top/color/00" + std::to_string(i) + ".png");
    EXPECT_EQ(im.depth, "top/depth/00" + std::to_string(i) + ".png");
    EXPECT_EQ(im.right, "top/right/00" + std::to_string(i) + ".png");
  }
  // Two views of a fixed camera differ only by the image noise.
  EXPECT_FALSE(SameImage(b.more_color[0][0], b.more_color[0][1]));
  const TransformEstimate* pose = b.truth.truth.Find("board", "top");
  ASSERT_NE(pose, nullptr);
  EXPECT_LT(
      TranslationError(pose->T_parent_child, SmallCamera().T_board_camera),
      1e-15);
  const TransformEstimate* eye = b.truth.truth.Find("top", "top_right");
  ASSERT_NE(eye, nullptr);
  const Rigid3 true_eye = SmallCamera().camera.right->T_left_right;
  EXPECT_LT(TranslationError(eye->T_parent_child, true_eye), 1e-15);
  // The session declares T_left_right drawn from its covariance (0.1 mm).
  const double declared = TranslationError(top.right->T_left_right, true_eye);
  EXPECT_GT(declared, 1e-6);
  EXPECT_LT(declared, 1e-3);
  ASSERT_EQ(b.truth.more_depth_fields.size(), 1u);
  EXPECT_EQ(b.truth.more_depth_fields[0].size(), 2u);

  // The fast mode: the first camera's observations as without the extra
  // camera; the extra camera's truth after them.
  std::mt19937 rng_c(9), rng_d(9);
  SimTruth truth_c, truth_d;
  const Observations oc = SimulateObservations(plain, rng_c, &truth_c);
  const Observations od = SimulateObservations(rig, rng_d, &truth_d);
  EXPECT_EQ(ObservationsToYaml(oc), ObservationsToYaml(od));
  EXPECT_EQ(truth_c.truth.Find("board", "top"), nullptr);
  EXPECT_NE(truth_d.truth.Find("board", "top"), nullptr);
}

// The written session with an extra camera loads with its cameras and
// images; the marker is detected in the extra camera's image (and its right
// eye's) at the projected true corners.
TEST(SimCameras, WrittenSessionRoundTripsAndDetects) {
  Scenario rig = SmallFixed();
  rig.num_views = 1;  // PNG level 9 is slow
  rig.more_cameras.push_back(SmallCamera());
  std::mt19937 rng(4);
  const SimulatedSession sim = SimulateSession(rig, rng);
  TempDir dir;
  WriteSimulatedSession(sim, dir.path() / "s", false);
  const Session loaded = LoadSession(dir.path() / "s");
  EXPECT_NO_THROW(ValidateSessionImages(loaded));
  EXPECT_EQ(SessionToYaml(loaded), SessionToYaml(sim.session));
  ASSERT_EQ(loaded.more_cameras.size(), 1u);
  EXPECT_EQ(loaded.more_cameras[0].name, "top");
  EXPECT_TRUE(loaded.more_cameras[0].IsStereo());
  ASSERT_EQ(loaded.views.size(), 1u);
  for (const View& v : loaded.views) {
    ASSERT_EQ(v.more.size(), 1u);
    EXPECT_TRUE(fs::is_regular_file(loaded.dir / v.more[0].color));
    EXPECT_TRUE(fs::is_regular_file(loaded.dir / v.more[0].depth));
    EXPECT_TRUE(fs::is_regular_file(loaded.dir / v.more[0].right));
  }
  // --force may replace it (every image folder is one touchcal wrote).
  EXPECT_NO_THROW(CheckReplaceableOutputFolder(dir.path() / "s"));
  const Calibration gt =
      LoadCalibration(dir.path() / "s" / "ground_truth.yaml");
  EXPECT_NE(gt.Find("board", "top"), nullptr);
  EXPECT_NE(gt.Find("top", "top_right"), nullptr);

  const SimExtraCamera x = SmallCamera();
  const auto corners = MarkerCornersInBoard(rig.board.marker.size);
  auto check = [&](const cv::Mat& bgr, const ColorIntrinsics& K,
                   const Rigid3& T_camera_board, const std::string& what) {
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    const MarkerDetection det = DetectMarker(grey, rig.board.marker, K);
    ASSERT_TRUE(det.found) << what;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d px =
          sim::ProjectToPixel(K, T_camera_board * corners[k]);
      EXPECT_LT((det.corners_px[k] - px).norm(), 0.5)
          << what << " corner " << k;
    }
  };
  const Rigid3 T_camera_board = x.T_board_camera.inverse();
  check(sim.more_color[0][0], x.camera.color, T_camera_board, "top");
  check(sim.more_right[0][0], x.camera.right->color,
        x.camera.right->T_left_right.inverse() * T_camera_board, "top right");
}

// The d435-plus-endoscope scenario: the endoscope on the ECM with its right
// eye, and the fixed D435 with depth that sees the marker at the projected
// true corners.
TEST(SimCameras, D435PlusEndoscope) {
  Scenario sc = BuiltinScenario("d435-plus-endoscope");
  ASSERT_NO_THROW(ValidateScenario(sc, sc.name));
  EXPECT_EQ(sc.camera.mount, "ECM");
  ASSERT_TRUE(sc.camera.right.has_value());
  EXPECT_NEAR(sc.camera.right->Baseline(), 0.005, 2e-4);
  ASSERT_EQ(sc.more_cameras.size(), 1u);
  const SimExtraCamera& d435 = sc.more_cameras[0];
  EXPECT_EQ(d435.camera.name, "d435");
  EXPECT_EQ(d435.camera.color.width, 1280);
  EXPECT_EQ(d435.camera.color.height, 720);
  EXPECT_EQ(d435.camera.depth_source, DepthSource::kMeasured);
  const double distance = d435.T_board_camera.t.norm();
  EXPECT_GT(distance, 0.27);
  EXPECT_LT(distance, 0.33);
  const double tilt =
      std::acos(-d435.T_board_camera.rotation().col(2).z()) * 180 / M_PI;
  EXPECT_GT(tilt, 20);
  EXPECT_LT(tilt, 30);

  // Fast: one view, the endoscope at a quarter of its resolution (the
  // same field of view); the D435 as in the scenario.
  sc.num_views = 1;
  sc.supersample = 1;
  Shrink(&sc.camera.color, 0.25);
  Shrink(&sc.camera.right->color, 0.25);
  std::mt19937 rng(5);
  const SimulatedSession sim = SimulateSession(sc, rng);
  ASSERT_EQ(sim.session.more_cameras.size(), 1u);
  ASSERT_EQ(sim.more_color.size(), 1u);
  ASSERT_EQ(sim.more_depth[0].size(), 1u);
  EXPECT_TRUE(sim.more_right[0].empty());
  EXPECT_EQ(sim.right.size(), 1u);
  EXPECT_TRUE(sim.depth.empty());
  const cv::Mat& depth = sim.more_depth[0][0];
  ASSERT_EQ(depth.type(), CV_16U);
  EXPECT_EQ(depth.cols, 1280);
  // The depth at the board centre reads the camera's true z (1 mm units).
  const Rigid3 T_camera_board = d435.T_board_camera.inverse();
  const Eigen::Vector3d centre = T_camera_board * Eigen::Vector3d(0.02, 0, 0);
  const Eigen::Vector2d c = sim::ProjectToPixel(d435.camera.color, centre);
  const int reading = depth.at<uint16_t>(static_cast<int>(std::lround(c.y())),
                                         static_cast<int>(std::lround(c.x())));
  EXPECT_NEAR(reading * 1e-3, centre.z(), 0.003);

  cv::Mat grey;
  cv::cvtColor(sim.more_color[0][0], grey, cv::COLOR_BGR2GRAY);
  const MarkerDetection det =
      DetectMarker(grey, sc.board.marker, d435.camera.color);
  ASSERT_TRUE(det.found);
  const auto corners = MarkerCornersInBoard(sc.board.marker.size);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d px =
        sim::ProjectToPixel(d435.camera.color, T_camera_board * corners[k]);
    EXPECT_LT((det.corners_px[k] - px).norm(), 0.5) << "corner " << k;
  }
  // ... and the endoscope's left eye sees it too.
  cv::cvtColor(sim.color[0], grey, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(DetectMarker(grey, sc.board.marker, sc.camera.color).found);
}

InputError ValidationError(const Scenario& sc) {
  try {
    ValidateScenario(sc, "rig.yaml");
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no error";
  return InputError("", "", "");
}

TEST(SimCameras, ValidationNamesTheField) {
  const Scenario good = [] {
    Scenario s = SmallFixed();
    s.more_cameras.push_back(SmallCamera());
    return s;
  }();
  EXPECT_NO_THROW(ValidateScenario(good, "rig.yaml"));
  auto with = [&](auto change) {
    Scenario s = good;
    change(&s.more_cameras[0]);
    return ValidationError(s).field();
  };
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.name = "PSM1"; }),
            "more_cameras[0].name");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.name = "board"; }),
            "more_cameras[0].name");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.name = "d435"; }),
            "more_cameras[0].name");  // the first camera's name
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.name = "a/b"; }),
            "more_cameras[0].name");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.mount = "ECM"; }),
            "more_cameras[0].mount");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.color.fx = -1; }),
            "more_cameras[0].color.fx");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->camera.depth.subpixel = 0; }),
            "more_cameras[0].depth.subpixel");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->supersample = 0; }),
            "more_cameras[0].supersample");
  EXPECT_EQ(with([](SimExtraCamera* x) { x->image_noise = -1; }),
            "more_cameras[0].image_noise");
  EXPECT_EQ(with([](SimExtraCamera* x) {
              x->T_board_camera = sim::LookAtBoard(
                  Eigen::Vector3d(0, 0, 0.28), Eigen::Vector3d(0.2, 0, 0), 0);
            }),
            "more_cameras[0].pose");  // looks beside the board
  EXPECT_EQ(with([](SimExtraCamera* x) {
              x->camera.right->T_left_right.t = Eigen::Vector3d(0.3, 0, 0);
            }),
            "more_cameras[0].right");  // the right eye misses the board
  Scenario twice = good;
  twice.more_cameras.push_back(SmallCamera());
  twice.more_cameras[1].T_board_camera = good.more_cameras[0].T_board_camera;
  EXPECT_EQ(ValidationError(twice).field(), "more_cameras[1].name");
  // Plausibility warnings name the extra camera's field too.
  EXPECT_TRUE(ScenarioWarnings(good, "rig.yaml").empty());
  Scenario blurred = good;
  blurred.more_cameras[0].blur_sigma_px = 40;
  const auto warnings = ScenarioWarnings(blurred, "rig.yaml");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("more_cameras[0].blur_sigma_px"),
            std::string::npos);
  Scenario no_first = good;
  no_first.has_camera = false;
  EXPECT_EQ(ValidationError(no_first).field(), "more_cameras");
}

// A misspelt scenario key names the key it meant (issue 25, U2).
TEST(SimCameras, ScenarioUnknownKeySaysDidYouMean) {
  TempDir dir;
  const fs::path file = dir.path() / "rig.yaml";
  auto message_of = [&](const std::string& yaml) {
    WriteText(file, yaml);
    try {
      LoadScenario(file);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  std::string m =
      message_of("base: d435-plus-endoscope\nnum_veiws: 5\nname: x\n");
  EXPECT_NE(m.find("rig.yaml: num_veiws: unknown key; did you mean "
                   "num_views? (line 2)"),
            std::string::npos)
      << m;
  m = message_of(
      "base: d435-plus-endoscope\n"
      "more_cameras:\n  - {name: d435, imgae_noise: 1}\n");
  EXPECT_NE(m.find("more_cameras[0].imgae_noise: unknown key; did you mean "
                   "image_noise?"),
            std::string::npos)
      << m;
}

TEST(SimCameras, ScenarioFileMoreCameras) {
  TempDir dir;
  const fs::path file = dir.path() / "rig.yaml";
  WriteText(file, R"(base: d435-plus-endoscope
more_cameras:
  - name: d435
    image_noise: 1.5
    depth: {subpixel: 0.1}
  - name: side
    color: {width: 640, height: 480, fx: 600, fy: 600, cx: 320, cy: 240}
    depth: {source: none}
    pose: {look_at: {eye: [0.2, 0.0, 0.2], roll_deg: 90}}
    right: {T_left_right: {xyz: [0.03, 0, 0], quat_xyzw: [0, 0, 0, 1]}}
    supersample: 2
)");
  const Scenario sc = LoadScenario(file);
  ASSERT_EQ(sc.more_cameras.size(), 2u);
  const SimExtraCamera& d435 = sc.more_cameras[0];
  EXPECT_EQ(d435.image_noise, 1.5);
  EXPECT_EQ(d435.camera.depth.subpixel, 0.1);
  EXPECT_EQ(d435.camera.color.width, 1280);  // kept from the base
  const SimExtraCamera& side = sc.more_cameras[1];
  EXPECT_EQ(side.camera.depth_source, DepthSource::kNone);
  EXPECT_EQ(side.supersample, 2);
  ASSERT_TRUE(side.camera.right.has_value());
  EXPECT_EQ(side.camera.right->color.fx, 600);  // the left eye's
  EXPECT_NEAR(side.camera.right->Baseline(), 0.03, 1e-12);
  EXPECT_FALSE(side.camera.right->covariance.has_value());
  EXPECT_NEAR((side.T_board_camera.t - Eigen::Vector3d(0.2, 0, 0.2)).norm(), 0,
              1e-12);

  WriteText(file, "base: d435-plus-endoscope\nmore_cameras: null\n");
  EXPECT_TRUE(LoadScenario(file).more_cameras.empty());

  auto field_of = [&](const std::string& yaml) {
    WriteText(file, yaml);
    try {
      LoadScenario(file);
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(field_of("more_cameras:\n  - {name: x, colour: {}}\n"),
            "more_cameras[0].colour");
  EXPECT_EQ(field_of("more_cameras:\n  - {name: x}\n"),
            "more_cameras[0].pose");  // a new camera needs its pose
  EXPECT_EQ(field_of("more_cameras:\n  - {pose: {xyz: [0, 0, 0.3], "
                     "quat_xyzw: [1, 0, 0, 0]}}\n"),
            "more_cameras[0].name");
  EXPECT_EQ(field_of("base: d435-plus-endoscope\nmore_cameras:\n"
                     "  - {name: d435, depth: {source: stereo}}\n"),
            "more_cameras[0].depth.source");
  EXPECT_EQ(field_of("base: d435-plus-endoscope\nmore_cameras:\n"
                     "  - {name: d435, mount: PSM1}\n"),
            "more_cameras[0].mount");
}

// Bags hold one camera: simulate-session refuses to drop the others.
TEST(SimCameras, BagFormatsRefuseExtraCameras) {
  TempDir dir;
  for (const std::string format : {"rosbag", "rosbag2"}) {
    const std::string ext = format == "rosbag" ? "s.bag" : "s.db3";
    const RunResult r =
        RunTool("simulate-session",
                {"--scenario", "d435-plus-endoscope", "--seed", "1", "--format",
                 format, "--output", (dir.path() / ext).string()},
                dir.path());
    EXPECT_EQ(r.code, 2) << format << ": " << r.err;
    EXPECT_TRUE(r.err.find("more_cameras") != std::string::npos ||
                r.err.find("built without") != std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir.path() / ext)) << format;
  }
}

}  // namespace
}  // namespace touchcal
