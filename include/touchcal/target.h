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
