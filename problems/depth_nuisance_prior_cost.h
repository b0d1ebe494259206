// Prior on a view's depth-error nuisance nu = [o, a, b] (depth_plane_cost.h):
//     r = [o / sigma_offset, a / sigma_tilt, b / sigma_tilt]
// Without it the offset would be free and absorb the depth's distance
// information entirely; with it, depth informs the distance only as far as
// the sensor's calibration is trusted.
#pragma once

#include <ceres/autodiff_cost_function.h>

namespace touchcal {

struct DepthNuisancePriorCost {
  DepthNuisancePriorCost(double sigma_offset, double sigma_tilt)
      : inv_offset_(1.0 / sigma_offset), inv_tilt_(1.0 / sigma_tilt) {}

  template <typename T>
  bool operator()(const T* nuisance, T* residual) const {
    residual[0] = nuisance[0] * T(inv_offset_);
    residual[1] = nuisance[1] * T(inv_tilt_);
    residual[2] = nuisance[2] * T(inv_tilt_);
    return true;
  }

  static ceres::CostFunction* Create(double sigma_offset, double sigma_tilt) {
    return new ceres::AutoDiffCostFunction<DepthNuisancePriorCost, 3, 3>(
        new DepthNuisancePriorCost(sigma_offset, sigma_tilt));
  }

  double inv_offset_;
  double inv_tilt_;
};

}  // namespace touchcal
