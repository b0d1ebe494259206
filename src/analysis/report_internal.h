// Shared between src/analysis/report.cc, src/analysis/report_html.cc and
// src/analysis/report_svg.cc (internal).
#pragma once

#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/compare.h"
#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {
namespace report_internal {

std::string Esc(const std::string& s);    // HTML/SVG text escape
std::string Fix(double v, int decimals);  // "n/a" when not finite
std::string Arrow(const std::string& parent, const std::string& child);
std::string Display(const std::string& name);  // "a<-b" -> "a ← b"
double Quantile(std::vector<double> v, double q);
// Camera k of the observations (0: the first, k: more_cameras[k-1]);
// nullptr when there is none.
const Camera* CameraOf(const Observations& obs, int camera);
// Where a pixel is, for names: "view 3", "view 3 right" (the first
// camera's right eye), "d435 view 3", "d435 view 3 right".
std::string PixelWhere(const Observations& obs, int camera, bool right_eye,
                       size_t view);
// A camera and eye in tables: "endoscope (left)", "endoscope (right)",
// "d435" (a camera without a right eye).
std::string CameraEyeTitle(const Camera& camera, bool right_eye);

// Inline <svg> plots (no xmlns: inline SVG in HTML5 needs none).
// Predicted 1-sigma of a point mapped b -> a over the board, at 0 and 50 mm.
std::string SvgTransferHeatMap(const Board& board, const std::string& title,
                               const Rigid3& T_ab, const Matrix6d& C,
                               const Rigid3& T_b_board);
// Histogram of whitened residuals with the standard normal.
std::string SvgHistogram(const std::string& title,
                         const std::vector<double>& whitened);
// Per-dot touch residual arrows of one arm (board frame, from above);
// max_xy: the largest in-plane error over all arms (common scale), m.
std::string SvgTouchVectors(const Board& board, const Calibration& cal,
                            const std::string& arm,
                            const std::vector<TouchResidual>& touches,
                            double max_xy);
// Depth residual map of one view in image coordinates.
// camera: the camera the depth is of (DepthResiduals::camera); its title
// names camera_label before the view when non-empty.
std::string SvgDepthMap(const Camera& camera, const DepthResiduals& depth,
                        const std::string& camera_label = "");

}  // namespace report_internal
}  // namespace touchcal
