// Arm touch point.
//
// An arm touched board point i (nominal position d_i, correction c_i, both in
// the board frame) and its forward kinematics reported p_in_arm (the mean of
// the readings of that contact). The prediction is
//     p_hat_in_arm = T_board_arm^-1 * (d_i + c_i)
// and the whitened residual (3)
//     r = (p_hat_in_arm - p_in_arm) / touch_sigma.
// touch_sigma is the 1-sigma kinematic error of one contact per axis; it is
// not divided by sqrt(samples): repeated readings of one contact share its
// kinematic error and only average the jitter.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "problems/pose_manifold.h"

namespace touchcal {

struct TouchCost {
  TouchCost(const Eigen::Vector3d& p_in_arm, const Eigen::Vector3d& dot_in_board,
            double touch_sigma)
      : p_in_arm_(p_in_arm),
        dot_in_board_(dot_in_board),
        inv_sigma_(1.0 / touch_sigma) {}

  template <typename T>
  bool operator()(const T* pose_board_arm, const T* correction,
                  T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_in_board =
        dot_in_board_.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(correction);
    const Eigen::Matrix<T, 3, 1> p_hat = InverseTransformPoint(pose_board_arm, p_in_board);
    for (int k = 0; k < 3; ++k)
      residual[k] = (p_hat[k] - T(p_in_arm_[k])) * T(inv_sigma_);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& p_in_arm,
                                     const Eigen::Vector3d& dot_in_board,
                                     double touch_sigma) {
    return new ceres::AutoDiffCostFunction<TouchCost, 3, 7, 3>(
        new TouchCost(p_in_arm, dot_in_board, touch_sigma));
  }

  Eigen::Vector3d p_in_arm_;
  Eigen::Vector3d dot_in_board_;
  double inv_sigma_;
};

}  // namespace touchcal
