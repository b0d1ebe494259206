// Live feedback while recording (record-session, docs/recording.md section
// 8): what one camera frame shows (marker found, the board plane's RMS in
// depth), the spread of one touch's readings, and the running closed-form
// residual of an arm's touches against the board model. No ROS here, so
// that it is tested and benchmarked without a master; PCL stays in the
// implementation.
#pragma once

#include <cstddef>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/session.h"

namespace touchcal {

struct FrameFeedback {
  bool marker_found = false;
  double distance = 0;      // marker centre from the camera, m (when found)
  size_t depth_points = 0;  // board points back-projected from depth
  // RMS distance of the plane's RANSAC inliers to the plane fitted to the
  // board's depth points, m; none without a marker or enough depth.
  std::optional<double> plane_rms;
  double inlier_fraction = 0;  // of depth_points
  std::string note;            // why there is no plane RMS, or ""
  // "marker found at 0.302 m, plane RMS 0.41 mm (5120 depth points, 99 %
  // inliers)" or "marker NOT found".
  std::string Line() const;
};

// One colour frame (CV_8UC3 BGR or CV_8UC1) and its aligned depth (CV_16UC1
// in camera.depth.scale units; may be empty): the board's marker detected
// as in Observe (edge-line corners), the board region's depth points
// (ExtractBoardDepthPoints, at most limits::kMaxDepthPointsPerView) and a
// RANSAC plane with the front end's threshold. Targets other than the
// single marker are reported as not found (with a note).
FrameFeedback EvaluateFrame(const Board& board, const Camera& camera,
                            const cv::Mat& colour, const cv::Mat& depth);

// RMS distance of the readings to their mean, m (0 for one reading).
double TouchSpread(const std::vector<Eigen::Vector3d>& samples);

// A touch of an arm with the board position it is planned at.
struct FitTouch {
  std::string label;        // "dot 3" or "top"
  Eigen::Vector3d p_arm;    // mean of the readings, arm frame, m
  bool in_model = false;    // the board knows its position (top: xyz)
  Eigen::Vector3d p_board;  // when in_model
};

struct ArmFitFeedback {
  bool fitted = false;  // at least 3 touches in the model, not collinear
  // Per touch (same order as the input): |T_board_arm p_arm - p_board|, m;
  // NaN for a touch not in the model.
  std::vector<double> residuals;
  double rms = 0;  // over the touches in the model, m
};

// The running closed-form residual: Kabsch registration (closed_form.h) of
// the arm's touches so far onto the board's nominal dots.
ArmFitFeedback FitArmTouches(const std::vector<FitTouch>& touches);

// The flag threshold of one touch's residual: the 99.73 % point (the
// two-sided 3-sigma probability) of the norm of a 3D error whose axes have
// 1-sigma s = sqrt(touch_sigma^2 + board in-plane tolerance^2), i.e.
// sqrt(chi2_3(0.9973)) * s = 3.76 * s. The fit absorbs part of every error
// (6 of the 3n degrees of freedom), so a correct touch exceeds it with a
// probability below 0.27 %.
double TouchFlagThreshold(const Board& board, double touch_sigma);

}  // namespace touchcal
