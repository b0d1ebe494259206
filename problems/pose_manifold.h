// Pose parameter block of the joint problem and its manifold.
//
// Layout (7 doubles): [tx, ty, tz, qx, qy, qz, qw], the Eigen quaternion
// memory order, so Eigen::Map<const Eigen::Quaternion<T>>(x + 3) works.
// Tangent (6): [dt, r], exactly the covariance convention of
// include/touchcal/geometry.h: t = t_hat + dt, R = Exp(r) * R_hat (full
// rotation angle, left, parent frame). A covariance returned by
// ceres::Covariance in tangent space for such a block is therefore already
// in the calibration file's convention; no conversion Jacobian is needed.
#pragma once

#include <ceres/manifold.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "touchcal/geometry.h"

namespace touchcal {

inline void PoseToBlock(const Rigid3& T, double* block) {
  block[0] = T.t.x();
  block[1] = T.t.y();
  block[2] = T.t.z();
  block[3] = T.q.x();
  block[4] = T.q.y();
  block[5] = T.q.z();
  block[6] = T.q.w();
}

inline Rigid3 BlockToPose(const double* block) {
  return Rigid3(Eigen::Quaterniond(block[6], block[3], block[4], block[5]),
                Eigen::Vector3d(block[0], block[1], block[2]));
}

// p_a = T_a_b * p_b for a pose block (templated for autodiff).
template <typename T>
Eigen::Matrix<T, 3, 1> TransformPoint(const T* pose,
                                      const Eigen::Matrix<T, 3, 1>& p) {
  Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
  Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(pose);
  return q * p + t;
}

// p_b = T_a_b^-1 * p_a.
template <typename T>
Eigen::Matrix<T, 3, 1> InverseTransformPoint(const T* pose,
                                             const Eigen::Matrix<T, 3, 1>& p) {
  Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
  Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(pose);
  return q.conjugate() * (p - t);
}

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }

  bool Plus(const double* x, const double* delta,
            double* x_plus_delta) const override {
    for (int i = 0; i < 3; ++i) x_plus_delta[i] = x[i] + delta[i];
    const Eigen::Map<const Eigen::Vector3d> r(delta + 3);
    const double theta = r.norm();
    Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
    if (theta > 0) dq = Eigen::Quaterniond(Eigen::AngleAxisd(theta, r / theta));
    const Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);
    Eigen::Quaterniond out = dq * q;
    out.normalize();
    x_plus_delta[3] = out.x();
    x_plus_delta[4] = out.y();
    x_plus_delta[5] = out.z();
    x_plus_delta[6] = out.w();
    return true;
  }

  // d Plus / d delta at delta = 0 (7x6, row-major).
  // Quaternion part: Exp(r) * q ~ (1, r/2) (x) q, so
  //   d q_vec / d r = 0.5 (q_w I - [q_vec]x),   d q_w / d r = -0.5 q_vec^T.
  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.topLeftCorner<3, 3>().setIdentity();
    const Eigen::Vector3d v(x[3], x[4], x[5]);
    const double w = x[6];
    J.block<3, 3>(3, 3) = 0.5 * (w * Eigen::Matrix3d::Identity() - Skew(v));
    J.block<1, 3>(6, 3) = -0.5 * v.transpose();
    return true;
  }

  bool Minus(const double* y, const double* x,
             double* y_minus_x) const override {
    const Vector6d d = BoxMinus(BlockToPose(y), BlockToPose(x));
    for (int i = 0; i < 6; ++i) y_minus_x[i] = d[i];
    return true;
  }

  // d Minus(y, x) / d y at y = x (6x7): the left inverse of PlusJacobian,
  //   d r / d q = 2 [q_w I + [q_vec]x, -q_vec].
  bool MinusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.topLeftCorner<3, 3>().setIdentity();
    const Eigen::Vector3d v(x[3], x[4], x[5]);
    const double w = x[6];
    J.block<3, 3>(3, 3) = 2.0 * (w * Eigen::Matrix3d::Identity() + Skew(v));
    J.block<3, 1>(3, 6) = -2.0 * v;
    return true;
  }
};

}  // namespace touchcal
