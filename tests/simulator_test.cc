// The simulator's truth draws, noise models, scenarios, determinism and the
// simulate-session tool.
#include "tests/test_util.h"
#include "touchcal/simulator.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "touchcal/board_alignment.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;


std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const SimArm& FindSimArm(const Scenario& sc, const std::string& name) {
  for (const SimArm& a : sc.arms)
    if (a.name == name) return a;
  throw std::runtime_error("no arm " + name);
}

// ---- truth, touches -------------------------------------------------------

TEST(Simulator, NoiseFreeTouchesAreExact) {
  const Scenario sc = BuiltinScenario("noise-free-fixed");
  std::mt19937 rng(3);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  ASSERT_EQ(obs.arms.size(), 3u);
  for (const ArmObservations& arm : obs.arms) {
    const Rigid3 T_arm_board = FindSimArm(sc, arm.name).T_board_arm.inverse();
    ASSERT_EQ(arm.touches.size(), sc.board.dots.size() + 1);  // + top
    for (const TouchObservation& t : arm.touches) {
      const Eigen::Vector3d p_board =
          t.is_top ? *sc.board.top->xyz : sc.board.dots[t.dot_index].xyz;
      // Tolerance: the touches are written rounded to 1 nm.
      EXPECT_LT((T_arm_board * p_board - t.p_in_arm).norm(), 1e-9);
    }
  }
  // No board error either.
  for (size_t i = 0; i < sc.board.dots.size(); ++i)
    EXPECT_EQ(truth.true_dots[i], sc.board.dots[i].xyz);
}

TEST(Simulator, NoiseFreeCameraObservationsAreExact) {
  for (const std::string name : {"noise-free-fixed", "noise-free-ecm"}) {
    const Scenario sc = BuiltinScenario(name);
    std::mt19937 rng(4);
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    ASSERT_EQ(obs.views.size(), static_cast<size_t>(sc.num_views)) << name;
    for (size_t i = 0; i < obs.views.size(); ++i) {
      const ViewObservations& v = obs.views[i];
      const Rigid3& T = truth.T_camera_board[i];
      EXPECT_TRUE(v.marker_found);
      // Tolerances: round-off of IPPE and of the least-squares plane.
      EXPECT_LT(TranslationError(v.T_camera_board_pnp, T), 1e-9) << name;
      EXPECT_LT(RotationError(v.T_camera_board_pnp, T), 1e-9) << name;
      ASSERT_TRUE(v.plane_in_camera.has_value());
      EXPECT_LT(TranslationError(v.T_camera_board_aligned, T), 1e-9) << name;
      EXPECT_LT(RotationError(v.T_camera_board_aligned, T), 1e-9) << name;
      EXPECT_EQ(v.depth_points.size(),
                static_cast<size_t>(sc.fast_depth_points));
      for (const Eigen::Vector3d& p : v.depth_points)
        EXPECT_LT(std::abs(v.plane_in_camera->SignedDistance(p)), 1e-12);
      if (!sc.camera.IsFixed()) {
        // The recorded tip pose closes the chain
        // T_board_camera = T_board_ECM * T_ECM_tip * T_tip_camera.
        ASSERT_TRUE(v.T_arm_tip.has_value());
        const Rigid3 T_board_camera =
            FindSimArm(sc, "ECM").T_board_arm * *v.T_arm_tip * sc.T_tip_camera;
        EXPECT_LT(TranslationError(T_board_camera, T.inverse()), 1e-8);
        EXPECT_LT(RotationError(T_board_camera, T.inverse()), 1e-9);
      }
    }
  }
}

TEST(Simulator, ArmMountedViewsAreDiverse) {
  const Scenario sc = BuiltinScenario("ecm-mounted");
  ASSERT_GE(sc.num_views, 6);
  std::mt19937 rng(5);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  ASSERT_EQ(truth.T_arm_tip.size(), static_cast<size_t>(sc.num_views));
  // Hand-eye needs rotations about different axes: the largest relative
  // rotation between views is well above a few degrees.
  double max_angle = 0;
  for (size_t i = 0; i < truth.T_arm_tip.size(); ++i)
    for (size_t j = i + 1; j < truth.T_arm_tip.size(); ++j)
      max_angle = std::max(
          max_angle, RotationError(truth.T_arm_tip[i], truth.T_arm_tip[j]));
  EXPECT_GT(max_angle, 20 * M_PI / 180);
  const TransformEstimate* hand_eye = truth.truth.Find("ECM_tip", "camera");
  ASSERT_NE(hand_eye, nullptr);
  for (const std::string arm : {"PSM1", "PSM2", "ECM"})
    EXPECT_NE(truth.truth.Find("board", arm), nullptr) << arm;
  EXPECT_EQ(truth.truth.Find("board", "camera"), nullptr);
}

TEST(Simulator, TouchNoiseHasTheRequestedSpread) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.board_in_plane_error = 0;
  sc.board_flatness_error = 0;
  double sum2 = 0;
  int n = 0;
  std::mt19937 rng(6);
  for (int trial = 0; trial < 100; ++trial) {
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    const ArmObservations& arm = obs.arms[0];
    const SimArm& sa = FindSimArm(sc, arm.name);
    for (const TouchObservation& t : arm.touches) {
      const Eigen::Vector3d p_board =
          t.is_top ? *sc.board.top->xyz : sc.board.dots[t.dot_index].xyz;
      sum2 += (sa.T_board_arm.inverse() * p_board - t.p_in_arm).squaredNorm();
      n += 3;
    }
  }
  const double sigma = std::sqrt(sum2 / n);
  // 2700 scalar draws: the sample sigma is within ~3% (1-sigma 1.4%).
  EXPECT_NEAR(sigma, FindSimArm(sc, "PSM1").touch_noise,
              0.05 * FindSimArm(sc, "PSM1").touch_noise);
}

TEST(Simulator, RepeatedSamplesOutliersAndScale) {
  Scenario sc = BuiltinScenario("noise-free-fixed");
  SimArm& psm1 = sc.arms[0];
  psm1.samples_per_touch = 3;
  psm1.sample_jitter = 2e-4;
  psm1.touch_noise = 1e-3;
  psm1.outliers = 2;
  psm1.outlier_size = 8e-3;
  SimArm& psm2 = sc.arms[1];
  psm2.scale_error = 0.01;
  std::mt19937 rng(7);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  // Repeated readings: 3 per contact, their mean is the measurement.
  for (const TouchObservation& t : obs.arms[0].touches)
    EXPECT_EQ(t.num_samples, 3);
  // Two outliers of PSM1, 8 mm in the board plane.
  ASSERT_EQ(truth.outliers.size(), 2u);
  const Rigid3 T_arm_board = psm1.T_board_arm.inverse();
  for (const SimTruth::Outlier& o : truth.outliers) {
    EXPECT_EQ(o.arm, "PSM1");
    EXPECT_NEAR(o.displacement_in_board.norm(), 8e-3, 1e-12);
    EXPECT_EQ(o.displacement_in_board.z(), 0.0);
    for (const TouchObservation& t : obs.arms[0].touches) {
      if (t.is_top || sc.board.dots[t.dot_index].id != o.dot) continue;
      const Eigen::Vector3d err =
          t.p_in_arm - T_arm_board * sc.board.dots[t.dot_index].xyz;
      // 8 mm displacement plus ~1.7 mm (3-sigma-ish) of contact noise.
      EXPECT_GT(err.norm(), 8e-3 - 4e-3);
      EXPECT_LT(err.norm(), 8e-3 + 4e-3);
    }
  }
  // Scale error: PSM2's noise-free reports are (1 + e) times the truth.
  const Rigid3 T_psm2_board = psm2.T_board_arm.inverse();
  for (const TouchObservation& t : obs.arms[1].touches) {
    const Eigen::Vector3d p_board =
        t.is_top ? *sc.board.top->xyz : sc.board.dots[t.dot_index].xyz;
    EXPECT_LT((t.p_in_arm - 1.01 * (T_psm2_board * p_board)).norm(), 2e-9);
  }
}

TEST(Simulator, RepeatedSamplesShareTheContactError) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.has_camera = false;
  for (SimArm& a : sc.arms) {
    a.samples_per_touch = 3;
    a.sample_jitter = 1e-4;
    a.touch_noise = 1e-3;
  }
  std::mt19937 rng(8);
  double spread2 = 0, mean_err2 = 0;
  int n_spread = 0, n_mean = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const SimulatedSession sim = SimulateSession(sc, rng);
    for (const Arm& arm : sim.session.arms) {
      const Rigid3 T_arm_board = FindSimArm(sc, arm.name).T_board_arm.inverse();
      for (const Touch& t : arm.touches) {
        ASSERT_EQ(t.samples.size(), 3u);
        const Eigen::Vector3d m = t.Mean();
        for (const auto& s : t.samples) spread2 += (s - m).squaredNorm();
        n_spread += 3 * 2;  // 3 axes, 2 dof per axis around the mean
        const Eigen::Vector3d p_board =
            t.is_top ? *sc.board.top->xyz
                     : sim.truth.true_dots[sc.board.DotIndex(t.dot)];
        mean_err2 += (m - T_arm_board * p_board).squaredNorm();
        n_mean += 3;
      }
    }
  }
  // The readings' spread is the jitter (0.1 mm); the mean's error is the
  // contact error (1 mm), not 1 mm / sqrt(3). Tolerances: >1000 draws each.
  EXPECT_NEAR(std::sqrt(spread2 / n_spread), 1e-4, 0.1e-4);
  EXPECT_NEAR(std::sqrt(mean_err2 / n_mean), std::sqrt(1e-6 + 1e-8 / 3),
              0.1e-3);
}

TEST(Simulator, FastModeCornerAndDepthNoise) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.correlated_depth = false;
  sc.fast_quantize_depth = false;
  sc.num_views = 1;
  std::mt19937 rng(9);
  double corner2 = 0, depth_mean = 0, depth2 = 0;
  int nc = 0, nd = 0;
  for (int trial = 0; trial < 50; ++trial) {
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    const ViewObservations& v = obs.views[0];
    const Rigid3& T = truth.T_camera_board[0];
    const Eigen::Vector3d n = T.rotation().col(2);
    const double s = sc.board.marker.size;
    const std::array<Eigen::Vector3d, 4> corners = {
        Eigen::Vector3d(-s / 2, s / 2, 0), Eigen::Vector3d(s / 2, s / 2, 0),
        Eigen::Vector3d(s / 2, -s / 2, 0), Eigen::Vector3d(-s / 2, -s / 2, 0)};
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = T * corners[k];
      const Eigen::Vector2d px(615 * p.x() / p.z() + 320,
                               615 * p.y() / p.z() + 240);
      corner2 += (v.corners_px[k] - px).squaredNorm();
      nc += 2;
    }
    for (const Eigen::Vector3d& p : v.depth_points) {
      // Depth error along the ray: measured z minus the plane's z on the ray.
      const double z_true = n.dot(T.t) / n.dot(p / p.z());
      const double e = (p.z() - z_true) / sc.camera.depth.SigmaZ(z_true, 615);
      depth_mean += e;
      depth2 += e * e;
      ++nd;
      // In the kept region: outside the marker, inside the radius.
      const Eigen::Vector3d pb = T.inverse() * (p * (z_true / p.z()));
      EXPECT_LE(pb.head<2>().norm(), sc.fast_depth_radius + 1e-9);
      EXPECT_GT(pb.head<2>().cwiseAbs().maxCoeff(),
                s / 2 + sc.fast_depth_margin - 1e-9);
    }
  }
  // 400 draws: sample sigma within ~10% (1-sigma 3.5%).
  EXPECT_NEAR(std::sqrt(corner2 / nc), sc.corner_noise_px,
              0.1 * sc.corner_noise_px);
  depth_mean /= nd;
  EXPECT_LT(std::abs(depth_mean), 0.02);  // 100k draws
  EXPECT_NEAR(std::sqrt(depth2 / nd - depth_mean * depth_mean), 1.0, 0.02);
}

TEST(Simulator, FastModeUsesTheSharedAlignment) {
  const Scenario sc = BuiltinScenario("paper-fixed-camera");
  std::mt19937 rng(10);
  const Observations obs = SimulateObservations(sc, rng, nullptr);
  for (const ViewObservations& v : obs.views) {
    ASSERT_TRUE(v.plane_in_camera.has_value());
    const Rigid3 aligned =
        AlignPoseToPlane(v.T_camera_board_pnp, *v.plane_in_camera);
    EXPECT_EQ(aligned.t, v.T_camera_board_aligned.t);
    // The plane faces the camera and the aligned board normal is the plane's.
    EXPECT_GT(v.plane_in_camera->d, 0);
    EXPECT_LT(
        (v.T_camera_board_aligned.rotation().col(2) - v.plane_in_camera->normal)
            .norm(),
        1e-12);
    EXPECT_LT(
        std::abs(v.plane_in_camera->SignedDistance(v.T_camera_board_aligned.t)),
        1e-12);
  }
}

TEST(BoardAlignment, HandComputedCase) {
  // Camera looking straight down at a board 0.3 m away; PnP tilted by 0.1
  // rad about the board's x axis and 5 mm too far; the plane is the truth.
  const Rigid3 T_true(
      Eigen::Matrix3d(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
      Eigen::Vector3d(0.01, 0.02, 0.3));
  const Rigid3 T_pnp(
      T_true.rotation() *
          Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix(),
      T_true.t * (0.305 / 0.3));
  Plane plane;
  plane.normal = Eigen::Vector3d(0, 0, 1);  // pointing away: gets flipped
  plane.d = -0.3;
  const Rigid3 aligned = AlignPoseToPlane(T_pnp, plane);
  // x axis unchanged (it is in the plane already), the normal restored, the
  // centre slid back along its ray onto z = 0.3.
  EXPECT_LT(RotationError(aligned, T_true), 1e-12);
  EXPECT_LT((aligned.t - T_true.t).norm(), 1e-12);
  // A ray parallel to the plane cannot be aligned.
  Plane side;
  side.normal = Eigen::Vector3d(1, 0, 0);
  side.d = 1.0;
  EXPECT_THROW(AlignPoseToPlane(Rigid3(Eigen::Matrix3d::Identity(),
                                       Eigen::Vector3d(0, 0, 0.3)),
                                side),
               CalibrationError);
}

// ---- both modes, determinism ---------------------------------------------

TEST(Simulator, BothModesDrawTheSameTruth) {
  Scenario sc = BuiltinScenario("ecm-mounted");
  sc.num_views = 2;
  sc.supersample = 1;  // speed; the truth does not depend on it
  std::mt19937 a(42), b(42);
  const SimulatedSession sim = SimulateSession(sc, a);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, b, &truth);
  EXPECT_EQ(CalibrationToYaml(sim.truth.truth), CalibrationToYaml(truth.truth));
  ASSERT_EQ(sim.truth.T_camera_board.size(), truth.T_camera_board.size());
  for (size_t i = 0; i < truth.T_camera_board.size(); ++i) {
    EXPECT_EQ(sim.truth.T_camera_board[i].t, truth.T_camera_board[i].t);
    EXPECT_EQ(sim.truth.depth_fields[i].offset, truth.depth_fields[i].offset);
    EXPECT_EQ(sim.session.views[i].arm_pose->t, obs.views[i].T_arm_tip->t);
  }
  const auto arms = ObserveArms(sim.session);
  ASSERT_EQ(arms.size(), obs.arms.size());
  for (size_t k = 0; k < arms.size(); ++k)
    for (size_t t = 0; t < arms[k].touches.size(); ++t)
      EXPECT_EQ(arms[k].touches[t].p_in_arm, obs.arms[k].touches[t].p_in_arm);
}

TEST(Simulator, CorrelatedFieldSwitchKeepsOtherDraws) {
  Scenario on = BuiltinScenario("paper-fixed-camera");
  Scenario off = on;
  off.correlated_depth = false;
  std::mt19937 a(1), b(1);
  SimTruth ta, tb;
  const Observations oa = SimulateObservations(on, a, &ta);
  const Observations ob = SimulateObservations(off, b, &tb);
  EXPECT_NE(ta.depth_fields[0].offset, 0.0);
  EXPECT_EQ(tb.depth_fields[0].offset, 0.0);
  EXPECT_EQ(oa.arms[0].touches[0].p_in_arm, ob.arms[0].touches[0].p_in_arm);
  EXPECT_EQ(oa.views[0].corners_px[0], ob.views[0].corners_px[0]);
  // Same draws, so the points differ only by the field (quantised to 1 mm,
  // so not every point moves).
  ASSERT_EQ(oa.views[0].depth_points.size(), ob.views[0].depth_points.size());
  int moved = 0;
  for (size_t i = 0; i < oa.views[0].depth_points.size(); ++i)
    moved += oa.views[0].depth_points[i] != ob.views[0].depth_points[i];
  EXPECT_GT(moved, 100);
}

TEST(Simulator, SameSeedGivesByteIdenticalFiles) {
  Scenario sc = BuiltinScenario("hard");
  sc.num_views = 1;
  TempDir d1, d2, d3;
  for (const auto& [dir, seed] : {std::pair<fs::path, int>{d1.path() / "s", 5},
                                  {d2.path() / "s", 5},
                                  {d3.path() / "s", 6}}) {
    std::mt19937 rng(seed);
    WriteSimulatedSession(SimulateSession(sc, rng), dir, false);
  }
  for (const std::string f : {"session.yaml", "ground_truth.yaml",
                              "color/000.png", "depth/000.png"}) {
    const std::string a = ReadFile(d1.path() / "s" / f);
    ASSERT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, ReadFile(d2.path() / "s" / f)) << f;
    EXPECT_NE(a, ReadFile(d3.path() / "s" / f)) << f;
  }
}

// A write that fails part-way leaves the old session exactly as it was (the
// new one is built in a temporary folder and swapped in only when
// complete), and a folder the call would have created does not appear; no
// temporary is left beside either.
TEST(Simulator, FailedWriteLeavesNoHalfSession) {
  Scenario sc = BuiltinScenario("hard");
  sc.num_views = 2;
  std::mt19937 rng(5);
  const SimulatedSession sim = SimulateSession(sc, rng);
  TempDir d;
  const fs::path dir = d.path() / "s";
  WriteSimulatedSession(sim, dir, false);
  ASSERT_NO_THROW(LoadSession(dir));
  const std::string old_yaml = ReadFile(dir / "session.yaml");
  const std::string old_png = ReadFile(dir / "color" / "001.png");
  auto entries = [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(d.path())) {
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  };

  // The new session fails after view 0 was written (view 1's image is not
  // encodable): over the old one, it is unchanged.
  SimulatedSession broken = sim;
  broken.session.name = "broken";
  broken.color[1] = cv::Mat();
  EXPECT_ANY_THROW(WriteSimulatedSession(broken, dir, true));
  EXPECT_EQ(ReadFile(dir / "session.yaml"), old_yaml);
  EXPECT_EQ(ReadFile(dir / "color" / "001.png"), old_png);
  EXPECT_NO_THROW(ValidateSessionImages(LoadSession(dir)));
  EXPECT_EQ(entries(), std::vector<std::string>{"s"});

  // Into a new folder: the folder does not appear.
  const fs::path fresh = d.path() / "fresh";
  EXPECT_ANY_THROW(WriteSimulatedSession(broken, fresh, false));
  EXPECT_FALSE(fs::exists(fresh));
  EXPECT_EQ(entries(), std::vector<std::string>{"s"});

  // A folder holding something touchcal did not write is not replaced.
  fs::create_directories(dir / "color" / "mine");
  EXPECT_THROW(WriteSimulatedSession(sim, dir, true), OutputError);
  EXPECT_TRUE(fs::is_directory(dir / "color" / "mine"));
  EXPECT_EQ(ReadFile(dir / "session.yaml"), old_yaml);
}

TEST(Simulator, WrittenSessionLoadsAndValidates) {
  Scenario sc = BuiltinScenario("ecm-mounted");
  sc.num_views = 2;
  sc.supersample = 2;
  TempDir dir;
  std::mt19937 rng(3);
  const SimulatedSession sim = SimulateSession(sc, rng);
  WriteSimulatedSession(sim, dir.path(), false);
  const Session loaded = LoadSession(dir.path());
  ValidateSessionImages(loaded);
  EXPECT_EQ(SessionToYaml(loaded), SessionToYaml(sim.session));
  ASSERT_TRUE(loaded.camera.has_value());
  EXPECT_EQ(loaded.camera->mount, "ECM");
  ASSERT_TRUE(loaded.views[1].arm_pose.has_value());
  const Calibration gt = LoadCalibration(dir.path() / "ground_truth.yaml");
  EXPECT_EQ(gt.method, "truth");
  EXPECT_NE(gt.Find("ECM_tip", "camera"), nullptr);
  // Not empty any more: refused without overwrite, nothing changed.
  const std::string before = ReadFile(dir.path() / "session.yaml");
  std::mt19937 rng2(4);
  EXPECT_THROW(
      WriteSimulatedSession(SimulateSession(sc, rng2), dir.path(), false),
      OutputError);
  EXPECT_EQ(before, ReadFile(dir.path() / "session.yaml"));
}

// ground_truth.yaml holds the true pose of every view: the board projected
// through it lands on the marker corners detected in the rendered images,
// the true tip pose closes the chain board -> ECM -> tip -> camera, and the
// recorded tip pose differs from it by the simulated kinematic noise.
TEST(Simulator, GroundTruthHasThePerViewTruePoses) {
  Scenario sc = BuiltinScenario("ecm-mounted");
  sc.num_views = 4;
  ASSERT_GT(sc.arm_pose_noise_t, 0);
  TempDir dir;
  std::mt19937 rng(17);
  const SimulatedSession sim = SimulateSession(sc, rng);
  WriteSimulatedSession(sim, dir.path(), false);

  const fs::path gt_file = dir.path() / "ground_truth.yaml";
  const std::string text = ReadFile(gt_file);
  const Calibration gt = LoadCalibration(gt_file);
  // Exact round trip of the file, views included.
  EXPECT_EQ(CalibrationToYaml(gt), text);
  ASSERT_EQ(gt.views.size(), 4u);

  const Session session = LoadSession(dir.path());
  const Observations obs = Observe(session);
  ASSERT_EQ(obs.views.size(), 4u);
  const TransformEstimate* board_ecm = gt.Find("board", "ECM");
  const TransformEstimate* tip_camera = gt.Find("ECM_tip", "camera");
  ASSERT_NE(board_ecm, nullptr);
  ASSERT_NE(tip_camera, nullptr);
  const auto corners = MarkerCornersInBoard(session.board.marker.size);
  double worst_px = 0;
  for (size_t i = 0; i < gt.views.size(); ++i) {
    const ViewTruth& v = gt.views[i];
    EXPECT_EQ(v.view, static_cast<int>(i));
    ASSERT_TRUE(obs.views[i].marker_found) << "view " << i;
    const Rigid3 T_camera_board = v.T_board_camera.inverse();
    std::vector<Eigen::Vector3d> p;
    for (const auto& c : corners) p.push_back(T_camera_board * c);
    const auto px = ProjectPoints(p, session.camera->color);
    for (int k = 0; k < 4; ++k) {
      const double e = (px[k] - obs.views[i].corners_px[k]).norm();
      EXPECT_LT(e, 0.5) << "view " << i << " corner " << k;
      worst_px = std::max(worst_px, e);
    }
    // The chain closes with the true tip pose ...
    ASSERT_TRUE(v.T_arm_tip.has_value()) << "view " << i;
    const Rigid3 chain =
        board_ecm->T_parent_child * *v.T_arm_tip * tip_camera->T_parent_child;
    EXPECT_LT(TranslationError(chain, v.T_board_camera), 1e-9);
    EXPECT_LT(RotationError(chain, v.T_board_camera), 1e-9);
    // ... and the recorded one is that pose with the kinematic noise.
    ASSERT_TRUE(session.views[i].arm_pose.has_value());
    EXPECT_GT(TranslationError(*session.views[i].arm_pose, *v.T_arm_tip), 1e-7);
    EXPECT_LT(TranslationError(*session.views[i].arm_pose, *v.T_arm_tip),
              10 * sc.arm_pose_noise_t);
  }
  std::printf("true pose vs detected corners: worst %.3f px\n", worst_px);
}

// A fixed camera's views all have the camera's pose and no tip pose.
TEST(Simulator, FixedCameraGroundTruthViews) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  std::mt19937 rng(5);
  SimTruth truth;
  SimulateObservations(sc, rng, &truth);
  ASSERT_EQ(truth.truth.views.size(), static_cast<size_t>(sc.num_views));
  for (const ViewTruth& v : truth.truth.views) {
    EXPECT_FALSE(v.T_arm_tip.has_value());
    EXPECT_LT(TranslationError(v.T_board_camera, sc.T_board_camera), 1e-12);
  }
  const Calibration back = CalibrationFromYaml(CalibrationToYaml(truth.truth));
  ASSERT_EQ(back.views.size(), truth.truth.views.size());
  EXPECT_EQ(CalibrationToYaml(back), CalibrationToYaml(truth.truth));
}

// ---- scenarios --------------------------------------------------------------

TEST(Scenario, BuiltinsAreValidAndAsSpecified) {
  for (const std::string& name : BuiltinScenarioNames()) {
    const Scenario sc = BuiltinScenario(name);
    EXPECT_EQ(sc.name, name);
    EXPECT_NO_THROW(ValidateScenario(sc, name));
  }
  const Scenario paper = BuiltinScenario("paper-fixed-camera");
  ASSERT_EQ(paper.board.dots.size(), 8u);
  EXPECT_NEAR(paper.board.dots[0].xyz.x(), 0.05, 1e-12);
  EXPECT_NEAR(paper.board.dots[2].xyz.y(), 0.05, 1e-12);
  EXPECT_EQ(paper.board.marker.size, 0.030);
  // Camera about 30 cm above the board, tilted 10-20 degrees.
  const Rigid3& T = paper.T_board_camera;
  const double tilt = std::acos(-T.rotation().col(2).z());
  EXPECT_GT(tilt, 10 * M_PI / 180);
  EXPECT_LT(tilt, 20 * M_PI / 180);
  EXPECT_NEAR(T.t.norm(), 0.30, 0.02);
  const Scenario hard = BuiltinScenario("hard");
  EXPECT_EQ(hard.camera.depth.scale, 1e-4);
  EXPECT_TRUE(hard.camera.color.HasDistortion());
  EXPECT_EQ(hard.arms[0].outliers, 1);
  EXPECT_EQ(hard.arms[0].samples_per_touch, 3);
  EXPECT_THROW(BuiltinScenario("no-such-scenario"), InputError);
}

TEST(Scenario, FileOverridesTheBase) {
  TempDir dir;
  const fs::path file = dir.path() / "mine.yaml";
  std::ofstream(file) << R"(base: paper-fixed-camera
name: mine
num_views: 2
correlated_depth: false
depth_error: {offset_sigma: 1.0e-4}
camera:
  color: {distortion: [0.05, -0.1, 0, 0, 0]}
  depth: {scale: 2.5e-4}
  pose: {look_at: {eye: [0.0, -0.05, 0.3], target: [0, 0, 0], roll_deg: 10}}
all_arms: {touch_noise: 2.0e-3, touch_sigma: 2.0e-3}
remove_arms: [PSM2]
arms:
  - {name: PSM1, outliers: 1, touched_dots: [0, 2, 4, 6]}
  - {name: PSM3, T_board_arm: {xyz: [0.1, 0.2, 0.1], quat_xyzw: [0, 0, 0, 1]}}
)";
  const Scenario sc = ResolveScenario(file.string());
  EXPECT_EQ(sc.name, "mine");
  EXPECT_EQ(sc.num_views, 2);
  EXPECT_FALSE(sc.correlated_depth);
  EXPECT_EQ(sc.depth_error.offset_sigma, 1e-4);
  EXPECT_EQ(sc.camera.color.distortion[0], 0.05);
  EXPECT_EQ(sc.camera.depth.scale, 2.5e-4);
  EXPECT_NEAR(sc.T_board_camera.t.y(), -0.05, 1e-15);
  ASSERT_EQ(sc.arms.size(), 3u);
  EXPECT_EQ(sc.arms[0].name, "PSM1");
  EXPECT_EQ(sc.arms[0].touch_noise, 2e-3);
  EXPECT_EQ(sc.arms[0].outliers, 1);
  EXPECT_EQ(sc.arms[0].touched_dots.size(), 4u);
  EXPECT_EQ(sc.arms[1].name, "ECM");
  EXPECT_EQ(sc.arms[2].name, "PSM3");
  std::mt19937 rng(1);
  const Observations obs = SimulateObservations(sc, rng, nullptr);
  EXPECT_EQ(obs.arms[0].touches.size(), 5u);  // 4 dots + top
}

struct BadScenario {
  const char* text;
  const char* field;  // expected InputError::field()
};

class BadScenarioTest : public ::testing::TestWithParam<BadScenario> {};

TEST_P(BadScenarioTest, ThrowsInputErrorNamingTheField) {
  TempDir dir;
  const fs::path file = dir.path() / "bad.yaml";
  std::ofstream(file) << GetParam().text;
  try {
    LoadScenario(file);
    FAIL() << "no error for: " << GetParam().text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), GetParam().field) << e.what();
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scenario, BadScenarioTest,
    ::testing::Values(
        BadScenario{"base: nope\n", "base"},
        BadScenario{"num_veiws: 3\n", "num_veiws"},
        BadScenario{"num_views: three\n", "num_views"},
        BadScenario{"num_views: 0\n", "num_views"},
        BadScenario{"depth_error: {offset: 1}\n", "depth_error.offset"},
        BadScenario{"camera: {mount: PSM9}\n", "camera.mount"},
        BadScenario{"camera: {depth: {scale: -1}}\n", "camera.depth.scale"},
        BadScenario{"camera: {color: {distortion: [1, 2]}}\n",
                    "camera.color.distortion"},
        BadScenario{
            "camera: {tip_pose: {xyz: [0, 0, 0], quat_xyzw: [1, 1, 0, 0]}}\n",
            "camera.tip_pose.quat_xyzw"},
        BadScenario{"arms: [{name: PSM4}]\n", "arms[0].T_board_arm"},
        BadScenario{"arms: [{name: PSM1, outliers: 20}]\n", "arms[0].outliers"},
        BadScenario{"arms: [{name: PSM1, touched_dots: [0, 42]}]\n",
                    "arms[0].touched_dots"},
        BadScenario{"remove_arms: [PSM7]\n", "remove_arms[0]"},
        BadScenario{"board: {marker: {dictionary: DICT_9X9_1}}\n",
                    "board.marker.dictionary"},
        BadScenario{"board: {dots: [{id: 1, xyz: [0, 0, 0]}, {id: 1, xyz: [1, "
                    "0, 0]}]}\n",
                    "board.dots"},
        BadScenario{"[1, 2, 3]\n", "(top level)"}));

TEST(Scenario, MissingFile) {
  EXPECT_THROW(LoadScenario("/nonexistent/scenario.yaml"), InputError);
  EXPECT_THROW(ResolveScenario("/nonexistent/scenario.yaml"), InputError);
}

// ---- the tool ---------------------------------------------------------------

int RunTool(const std::string& args) {
  const std::string tool =
      std::string(TOUCHCAL_BINARY_DIR) + "/bin/simulate-session";
  const int status = std::system((tool + " " + args + " 2>/dev/null").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SimulateSessionTool, WritesRefusesAndReportsErrors) {
  ASSERT_TRUE(
      fs::exists(std::string(TOUCHCAL_BINARY_DIR) + "/bin/simulate-session"))
      << "build the simulate-session target first";
  TempDir dir;
  const fs::path out = dir.path() / "out";
  const std::string base =
      "--scenario paper-fixed-camera --num_views 1 --supersample 1 ";
  EXPECT_EQ(RunTool(base + "--seed 3 --output " + out.string()), 0);
  EXPECT_NO_THROW(ValidateSessionImages(LoadSession(out)));
  const std::string before = ReadFile(out / "color/000.png");
  // Non-empty output without --force: refused (usage/output error), untouched.
  EXPECT_EQ(RunTool(base + "--seed 4 --output " + out.string()), 2);
  EXPECT_EQ(before, ReadFile(out / "color/000.png"));
  EXPECT_EQ(RunTool(base + "--seed 4 --force --output " + out.string()), 0);
  EXPECT_NE(before, ReadFile(out / "color/000.png"));
  // Bad scenario and bad override: invalid input.
  EXPECT_EQ(RunTool("--scenario nope --output " + (dir.path() / "x").string()),
            3);
  EXPECT_EQ(RunTool(base + "--distortion 1,2 --output " +
                    (dir.path() / "y").string()),
            2);
  EXPECT_FALSE(fs::exists(dir.path() / "x"));
  // Missing arguments: usage.
  EXPECT_EQ(RunTool("--scenario paper-fixed-camera"), 2);
  // Fast mode.
  const fs::path fast = dir.path() / "fast";
  EXPECT_EQ(RunTool("--scenario ecm-mounted --fast --seed 1 --output " +
                    fast.string()),
            0);
  EXPECT_TRUE(fs::exists(fast / "observations.yaml"));
  EXPECT_NO_THROW(LoadCalibration(fast / "ground_truth.yaml"));
}

}  // namespace
}  // namespace touchcal

namespace touchcal {
namespace {

// The warning about field (empty when there is none).
std::string WarningAbout(const std::vector<std::string>& warnings,
                         const std::string& field) {
  for (const auto& w : warnings) {
    if (w.find(field) != std::string::npos) return w;
  }
  return "";
}

TEST(ScenarioWarnings, BuiltinsArePlausible) {
  for (const std::string& name : BuiltinScenarioNames()) {
    EXPECT_TRUE(ScenarioWarnings(BuiltinScenario(name), name).empty())
        << name << ": " << ScenarioWarnings(BuiltinScenario(name), name)[0];
  }
}

TEST(ScenarioWarnings, NameTheFieldAndTheLikelyUnitMistake) {
  Scenario s = BuiltinScenario("ecm-mounted");
  s.arms[1].touch_noise = 1.0;  // 1 mm written as metres
  s.corner_noise_px = 8;
  s.camera.depth.subpixel = 2;
  s.camera_distance = 300;   // mm
  s.arm_pose_noise_r = 0.5;  // degrees written as radians
  const auto warnings = ScenarioWarnings(s, "my.yaml");
  EXPECT_EQ(warnings.size(), 5u);
  const std::string touch = WarningAbout(warnings, "arms[1].touch_noise");
  EXPECT_NE(touch.find("my.yaml"), std::string::npos) << touch;
  EXPECT_NE(touch.find(s.arms[1].name), std::string::npos) << touch;
  EXPECT_NE(touch.find("metres"), std::string::npos) << touch;
  EXPECT_NE(touch.find("mm"), std::string::npos) << touch;
  EXPECT_NE(WarningAbout(warnings, "corner_noise_px").find("px"),
            std::string::npos);
  EXPECT_NE(WarningAbout(warnings, "camera.depth.subpixel"), "");
  EXPECT_NE(WarningAbout(warnings, "camera_distance").find("0.3 m"),
            std::string::npos)
      << WarningAbout(warnings, "camera_distance");
  EXPECT_NE(WarningAbout(warnings, "arm_pose_noise_r").find("degrees"),
            std::string::npos);
  // The same values at their plausible limits: no warning.
  s = BuiltinScenario("ecm-mounted");
  s.arms[1].touch_noise = 0.010;
  s.corner_noise_px = 5;
  s.camera.depth.subpixel = 1;
  s.camera_distance = 0.05;
  EXPECT_TRUE(ScenarioWarnings(s, "my.yaml").empty());
  s.camera_distance = 0.04;  // 4 cm: too close
  EXPECT_NE(WarningAbout(ScenarioWarnings(s, "my.yaml"), "camera_distance"),
            "");
}

}  // namespace
}  // namespace touchcal
