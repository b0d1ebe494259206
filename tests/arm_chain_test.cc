// Camera-only sessions through an arm: a camera on an arm looking at a fixed
// chessboard (eye-in-hand) and a fixed camera looking at a chessboard on an
// arm's tip (eye-to-hand), with no touches. Observation-level simulations
// with fixed seeds: exact recovery, honest covariance (NEES) and the refined
// result against OpenCV's hand-eye methods on the same sessions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>

#include "touchcal/closed_form.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/refine.h"

namespace touchcal {
namespace {

constexpr int kNx = 9, kNy = 6;
constexpr double kSquare = 0.0236;
constexpr int kViews = 8;

struct World {
  bool target_on_arm = false;
  Rigid3 T_arm_board;   // eye-in-hand: the fixed board in the arm base
  Rigid3 T_tip_camera;  // eye-in-hand: the hand-eye transform
  Rigid3 T_arm_camera;  // eye-to-hand: the fixed camera in the arm base
  Rigid3 T_tip_board;   // eye-to-hand: the board on the tip
};

Camera TestCamera() {
  Camera c;
  c.color.fx = c.color.fy = 607.6;
  c.color.cx = 323.5;
  c.color.cy = 243.3;
  c.corner_sigma_px = 0.3;
  return c;
}

Board Chessboard(bool on_arm) {
  Board b;
  b.target.type = "chessboard";
  b.target.nx = kNx;
  b.target.ny = kNy;
  b.target.square = kSquare;
  b.mount = on_arm ? "robot" : "fixed";
  return b;
}

// Board centre (board frame) of the 9 x 6 corner grid.
Eigen::Vector3d BoardCentre() {
  return Eigen::Vector3d(0.5 * (kNx - 1) * kSquare, -0.5 * (kNy - 1) * kSquare,
                         0);
}

Eigen::Matrix3d LookAt(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  return R;
}

// Views: the camera 0.3-0.5 m from the board centre, looking at it from
// directions within ~35 deg of its normal, with a random roll; the arm pose
// follows from the world's fixed transforms.
Observations MakeObservations(const World& w, int num_views, double noise_px,
                              std::mt19937& rng, double pose_noise_t = 0,
                              double pose_noise_r = 0) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n(0, 1);
  Observations obs;
  obs.board = Chessboard(w.target_on_arm);
  obs.camera = TestCamera();
  if (!w.target_on_arm) obs.camera->mount = "robot";
  obs.arms.push_back({"robot", 1e-3, {}});
  const Eigen::Vector3d centre = BoardCentre();
  for (int i = 0; i < num_views; ++i) {
    // Camera pose relative to the board.
    const Eigen::Vector3d dir =
        Eigen::Vector3d(0.6 * u(rng), 0.6 * u(rng), 1).normalized();
    const double dist = 0.4 + 0.1 * u(rng);
    const Eigen::Vector3d eye = centre + dist * dir;
    Eigen::Matrix3d R_board_camera = LookAt(centre - eye);
    R_board_camera =
        R_board_camera * Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitZ())
                             .toRotationMatrix();
    const Rigid3 T_board_camera(R_board_camera, eye);
    const Rigid3 T_camera_board = T_board_camera.inverse();
    ViewObservations v;
    v.view_index = i;
    v.marker_found = true;
    // Arm pose from the chain.
    if (w.target_on_arm) {
      // T_arm_camera = T_arm_tip * T_tip_board * T_board_camera.
      v.T_arm_tip = w.T_arm_camera * T_camera_board * w.T_tip_board.inverse();
    } else {
      // T_arm_board * T_board_camera = T_arm_tip * T_tip_camera.
      v.T_arm_tip = w.T_arm_board * T_board_camera * w.T_tip_camera.inverse();
    }
    // The robot records its pose with an error (kinematics).
    Vector6d e;
    for (int k = 0; k < 3; ++k) e[k] = pose_noise_t * n(rng);
    for (int k = 3; k < 6; ++k) e[k] = pose_noise_r * n(rng);
    v.T_arm_tip = Perturb(*v.T_arm_tip, e);
    for (int k = 0; k < kNx * kNy; ++k) {
      TargetPoint p;
      p.id = k;
      p.p_board = Eigen::Vector3d((k % kNx) * kSquare, -(k / kNx) * kSquare, 0);
      const Eigen::Vector3d q = T_camera_board * p.p_board;
      const auto px = ProjectPoints({q}, obs.camera->color)[0];
      p.px = px + noise_px * Eigen::Vector2d(n(rng), n(rng));
      v.target_points.push_back(p);
    }
    // The per-view pose the front end would compute: planar PnP on the
    // noisy points.
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& p : v.target_points) {
      object.emplace_back(p.p_board.x(), p.p_board.y(), p.p_board.z());
      image.emplace_back(p.px.x(), p.px.y());
    }
    cv::Mat rvec, tvec;
    cv::solvePnP(object, image, obs.camera->color.CameraMatrix(),
                 obs.camera->color.DistortionCoeffs(), rvec, tvec, false,
                 cv::SOLVEPNP_IPPE);
    v.T_camera_board_pnp = Rigid3::FromRotationVector(
        Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
        Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
    v.T_camera_board_aligned = v.T_camera_board_pnp;
    obs.views.push_back(v);
  }
  return obs;
}

World MakeWorld(bool target_on_arm) {
  World w;
  w.target_on_arm = target_on_arm;
  w.T_arm_board = Rigid3::FromRotationVector(Eigen::Vector3d(2.2, -2.2, 0.02),
                                             Eigen::Vector3d(0.54, 0.12, 0.09));
  w.T_tip_camera = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.002, 0.009, 1.58), Eigen::Vector3d(0.058, -0.034, -0.042));
  w.T_arm_camera = Rigid3::FromRotationVector(Eigen::Vector3d(1.9, 0.3, -0.4),
                                              Eigen::Vector3d(1.2, 0.1, 0.6));
  w.T_tip_board = Rigid3::FromRotationVector(Eigen::Vector3d(0.1, -0.2, 0.3),
                                             Eigen::Vector3d(0.02, -0.05, 0.12));
  return w;
}

// The unknowns as they appear in results.
std::vector<TransformEstimate> Truth(const World& w) {
  if (w.target_on_arm)
    return {{"robot", "camera", w.T_arm_camera, std::nullopt},
            {"robot_tip", "board", w.T_tip_board, std::nullopt}};
  return {{"board", "robot", w.T_arm_board.inverse(), std::nullopt},
          {"robot_tip", "camera", w.T_tip_camera, std::nullopt}};
}

class ArmChainTest : public ::testing::TestWithParam<bool> {};

TEST_P(ArmChainTest, NoiseFreeRecoveryByEverySeedAndRefined) {
  const World w = MakeWorld(GetParam());
  std::mt19937 rng(5);
  const Observations obs = MakeObservations(w, 8, 0.0, rng);
  for (const std::string& method : AvailableSeedMethods(obs)) {
    if (method == "opencv-andreff" || method == "opencv-li") continue;  // see docs/accuracy.md
    SCOPED_TRACE(method);
    const Calibration c = SolveSeedMethod(obs, method);
    for (const auto& t : Truth(w)) {
      const TransformEstimate* e = c.Find(t.parent, t.child);
      ASSERT_NE(e, nullptr) << t.parent << " <- " << t.child;
      EXPECT_LT(TranslationError(e->T_parent_child, t.T_parent_child), 1e-6);
      EXPECT_LT(RotationError(e->T_parent_child, t.T_parent_child), 1e-6);
    }
  }
  PipelineOptions options;
  const Calibration refined = CalibrateObservations(obs, options);
  EXPECT_EQ(refined.status, SolveStatus::kConverged);
  EXPECT_EQ(refined.reference, GetParam() ? "robot" : "board");
  for (const auto& t : Truth(w)) {
    const TransformEstimate* e = refined.Find(t.parent, t.child);
    ASSERT_NE(e, nullptr) << t.parent << " <- " << t.child;
    EXPECT_LT(TranslationError(e->T_parent_child, t.T_parent_child), 1e-8);
    EXPECT_LT(RotationError(e->T_parent_child, t.T_parent_child), 1e-8);
    ASSERT_TRUE(e->covariance.has_value());
  }
}

// Many views: the solver and the covariance switch to their sparse paths
// (Schur complement, sparse QR) above 150 parameters; the result must be as
// exact, and 40 views must be more certain than 8.
TEST_P(ArmChainTest, ManyViewsTakeTheSparsePathAndStayExact) {
  const World w = MakeWorld(GetParam());
  std::mt19937 rng(9);
  PipelineOptions options;
  const Calibration few = CalibrateObservations(MakeObservations(w, 8, 0.0, rng), options);
  const Calibration many = CalibrateObservations(MakeObservations(w, 40, 0.0, rng), options);
  ASSERT_EQ(many.status, SolveStatus::kConverged);
  for (const auto& t : Truth(w)) {
    const TransformEstimate* e = many.Find(t.parent, t.child);
    const TransformEstimate* f = few.Find(t.parent, t.child);
    ASSERT_NE(e, nullptr);
    ASSERT_NE(f, nullptr);
    EXPECT_LT(TranslationError(e->T_parent_child, t.T_parent_child), 1e-8);
    EXPECT_LT(RotationError(e->T_parent_child, t.T_parent_child), 1e-8);
    ASSERT_TRUE(e->covariance.has_value());
    ASSERT_TRUE(f->covariance.has_value());
    Eigen::SelfAdjointEigenSolver<Matrix6d> eig(*e->covariance);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0);
    const double many_var = e->covariance->topLeftCorner(3, 3).trace();
    const double few_var = f->covariance->topLeftCorner(3, 3).trace();
    EXPECT_LT(many_var, few_var);
  }
}

// Monte-Carlo: 0.3 px corner noise (the sigma the problem assumes) and a
// recorded arm pose error of 0.5 mm and 0.05 deg per axis, which the
// refinement does not know and estimates, 8 views. The covariance must be
// honest (mean NEES of the 6-dof transforms near 6) and the refined
// hand-eye error below the best OpenCV method's.
TEST_P(ArmChainTest, HonestCovarianceAndBetterThanOpenCv) {
  const World w = MakeWorld(GetParam());
  const std::string hand_eye =
      GetParam() ? "robot" : "robot_tip";  // parent of the camera transform
  constexpr int kTrials = 100;
  std::mt19937 rng(77);
  std::map<std::string, double> sq_err;  // method -> sum of squared mm
  std::map<std::string, double> nees;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Observations obs = MakeObservations(w, kViews, 0.3, rng, 0.5e-3, 0.05 * M_PI / 180);
    PipelineOptions options;
    const Calibration refined = CalibrateObservations(obs, options);
    ASSERT_EQ(refined.status, SolveStatus::kConverged);
    for (const auto& t : Truth(w)) {
      const TransformEstimate* e = refined.Find(t.parent, t.child);
      ASSERT_NE(e, nullptr);
      nees[t.parent + "<-" + t.child] +=
          Nees(t.T_parent_child, e->T_parent_child, *e->covariance) / kTrials;
    }
    const Rigid3 truth_camera = Truth(w)[GetParam() ? 0 : 1].T_parent_child;
    auto add = [&](const std::string& name, const Calibration& c) {
      const TransformEstimate* e = c.Find(hand_eye, "camera");
      ASSERT_NE(e, nullptr) << name;
      sq_err[name] += std::pow(1e3 * TranslationError(e->T_parent_child, truth_camera), 2);
    };
    add("refined", refined);
    for (const std::string m : {"opencv-tsai", "opencv-park", "opencv-horaud",
                                "opencv-daniilidis", "opencv-shah"})
      add(m, SolveSeedMethod(obs, m));
  }
  for (const auto& [name, v] : nees) {
    SCOPED_TRACE(name);
    std::printf("%s mean NEES %s = %.2f (6 dof)\n",
                GetParam() ? "eye-to-hand" : "eye-in-hand", name.c_str(), v);
    // 100 trials of a chi2(6): the mean has a standard error of ~0.35.
    EXPECT_GT(v, 4.8);
    EXPECT_LT(v, 7.2);
  }
  const double refined_rms = std::sqrt(sq_err["refined"] / kTrials);
  double best = 1e300;
  std::string best_name;
  for (const auto& [name, v] : sq_err) {
    const double rms = std::sqrt(v / kTrials);
    std::printf("%s %-18s hand-eye translation RMS %.3f mm\n",
                GetParam() ? "eye-to-hand" : "eye-in-hand", name.c_str(), rms);
    if (name != "refined" && rms < best) best = rms, best_name = name;
  }
  EXPECT_LT(refined_rms, best) << "best OpenCV: " << best_name;
}

INSTANTIATE_TEST_SUITE_P(Mounts, ArmChainTest, ::testing::Values(false, true),
                         [](const auto& info) {
                           return info.param ? std::string("TargetOnArm")
                                             : std::string("CameraOnArm");
                         });

}  // namespace
}  // namespace touchcal
