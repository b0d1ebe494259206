#include "touchcal/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "touchcal/exports.h"  // RotationToRpy
#include "src/core/text_util.h"
#include "touchcal/metrics.h"

namespace touchcal {

namespace {

// Widths of the parent and child columns: the longest names shown.
struct Columns {
  int parent = 0;
  int child = 0;
};

Columns ColumnsOf(const Calibration& cal) {
  Columns c;
  for (const auto* list : {&cal.transforms, &cal.relative_transforms}) {
    for (const auto& t : *list) {
      c.parent = std::max(c.parent, static_cast<int>(t.parent.size()));
      c.child = std::max(c.child, static_cast<int>(t.child.size()));
    }
  }
  return c;
}

std::string Line(const TransformEstimate& t, const Calibration& cal,
                 const Columns& columns) {
  constexpr double kDeg = kRadToDeg;
  char buf[512];
  // Angles that print as zero print without a sign ("0.000", not "-0.000").
  const auto unsigned_zero = [](Eigen::Vector3d v) {
    for (int i = 0; i < 3; ++i) {
      if (std::abs(v[i]) < 5e-4) v[i] = 0;
    }
    return v;
  };
  const Eigen::Vector3d r =
      unsigned_zero(t.T_parent_child.rotation_vector() * kDeg);
  const Eigen::Vector3d rpy =
      unsigned_zero(RotationToRpy(t.T_parent_child.rotation()) * kDeg);
  std::snprintf(buf, sizeof(buf),
                "  %-*s <- %-*s t = [%8.2f %8.2f %8.2f] mm  rotvec = [%7.3f "
                "%7.3f %7.3f] deg  rpy = [%8.3f %8.3f %8.3f] deg",
                columns.parent, t.parent.c_str(), columns.child,
                t.child.c_str(), t.T_parent_child.t.x() * 1e3,
                t.T_parent_child.t.y() * 1e3, t.T_parent_child.t.z() * 1e3,
                r.x(), r.y(), r.z(), rpy.x(), rpy.y(), rpy.z());
  std::string s = buf;
  if (t.covariance) {
    const Matrix6d& C = *t.covariance;
    const double st = std::sqrt(C(0, 0) + C(1, 1) + C(2, 2));
    const double sr = std::sqrt(C(3, 3) + C(4, 4) + C(5, 5));
    std::snprintf(buf, sizeof(buf), "  1-sigma %.3f mm, %.4f deg", st * 1e3,
                  sr * kDeg);
    s += buf;
    if (t.parent != "board" && cal.reference == "board") {
      // Point transfer over the paper's workspace, for tool pairs.
      try {
        const Rigid3 T_child_board = RelativeTransform(cal, t.child, "board");
        const double rms = PredictedTransferRms(
            t.T_parent_child, C, T_child_board, WorkspacePoints());
        std::snprintf(buf, sizeof(buf),
                      "  (workspace point transfer %.3f mm RMS)", rms * 1e3);
        s += buf;
      } catch (...) {
      }
    }
  }
  return s;
}

}  // namespace

std::string FormatDepthScale(const Calibration& cal) {
  if (!cal.depth_scale) return "";
  const double s = cal.depth_scale->value;
  const double sigma = cal.depth_scale->sigma;
  // One decimal of a per cent, two when the 1-sigma is below 0.1 %.
  const int digits = sigma > 0 && sigma < 0.001 ? 2 : 1;
  char buf[256];
  std::snprintf(buf, sizeof(buf), "depth reads %.*f %% %s", digits,
                std::abs(s) * 100, s >= 0 ? "long" : "short");
  std::string line = buf;
  if (sigma > 0) {
    std::snprintf(buf, sizeof(buf), " (\u00b1%.*f %%)", digits, sigma * 100);
    line += buf;
  }
  if (std::abs(s) > 0.01 && (sigma > 0 ? std::abs(s) > 3 * sigma : true))
    line +=
        ": larger than a calibrated RealSense (about 1 %); run Intel's "
        "on-chip calibration (RealSense Viewer or Dynamic Calibrator) or keep "
        "touchcal's estimate (depth_scale in this calibration file corrects "
        "it)";
  return line;
}

std::string FormatSummary(const Calibration& cal) {
  std::ostringstream os;
  os << "method: " << cal.method;
  // A direct method's status is the method itself: only its detail is news.
  const bool named = cal.status != SolveStatus::kNone && cal.status != SolveStatus::kDirect;
  if (named) os << " (" << SolveStatusName(cal.status);
  if (!cal.status_detail.empty()) os << (named ? ": " : " (") << cal.status_detail;
  if (named || !cal.status_detail.empty()) os << ")";
  os << "\n";
  os << "transforms (T_parent_child; 1-sigma over translation norm and "
        "rotation angle):\n"
        "  (t: translation, mm; rotvec: rotation vector = axis * angle, deg; "
        "rpy: fixed-axis roll, pitch, yaw, R = Rz(yaw) Ry(pitch) Rx(roll), "
        "deg)\n";
  const Columns columns = ColumnsOf(cal);
  for (const auto& t : cal.transforms) os << Line(t, cal, columns) << "\n";
  if (!cal.relative_transforms.empty()) {
    os << "relative transforms:\n";
    for (const auto& t : cal.relative_transforms) {
      os << Line(t, cal, columns) << "\n";
    }
  }
  if (!cal.residuals.empty()) {
    os << "residuals:\n";
    int name_width = 15;
    for (const auto& g : cal.residuals) {
      name_width = std::max(name_width, static_cast<int>(g.name.size()));
    }
    char buf[512];
    for (const auto& g : cal.residuals) {
      std::snprintf(buf, sizeof(buf),
                    "  %-*s n = %-7d rms = %.4f %s  chi2/dof = %.2f\n",
                    name_width, g.name.c_str(), g.count, g.rms, g.unit.c_str(),
                    g.variance_factor);
      os << buf;
    }
    // Only the refinement computes the overall chi^2/dof (0: not computed).
    if (std::isfinite(cal.variance_factor) && cal.variance_factor > 0) {
      std::snprintf(buf, sizeof(buf), "  overall chi2/dof = %.3f\n",
                    cal.variance_factor);
      os << buf;
    }
  }
  if (cal.depth_scale) os << FormatDepthScale(cal) << "\n";
  if (!cal.outliers.empty()) {
    os << "outliers (normalised residual > threshold):\n";
    for (const auto& o : cal.outliers)
      os << "  " << o.group << ": " << o.what << " (" << o.normalized_residual
         << " sigma)\n";
  }
  for (const auto& w : cal.warnings) os << "warning: " << w << "\n";
  if (cal.solver_seconds > 0) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "solver: %d iterations, %.3f s\n",
                  cal.solver_iterations, cal.solver_seconds);
    os << buf;
  }
  return os.str();
}

}  // namespace touchcal
