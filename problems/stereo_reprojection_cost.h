// Reprojection of a board point into the right eye of a stereo camera: a
// marker corner or a reference dot centre (with its correction c_i) seen in
// the right image, through the stereo extrinsics T_left_right (the camera
// frame is the left eye's):
//
//     p_left  = T_board_camera(view)^-1 * (d + c)     (camera_chain.h)
//     p_right = T_left_right^-1 * p_left
//     r = (Project_right(p_right) - u_detected) / sigma_px   (2 residuals)
//
// Project_right() is the right eye's OpenCV pinhole model (its own
// intrinsics and k1 k2 p1 p2 k3 distortion), on raw detected pixels.
// T_left_right is a parameter block: held fixed, or refined under its
// stereo-calibration prior (pose_prior_cost.h).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "problems/camera_chain.h"

namespace touchcal {

struct StereoReprojectionCost {
  StereoReprojectionCost(const Eigen::Vector2d& u_detected,
                         const Eigen::Vector3d& point_in_board,
                         const PinholeModel& right_model, const MountLink& link,
                         double sigma_px)
      : u_detected_(u_detected),
        point_in_board_(point_in_board),
        model_(right_model),
        link_(link),
        inv_sigma_(1.0 / sigma_px) {}

  template <typename T>
  bool operator()(const T* pose_board_mount, const T* pose_tip_camera,
                  const T* pose_left_right, const T* correction, const T* delta,
                  T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_in_board =
        point_in_board_.cast<T>() +
        Eigen::Map<const Eigen::Matrix<T, 3, 1>>(correction);
    const Eigen::Matrix<T, 3, 1> p_left = BoardToCamera(
        pose_board_mount, link_, delta, pose_tip_camera, p_in_board);
    const Eigen::Matrix<T, 3, 1> p_right =
        InverseTransformPoint(pose_left_right, p_left);
    return model_.Residual(p_right, u_detected_, inv_sigma_, residual);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& u_detected,
                                     const Eigen::Vector3d& point_in_board,
                                     const PinholeModel& right_model,
                                     const MountLink& link, double sigma_px) {
    return new ceres::AutoDiffCostFunction<StereoReprojectionCost, 2, 7, 7, 7,
                                           3, 6>(new StereoReprojectionCost(
        u_detected, point_in_board, right_model, link, sigma_px));
  }

  Eigen::Vector2d u_detected_;
  Eigen::Vector3d point_in_board_;
  PinholeModel model_;
  MountLink link_;
  double inv_sigma_;
};

}  // namespace touchcal
