// Reprojection of a board point into the colour image: a marker corner
// (correction fixed at zero: the marker is the board's reference print) or a
// reference dot centre (with its correction c_i).
//
//     p_in_camera = T_board_camera(view)^-1 * (d + c)     (camera_chain.h,
//                   with the view's arm-pose error delta)
//     r = (Project(p_in_camera) - u_detected) / sigma_px   (2 residuals)
//
// Project() is the OpenCV pinhole model with k1 k2 p1 p2 k3 distortion, so
// detections are used in raw (distorted) pixels, as detected.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "problems/camera_chain.h"

namespace touchcal {

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& u_detected,
                   const Eigen::Vector3d& point_in_board,
                   const PinholeModel& model, const MountLink& link,
                   double sigma_px)
      : u_detected_(u_detected),
        point_in_board_(point_in_board),
        model_(model),
        link_(link),
        inv_sigma_(1.0 / sigma_px) {}

  template <typename T>
  bool operator()(const T* pose_board_mount, const T* pose_tip_camera,
                  const T* correction, const T* delta, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_in_board =
        point_in_board_.cast<T>() +
        Eigen::Map<const Eigen::Matrix<T, 3, 1>>(correction);
    const Eigen::Matrix<T, 3, 1> p_in_camera = BoardToCamera(
        pose_board_mount, link_, delta, pose_tip_camera, p_in_board);
    return model_.Residual(p_in_camera, u_detected_, inv_sigma_, residual);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& u_detected,
                                     const Eigen::Vector3d& point_in_board,
                                     const PinholeModel& model,
                                     const MountLink& link, double sigma_px) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 7, 7, 3, 6>(
        new ReprojectionCost(u_detected, point_in_board, model, link,
                             sigma_px));
  }

  Eigen::Vector2d u_detected_;
  Eigen::Vector3d point_in_board_;
  PinholeModel model_;
  MountLink link_;
  double inv_sigma_;
};

}  // namespace touchcal
