// The camera pose of one view as a chain of parameter blocks, shared by the
// camera cost terms:
//     T_board_camera(view) = T_board_mount * T_mount_tip(view) * T_tip_camera
// Arm-mounted camera: mount = the carrying arm (block T_board_<arm>, shared
// with that arm's touches), T_mount_tip(view) = the recorded tip pose
// (constant), T_tip_camera = the hand-eye block.
// Fixed camera: the first block is a constant identity pose, T_mount_tip is
// the identity, and T_tip_camera is T_board_camera.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "problems/pose_manifold.h"
#include "touchcal/geometry.h"

namespace touchcal {

// p_in_camera = T_board_camera(view)^-1 * p_in_board.
template <typename T>
Eigen::Matrix<T, 3, 1> BoardToCamera(const T* pose_board_mount,
                                     const Rigid3& T_mount_tip,
                                     const T* pose_tip_camera,
                                     const Eigen::Matrix<T, 3, 1>& p_in_board) {
  const Eigen::Matrix<T, 3, 1> p_in_mount =
      InverseTransformPoint(pose_board_mount, p_in_board);
  const Eigen::Matrix<T, 3, 1> p_in_tip =
      T_mount_tip.q.conjugate().cast<T>() * (p_in_mount - T_mount_tip.t.cast<T>());
  return InverseTransformPoint(pose_tip_camera, p_in_tip);
}

// p_in_board = T_board_camera(view) * p_in_camera.
template <typename T>
Eigen::Matrix<T, 3, 1> CameraToBoard(const T* pose_board_mount,
                                     const Rigid3& T_mount_tip,
                                     const T* pose_tip_camera,
                                     const Eigen::Matrix<T, 3, 1>& p_in_camera) {
  const Eigen::Matrix<T, 3, 1> p_in_tip = TransformPoint(pose_tip_camera, p_in_camera);
  const Eigen::Matrix<T, 3, 1> p_in_mount =
      T_mount_tip.q.cast<T>() * p_in_tip + T_mount_tip.t.cast<T>();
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
};

}  // namespace touchcal
