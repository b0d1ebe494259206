// A zero-mean prior with independent 1-sigmas on the N entries of one
// parameter block x:
//     r_k = x_k / sigma_k                                   (N residuals)
// Used for
// - the board's manufacturing tolerance: each dot's correction c (board
//   frame), sigmas [in_plane, in_plane, flatness]; these priors also fix the
//   gauge (without them a common motion of all dots and all poses would
//   leave every other residual unchanged);
// - the depth nuisance of a view [offset, tilt_x, tilt_y]
//   (depth_plane_cost.h), sigmas [offset, tilt, tilt];
// - the error of one recorded tip pose delta = [dt, r] in the arm's base
//   frame (geometry.h convention: R_true = Exp(r) R_recorded, t_true =
//   t_recorded + dt), sigmas [sigma_t x3, sigma_r x3]; delta enters the
//   camera chain through MountLink (camera_chain.h).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <array>

namespace touchcal {

template <int N>
struct DiagonalPriorCost {
  explicit DiagonalPriorCost(const std::array<double, N>& sigmas) {
    for (int k = 0; k < N; ++k) inv_sigma_[k] = 1.0 / sigmas[k];
  }

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int k = 0; k < N; ++k) residual[k] = x[k] * T(inv_sigma_[k]);
    return true;
  }

  static ceres::CostFunction* Create(const std::array<double, N>& sigmas) {
    return new ceres::AutoDiffCostFunction<DiagonalPriorCost, N, N>(
        new DiagonalPriorCost(sigmas));
  }

  std::array<double, N> inv_sigma_;
};

}  // namespace touchcal
