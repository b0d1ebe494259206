// The camera pose of one view as a chain of parameter blocks, shared by the
// camera cost terms:
//     T_board_camera(view) = T_board_mount * T_mount_tip(view) * T_tip_camera
// Arm-mounted camera: mount = the carrying arm (block T_board_<arm>, shared
// with that arm's touches), T_mount_tip(view) = the recorded tip pose with
// its error block (MountLink), T_tip_camera = the hand-eye block.
// Board on an arm: the first block is T_board_<arm>_tip, T_mount_tip(view)
// the inverse of the recorded tip pose, the last block T_<arm>_camera.
// Fixed camera: the first block is a constant identity pose, T_mount_tip is
// the identity, and T_tip_camera is T_board_camera.
#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "problems/pose_manifold.h"
#include "touchcal/geometry.h"

namespace touchcal {

// The chain's middle link from the recorded tip pose T_arm_tip(view),
// corrected by the view's arm-pose error delta = [dt, r] (geometry.h
// convention, in the arm's base frame: R = Exp(r) R_rec, t = t_rec + dt):
// camera on the arm: T_mount_tip = corrected pose; board on the arm
// (inverted): T_mount_tip = corrected pose^-1. A fixed camera uses the
// identity with delta held at zero.
struct MountLink {
  Rigid3 recorded;
  bool inverted = false;

  template <typename T>
  void Evaluate(const T* delta, Eigen::Quaternion<T>* q,
                Eigen::Matrix<T, 3, 1>* t) const {
    T dq[4];
    ceres::AngleAxisToQuaternion(delta + 3, dq);  // w, x, y, z
    const Eigen::Quaternion<T> q_c =
        Eigen::Quaternion<T>(dq[0], dq[1], dq[2], dq[3]) * recorded.q.cast<T>();
    const Eigen::Matrix<T, 3, 1> t_c =
        recorded.t.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(delta);
    if (inverted) {
      *q = q_c.conjugate();
      *t = -(*q * t_c);
    } else {
      *q = q_c;
      *t = t_c;
    }
  }
};

// p_in_camera = T_board_camera(view)^-1 * p_in_board.
template <typename T>
Eigen::Matrix<T, 3, 1> BoardToCamera(const T* pose_board_mount,
                                     const MountLink& link, const T* delta,
                                     const T* pose_tip_camera,
                                     const Eigen::Matrix<T, 3, 1>& p_in_board) {
  Eigen::Quaternion<T> q;
  Eigen::Matrix<T, 3, 1> t;
  link.Evaluate(delta, &q, &t);
  const Eigen::Matrix<T, 3, 1> p_in_mount =
      InverseTransformPoint(pose_board_mount, p_in_board);
  const Eigen::Matrix<T, 3, 1> p_in_tip = q.conjugate() * (p_in_mount - t);
  return InverseTransformPoint(pose_tip_camera, p_in_tip);
}

// p_in_board = T_board_camera(view) * p_in_camera.
template <typename T>
Eigen::Matrix<T, 3, 1> CameraToBoard(
    const T* pose_board_mount, const MountLink& link, const T* delta,
    const T* pose_tip_camera, const Eigen::Matrix<T, 3, 1>& p_in_camera) {
  Eigen::Quaternion<T> q;
  Eigen::Matrix<T, 3, 1> t;
  link.Evaluate(delta, &q, &t);
  const Eigen::Matrix<T, 3, 1> p_in_tip =
      TransformPoint(pose_tip_camera, p_in_camera);
  const Eigen::Matrix<T, 3, 1> p_in_mount = q * p_in_tip + t;
  return TransformPoint(pose_board_mount, p_in_mount);
}

// OpenCV pinhole + (k1, k2, p1, p2, k3) distortion.
struct PinholeModel {
  double fx, fy, cx, cy;
  double k1, k2, p1, p2, k3;

  template <typename T>
  Eigen::Matrix<T, 2, 1> Project(const Eigen::Matrix<T, 3, 1>& p) const {
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (T(k1) + r2 * (T(k2) + r2 * T(k3)));
    const T xd = x * radial + T(2 * p1) * x * y + T(p2) * (r2 + T(2) * x * x);
    const T yd = y * radial + T(p1) * (r2 + T(2) * y * y) + T(2 * p2) * x * y;
    return Eigen::Matrix<T, 2, 1>(T(fx) * xd + T(cx), T(fy) * yd + T(cy));
  }

  // The whitened reprojection residual (Project(p) - u_detected) *
  // inv_sigma of a point p in this camera's frame; false behind it.
  template <typename T>
  bool Residual(const Eigen::Matrix<T, 3, 1>& p,
                const Eigen::Vector2d& u_detected, double inv_sigma,
                T* residual) const {
    if (p[2] <= T(1e-6)) return false;
    const Eigen::Matrix<T, 2, 1> u = Project(p);
    residual[0] = (u[0] - T(u_detected[0])) * T(inv_sigma);
    residual[1] = (u[1] - T(u_detected[1])) * T(inv_sigma);
    return true;
  }
};

}  // namespace touchcal
