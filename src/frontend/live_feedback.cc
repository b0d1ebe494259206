// Live feedback while recording (include/touchcal/live_feedback.h).
#include "touchcal/live_feedback.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/plane_fit.h"

namespace touchcal {

namespace {

// Fewer board points than this give no plane RMS (as Observe).
constexpr size_t kMinPlanePoints = 50;
// sqrt of the chi-square (3 degrees of freedom) 99.73 % quantile, 14.16.
constexpr double kChi3At3Sigma = 3.7629;

}  // namespace

std::string FrameFeedback::Line() const {
  if (!marker_found)
    return "marker NOT found" + (note.empty() ? "" : ": " + note);
  char buf[160];
  if (!plane_rms) {
    std::snprintf(buf, sizeof buf, "marker found at %.3f m, no plane RMS",
                  distance);
    return buf + (note.empty() ? std::string() : ": " + note);
  }
  std::snprintf(buf, sizeof buf,
                "marker found at %.3f m, plane RMS %.2f mm (%zu depth points, "
                "%.0f %% inliers)",
                distance, *plane_rms * 1e3, depth_points,
                100 * inlier_fraction);
  return buf;
}

FrameFeedback EvaluateFrame(const Board& board, const Camera& camera,
                            const cv::Mat& colour, const cv::Mat& depth) {
  FrameFeedback out;
  if (!board.target.IsMarker()) {
    out.note = "live feedback supports the single-marker board only";
    return out;
  }
  if (colour.empty()) {
    out.note = "empty colour frame";
    return out;
  }
  cv::Mat grey;
  if (colour.channels() == 3)
    cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  else
    grey = colour;
  const MarkerDetection detection =
      DetectMarker(grey, board.marker, camera.color);
  if (!detection.found) return out;
  out.marker_found = true;
  Rigid3 T_pnp;
  try {
    T_pnp =
        SolveMarkerPose(detection.corners_px, board.marker.size, camera.color);
  } catch (const CalibrationError& e) {
    out.note = e.what();
    return out;
  }
  out.distance = T_pnp.t.norm();
  if (depth.empty()) {
    out.note = "no depth frame";
    return out;
  }
  const ObserveOptions options;
  const std::vector<Eigen::Vector3d> points =
      ExtractBoardDepthPoints(depth, camera, board, T_pnp, options);
  out.depth_points = points.size();
  if (points.size() < kMinPlanePoints) {
    out.note =
        "only " + std::to_string(points.size()) + " depth points on the board";
    return out;
  }
  // The front end's threshold at the board's farthest point.
  const double radius = BoardRegionRadius(board, options);
  double z_far = T_pnp.t.z();
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * M_PI * k / 8;
    z_far = std::max(z_far, (T_pnp * Eigen::Vector3d(radius * std::cos(a),
                                                     radius * std::sin(a), 0))
                                .z());
  }
  PlaneRansacOptions ransac;
  ransac.threshold = DepthPlaneThreshold(camera, z_far, options);
  try {
    const PlaneFit fit = FitPlaneRansac(points, ransac);
    out.plane_rms = fit.rms;
    out.inlier_fraction =
        static_cast<double>(fit.inliers.size()) / points.size();
  } catch (const CalibrationError& e) {
    out.note = std::string("plane fit failed: ") + e.what();
  }
  return out;
}

double TouchSpread(const std::vector<Eigen::Vector3d>& samples) {
  if (samples.size() < 2) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : samples) mean += s;
  mean /= static_cast<double>(samples.size());
  double sum = 0;
  for (const auto& s : samples) sum += (s - mean).squaredNorm();
  return std::sqrt(sum / samples.size());
}

ArmFitFeedback FitArmTouches(const std::vector<FitTouch>& touches) {
  ArmFitFeedback out;
  out.residuals.assign(touches.size(),
                       std::numeric_limits<double>::quiet_NaN());
  std::vector<Eigen::Vector3d> arm, board;
  for (const auto& t : touches)
    if (t.in_model) {
      arm.push_back(t.p_arm);
      board.push_back(t.p_board);
    }
  if (board.size() < 3) return out;
  // Collinear (or coincident) board points leave a rotation free.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : board) centre += p;
  centre /= static_cast<double>(board.size());
  Eigen::MatrixXd centred(board.size(), 3);
  for (size_t i = 0; i < board.size(); ++i)
    centred.row(i) = (board[i] - centre).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
  if (svd.singularValues()(1) < 1e-3 * std::max(svd.singularValues()(0), 1e-9))
    return out;
  const Rigid3 T_board_arm = KabschRegistration(arm, board);
  out.fitted = true;
  double sum = 0;
  for (size_t i = 0; i < touches.size(); ++i) {
    if (!touches[i].in_model) continue;
    out.residuals[i] =
        (T_board_arm * touches[i].p_arm - touches[i].p_board).norm();
    sum += out.residuals[i] * out.residuals[i];
  }
  out.rms = std::sqrt(sum / board.size());
  return out;
}

double TouchFlagThreshold(const Board& board, double touch_sigma) {
  const double in_plane = board.tolerance.in_plane;
  return kChi3At3Sigma *
         std::sqrt(touch_sigma * touch_sigma + in_plane * in_plane);
}

}  // namespace touchcal
