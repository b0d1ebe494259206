// Board manufacturing tolerance: each dot's correction c (board frame) is a
// zero-mean error with 1-sigma in_plane along x and y and flatness along z:
//     r = [c.x / in_plane, c.y / in_plane, c.z / flatness]
// These priors also fix the gauge: without them a common motion of all dots
// and all poses would leave every other residual unchanged.
#pragma once

#include <ceres/autodiff_cost_function.h>

namespace touchcal {

struct DotToleranceCost {
  DotToleranceCost(double in_plane, double flatness)
      : inv_in_plane_(1.0 / in_plane), inv_flatness_(1.0 / flatness) {}

  template <typename T>
  bool operator()(const T* correction, T* residual) const {
    residual[0] = correction[0] * T(inv_in_plane_);
    residual[1] = correction[1] * T(inv_in_plane_);
    residual[2] = correction[2] * T(inv_flatness_);
    return true;
  }

  static ceres::CostFunction* Create(double in_plane, double flatness) {
    return new ceres::AutoDiffCostFunction<DotToleranceCost, 3, 3>(
        new DotToleranceCost(in_plane, flatness));
  }

  double inv_in_plane_;
  double inv_flatness_;
};

}  // namespace touchcal
