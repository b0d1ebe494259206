// Between the analysis of uncertainty-report (src/analysis/report.cc) and its HTML
// page (src/analysis/report_html.cc); internal.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/compare.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/report.h"
#include "touchcal/session.h"

namespace touchcal {
namespace report_internal {

constexpr int kDraws = 2000;  // draws for the 95% bounds

struct Bounds {
  double rms = std::nan("");
  double q95 = std::nan("");
};

// sqrt(E|d|^2) and the 95% quantile of |d| for d = translation or rotation
// part of delta ~ N(0, C).
Bounds PartBounds(const Matrix6d& C, bool rotation, uint32_t seed);

// Point-transfer RMS over the workspace and the 95% quantile of the
// per-point error, pooled over points and draws.
Bounds TransferBounds(const Rigid3& T_ab, const Matrix6d& C,
                      const Rigid3& T_b_board,
                      const std::vector<Eigen::Vector3d>& ws, uint32_t seed);

// A pair of board tools with a relative covariance.
struct ToolPair {
  std::string a, b;
  Rigid3 T_ab, T_b_board;
  Matrix6d C;
  Bounds transfer;
};

// A residual above the outlier threshold (recomputed from the session).
struct Outlier {
  std::string group, what;
  double sigmas, size;
  std::string unit;
};

// What the page shows beyond UncertaintyReport's own fields.
struct ReportAnalysis {
  ResidualSet res;
  bool any_cov = false;
  std::vector<ToolPair> pairs;    // arms sorted, camera last
  std::vector<Outlier> outliers;  // largest first
  int overlay_view = -1;          // view of rep.overlay, -1 without
};

// Writes rep->html and rep->sections from the analysis and rep's verdicts,
// weak directions, advice and overlay.
void WriteReportHtml(const Session& session, const Observations& obs,
                     const Calibration& cal, const ReportOptions& options,
                     const ReportAnalysis& analysis, UncertaintyReport* rep);

}  // namespace report_internal
}  // namespace touchcal
