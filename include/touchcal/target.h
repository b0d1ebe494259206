// Calibration targets other than the paper's single marker: OpenCV
// chessboard, ChArUco board and ArUco grid board (Board::target), and the
// helpers shared by every target type. Board frames are defined in
// include/touchcal/session.h (struct Target) and docs/session-format.md.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {

// Every point of the target in the board frame (px left zero), by id:
// chessboard: corner index r * nx + c; ChArUco: OpenCV's chessboard-corner
// id; ArUco grid: marker id * 4 + corner (OpenCV corner order).
// For the single marker: its 4 corners, ids 0-3.
std::vector<TargetPoint> TargetModelPoints(const Board& board);

struct TargetDetectionOptions {
  // Chessboard corners: cv::cornerSubPix window half-size in pixels (0 =
  // from the square size in the image).
  int subpix_window = 0;
  // Chessboard detector tried first: "classic" (cv::findChessboardCorners +
  // cv::cornerSubPix) or "sb" (cv::findChessboardCornersSB with
  // CALIB_CB_ACCURACY); the other one is the fallback.
  std::string chessboard_detector = "classic";
  // Marker corner refinement before ChArUco interpolation: "none" or
  // "subpix" (the ChArUco corners are refined by cv::cornerSubPix anyway).
  std::string charuco_marker_refinement = "none";
  // ArUco grid marker corners: "edge-lines" (cv::cornerSubPix with a window
  // of 0.6 marker cell, then RefineCornersByEdgeLines per marker, which
  // removes the inward bias of sub-pixel corners on blurred markers),
  // "subpix" (only the first step) or "none" (OpenCV's contour corners).
  std::string grid_marker_refinement = "edge-lines";
  // A warning is added when the points fit the best board -> image
  // homography (undistorted pixels) worse than this RMS: a sign of a wrong
  // layout (nx and ny swapped, wrong first_id, ...).
  double max_layout_rms_px = 3.0;
};

struct TargetDetection {
  bool found = false;
  std::vector<TargetPoint> points;  // id, board position and pixel
  std::vector<std::string> warnings;
};

// Detects board.target in an 8-bit grey image. Fewer than 4 usable points
// is "not found" (with a warning saying why).
TargetDetection DetectTarget(const cv::Mat& grey, const Board& board,
                             const ColorIntrinsics& intrinsics,
                             const TargetDetectionOptions& options = {});

// T_camera_board from detected target points (at least 4, planar target):
// cv::solvePnP with SOLVEPNP_IPPE, then Levenberg-Marquardt refinement, with
// the camera matrix and distortion. Throws CalibrationError if OpenCV fails.
Rigid3 SolveTargetPose(const std::vector<TargetPoint>& points,
                       const ColorIntrinsics& intrinsics);

// Ids of the markers of an OpenCV dictionary (e.g. "DICT_APRILTAG_36h11")
// seen in an 8-bit grey image, sorted, each once (for importers that know a
// tag family but not its id).
std::vector<int> DetectMarkerIds(const cv::Mat& grey,
                                 const std::string& dictionary);

}  // namespace touchcal
