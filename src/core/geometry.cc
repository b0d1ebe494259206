#include "touchcal/geometry.h"

#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace touchcal {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& r) {
  const double theta = r.norm();
  if (theta < 1e-12) return Eigen::Matrix3d::Identity() + Skew(r);
  return Eigen::AngleAxisd(theta, r / theta).toRotationMatrix();
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  // Through the quaternion: stable for small and for near-pi angles.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double theta = 2.0 * std::atan2(s, q.w());
  return q.vec() * (theta / s);
}

namespace {
Eigen::Quaterniond Canonical(Eigen::Quaterniond q) {
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}
}  // namespace

Rigid3::Rigid3(const Eigen::Quaterniond& rotation,
               const Eigen::Vector3d& translation)
    : q(Canonical(rotation)), t(translation) {}

Rigid3::Rigid3(const Eigen::Matrix3d& rotation,
               const Eigen::Vector3d& translation)
    : q(Canonical(Eigen::Quaterniond(rotation))), t(translation) {}

Rigid3 Rigid3::FromRotationVector(const Eigen::Vector3d& r,
                                  const Eigen::Vector3d& translation) {
  return Rigid3(ExpSO3(r), translation);
}

Rigid3 Rigid3::FromMatrix(const Eigen::Matrix4d& T) {
  return Rigid3(Eigen::Matrix3d(T.topLeftCorner<3, 3>()),
                Eigen::Vector3d(T.topRightCorner<3, 1>()));
}

std::string RigidMatrixProblem(const Eigen::Matrix4d& T,
                               double ortho_tolerance) {
  if (!T.allFinite()) return "has a non-finite entry";
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    return "the last row must be [0, 0, 0, 1]";
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (ortho > ortho_tolerance || R.determinant() < 0) {
    char buf[96];
    std::snprintf(buf, sizeof(buf),
                  "the rotation part is not a rotation (|R^T R - I| = %.3g, "
                  "det %.3g)",
                  ortho, R.determinant());
    return buf;
  }
  return "";
}

Eigen::Matrix4d Rigid3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rotation();
  T.topRightCorner<3, 1>() = t;
  return T;
}

Rigid3 Rigid3::inverse() const {
  const Eigen::Quaterniond qi = q.conjugate();
  return Rigid3(qi, -(qi * t));
}

Rigid3 Rigid3::operator*(const Rigid3& other) const {
  return Rigid3(q * other.q, q * other.t + t);
}

Rigid3 Perturb(const Rigid3& T_hat, const Vector6d& delta) {
  return Rigid3(Eigen::Matrix3d(ExpSO3(delta.tail<3>()) * T_hat.rotation()),
                Eigen::Vector3d(T_hat.t + delta.head<3>()));
}

Vector6d BoxMinus(const Rigid3& T, const Rigid3& T_hat) {
  Vector6d delta;
  delta.head<3>() = T.t - T_hat.t;
  delta.tail<3>() = LogSO3(T.rotation() * T_hat.rotation().transpose());
  return delta;
}

double TranslationError(const Rigid3& a, const Rigid3& b) {
  return (a.t - b.t).norm();
}

double RotationError(const Rigid3& a, const Rigid3& b) {
  return LogSO3(a.rotation().transpose() * b.rotation()).norm();
}

void ComposeJacobians(const Rigid3& T_a_b, const Rigid3& T_b_c, Matrix6d* J_ab,
                      Matrix6d* J_bc) {
  // R_ac = R_ab R_bc, t_ac = R_ab t_bc + t_ab.
  // delta_ab = [dt1, r1]: r_ac = r1, dt_ac = dt1 - [R_ab t_bc]x r1.
  // delta_bc = [dt2, r2]: r_ac = R_ab r2, dt_ac = R_ab dt2.
  const Eigen::Matrix3d R_ab = T_a_b.rotation();
  if (J_ab) {
    J_ab->setIdentity();
    J_ab->block<3, 3>(0, 3) = -Skew(R_ab * T_b_c.t);
  }
  if (J_bc) {
    J_bc->setZero();
    J_bc->block<3, 3>(0, 0) = R_ab;
    J_bc->block<3, 3>(3, 3) = R_ab;
  }
}

Matrix6d InverseJacobian(const Rigid3& T_a_b) {
  // R_ba = R_ab^T, t_ba = -R_ab^T t_ab.
  // r_ba = -R_ba r, dt_ba = -R_ba dt - R_ba [t_ab]x r.
  const Eigen::Matrix3d R_ba = T_a_b.rotation().transpose();
  Matrix6d J = Matrix6d::Zero();
  J.block<3, 3>(0, 0) = -R_ba;
  J.block<3, 3>(0, 3) = -R_ba * Skew(T_a_b.t);
  J.block<3, 3>(3, 3) = -R_ba;
  return J;
}

Eigen::Matrix<double, 3, 6> TransformPointJacobian(const Rigid3& T_a_b,
                                                   const Eigen::Vector3d& p_b) {
  // p_a = Exp(r) R p_b + t + dt: dp_a = dt - [R p_b]x r.
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>().setIdentity();
  J.rightCols<3>() = -Skew(T_a_b.rotation() * p_b);
  return J;
}

Matrix6d ComposeCovariance(const Rigid3& T_a_b, const Matrix6d& cov_ab,
                           const Rigid3& T_b_c, const Matrix6d& cov_bc) {
  Matrix6d J_ab, J_bc;
  ComposeJacobians(T_a_b, T_b_c, &J_ab, &J_bc);
  return J_ab * cov_ab * J_ab.transpose() + J_bc * cov_bc * J_bc.transpose();
}

Matrix6d InverseCovariance(const Rigid3& T_a_b, const Matrix6d& cov_ab) {
  const Matrix6d J = InverseJacobian(T_a_b);
  return J * cov_ab * J.transpose();
}

Eigen::Matrix3d AverageRotations(const std::vector<Eigen::Matrix3d>& rotations,
                                 const std::vector<double>& weights) {
  if (rotations.empty()) throw std::invalid_argument("AverageRotations: empty");
  auto w = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  // Chordal L2 mean: projection of the weighted sum onto SO(3).
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  double wsum = 0;
  for (size_t i = 0; i < rotations.size(); ++i) {
    M += w(i) * rotations[i];
    wsum += w(i);
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) =
      (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  // Karcher mean: Gauss-Newton on the geodesic distance.
  for (int it = 0; it < 50; ++it) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < rotations.size(); ++i)
      step += w(i) * LogSO3(R.transpose() * rotations[i]);
    step /= wsum;
    R = R * ExpSO3(step);
    if (step.norm() < 1e-15) break;
  }
  return R;
}

Rigid3 AverageTransforms(const std::vector<Rigid3>& transforms,
                         const std::vector<double>& weights) {
  if (transforms.empty())
    throw std::invalid_argument("AverageTransforms: empty");
  std::vector<Eigen::Matrix3d> Rs;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double wsum = 0;
  for (size_t i = 0; i < transforms.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    Rs.push_back(transforms[i].rotation());
    t += w * transforms[i].t;
    wsum += w;
  }
  return Rigid3(AverageRotations(Rs, weights), Eigen::Vector3d(t / wsum));
}

}  // namespace touchcal
