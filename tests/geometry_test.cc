#include "touchcal/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace touchcal {
namespace {

Rigid3 RandomTransform(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Rigid3::FromRotationVector(
      Eigen::Vector3d(n(rng), n(rng), n(rng)),
      Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.2);
}

TEST(Geometry, ExpLogRoundTrip) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    Eigen::Vector3d r(u(rng), u(rng), u(rng));
    r *= 3.0 / std::max(1.0, r.norm());  // angles up to 3 rad
    EXPECT_LT((LogSO3(ExpSO3(r)) - r).norm(), 1e-12);
  }
  // Near pi the log must stay accurate.
  const Eigen::Vector3d r(0, 0, M_PI - 1e-9);
  EXPECT_NEAR(LogSO3(ExpSO3(r)).norm(), M_PI - 1e-9, 1e-8);
}

TEST(Geometry, HandComputedComposition) {
  // 90 deg about z, then translation.
  const Rigid3 T_a_b = Rigid3::FromRotationVector(
      Eigen::Vector3d(0, 0, M_PI / 2), Eigen::Vector3d(1, 0, 0));
  const Eigen::Vector3d p_b(1, 0, 0);
  const Eigen::Vector3d p_a = T_a_b * p_b;  // rotate to (0,1,0), then +x
  EXPECT_NEAR((p_a - Eigen::Vector3d(1, 1, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((T_a_b.inverse() * p_a - p_b).norm(), 0, 1e-15);
  const Rigid3 I = T_a_b * T_a_b.inverse();
  EXPECT_LT(I.t.norm(), 1e-15);
  EXPECT_LT(RotationError(I, Rigid3()), 1e-15);
}

TEST(Geometry, PerturbBoxMinusConvention) {
  const Rigid3 T = Rigid3::FromRotationVector(Eigen::Vector3d(0.1, 0.2, 0.3),
                                              Eigen::Vector3d(1, 2, 3));
  Vector6d d;
  d << 0.01, -0.02, 0.03, 0.0, 0.0, 0.1;
  const Rigid3 P = Perturb(T, d);
  // Translation moves by dt only; the rotation is left-multiplied.
  EXPECT_LT((P.t - T.t - d.head<3>()).norm(), 1e-15);
  EXPECT_LT((P.rotation() - ExpSO3(d.tail<3>()) * T.rotation()).norm(), 1e-14);
  EXPECT_LT((BoxMinus(P, T) - d).norm(), 1e-13);
}

// Numeric Jacobian of f: delta (6) -> delta' (6) at zero.
template <typename F>
Matrix6d NumericJacobian(F f) {
  Matrix6d J;
  const double h = 1e-7;
  for (int k = 0; k < 6; ++k) {
    Vector6d e = Vector6d::Zero();
    e[k] = h;
    J.col(k) = (f(e) - f(-e)) / (2 * h);
  }
  return J;
}

TEST(Geometry, JacobiansMatchNumeric) {
  std::mt19937 rng(7);
  for (int i = 0; i < 10; ++i) {
    const Rigid3 A = RandomTransform(rng), B = RandomTransform(rng);
    Matrix6d J_ab, J_bc;
    ComposeJacobians(A, B, &J_ab, &J_bc);
    const Rigid3 AB = A * B;
    const Matrix6d N_ab = NumericJacobian(
        [&](const Vector6d& e) { return BoxMinus(Perturb(A, e) * B, AB); });
    const Matrix6d N_bc = NumericJacobian(
        [&](const Vector6d& e) { return BoxMinus(A * Perturb(B, e), AB); });
    // Central differences with h = 1e-7: truncation ~1e-14, rounding ~1e-9.
    EXPECT_LT((J_ab - N_ab).norm(), 1e-6);
    EXPECT_LT((J_bc - N_bc).norm(), 1e-6);
    const Matrix6d N_inv = NumericJacobian([&](const Vector6d& e) {
      return BoxMinus(Perturb(A, e).inverse(), A.inverse());
    });
    EXPECT_LT((InverseJacobian(A) - N_inv).norm(), 1e-6);
    const Eigen::Vector3d p(0.1, -0.2, 0.3);
    Eigen::Matrix<double, 3, 6> Np;
    for (int k = 0; k < 6; ++k) {
      Vector6d e = Vector6d::Zero();
      e[k] = 1e-7;
      Np.col(k) = (Perturb(A, e) * p - Perturb(A, -e) * p) / 2e-7;
    }
    EXPECT_LT((TransformPointJacobian(A, p) - Np).norm(), 1e-6);
  }
}

TEST(Geometry, RotationAveragingHandCases) {
  // +-theta about one axis average to identity.
  const double th = 0.4;
  const std::vector<Eigen::Matrix3d> Rs = {ExpSO3(Eigen::Vector3d(0, 0, th)),
                                           ExpSO3(Eigen::Vector3d(0, 0, -th))};
  EXPECT_LT(LogSO3(AverageRotations(Rs)).norm(), 1e-12);
  // Weighted 3:1 on a single axis: the geodesic mean is at theta/2 of
  // the weighted angles = (3*th - th)/4.
  const Eigen::Matrix3d Rw = AverageRotations(Rs, {3.0, 1.0});
  EXPECT_NEAR(LogSO3(Rw).z(), (3 * th - th) / 4, 1e-10);
  // Differs from naive quaternion component means for large spreads? The
  // geodesic mean of 0, 0, 2.4 rad about z is 0.8 rad exactly.
  const std::vector<Eigen::Matrix3d> Rs3 = {Eigen::Matrix3d::Identity(),
                                            Eigen::Matrix3d::Identity(),
                                            ExpSO3(Eigen::Vector3d(0, 0, 2.4))};
  EXPECT_NEAR(LogSO3(AverageRotations(Rs3)).z(), 0.8, 1e-10);
}

TEST(Geometry, CovariancePropagationMonteCarlo) {
  // The propagated covariance of an inverse matches a sampled one.
  std::mt19937 rng(3);
  const Rigid3 A = RandomTransform(rng);
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << 1e-6, 2e-6, 3e-6, 1e-5, 2e-5, 3e-5;
  const Matrix6d predicted = InverseCovariance(A, cov);
  std::normal_distribution<double> n(0, 1);
  Matrix6d sampled = Matrix6d::Zero();
  const int N = 20000;
  for (int i = 0; i < N; ++i) {
    Vector6d e;
    for (int k = 0; k < 6; ++k) e[k] = std::sqrt(cov(k, k)) * n(rng);
    const Vector6d d = BoxMinus(Perturb(A, e).inverse(), A.inverse());
    sampled += d * d.transpose() / N;
  }
  for (int k = 0; k < 6; ++k)  // 20000 samples: ~1% std error on a variance
    EXPECT_NEAR(sampled(k, k) / predicted(k, k), 1.0, 0.05);
}

}  // namespace
}  // namespace touchcal
