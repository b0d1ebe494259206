// A Gaussian prior with a full 6x6 covariance on one pose block: the
// stereo extrinsics T_left_right of a stereo camera, known from its stereo
// calibration with covariance C (file convention [dt, r], geometry.h).
//
//     e = [t - t0, Log(R R0^T)]          (the tangent of pose_manifold.h)
//     r = L^-1 e,  C = L L^T             (6 residuals, whitened)
//
// so that |r|^2 = e^T C^-1 e. At the prior e = 0, and near it e is the
// manifold's own tangent, so the information C^-1 enters the problem in
// the same convention as the covariance Ceres returns for the block.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "problems/pose_manifold.h"
#include "touchcal/geometry.h"

namespace touchcal {

struct PosePriorCost {
  PosePriorCost(const Rigid3& prior, const Matrix6d& covariance)
      : prior_(prior) {
    // L^-1 from the Cholesky factor (the parser checked C is positive
    // definite).
    const Eigen::LLT<Matrix6d> llt(covariance);
    inv_l_ = llt.matrixL().solve(Matrix6d::Identity());
  }

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    Eigen::Matrix<T, 6, 1> e;
    for (int k = 0; k < 3; ++k) e[k] = pose[k] - T(prior_.t[k]);
    // R R0^T as a quaternion (w, x, y, z for ceres), then its rotation
    // vector.
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Quaternion<T> d = q * prior_.q.conjugate().cast<T>();
    const T dq[4] = {d.w(), d.x(), d.y(), d.z()};
    T r[3];
    ceres::QuaternionToAngleAxis(dq, r);
    for (int k = 0; k < 3; ++k) e[3 + k] = r[k];
    const Eigen::Matrix<T, 6, 1> w = inv_l_.cast<T>() * e;
    for (int k = 0; k < 6; ++k) residual[k] = w[k];
    return true;
  }

  static ceres::CostFunction* Create(const Rigid3& prior,
                                     const Matrix6d& covariance) {
    return new ceres::AutoDiffCostFunction<PosePriorCost, 6, 7>(
        new PosePriorCost(prior, covariance));
  }

  Rigid3 prior_;
  Matrix6d inv_l_;
};

}  // namespace touchcal
