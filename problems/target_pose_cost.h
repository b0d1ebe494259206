// A measured target pose (pose-pair sessions: easy_handeye, MoveIt
// Calibration): an external detector's T_camera_board for the view.
//
//     T_board_camera(view) = T_board_mount * T_mount_tip(view) * T_tip_camera
//                            (camera_chain.h, with the view's arm-pose error)
//     T_camera_board(pred) = T_board_camera(view)^-1
//     r_t = (t_pred - t_meas) / sigma_t                        (camera frame)
//     r_r = Log(R_pred * R_meas^T) / sigma_r    (rotation vector, on the left
//                                                in the camera frame)
// 6 residuals; the file convention of a T_camera_board covariance
// (geometry.h), so a detector's 1-sigma per axis is what the sigmas mean.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "problems/camera_chain.h"

namespace touchcal {

struct TargetPoseCost {
  TargetPoseCost(const Rigid3& T_camera_board, const MountLink& link,
                 double sigma_t, double sigma_r)
      : measured_(T_camera_board),
        link_(link),
        inv_sigma_t_(1.0 / sigma_t),
        inv_sigma_r_(1.0 / sigma_r) {}

  template <typename T>
  bool operator()(const T* pose_board_mount, const T* pose_tip_camera,
                  const T* delta, T* residual) const {
    using Q = Eigen::Quaternion<T>;
    using V = Eigen::Matrix<T, 3, 1>;
    Q q_mt;
    V t_mt;
    link_.Evaluate(delta, &q_mt, &t_mt);
    const Eigen::Map<const Q> q_bm(pose_board_mount + 3);
    const Eigen::Map<const V> t_bm(pose_board_mount);
    const Eigen::Map<const Q> q_tc(pose_tip_camera + 3);
    const Eigen::Map<const V> t_tc(pose_tip_camera);
    const Q q_bc = q_bm * q_mt * q_tc;
    const V t_bc = q_bm * (q_mt * t_tc + t_mt) + t_bm;
    const Q q_cb = q_bc.conjugate();
    const V t_cb = -(q_cb * t_bc);
    for (int k = 0; k < 3; ++k)
      residual[k] = (t_cb[k] - T(measured_.t[k])) * T(inv_sigma_t_);
    const Q e = q_cb * measured_.q.conjugate().cast<T>();
    // w, x, y, z for ceres; the sign of w is irrelevant to the angle axis
    // ceres returns (it takes the short way for w < 0).
    const T wxyz[4] = {e.w(), e.x(), e.y(), e.z()};
    T r[3];
    ceres::QuaternionToAngleAxis(wxyz, r);
    for (int k = 0; k < 3; ++k) residual[3 + k] = r[k] * T(inv_sigma_r_);
    return true;
  }

  static ceres::CostFunction* Create(const Rigid3& T_camera_board,
                                     const MountLink& link, double sigma_t,
                                     double sigma_r) {
    return new ceres::AutoDiffCostFunction<TargetPoseCost, 6, 7, 7, 6>(
        new TargetPoseCost(T_camera_board, link, sigma_t, sigma_r));
  }

  Rigid3 measured_;
  MountLink link_;
  double inv_sigma_t_, inv_sigma_r_;
};

}  // namespace touchcal
