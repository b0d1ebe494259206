// Each cost term of problems/: a residual checked by hand, zero at the
// truth, and the autodiff Jacobian against numeric differences
// (ceres::GradientChecker), with the pose manifold in place.
#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <random>

#include "problems/diagonal_prior_cost.h"
#include "problems/depth_plane_cost.h"
#include "problems/pose_manifold.h"
#include "problems/reprojection_cost.h"
#include "problems/touch_cost.h"

namespace touchcal {
namespace {

using Block7 = std::array<double, 7>;

Block7 ToBlock(const Rigid3& T) {
  Block7 b;
  PoseToBlock(T, b.data());
  return b;
}

// Checks a cost's autodiff Jacobians, mapped into the tangent spaces by
// each manifold's PlusJacobian, against central differences taken through
// Manifold::Plus. The comparison is relative to each block's Jacobian norm:
// structurally zero entries come out as round-off numerically. h = 1e-6 on
// O(1) whitened residuals: truncation ~1e-12, round-off ~1e-10 relative.
void ExpectGradientsMatch(const ceres::CostFunction* cost,
                          const std::vector<const ceres::Manifold*>& manifolds,
                          std::vector<double*> parameters) {
  const int nr = cost->num_residuals();
  const auto& sizes = cost->parameter_block_sizes();
  std::vector<std::vector<double>> jac(sizes.size());
  std::vector<double*> jac_ptrs;
  for (size_t b = 0; b < sizes.size(); ++b) {
    jac[b].resize(nr * sizes[b]);
    jac_ptrs.push_back(jac[b].data());
  }
  std::vector<double> r0(nr);
  ASSERT_TRUE(cost->Evaluate(parameters.data(), r0.data(), jac_ptrs.data()));
  for (size_t b = 0; b < sizes.size(); ++b) {
    const int ambient = sizes[b];
    const int tangent = manifolds[b] ? manifolds[b]->TangentSize() : ambient;
    Eigen::MatrixXd J_ambient = Eigen::Map<
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jac[b].data(), nr, ambient);
    Eigen::MatrixXd plus = Eigen::MatrixXd::Identity(ambient, tangent);
    if (manifolds[b]) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(
          ambient, tangent);
      manifolds[b]->PlusJacobian(parameters[b], P.data());
      plus = P;
    }
    const Eigen::MatrixXd J = J_ambient * plus;
    Eigen::MatrixXd N(nr, tangent);
    const std::vector<double> x(parameters[b], parameters[b] + ambient);
    const double h = 1e-6;
    for (int k = 0; k < tangent; ++k) {
      std::vector<double> rp(nr), rm(nr), xp(ambient), xm(ambient),
          d(tangent, 0.0);
      d[k] = h;
      if (manifolds[b]) {
        manifolds[b]->Plus(x.data(), d.data(), xp.data());
        d[k] = -h;
        manifolds[b]->Plus(x.data(), d.data(), xm.data());
      } else {
        xp = x;
        xm = x;
        xp[k] += h;
        xm[k] -= h;
      }
      std::copy(xp.begin(), xp.end(), parameters[b]);
      ASSERT_TRUE(cost->Evaluate(parameters.data(), rp.data(), nullptr));
      std::copy(xm.begin(), xm.end(), parameters[b]);
      ASSERT_TRUE(cost->Evaluate(parameters.data(), rm.data(), nullptr));
      std::copy(x.begin(), x.end(), parameters[b]);
      for (int i = 0; i < nr; ++i) N(i, k) = (rp[i] - rm[i]) / (2 * h);
    }
    const double scale = std::max(J.norm(), 1e-12);
    EXPECT_LT((J - N).norm() / scale, 1e-6) << "block " << b << "\nautodiff\n"
                                            << J << "\nnumeric\n"
                                            << N;
  }
}

const Rigid3 kT_board_arm = Rigid3::FromRotationVector(
    Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(0.12, -0.05, 0.2));
// Camera 0.3 m above the board, looking down (camera z = -board z).
const Rigid3 kT_board_camera =
    Rigid3::FromRotationVector(Eigen::Vector3d(M_PI * 0.95, 0.05, 0.0),
                               Eigen::Vector3d(0.01, -0.08, 0.29));

TEST(PoseManifold, Invariants) {
  PoseManifold manifold;
  Block7 x = ToBlock(kT_board_arm);
  const Eigen::Matrix<double, 6, 1> delta =
      (Eigen::Matrix<double, 6, 1>() << 0.01, 0.02, -0.03, 0.1, -0.2, 0.05)
          .finished();
  using Vector7d = Eigen::Matrix<double, 7, 1>;
  const Vector7d xv = Eigen::Map<const Vector7d>(x.data());
  Block7 other = ToBlock(kT_board_camera);
  const Vector7d yv = Eigen::Map<const Vector7d>(other.data());
  using namespace ceres;  // the invariant macro names ceres helpers unqualified
  EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, xv, delta, yv, 1e-9);
  // Plus is the file convention's Perturb.
  Block7 y;
  manifold.Plus(x.data(), delta.data(), y.data());
  const Rigid3 expected = Perturb(kT_board_arm, delta);
  EXPECT_LT((BlockToPose(y.data()).t - expected.t).norm(), 1e-15);
  EXPECT_LT(RotationError(BlockToPose(y.data()), expected), 1e-12);
}

TEST(TouchCost, HandValueZeroAtTruthAndGradient) {
  const Eigen::Vector3d dot(0.05, 0.0, 0.0);
  const Eigen::Vector3d correction(1e-4, -2e-4, 5e-5);
  const Eigen::Vector3d p_in_arm = kT_board_arm.inverse() * (dot + correction);
  Block7 pose = ToBlock(kT_board_arm);
  std::array<double, 3> c{correction.x(), correction.y(), correction.z()};
  std::unique_ptr<ceres::CostFunction> cost(
      TouchCost::Create(p_in_arm, dot, 1e-3));
  double r[3];
  const double* params[] = {pose.data(), c.data()};
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  // By hand: an arm reading 2 mm off along the arm's x axis gives -2 sigma.
  std::unique_ptr<ceres::CostFunction> off(
      TouchCost::Create(p_in_arm + Eigen::Vector3d(2e-3, 0, 0), dot, 1e-3));
  ASSERT_TRUE(off->Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[0], -2.0, 1e-9);
  EXPECT_NEAR(r[1], 0.0, 1e-9);
  PoseManifold manifold;
  ExpectGradientsMatch(off.get(), {&manifold, nullptr},
                       {pose.data(), c.data()});
}

TEST(ReprojectionCost, HandValueZeroAtTruthAndGradient) {
  const PinholeModel model{615, 615, 320, 240, 0.1, -0.2, 0.001, -0.002, 0.05};
  const Eigen::Vector3d corner(-0.015, 0.015, 0);
  const Eigen::Vector3d p_in_camera = kT_board_camera.inverse() * corner;
  const Eigen::Vector2d u = model.Project(p_in_camera);
  // By hand, without distortion: u = fx x / z + cx.
  const PinholeModel plain{615, 615, 320, 240, 0, 0, 0, 0, 0};
  const Eigen::Vector2d u_plain = plain.Project(p_in_camera);
  EXPECT_NEAR(u_plain.x(), 615 * p_in_camera.x() / p_in_camera.z() + 320, 1e-9);
  // Radial distortion by hand at a point with p = 0.
  const double x = p_in_camera.x() / p_in_camera.z(),
               y = p_in_camera.y() / p_in_camera.z();
  const double r2 = x * x + y * y;
  const PinholeModel radial{615, 615, 320, 240, 0.1, -0.2, 0, 0, 0.05};
  EXPECT_NEAR(
      radial.Project(p_in_camera).y(),
      615 * y * (1 + 0.1 * r2 - 0.2 * r2 * r2 + 0.05 * r2 * r2 * r2) + 240,
      1e-9);

  Block7 identity = ToBlock(Rigid3());
  Block7 cam = ToBlock(kT_board_camera);
  std::array<double, 3> zero{0, 0, 0};
  std::unique_ptr<ceres::CostFunction> cost(
      ReprojectionCost::Create(u, corner, model, MountLink{}, 0.5));
  std::array<double, 6> no_delta{0, 0, 0, 0, 0, 0};
  const double* params[] = {identity.data(), cam.data(), zero.data(), no_delta.data()};
  double r[2];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[0], 0, 1e-9);
  EXPECT_NEAR(r[1], 0, 1e-9);
  std::unique_ptr<ceres::CostFunction> off(ReprojectionCost::Create(
      u + Eigen::Vector2d(1.0, 0), corner, model, MountLink{}, 0.5));
  ASSERT_TRUE(off->Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[0], -2.0, 1e-9);  // 1 px / 0.5 px
  PoseManifold manifold;
  ExpectGradientsMatch(off.get(), {&manifold, &manifold, nullptr, nullptr},
                       {identity.data(), cam.data(), zero.data(), no_delta.data()});

  // Arm-mounted chain: T_board_camera = T_board_arm * T_arm_tip * T_tip_camera.
  const Rigid3 T_arm_tip = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.02, 0.01, -0.1));
  const Rigid3 T_tip_camera =
      (kT_board_arm * T_arm_tip).inverse() * kT_board_camera;
  Block7 arm = ToBlock(kT_board_arm), hand_eye = ToBlock(T_tip_camera);
  std::unique_ptr<ceres::CostFunction> chained(
      ReprojectionCost::Create(u, corner, model, MountLink{T_arm_tip, false}, 0.5));
  const double* chained_params[] = {arm.data(), hand_eye.data(), zero.data(),
                                    no_delta.data()};
  ASSERT_TRUE(chained->Evaluate(chained_params, r, nullptr));
  EXPECT_NEAR(r[0], 0, 1e-8);
  EXPECT_NEAR(r[1], 0, 1e-8);
  // An arm-pose error delta acts as the recorded pose perturbed by it
  // (geometry.h's Perturb), and its gradient matches numeric differences.
  Vector6d d;
  d << 1e-3, -2e-3, 5e-4, 2e-3, -1e-3, 3e-3;
  std::array<double, 6> delta;
  for (int k = 0; k < 6; ++k) delta[k] = d[k];
  const double* delta_params[] = {arm.data(), hand_eye.data(), zero.data(), delta.data()};
  double r_delta[2], r_perturbed[2];
  ASSERT_TRUE(chained->Evaluate(delta_params, r_delta, nullptr));
  std::unique_ptr<ceres::CostFunction> perturbed(ReprojectionCost::Create(
      u, corner, model, MountLink{Perturb(T_arm_tip, d), false}, 0.5));
  ASSERT_TRUE(perturbed->Evaluate(chained_params, r_perturbed, nullptr));
  EXPECT_NEAR(r_delta[0], r_perturbed[0], 1e-9);
  EXPECT_NEAR(r_delta[1], r_perturbed[1], 1e-9);
  EXPECT_GT(std::abs(r_delta[0]) + std::abs(r_delta[1]), 1.0);  // it does act
  ExpectGradientsMatch(chained.get(), {&manifold, &manifold, nullptr, nullptr},
                       {arm.data(), hand_eye.data(), zero.data(), delta.data()});

  // Board on the arm: T_board_camera = T_board_tip * T_arm_tip^-1 * T_arm_camera.
  const Rigid3 T_board_tip = kT_board_arm;
  const Rigid3 T_arm_camera = T_arm_tip * T_board_tip.inverse() * kT_board_camera;
  Block7 board_tip = ToBlock(T_board_tip), arm_camera = ToBlock(T_arm_camera);
  std::unique_ptr<ceres::CostFunction> inverted(
      ReprojectionCost::Create(u, corner, model, MountLink{T_arm_tip, true}, 0.5));
  const double* inverted_params[] = {board_tip.data(), arm_camera.data(), zero.data(),
                                     no_delta.data()};
  ASSERT_TRUE(inverted->Evaluate(inverted_params, r, nullptr));
  EXPECT_NEAR(r[0], 0, 1e-8);
  EXPECT_NEAR(r[1], 0, 1e-8);
  std::unique_ptr<ceres::CostFunction> inverted_perturbed(ReprojectionCost::Create(
      u, corner, model, MountLink{Perturb(T_arm_tip, d), true}, 0.5));
  const double* inverted_delta[] = {board_tip.data(), arm_camera.data(), zero.data(),
                                    delta.data()};
  ASSERT_TRUE(inverted->Evaluate(inverted_delta, r_delta, nullptr));
  ASSERT_TRUE(inverted_perturbed->Evaluate(inverted_params, r_perturbed, nullptr));
  EXPECT_NEAR(r_delta[0], r_perturbed[0], 1e-9);
  EXPECT_NEAR(r_delta[1], r_perturbed[1], 1e-9);
  ExpectGradientsMatch(inverted.get(), {&manifold, &manifold, nullptr, nullptr},
                       {board_tip.data(), arm_camera.data(), zero.data(), delta.data()});
}

TEST(DepthPlaneCost, EqualsPointResidualsAndGradient) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::normal_distribution<double> noise(0, 3e-4);
  const Rigid3 T_camera_board = kT_board_camera.inverse();
  std::vector<Eigen::Vector3d> points;
  std::vector<double> sigmas;
  // 5000 points: more than one block of the incremental QR (2048 rows).
  for (int i = 0; i < 5000; ++i) {
    Eigen::Vector3d p = T_camera_board * Eigen::Vector3d(u(rng), u(rng), 0);
    p *= (p.z() + noise(rng)) / p.z();  // depth noise along the ray
    points.push_back(p);
    sigmas.push_back(3e-4 + 1e-4 * (i % 3));
  }
  Block7 identity = ToBlock(Rigid3());
  Block7 cam = ToBlock(kT_board_camera);
  std::array<double, 3> nu{2e-4, -1e-4, 3e-4};
  // Sum of squares of the 13 compressed residuals = sum over the points of
  // (distance to the plane / sigma)^2, computed by hand here.
  double expected = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    const double dz = nu[0] + nu[1] * p.x() / p.z() + nu[2] * p.y() / p.z();
    const Eigen::Vector3d pc = p * (p.z() - dz) / p.z();
    const double d = (kT_board_camera * pc).z() / sigmas[i];
    expected += d * d;
  }
  std::unique_ptr<ceres::CostFunction> cost(
      DepthPlaneCost::Create(points, sigmas, MountLink{}));
  std::array<double, 6> no_delta{0, 0, 0, 0, 0, 0};
  std::array<double, 3> no_static{0, 0, 0};
  std::array<double, 1> no_scale{0};
  const double* params[] = {identity.data(),  cam.data(),      nu.data(),
                            no_static.data(), no_scale.data(), no_delta.data()};
  double r[13];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  double got = 0;
  for (double v : r) got += v * v;
  EXPECT_NEAR(got / expected, 1.0, 1e-9);
  const auto pr = DepthPlaneCost::PointResiduals(
      points, sigmas, identity.data(), MountLink{}, no_delta.data(), cam.data(),
      nu.data(), no_static.data(), no_scale.data());
  double by_point = 0;
  for (double v : pr) by_point += v * v;
  EXPECT_NEAR(by_point / expected, 1.0, 1e-9);

  // Zero at the truth: noise-free points on the plane, no nuisance.
  std::vector<Eigen::Vector3d> exact;
  for (int i = 0; i < 50; ++i)
    exact.push_back(T_camera_board * Eigen::Vector3d(u(rng), u(rng), 0));
  std::unique_ptr<ceres::CostFunction> exact_cost(
      DepthPlaneCost::Create(exact, std::vector<double>(50, 3e-4), MountLink{}));
  std::array<double, 3> nu0{0, 0, 0};
  const double* params0[] = {identity.data(), cam.data(),
                             nu0.data(),      no_static.data(),
                             no_scale.data(), no_delta.data()};
  ASSERT_TRUE(exact_cost->Evaluate(params0, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-8);  // round-off of |A| |psi| ~ 1e-12

  PoseManifold manifold;
  ExpectGradientsMatch(
      cost.get(), {&manifold, &manifold, nullptr, nullptr, nullptr, nullptr},
      {identity.data(), cam.data(), nu.data(), no_static.data(),
       no_scale.data(), no_delta.data()});
}

// The depth scale s and the static field: p_c = p (z - dz) / z / (1 + s)
// with dz from the sum of the view's and the static nuisance; the residual
// is the distance in the measured space, (1 + s) (T_board_camera p_c).z.
TEST(DepthPlaneCost, ScaleAndStaticFieldHandValueZeroAtTruthAndGradient) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  const Rigid3 T_camera_board = kT_board_camera.inverse();
  const double s_true = 0.015;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 300; ++i)  // on the plane, read 1.5 % long
    points.push_back((1 + s_true) *
                     (T_camera_board * Eigen::Vector3d(u(rng), u(rng), 0)));
  const std::vector<double> sigmas(points.size(), 3e-4);
  std::unique_ptr<ceres::CostFunction> cost(
      DepthPlaneCost::Create(points, sigmas, MountLink{}));
  Block7 identity = ToBlock(Rigid3());
  Block7 cam = ToBlock(kT_board_camera);
  std::array<double, 6> no_delta{0, 0, 0, 0, 0, 0};
  std::array<double, 3> zero3{0, 0, 0};
  double r[13];

  // Zero at the truth: the scale undoes the long reading exactly.
  std::array<double, 1> scale{s_true};
  const double* truth[] = {identity.data(), cam.data(),   zero3.data(),
                           zero3.data(),    scale.data(), no_delta.data()};
  ASSERT_TRUE(cost->Evaluate(truth, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-7);
  // Without the scale the residuals are the 1.5 % of the range, in sigmas.
  std::array<double, 1> no_scale{0};
  const double* unscaled[] = {identity.data(), cam.data(),
                              zero3.data(),    zero3.data(),
                              no_scale.data(), no_delta.data()};
  ASSERT_TRUE(cost->Evaluate(unscaled, r, nullptr));
  double chi2 = 0;
  for (double v : r) chi2 += v * v;
  EXPECT_GT(chi2, 100.0 * points.size());

  // Hand value with a view nuisance, a static nuisance and a scale.
  std::array<double, 3> nu{1e-4, -2e-4, 1e-4};
  std::array<double, 3> st{2e-4, 1e-4, -3e-4};
  std::array<double, 1> s{0.01};
  double expected = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    const double dz = (nu[0] + st[0]) + (nu[1] + st[1]) * p.x() / p.z() +
                      (nu[2] + st[2]) * p.y() / p.z();
    const Eigen::Vector3d pc = p * (p.z() - dz) / p.z() / (1 + s[0]);
    const double d = (1 + s[0]) * (kT_board_camera * pc).z() / sigmas[i];
    expected += d * d;
  }
  const double* params[] = {identity.data(), cam.data(), nu.data(),
                            st.data(),       s.data(),   no_delta.data()};
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  double got = 0;
  for (double v : r) got += v * v;
  EXPECT_NEAR(got / expected, 1.0, 1e-9);
  const auto pr = DepthPlaneCost::PointResiduals(
      points, sigmas, identity.data(), MountLink{}, no_delta.data(), cam.data(),
      nu.data(), st.data(), s.data());
  double by_point = 0;
  for (double v : pr) by_point += v * v;
  EXPECT_NEAR(by_point / expected, 1.0, 1e-9);

  PoseManifold manifold;
  ExpectGradientsMatch(
      cost.get(), {&manifold, &manifold, nullptr, nullptr, nullptr, nullptr},
      {identity.data(), cam.data(), nu.data(), st.data(), s.data(),
       no_delta.data()});
}

TEST(PriorCosts, HandValues) {
  std::unique_ptr<ceres::CostFunction> dot(
      DiagonalPriorCost<3>::Create({1e-4, 1e-4, 5e-5}));
  std::array<double, 3> c{1e-4, -2e-4, 1e-4};
  const double* p[] = {c.data()};
  double r[3];
  ASSERT_TRUE(dot->Evaluate(p, r, nullptr));
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], -2.0, 1e-12);
  EXPECT_NEAR(r[2], 2.0, 1e-12);
  std::unique_ptr<ceres::CostFunction> nu(
      DiagonalPriorCost<3>::Create({1e-3, 2e-3, 2e-3}));
  std::array<double, 3> n{1e-3, 2e-3, -4e-3};
  const double* q[] = {n.data()};
  ASSERT_TRUE(nu->Evaluate(q, r, nullptr));
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], 1.0, 1e-12);
  EXPECT_NEAR(r[2], -2.0, 1e-12);
  ExpectGradientsMatch(dot.get(), {nullptr}, {c.data()});
  std::unique_ptr<ceres::CostFunction> arm_pose(DiagonalPriorCost<6>::Create({1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3}));
  std::array<double, 6> e{1e-3, -3e-3, 0, 2e-3, 0, -1e-3};
  const double* a[] = {e.data()};
  double r6[6];
  ASSERT_TRUE(arm_pose->Evaluate(a, r6, nullptr));
  EXPECT_NEAR(r6[0], 1.0, 1e-12);
  EXPECT_NEAR(r6[1], -3.0, 1e-12);
  EXPECT_NEAR(r6[3], 1.0, 1e-12);
  EXPECT_NEAR(r6[5], -0.5, 1e-12);
}

}  // namespace
}  // namespace touchcal
