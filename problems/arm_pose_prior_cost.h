// Prior on the error of one recorded tip pose (robot kinematics and
// timing): delta = [dt, r] in the arm's base frame (the convention of
// geometry.h: R_true = Exp(r) R_recorded, t_true = t_recorded + dt), zero
// mean with 1-sigma sigma_t (m, per axis) and sigma_r (rad, per axis):
//     r = [dt / sigma_t, r / sigma_r]                          (6 residuals)
// delta enters the camera chain through MountLink (camera_chain.h).
#pragma once

#include <ceres/autodiff_cost_function.h>

namespace touchcal {

struct ArmPosePriorCost {
  ArmPosePriorCost(double sigma_t, double sigma_r)
      : inv_sigma_t_(1.0 / sigma_t), inv_sigma_r_(1.0 / sigma_r) {}

  template <typename T>
  bool operator()(const T* delta, T* residual) const {
    for (int k = 0; k < 3; ++k) residual[k] = delta[k] * T(inv_sigma_t_);
    for (int k = 3; k < 6; ++k) residual[k] = delta[k] * T(inv_sigma_r_);
    return true;
  }

  static ceres::CostFunction* Create(double sigma_t, double sigma_r) {
    return new ceres::AutoDiffCostFunction<ArmPosePriorCost, 6, 6>(
        new ArmPosePriorCost(sigma_t, sigma_r));
  }

  double inv_sigma_t_;
  double inv_sigma_r_;
};

}  // namespace touchcal
