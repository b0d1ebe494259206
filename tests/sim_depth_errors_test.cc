// The simulator's model of an uncalibrated depth camera (issue 16): the depth
// scale bias, the depth-to-colour misregistration and the static correlated
// field, in the rendered and in the fast observation-level mode, measured
// back from the simulated depth against the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "src/sim/sim_internal.h"
#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// Noise-free fixed camera, one view, fine depth unit (10 um: a 0.3 m board
// and the table 2 cm behind it fit in 16 bits), no invalid band.
Scenario CleanDepthScenario() {
  Scenario sc = BuiltinScenario("noise-free-fixed");
  sc.num_views = 1;
  sc.supersample = 1;
  sc.camera.depth.scale = 1.0e-5;
  sc.depth_border_px = 0;
  return sc;
}

// True depth z of the ray of colour pixel (u, v) on the board plane, or on
// the table plane table_offset behind it; NaN when the ray misses.
struct TruePlanes {
  Eigen::Vector3d n;  // board +z in the camera frame
  double n_dot_t;
  double table_n_dot_t;
  Rigid3 T_board_camera;
  double half;

  TruePlanes(const Scenario& sc, const Rigid3& T_camera_board)
      : n(T_camera_board.rotation().col(2)),
        n_dot_t(n.dot(T_camera_board.t)),
        table_n_dot_t(n.dot(T_camera_board.t - sc.table_offset * n)),
        T_board_camera(T_camera_board.inverse()),
        half(sc.board_half_size) {}

  // z on the board plane along normalised ray (x, y, 1).
  double BoardZ(const Eigen::Vector2d& xy) const {
    return n_dot_t / n.dot(Eigen::Vector3d(xy.x(), xy.y(), 1));
  }
  double TableZ(const Eigen::Vector2d& xy) const {
    return table_n_dot_t / n.dot(Eigen::Vector3d(xy.x(), xy.y(), 1));
  }
  // The ray hits the board inside the square shrunk by margin.
  bool OnBoard(const Eigen::Vector2d& xy, double margin) const {
    const Eigen::Vector3d p =
        T_board_camera * (BoardZ(xy) * Eigen::Vector3d(xy.x(), xy.y(), 1));
    return std::abs(p.x()) < half - margin && std::abs(p.y()) < half - margin;
  }
};

TEST(SimDepthErrors, RenderedDepthHasTheDeclaredScale) {
  for (const double bias : {0.0, 0.015, -0.019}) {
    SCOPED_TRACE(bias);
    Scenario sc = CleanDepthScenario();
    sc.depth_scale_bias = bias;
    std::mt19937 rng(11);
    const SimulatedSession sim = SimulateSession(sc, rng);
    const ColorIntrinsics& K = sc.camera.color;
    const TruePlanes planes(sc, sim.truth.T_camera_board[0]);
    const cv::Mat grid = sim::NormalizedSampleGrid(K, 1);
    // Least-squares ratio of the measured against the true depth over the
    // board (5 mm inside its rim).
    double zm_z = 0, z_z = 0;
    int count = 0;
    for (int v = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u) {
        const cv::Vec2f g = grid.at<cv::Vec2f>(v, u);
        const Eigen::Vector2d xy(g[0], g[1]);
        if (!planes.OnBoard(xy, 0.005)) continue;
        const uint16_t units = sim.depth[0].at<uint16_t>(v, u);
        ASSERT_GT(units, 0) << u << ", " << v;
        const double z = planes.BoardZ(xy);
        const double zm = units * sc.camera.depth.scale;
        zm_z += zm * z;
        z_z += z * z;
        ++count;
      }
    }
    ASSERT_GT(count, 50000);
    const double ratio = zm_z / z_z;
    std::printf("bias %+.4f: rendered ratio - 1 = %+.6f over %d pixels\n", bias,
                ratio - 1, count);
    // Quantisation: 5 um of 0.3 m per pixel at most, far less on average.
    EXPECT_NEAR(ratio, 1 + bias, 2e-5);
  }
}

TEST(SimDepthErrors, FastDepthHasTheDeclaredScale) {
  for (const double bias : {0.0, 0.015, -0.019}) {
    SCOPED_TRACE(bias);
    Scenario sc = CleanDepthScenario();
    sc.depth_scale_bias = bias;
    std::mt19937 rng(12);
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    ASSERT_EQ(obs.views.size(), 1u);
    const TruePlanes planes(sc, truth.T_camera_board[0]);
    ASSERT_EQ(obs.views[0].depth_points.size(),
              static_cast<size_t>(sc.fast_depth_points));
    double max_dev = 0;
    for (const Eigen::Vector3d& p : obs.views[0].depth_points) {
      const Eigen::Vector2d xy = p.head<2>() / p.z();
      max_dev =
          std::max(max_dev, std::abs(p.z() / planes.BoardZ(xy) - (1 + bias)));
    }
    EXPECT_LT(max_dev, 1e-12);
  }
}

// The measured board region of the rendered depth (readings at least 10 mm
// in front of the table) against the true board region: the region moves by
// -d (depth pixel (u, v) holds colour pixel (u + du, v + dv)), measured as
// the shift of its centroid.
TEST(SimDepthErrors, RenderedMisregistrationIsMeasuredBack) {
  for (const Eigen::Vector2d d :
       {Eigen::Vector2d(0.8, 0.3), Eigen::Vector2d(-1.7, 0.5),
        Eigen::Vector2d(0.0, 0.0)}) {
    SCOPED_TRACE(d.transpose());
    Scenario sc = CleanDepthScenario();
    sc.depth_misregistration_px = d;
    std::mt19937 rng(13);
    const SimulatedSession sim = SimulateSession(sc, rng);
    const ColorIntrinsics& K = sc.camera.color;
    const TruePlanes planes(sc, sim.truth.T_camera_board[0]);
    const cv::Mat grid = sim::NormalizedSampleGrid(K, 1);
    Eigen::Vector2d sum_measured = Eigen::Vector2d::Zero();
    Eigen::Vector2d sum_true = Eigen::Vector2d::Zero();
    int n_measured = 0, n_true = 0;
    // Plane check: on the board, away from the rim, the reading is the true
    // board depth along the shifted ray.
    double max_plane_error = 0;
    for (int v = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u) {
        const cv::Vec2f g = grid.at<cv::Vec2f>(v, u);
        const Eigen::Vector2d xy(g[0], g[1]);
        if (planes.OnBoard(xy, 0.0)) {
          sum_true += Eigen::Vector2d(u, v);
          ++n_true;
        }
        const uint16_t units = sim.depth[0].at<uint16_t>(v, u);
        if (units == 0) continue;
        const double zm = units * sc.camera.depth.scale;
        if (zm < planes.TableZ(xy) - 0.010) {
          sum_measured += Eigen::Vector2d(u, v);
          ++n_measured;
        }
        if (planes.OnBoard(xy, 0.005)) {
          const Eigen::Vector2d shifted =
              sim::PixelToNormalized(K, u + d.x(), v + d.y());
          max_plane_error =
              std::max(max_plane_error, std::abs(zm - planes.BoardZ(shifted)));
        }
      }
    }
    ASSERT_GT(n_true, 50000);
    ASSERT_GT(n_measured, 50000);
    const Eigen::Vector2d measured_shift =
        sum_true / n_true - sum_measured / n_measured;
    std::printf("misregistration [%+.2f, %+.2f] px: measured [%+.3f, %+.3f]\n",
                d.x(), d.y(), measured_shift.x(), measured_shift.y());
    EXPECT_NEAR(measured_shift.x(), d.x(), 0.1);
    EXPECT_NEAR(measured_shift.y(), d.y(), 0.1);
    // Half a depth unit, plus float rays.
    EXPECT_LT(max_plane_error, 0.5 * sc.camera.depth.scale + 1e-6);
  }
}

TEST(SimDepthErrors, FastMisregistrationTakesTheDepthOfTheShiftedPixel) {
  Scenario sc = CleanDepthScenario();
  sc.depth_misregistration_px = Eigen::Vector2d(0.8, 0.3);
  sc.depth_scale_bias = 0.01;
  std::mt19937 rng(14);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  const ColorIntrinsics& K = sc.camera.color;
  const TruePlanes planes(sc, truth.T_camera_board[0]);
  double max_error = 0, mean_unshifted = 0;
  const auto& points = obs.views[0].depth_points;
  ASSERT_FALSE(points.empty());
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector2d px = sim::ProjectToPixel(K, p);
    const Eigen::Vector2d shifted =
        sim::PixelToNormalized(K, px.x() + sc.depth_misregistration_px.x(),
                               px.y() + sc.depth_misregistration_px.y());
    max_error =
        std::max(max_error, std::abs(p.z() - 1.01 * planes.BoardZ(shifted)));
    mean_unshifted +=
        std::abs(p.z() - 1.01 * planes.BoardZ(p.head<2>() / p.z()));
  }
  mean_unshifted /= points.size();
  EXPECT_LT(max_error, 1e-9);
  // The shift is visible: about 0.1 mm per pixel on the tilted board.
  EXPECT_GT(mean_unshifted, 1e-5);
  std::printf("fast misregistration: mean depth change %.1f um\n",
              mean_unshifted * 1e6);
}

bool SameField(const SimDepthField& a, const SimDepthField& b) {
  return a.offset == b.offset && a.tilt == b.tilt &&
         a.wave_amplitude == b.wave_amplitude &&
         a.wave_directions == b.wave_directions &&
         a.wave_phases == b.wave_phases;
}

TEST(SimDepthErrors, StaticFieldIsTheSameInEveryView) {
  for (const std::string base : {"paper-fixed-camera", "ecm-mounted"}) {
    SCOPED_TRACE(base);
    for (const bool is_static : {false, true}) {
      Scenario sc = BuiltinScenario(base);
      sc.depth_error.is_static = is_static;
      std::mt19937 rng(15);
      SimTruth truth;
      SimulateObservations(sc, rng, &truth);
      ASSERT_GE(truth.depth_fields.size(), 3u);
      EXPECT_NE(truth.depth_fields[0].offset, 0.0);
      for (size_t i = 1; i < truth.depth_fields.size(); ++i) {
        EXPECT_EQ(SameField(truth.depth_fields[0], truth.depth_fields[i]),
                  is_static)
            << "view " << i;
      }
      EXPECT_EQ(truth.depth_field_static, is_static);
    }
  }
  // The other draws do not change: the touches are the same.
  Scenario a = BuiltinScenario("paper-fixed-camera");
  Scenario b = a;
  b.depth_error.is_static = true;
  std::mt19937 ra(16), rb(16);
  SimTruth ta, tb;
  const Observations oa = SimulateObservations(a, ra, &ta);
  const Observations ob = SimulateObservations(b, rb, &tb);
  EXPECT_TRUE(SameField(ta.depth_fields[0], tb.depth_fields[0]));
  ASSERT_EQ(oa.arms.size(), ob.arms.size());
  for (size_t k = 0; k < oa.arms.size(); ++k)
    for (size_t t = 0; t < oa.arms[k].touches.size(); ++t)
      EXPECT_EQ(oa.arms[k].touches[t].p_in_arm, ob.arms[k].touches[t].p_in_arm);
}

// Rendered, noise-free apart from the field: a fixed camera's frames are
// identical depth images with a static field, and differ without it.
TEST(SimDepthErrors, RenderedStaticFieldGivesIdenticalFrames) {
  for (const bool is_static : {false, true}) {
    SCOPED_TRACE(is_static);
    Scenario sc = CleanDepthScenario();
    sc.num_views = 2;
    sc.correlated_depth = true;
    sc.depth_error.is_static = is_static;
    std::mt19937 rng(17);
    const SimulatedSession sim = SimulateSession(sc, rng);
    ASSERT_EQ(sim.depth.size(), 2u);
    const int differing = cv::countNonZero(sim.depth[0] != sim.depth[1]);
    if (is_static) {
      EXPECT_EQ(differing, 0);
    } else {
      EXPECT_GT(differing, 10000);
    }
  }
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

TEST(SimDepthErrors, ScenarioKeys) {
  TempDir dir;
  const fs::path file = dir.path() / "d435.yaml";
  WriteText(file,
            "base: paper-fixed-camera\n"
            "depth_scale_bias: 0.018\n"
            "depth_misregistration_px: [0.8, 0.3]\n"
            "depth_field: {static: true}\n");
  const Scenario sc = LoadScenario(file);
  EXPECT_EQ(sc.depth_scale_bias, 0.018);
  EXPECT_EQ(sc.depth_misregistration_px, Eigen::Vector2d(0.8, 0.3));
  EXPECT_TRUE(sc.depth_error.is_static);
  EXPECT_TRUE(ScenarioWarnings(sc, file.string()).empty());

  WriteText(file, "depth_error: {static: true}\n");
  EXPECT_TRUE(LoadScenario(file).depth_error.is_static);
  // Defaults.
  WriteText(file, "base: hard\n");
  const Scenario hard = LoadScenario(file);
  EXPECT_EQ(hard.depth_scale_bias, 0.0);
  EXPECT_TRUE(hard.depth_misregistration_px.isZero(0));
  EXPECT_FALSE(hard.depth_error.is_static);

  auto error_of = [&](const std::string& text) {
    WriteText(file, text);
    try {
      LoadScenario(file);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("depth_scale_bias: 0.6\n").find("depth_scale_bias"),
            std::string::npos);
  EXPECT_NE(error_of("depth_misregistration_px: [0.5]\n")
                .find("depth_misregistration_px"),
            std::string::npos);
  EXPECT_NE(error_of("depth_misregistration_px: [80, 0]\n")
                .find("depth_misregistration_px"),
            std::string::npos);
  EXPECT_NE(error_of("depth_field: {static: true}\n"
                     "depth_error: {static: false}\n")
                .find("depth_field.static"),
            std::string::npos);
  EXPECT_NE(error_of("depth_field: {static: true, offset: 1}\n")
                .find("depth_field.offset"),
            std::string::npos);

  // Implausible but valid: warned, naming the key.
  WriteText(file,
            "depth_scale_bias: 1.8e-1\n"
            "depth_misregistration_px: [12, 3]\n");
  const auto warnings = ScenarioWarnings(LoadScenario(file), file.string());
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("depth_scale_bias"), std::string::npos);
  EXPECT_NE(warnings[1].find("depth_misregistration_px"), std::string::npos);
}

TEST(SimDepthErrors, GroundTruthRecordsTheDepthErrors) {
  // Without the new errors the file is the calibration alone (older and
  // bundled ground truths are unchanged), and reads back as the defaults.
  Scenario plain = BuiltinScenario("paper-fixed-camera");
  std::mt19937 r1(18);
  SimTruth t1;
  SimulateObservations(plain, r1, &t1);
  EXPECT_EQ(GroundTruthToYaml(t1), CalibrationToYaml(t1.truth));
  const SimDepthTruth none = SimDepthTruthFromYaml(GroundTruthToYaml(t1), "gt");
  EXPECT_EQ(none.depth_scale_bias, 0.0);
  EXPECT_TRUE(none.depth_misregistration_px.isZero(0));
  EXPECT_FALSE(none.depth_field_static);

  Scenario sc = CleanDepthScenario();
  sc.depth_scale_bias = 0.018;
  sc.depth_misregistration_px = Eigen::Vector2d(0.8, 0.3);
  sc.depth_error.is_static = true;
  TempDir d1, d2;
  for (const fs::path& out : {d1.path() / "s", d2.path() / "s"}) {
    std::mt19937 rng(19);
    WriteSimulatedSession(SimulateSession(sc, rng), out, false);
  }
  for (const std::string f :
       {"session.yaml", "ground_truth.yaml", "color/000.png", "depth/000.png"})
    EXPECT_EQ(ReadText(d1.path() / "s" / f), ReadText(d2.path() / "s" / f))
        << f;
  const fs::path gt = d1.path() / "s" / "ground_truth.yaml";
  const SimDepthTruth t = LoadSimDepthTruth(gt);
  EXPECT_EQ(t.depth_scale_bias, 0.018);
  EXPECT_EQ(t.depth_misregistration_px, Eigen::Vector2d(0.8, 0.3));
  EXPECT_TRUE(t.depth_field_static);
  // The calibration reader accepts the block.
  EXPECT_NO_THROW(LoadCalibration(gt));

  try {
    SimDepthTruthFromYaml("simulated_depth: {depth_scale_bias: x}\n",
                          "gt.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("simulated_depth.depth_scale_bias"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace touchcal
