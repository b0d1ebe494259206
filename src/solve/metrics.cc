#include "touchcal/metrics.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "touchcal/errors.h"

namespace touchcal {

std::vector<Eigen::Vector3d> WorkspacePoints(double radius, double height,
                                             double step) {
  std::vector<Eigen::Vector3d> points;
  const int n = static_cast<int>(std::floor(radius / step + 1e-9));
  const int nz = static_cast<int>(std::floor(height / step + 1e-9));
  for (int iz = 0; iz <= nz; ++iz)
    for (int ix = -n; ix <= n; ++ix)
      for (int iy = -n; iy <= n; ++iy) {
        const Eigen::Vector3d p(ix * step, iy * step, iz * step);
        if (p.head<2>().norm() <= radius + 1e-12) points.push_back(p);
      }
  return points;
}

TransferError PointTransferError(const Rigid3& T_a_b_estimated,
                                 const Rigid3& T_a_b_true,
                                 const Rigid3& T_b_board_true,
                                 const std::vector<Eigen::Vector3d>& workspace) {
  TransferError e;
  double sum = 0;
  for (const auto& x : workspace) {
    const Eigen::Vector3d p_b = T_b_board_true * x;
    const double d = (T_a_b_estimated * p_b - T_a_b_true * p_b).norm();
    sum += d * d;
    e.max = std::max(e.max, d);
  }
  e.rms = workspace.empty() ? 0 : std::sqrt(sum / workspace.size());
  return e;
}

double PredictedTransferRms(const Rigid3& T_a_b, const Matrix6d& cov_a_b,
                            const Rigid3& T_b_board,
                            const std::vector<Eigen::Vector3d>& workspace) {
  double sum = 0;
  for (const auto& x : workspace) {
    const Eigen::Matrix<double, 3, 6> J = TransformPointJacobian(T_a_b, T_b_board * x);
    sum += (J * cov_a_b * J.transpose()).trace();
  }
  return workspace.empty() ? 0 : std::sqrt(sum / workspace.size());
}

Rigid3 RelativeTransform(const Calibration& calibration, const std::string& a,
                         const std::string& b) {
  if (const auto* direct = calibration.Find(a, b)) return direct->T_parent_child;
  if (const auto* inverse = calibration.Find(b, a)) return inverse->T_parent_child.inverse();
  for (const auto& r : calibration.relative_transforms) {
    if (r.parent == a && r.child == b) return r.T_parent_child;
    if (r.parent == b && r.child == a) return r.T_parent_child.inverse();
  }
  const auto* pa = calibration.Find(calibration.reference, a);
  const auto* pb = calibration.Find(calibration.reference, b);
  if (pa && pb) return pa->T_parent_child.inverse() * pb->T_parent_child;
  throw CalibrationError("calibration has no transform between '" + a + "' and '" + b + "'");
}

double Nees(const Rigid3& T_true, const Rigid3& T_estimated, const Matrix6d& cov) {
  const Vector6d d = BoxMinus(T_true, T_estimated);
  return d.dot(cov.ldlt().solve(d));
}

}  // namespace touchcal
