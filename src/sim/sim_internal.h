// Internals of the simulator shared by src/sim/simulator.cc,
// src/sim/scenario.cc and src/sim/render.cc (not installed). Tests may include
// it as "src/sim/sim_internal.h".
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace sim {

// T_board_camera of a camera at eye (board frame) looking at target, with
// the image x axis as close as possible to the board's +x axis, then rolled
// by roll (rad) about the optical axis. OpenCV optical frame: z forward,
// y down in the image.
Rigid3 LookAtBoard(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                   double roll);

// OpenCV distortion model (k1 k2 p1 p2 k3) on normalised coordinates:
//   r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
Eigen::Vector2d Distort(const std::array<double, 5>& k,
                        const Eigen::Vector2d& xy);
// Inverse of Distort by Newton's method with the analytic 2x2 Jacobian,
// started at x_d; converges to round-off in a few steps for the moderate
// distortion of real lenses.
Eigen::Vector2d Undistort(const std::array<double, 5>& k,
                          const Eigen::Vector2d& xy_distorted);

// Pixel <-> normalised undistorted image coordinates (x/z, y/z).
Eigen::Vector2d PixelToNormalized(const ColorIntrinsics& K, double u, double v);
Eigen::Vector2d ProjectToPixel(const ColorIntrinsics& K,
                               const Eigen::Vector3d& p_in_camera);

// Normalised coordinates of every sample of an ss x ss supersampled pixel
// grid (sample (i, j) of pixel (u, v) sits at u + (i + 0.5) / ss - 0.5),
// as a CV_32FC2 of (height * ss) x (width * ss). Computed once per camera.
// shift (px) moves every sample: sample (i, j) of pixel (u, v) looks along
// u + shift.x() + ..., v + shift.y() + ... (the depth misregistration).
cv::Mat NormalizedSampleGrid(
    const ColorIntrinsics& K, int ss,
    const Eigen::Vector2d& shift = Eigen::Vector2d::Zero());

// The OpenCV predefined dictionary of a name such as "DICT_4X4_50"; throws
// InputError (field board.marker.dictionary) for unknown names.
int DictionaryId(const std::string& name, const std::string& source);

// The marker bitmap, one pixel per cell (0 black, 255 white), including the
// one-cell black border: (bits + 2) x (bits + 2).
cv::Mat MarkerCells(const Marker& marker, const std::string& source);

// Draws one realisation of the correlated depth field.
SimDepthField DrawDepthField(const SimDepthError& error, bool enabled,
                             std::mt19937& rng);

// Colour image (CV_8UC3, BGR) of the board seen from T_camera_board.
// sample_grid from NormalizedSampleGrid(camera.color, scenario.supersample).
cv::Mat RenderColor(const Scenario& scenario, const cv::Mat& marker_cells,
                    const std::vector<Eigen::Vector3d>& true_dots,
                    const Rigid3& T_camera_board, const cv::Mat& sample_grid,
                    std::mt19937& rng);

// Depth image (CV_16U, camera.depth.scale units, 0 = no reading) aligned to
// colour. pixel_grid from NormalizedSampleGrid(camera.color, 1).
cv::Mat RenderDepth(const Scenario& scenario, const Rigid3& T_camera_board,
                    const SimDepthField& field, const cv::Mat& pixel_grid,
                    std::mt19937& rng);

// True when every marker corner (of a marker of side marker_size at the
// board origin) and every dot projects inside K's image, 15 px from its
// edges and right of the depth image's invalid band of depth_border_px (the
// view is usable).
bool BoardVisibleIn(double marker_size, int depth_border_px,
                    const ColorIntrinsics& K, const Rigid3& T_camera_board,
                    const std::vector<Eigen::Vector3d>& dots);

// The scenario that renders extra camera x like the first camera: a copy of
// scenario with x's camera, pose and image formation, no depth scale bias or
// misregistration, and no extra cameras.
Scenario ExtraCameraScenario(const Scenario& scenario, const SimExtraCamera& x);

// Nominal board: n dots on a circle (dot 0 at +x, counter-clockwise seen
// from +z), top point and tolerance.
Board CircleBoard(int num_dots, double radius, double marker_size);

}  // namespace sim
}  // namespace touchcal
