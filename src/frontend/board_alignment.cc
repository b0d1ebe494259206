#include "touchcal/board_alignment.h"

#include <cmath>

#include "touchcal/errors.h"

namespace touchcal {

Rigid3 AlignPoseToPlane(const Rigid3& T_camera_board_pnp,
                        const Plane& plane_in_camera) {
  Eigen::Vector3d n = plane_in_camera.normal.normalized();
  double d = plane_in_camera.d / plane_in_camera.normal.norm();
  if (d < 0) {
    n = -n;
    d = -d;
  }
  const Eigen::Matrix3d R_pnp = T_camera_board_pnp.rotation();
  const Eigen::Vector3d x_pnp = R_pnp.col(0);
  Eigen::Vector3d x = x_pnp - x_pnp.dot(n) * n;
  if (x.norm() < 1e-6) {
    throw CalibrationError(
        "AlignPoseToPlane: the marker's x axis is perpendicular to the depth "
        "plane; the PnP pose and the plane disagree");
  }
  x.normalize();
  const Eigen::Vector3d y = n.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = n;

  const Eigen::Vector3d& t_pnp = T_camera_board_pnp.t;
  const double n_dot_t = n.dot(t_pnp);
  // The ray must hit the plane in front of the camera at a sane angle.
  if (std::abs(n_dot_t) < 1e-6 * t_pnp.norm() || t_pnp.norm() == 0) {
    throw CalibrationError(
        "AlignPoseToPlane: the marker's viewing ray is parallel to the depth "
        "plane");
  }
  const double s = -d / n_dot_t;
  if (s <= 0) {
    throw CalibrationError(
        "AlignPoseToPlane: the depth plane is behind the camera along the "
        "marker's viewing ray");
  }
  return Rigid3(R, s * t_pnp);
}

}  // namespace touchcal
