#include "touchcal/summary.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "touchcal/metrics.h"

namespace touchcal {

namespace {

std::string Line(const TransformEstimate& t, const Calibration& cal) {
  constexpr double kDeg = 180.0 / M_PI;
  char buf[512];
  const Eigen::Vector3d r = t.T_parent_child.rotation_vector();
  std::snprintf(buf, sizeof(buf),
                "  %-8s <- %-8s t = [%8.2f %8.2f %8.2f] mm  r = [%7.3f %7.3f %7.3f] deg",
                t.parent.c_str(), t.child.c_str(), t.T_parent_child.t.x() * 1e3,
                t.T_parent_child.t.y() * 1e3, t.T_parent_child.t.z() * 1e3, r.x() * kDeg,
                r.y() * kDeg, r.z() * kDeg);
  std::string s = buf;
  if (t.covariance) {
    const Matrix6d& C = *t.covariance;
    const double st = std::sqrt(C(0, 0) + C(1, 1) + C(2, 2));
    const double sr = std::sqrt(C(3, 3) + C(4, 4) + C(5, 5));
    std::snprintf(buf, sizeof(buf), "  1-sigma %.3f mm, %.4f deg", st * 1e3, sr * kDeg);
    s += buf;
    if (t.parent != "board" && cal.reference == "board") {
      // Point transfer over the paper's workspace, for tool pairs.
      try {
        const Rigid3 T_child_board = RelativeTransform(cal, t.child, "board");
        const double rms = PredictedTransferRms(t.T_parent_child, C, T_child_board,
                                                WorkspacePoints());
        std::snprintf(buf, sizeof(buf), "  (workspace point transfer %.3f mm RMS)", rms * 1e3);
        s += buf;
      } catch (...) {
      }
    }
  }
  return s;
}

}  // namespace

std::string FormatSummary(const Calibration& cal) {
  std::ostringstream os;
  os << "method: " << cal.method;
  if (cal.status != SolveStatus::kNone) os << " (" << SolveStatusName(cal.status);
  if (!cal.status_detail.empty())
    os << (cal.status != SolveStatus::kNone ? ": " : " (") << cal.status_detail;
  if (cal.status != SolveStatus::kNone || !cal.status_detail.empty()) os << ")";
  os << "\n";
  os << "transforms (T_parent_child; 1-sigma over translation norm and rotation angle):\n";
  for (const auto& t : cal.transforms) os << Line(t, cal) << "\n";
  if (!cal.relative_transforms.empty()) {
    os << "relative transforms:\n";
    for (const auto& t : cal.relative_transforms) os << Line(t, cal) << "\n";
  }
  if (!cal.residuals.empty()) {
    os << "residuals:\n";
    char buf[256];
    for (const auto& g : cal.residuals) {
      std::snprintf(buf, sizeof(buf), "  %-15s n = %-7d rms = %.4f %s  chi2/dof = %.2f\n",
                    g.name.c_str(), g.count, g.rms, g.unit.c_str(), g.variance_factor);
      os << buf;
    }
    std::snprintf(buf, sizeof(buf), "  overall chi2/dof = %.3f\n", cal.variance_factor);
    os << buf;
  }
  if (!cal.outliers.empty()) {
    os << "outliers (normalised residual > threshold):\n";
    for (const auto& o : cal.outliers)
      os << "  " << o.group << ": " << o.what << " (" << o.normalized_residual << " sigma)\n";
  }
  for (const auto& w : cal.warnings) os << "warning: " << w << "\n";
  if (cal.solver_seconds > 0) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "solver: %d iterations, %.3f s\n", cal.solver_iterations,
                  cal.solver_seconds);
    os << buf;
  }
  return os.str();
}

}  // namespace touchcal
