#include "touchcal/metrics.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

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

namespace {

// Two answers for the same T_a_b that differ by more than 1 mm or 0.1 deg
// come from a cycle of transforms that does not close.
void CheckSameAnswer(const Rigid3& T1, const std::string& from1,
                     const Rigid3& T2, const std::string& from2,
                     const std::string& a, const std::string& b) {
  const Rigid3 d = T1.inverse() * T2;
  const double dt = d.t.norm();
  double dr = Eigen::AngleAxisd(d.q.normalized()).angle();
  dr = std::min(dr, 2 * M_PI - dr);
  if (dt <= 1e-3 && dr <= 0.1 * M_PI / 180) return;
  char numbers[128];
  std::snprintf(numbers, sizeof(numbers), "%.3f mm and %.3f deg", dt * 1e3,
                dr * 180 / M_PI);
  throw InputError(
      "calibration", "transforms",
      "gives two different " + a + "<-" + b + ": " + from1 + " and " + from2 +
          " differ by " + numbers +
          " (a cycle of transforms that does not close); fix or remove one");
}

}  // namespace

Rigid3 RelativeTransform(const Calibration& calibration, const std::string& a,
                         const std::string& b) {
  // Every way the file gives T_a_b must agree: otherwise the answer would
  // depend on which one is looked at first.
  {
    std::vector<std::pair<Rigid3, std::string>> answers;
    if (const auto* d = calibration.Find(a, b))
      answers.push_back({d->T_parent_child, a + "<-" + b});
    if (const auto* i = calibration.Find(b, a))
      answers.push_back({i->T_parent_child.inverse(), b + "<-" + a});
    const auto* pa = calibration.Find(calibration.reference, a);
    const auto* pb = calibration.Find(calibration.reference, b);
    if (pa && pb)
      answers.push_back({pa->T_parent_child.inverse() * pb->T_parent_child,
                         calibration.reference + "<-" + a + " with " +
                             calibration.reference + "<-" + b});
    for (size_t k = 1; k < answers.size(); ++k)
      CheckSameAnswer(answers[0].first, answers[0].second, answers[k].first,
                      answers[k].second, a, b);
  }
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
