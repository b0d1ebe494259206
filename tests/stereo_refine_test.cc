// A stereo camera in the joint problem (issue 14): marker corners and dot
// centres seen by the right eye enter as reprojection costs through
// T_left_right (problems/stereo_reprojection_cost.h), a block held fixed or
// refined under its stereo-calibration prior (problems/pose_prior_cost.h);
// its covariance is extracted as camera <- camera_right. Observation level
// (no images): an endoscope-like pair with a 5 mm baseline at 80 mm from a
// small board.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "problems/pose_prior_cost.h"
#include "problems/stereo_reprojection_cost.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"

namespace touchcal {
namespace {

constexpr double kSigmaPx = 0.3;

Rigid3 Pose(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t) {
  Rigid3 T;
  const double a = axis_angle.norm();
  T.q = a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, axis_angle / a))
              : Eigen::Quaterniond::Identity();
  T.t = t;
  return T;
}

ColorIntrinsics Endoscope() {
  ColorIntrinsics k;
  k.width = 1280;
  k.height = 1024;
  k.fx = k.fy = 1100;
  k.cx = 640;
  k.cy = 512;
  k.distortion = {-0.25, 0.08, 0, 0, 0};
  return k;
}

struct Truth {
  Rigid3 T_board_camera;
  Rigid3 T_left_right;
};

Truth MakeTruth() {
  Truth t;
  // Looking down at the board from 80 mm, slightly tilted (z of the camera
  // towards the board: the camera's z axis is -z of the board).
  t.T_board_camera = Pose(Eigen::Vector3d(M_PI - 0.15, 0.1, 0),
                          Eigen::Vector3d(0.004, -0.006, 0.08));
  t.T_left_right =
      Pose(Eigen::Vector3d(0.002, -0.004, 0.001), Eigen::Vector3d(0.005, 0, 0));
  return t;
}

// Fixed stereo camera, `views` views of a 10 mm marker and 8 dots on a
// 15 mm radius, each with fresh pixel noise (none when noise is false).
Observations MakeObservations(const Truth& truth, bool with_covariance,
                              int views, bool noise, uint32_t seed) {
  Observations obs;
  obs.board.marker = {"DICT_4X4_50", 0, 0.010};
  for (int i = 0; i < 8; ++i) {
    const double a = 2 * M_PI * i / 8;
    obs.board.dots.push_back(
        {i, Eigen::Vector3d(0.015 * std::cos(a), 0.015 * std::sin(a), 0)});
  }
  Camera cam;
  cam.name = "endoscope";
  cam.color = Endoscope();
  cam.depth_source = DepthSource::kNone;
  cam.corner_sigma_px = kSigmaPx;
  StereoPartner right;
  right.color = Endoscope();
  right.color.cx = 630;
  right.T_left_right = truth.T_left_right;
  if (with_covariance) {
    Matrix6d cov = Matrix6d::Zero();
    // A stereo calibration's 1-sigma: 0.02 mm, 0.2 mrad per axis.
    cov.diagonal() << 4e-10, 4e-10, 4e-10, 4e-8, 4e-8, 4e-8;
    right.covariance = cov;
  }
  std::mt19937 rng(seed);
  if (with_covariance && noise) {
    // The declared stereo calibration is itself a measurement: drawn from
    // its covariance around the truth.
    const Eigen::LLT<Matrix6d> llt(*right.covariance);
    std::normal_distribution<double> z(0, 1);
    Vector6d d;
    for (int k = 0; k < 6; ++k) d[k] = z(rng);
    right.T_left_right = Perturb(truth.T_left_right, llt.matrixL() * d);
  }
  cam.right = right;
  obs.camera = cam;
  std::normal_distribution<double> n01(0, 1);
  const double sigma = noise ? kSigmaPx : 0.0;
  auto n = [&](std::mt19937& g) { return sigma * n01(g); };
  const Rigid3 T_cam_board = truth.T_board_camera.inverse();
  const Rigid3 T_right_board = truth.T_left_right.inverse() * T_cam_board;
  const auto corners = MarkerCornersInBoard(obs.board.marker.size);
  auto px = [&](const Rigid3& T, const ColorIntrinsics& k,
                const Eigen::Vector3d& p) -> Eigen::Vector2d {
    const Eigen::Vector2d u = ProjectPoints({T * p}, k)[0];
    const double dx = n(rng), dy = n(rng);
    return u + Eigen::Vector2d(dx, dy);
  };
  for (int v = 0; v < views; ++v) {
    ViewObservations view;
    view.view_index = v;
    view.marker_found = true;
    for (int k = 0; k < 4; ++k) {
      view.corners_px[k] = px(T_cam_board, cam.color, corners[k]);
      view.right_points.push_back(
          {k, corners[k], px(T_right_board, right.color, corners[k])});
    }
    for (int i = 0; i < 8; ++i) {
      view.dots_px.push_back(
          {i, px(T_cam_board, cam.color, obs.board.dots[i].xyz)});
      view.right_dots_px.push_back(
          {i, px(T_right_board, right.color, obs.board.dots[i].xyz)});
    }
    view.T_camera_board_pnp = T_cam_board;
    view.T_camera_board_aligned = T_cam_board;
    obs.views.push_back(view);
  }
  return obs;
}

RefineOptions Options() {
  RefineOptions o;
  o.loss = Loss::kNone;
  o.estimate_noise = false;
  o.scale_covariance_by_variance_factor = false;
  return o;
}

Calibration Seed(const Truth& truth) {
  Calibration seed;
  seed.method = "closed-form";
  seed.reference = "board";
  seed.transforms.push_back(
      {"board", "camera",
       Pose(Eigen::Vector3d(0.01, -0.02, 0.01), Eigen::Vector3d(0, 0, 0)) *
           truth.T_board_camera *
           Pose(Eigen::Vector3d(0, 0, 0),
                Eigen::Vector3d(0.001, -0.002, 0.003)),
       std::nullopt});
  return seed;
}

const TransformEstimate& Find(const Calibration& c, const std::string& parent,
                              const std::string& child) {
  const TransformEstimate* t = c.Find(parent, child);
  if (!t) throw std::runtime_error("no " + parent + " <- " + child);
  return *t;
}

TEST(StereoCosts, ZeroAtTruthAndPriorWhitening) {
  const Truth truth = MakeTruth();
  const ColorIntrinsics k = Endoscope();
  const PinholeModel model{
      k.fx, k.fy, k.cx, k.cy, k.distortion[0], k.distortion[1], 0, 0, 0};
  const Eigen::Vector3d p(0.01, -0.005, 0);
  const Rigid3 T_right_board =
      truth.T_left_right.inverse() * truth.T_board_camera.inverse();
  const Eigen::Vector2d u = ProjectPoints({T_right_board * p}, k)[0];
  StereoReprojectionCost cost(u, p, model, MountLink{}, kSigmaPx);
  double mount[7] = {0, 0, 0, 0, 0, 0, 1}, cam[7], lr[7], c[3] = {0, 0, 0},
         delta[6] = {0, 0, 0, 0, 0, 0}, r[2];
  PoseToBlock(truth.T_board_camera, cam);
  PoseToBlock(truth.T_left_right, lr);
  ASSERT_TRUE(cost(mount, cam, lr, c, delta, r));
  EXPECT_NEAR(r[0], 0, 1e-6);
  EXPECT_NEAR(r[1], 0, 1e-6);
  // A 1 mm error of the baseline moves the right-eye point.
  lr[0] += 1e-3;
  ASSERT_TRUE(cost(mount, cam, lr, c, delta, r));
  EXPECT_GT(std::hypot(r[0], r[1]), 10.0);

  // The prior: |r|^2 = e^T C^-1 e for e = [dt, r] in the manifold's
  // convention (R = Exp(r) R0).
  Matrix6d C = Matrix6d::Identity();
  C.diagonal() << 4e-8, 1e-8, 1e-8, 1e-6, 4e-6, 1e-6;
  C(0, 3) = C(3, 0) = 1e-7;
  PosePriorCost prior(truth.T_left_right, C);
  Vector6d e;
  e << 2e-4, -1e-4, 5e-5, 1e-3, -2e-3, 5e-4;
  const Rigid3 moved = Perturb(truth.T_left_right, e);
  double block[7], w[6];
  PoseToBlock(moved, block);
  ASSERT_TRUE(prior(block, w));
  double norm2 = 0;
  for (double v : w) norm2 += v * v;
  EXPECT_NEAR(norm2, e.dot(C.inverse() * e), 1e-6 * norm2);
}

TEST(StereoRefine, RecoversTheTruthAndAddsTheRightEyeBlock) {
  const Truth truth = MakeTruth();
  const Observations obs = MakeObservations(truth, true, 3, false, 1);
  const Calibration result = Refine(obs, Seed(truth), Options());
  ASSERT_EQ(result.status, SolveStatus::kConverged);
  const TransformEstimate& cam = Find(result, "board", "camera");
  EXPECT_LT((cam.T_parent_child.t - truth.T_board_camera.t).norm(), 1e-9);
  EXPECT_LT(cam.T_parent_child.q.angularDistance(truth.T_board_camera.q), 1e-9);
  const TransformEstimate& right = Find(result, "camera", "camera_right");
  EXPECT_LT((right.T_parent_child.t - truth.T_left_right.t).norm(), 1e-9);
  ASSERT_TRUE(right.covariance);
  ASSERT_TRUE(cam.covariance);
  // The data add information: the posterior is tighter than the prior
  // (baseline direction and rotations).
  for (int k = 0; k < 6; ++k)
    EXPECT_LE((*right.covariance)(k, k),
              (*obs.camera->right->covariance)(k, k) * (1 + 1e-9))
        << k;
  const ResidualGroup* corner = nullptr;
  for (const auto& g : result.residuals)
    if (g.name == "corner") corner = &g;
  ASSERT_NE(corner, nullptr);
  EXPECT_EQ(corner->count, 3 * (4 + 4) * 2);  // left and right, 2 each
}

// The second eye is what a small baseline adds: the depth of the camera
// (along its optical axis, here about -z of the board) is determined better
// with both images than with the left one alone.
TEST(StereoRefine, TheRightEyeTightensTheCameraPose) {
  const Truth truth = MakeTruth();
  const Observations stereo = MakeObservations(truth, true, 3, false, 2);
  Observations mono = stereo;
  for (auto& v : mono.views) {
    v.right_points.clear();
    v.right_dots_px.clear();
  }
  const Calibration a = Refine(stereo, Seed(truth), Options());
  const Calibration b = Refine(mono, Seed(truth), Options());
  EXPECT_EQ(b.Find("camera", "camera_right"), nullptr);
  const Matrix6d& Ca = *Find(a, "board", "camera").covariance;
  const Matrix6d& Cb = *Find(b, "board", "camera").covariance;
  const double trace_a = Ca.topLeftCorner<3, 3>().trace();
  const double trace_b = Cb.topLeftCorner<3, 3>().trace();
  std::cout << "camera position sigma: mono " << std::sqrt(trace_b) * 1e3
            << " mm, stereo " << std::sqrt(trace_a) * 1e3 << " mm\n";
  EXPECT_LT(trace_a, 0.9 * trace_b);
}

// Without a covariance T_left_right is held at the stereo calibration.
TEST(StereoRefine, WithoutCovarianceTheExtrinsicsAreHeldFixed) {
  const Truth truth = MakeTruth();
  Observations obs = MakeObservations(truth, false, 3, true, 3);
  const Calibration result = Refine(obs, Seed(truth), Options());
  const TransformEstimate& right = Find(result, "camera", "camera_right");
  EXPECT_EQ(right.T_parent_child.t, truth.T_left_right.t);
  EXPECT_FALSE(right.covariance);
  EXPECT_TRUE(Find(result, "board", "camera").covariance);
}

// With pixel noise the refined camera pose and T_left_right are within
// their predicted uncertainty over fixed seeds (mean NEES of 6-dof errors
// near 6; 40 trials give a mean within about +-1.9 at 3 sigma).
TEST(StereoRefine, ErrorsMatchThePredictedCovariance) {
  const Truth truth = MakeTruth();
  double nees_cam = 0, nees_right = 0;
  const int trials = 40;
  for (int s = 0; s < trials; ++s) {
    const Observations obs = MakeObservations(truth, true, 3, true, 100 + s);
    const Calibration r = Refine(obs, Seed(truth), Options());
    const TransformEstimate& cam = Find(r, "board", "camera");
    const TransformEstimate& right = Find(r, "camera", "camera_right");
    const Vector6d ec = BoxMinus(truth.T_board_camera, cam.T_parent_child);
    const Vector6d er = BoxMinus(truth.T_left_right, right.T_parent_child);
    nees_cam += ec.dot(cam.covariance->ldlt().solve(ec));
    nees_right += er.dot(right.covariance->ldlt().solve(er));
  }
  nees_cam /= trials;
  nees_right /= trials;
  std::cout << "mean NEES: T_board_camera " << nees_cam
            << ", T_camera_camera_right " << nees_right << "\n";
  EXPECT_GT(nees_cam, 4.1);
  EXPECT_LT(nees_cam, 7.9);
  EXPECT_GT(nees_right, 4.1);
  EXPECT_LT(nees_right, 7.9);
}

}  // namespace
}  // namespace touchcal
