// ArUco marker detection in a colour image (OpenCV 4.6, old aruco API),
// sub-pixel corners, an optional edge-line refinement, and the marker's
// IPPE_SQUARE pose.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {

using MarkerCorners = std::array<Eigen::Vector2d, 4>;

// The marker's corners in the board frame, OpenCV ArUco order: corner 0 at
// (-s/2, +s/2, 0), then clockwise seen from +z: (+s/2, +s/2),
// (+s/2, -s/2), (-s/2, -s/2).
std::array<Eigen::Vector3d, 4> MarkerCornersInBoard(double size);

struct MarkerDetectionOptions {
  // Replace OpenCV's sub-pixel corners by intersections of the marker's four
  // outer edge lines fitted to sub-pixel edge points.
  bool edge_line_refinement = true;
};

struct MarkerDetection {
  bool found = false;
  MarkerCorners corners_px;         // final corners (refined if requested)
  MarkerCorners corners_subpix_px;  // OpenCV CORNER_REFINE_SUBPIX corners
  bool edge_refined = false;        // edge-line refinement succeeded
  int candidates_with_id = 0;       // detections carrying the marker's id
  std::vector<std::string> warnings;
};

// Detects the board's marker (dictionary and id of marker; other ids are
// ignored) in an 8-bit grey image. With several detections of the id the
// largest is kept (and a warning added).
MarkerDetection DetectMarker(const cv::Mat& grey, const Marker& marker,
                             const ColorIntrinsics& intrinsics,
                             const MarkerDetectionOptions& options = {});

// Edge-line refinement of approximate corners (OpenCV order, pixels).
// Sub-pixel edge points are found along the normals of each outer edge (fit
// of a blurred step to the intensity profile), undistorted, fitted with a
// line per edge (total least squares); adjacent lines are intersected and the
// corners re-distorted. cells_across is the marker's width in cells
// (bits + 2 border cells; 6 for 4x4 dictionaries): the edge profiles stay
// inside the black border cell. Returns false (corners untouched) when an
// edge has too few usable pixels or the fit is implausible.
bool RefineCornersByEdgeLines(const cv::Mat& grey,
                              const ColorIntrinsics& intrinsics,
                              int cells_across, MarkerCorners* corners);

// T_camera_board from the four corners by cv::solvePnP(SOLVEPNP_IPPE_SQUARE)
// with the camera matrix and distortion. Throws CalibrationError if OpenCV
// fails.
Rigid3 SolveMarkerPose(const MarkerCorners& corners_px, double marker_size,
                       const ColorIntrinsics& intrinsics);

// Centres of dark, roughly round reference dots near their predicted
// pixels: the darkness-weighted centroid inside a smoothly tapered circular
// window of search_radius_px, re-centred until it settles (the window is then
// symmetric about the blob, so blur and straight lines through the dot, such
// as a printed circle, do not bias it). Darkness is measured against the
// window's own paper (90th percentile) and ink (minimum) levels. Returns
// (index into predicted_px, centre) for the dots that were found: enough
// contrast, a settled centre within search_radius_px of the prediction.
std::vector<std::pair<int, Eigen::Vector2d>> DetectDotCentres(
    const cv::Mat& grey, const std::vector<Eigen::Vector2d>& predicted_px,
    const std::vector<double>& search_radius_px);

// Projection of camera-frame points with the intrinsics (and distortion).
std::vector<Eigen::Vector2d> ProjectPoints(
    const std::vector<Eigen::Vector3d>& p_in_camera,
    const ColorIntrinsics& intrinsics);
// Pixels -> undistorted normalised image coordinates (x/z, y/z).
std::vector<Eigen::Vector2d> UndistortToNormalized(
    const std::vector<Eigen::Vector2d>& pixels,
    const ColorIntrinsics& intrinsics);

}  // namespace touchcal
