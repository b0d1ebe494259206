// What the sensors saw, in the form every solver consumes. Produced from a
// recorded session by Observe() (marker detection in colour, board points in
// depth) or directly by the simulator's fast observation-level mode.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/limits.h"
#include "touchcal/session.h"

namespace touchcal {

// One touched contact, reduced to its measurement.
struct TouchObservation {
  bool is_top = false;
  int dot_index = -1;  // index into Board::dots; -1 for the top point
  Eigen::Vector3d p_in_arm = Eigen::Vector3d::Zero();  // mean of the samples
  int num_samples = 1;
};

struct ArmObservations {
  std::string name;
  double touch_sigma = 1.0e-3;
  std::vector<TouchObservation> touches;
};

// A plane n . p + d = 0 with |n| = 1.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0;
  double SignedDistance(const Eigen::Vector3d& p) const {
    return normal.dot(p) + d;
  }
};

// A point of a calibration target (chessboard, ChArUco, ArUco grid) seen in
// a colour image: its id in the target (see include/touchcal/target.h), its
// position in the board frame and its pixel.
struct TargetPoint {
  int id = 0;
  Eigen::Vector3d p_board = Eigen::Vector3d::Zero();
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
};

struct ViewObservations {
  // The value of corners_px before (or without) a marker detection.
  static std::array<Eigen::Vector2d, 4> UnsetCorners() {
    const Eigen::Vector2d nan =
        Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
    return {nan, nan, nan, nan};
  }

  size_t view_index = 0;
  // The target was found (for the single marker: the marker and its id).
  bool marker_found = false;
  // Single-marker target only: the marker corners in pixels, OpenCV ArUco
  // order (see docs/session-format.md). NaN until the marker is found, and
  // always NaN for the other targets (chessboard, ChArUco, ArUco grid),
  // whose points are in target_points: read the points of any target
  // through ImagePoints(board, view).
  std::array<Eigen::Vector2d, 4> corners_px = UnsetCorners();
  // Reference dot centres found in the colour image: (dot index, pixel).
  std::vector<std::pair<int, Eigen::Vector2d>> dots_px;
  // Targets other than the single marker: the detected points (the marker's
  // corners stay in corners_px).
  std::vector<TargetPoint> target_points;
  // A stereo camera's right eye (Camera::right): the target points (marker
  // corners, ids 0-3) and reference dot centres found in the right image,
  // raw right-eye pixels. Empty without a right image.
  std::vector<TargetPoint> right_points;
  std::vector<std::pair<int, Eigen::Vector2d>> right_dots_px;
  // Target pose from solvePnP (IPPE_SQUARE for the marker, planar PnP for
  // other targets), before plane alignment.
  Rigid3 T_camera_board_pnp;
  // Board points back-projected from depth, camera frame, m.
  std::vector<Eigen::Vector3d> depth_points;
  // Plane fitted to depth_points (RANSAC + least squares), camera frame.
  std::optional<Plane> plane_in_camera;
  // Marker pose aligned on the depth plane (the paper's alignment).
  Rigid3 T_camera_board_aligned;
  // Arm-mounted camera: the carrying arm's recorded tip pose T_<arm>_<arm>_tip.
  std::optional<Rigid3> T_arm_tip;
  // A detector's measured T_camera_board (the view's target_pose; pose-pair
  // sessions). For an external target it is the view's only observation:
  // marker_found is true and T_camera_board_pnp / _aligned are this pose.
  std::optional<Rigid3> T_camera_board_measured;
  std::vector<std::string> warnings;
};

// A further camera of a several-camera session (Session::more_cameras):
// what it saw in every view (views[i] is the session's view i; marker_found
// is false where the view holds no image of it).
struct CameraObservations {
  Camera camera;
  std::vector<ViewObservations> views;
};

struct Observations {
  Board board;
  std::vector<ArmObservations> arms;
  std::optional<Camera> camera;
  std::vector<ViewObservations> views;
  // The frame that names the camera in calibrations: "camera" for the first
  // camera (a v1 session's), the camera's own name for the others (see
  // CameraSlice).
  std::string camera_frame = "camera";
  // Session::more_cameras[k]'s observations in more_cameras[k].
  std::vector<CameraObservations> more_cameras;
  std::vector<std::string> warnings;
  // Touches left out by ExcludeTouches, as selectors ("PSM1:3", "PSM1:top");
  // a calibration of these observations records them.
  std::vector<std::string> excluded_touches;

  const ArmObservations* FindArm(const std::string& name) const;
  int NumViewsWithMarker() const;
  // Camera k+1 (more_cameras[k]) as the one camera of observations with the
  // same board and arms: camera_frame is its name, no further cameras.
  // Every single-camera step (closed form, rig, residuals) reads it as it
  // reads a one-camera session.
  Observations CameraSlice(size_t k) const;
};

// The target points of a view with their board positions: the marker's 4
// corners (ids 0-3) or ViewObservations::target_points. Empty when the
// target was not found.
std::vector<TargetPoint> ImagePoints(const Board& board,
                                     const ViewObservations& view);

// The depth noise model of board points seen by the camera at
// T_board_camera: the stereo sigma_z (DepthModel::SigmaZ) with the depth
// quantisation step, projected on the board normal (at least 0.2 of it at
// grazing angles): the 1-sigma of each point's distance to the board plane.
// The one formula of the joint problem and its residuals.
std::vector<double> DepthPointSigmas(
    const Camera& camera, const Rigid3& T_board_camera,
    const std::vector<Eigen::Vector3d>& points_in_camera);
// One touch named on a command line: "ARM:DOT_ID" (a dot id of the board,
// as in session.yaml) or "ARM:top".
struct TouchSelector {
  std::string arm;
  bool is_top = false;
  int dot_id = -1;  // when !is_top
  // "PSM1:3" or "PSM1:top".
  std::string ToString() const;
};

// Parses one selector or a comma-separated list ("PSM1:3,PSM2:top"); spaces
// around items are ignored. Throws InputError(source, the item, ...) for a
// malformed item or an empty list.
std::vector<TouchSelector> ParseTouchSelectors(
    const std::string& text, const std::string& source = "--exclude");

// Removes every touch matched by a selector (all touches of that dot by
// that arm) and appends the selectors to obs->excluded_touches. Throws
// InputError(source, selector, ...) naming the selector when it matches no
// touch (unknown arm, or a dot / top point the arm did not touch); obs is
// then left unchanged.
void ExcludeTouches(Observations* obs,
                    const std::vector<TouchSelector>& selectors,
                    const std::string& source = "--exclude");

// Reduce touches (sample means, dot ids -> indices).
std::vector<ArmObservations> ObserveArms(const Session& session);

// Options of the camera front end.
struct ObserveOptions {
  // Refine ArUco corners by fitting the marker's edge lines (removes the
  // inward bias of OpenCV's sub-pixel corners on blurred markers).
  bool edge_line_refinement = true;
  // Depth pixels closer than this to the marker's edge or to the board rim
  // are skipped (m, on the board).
  double edge_margin = 0.004;
  // Radius of the board region used for depth (m); 0 = from the dots.
  double board_radius = 0;
  // RANSAC inlier threshold as a multiple of the depth sigma at the board.
  double ransac_sigmas = 3.0;
  // Keep at most this many depth points per view (uniform subsample); 0 = all.
  // The default, limits::kMaxDepthPointsPerView (8192), is 16 times the
  // refinement's depth_effective_points: a view's depth weighs the same,
  // and memory and time no longer grow with the board's pixel count.
  size_t max_depth_points = limits::kMaxDepthPointsPerView;
  // Find the reference dots' centres in colour (ViewObservations::dots_px)
  // near their positions predicted by the aligned pose, searching within
  // this radius on the board (m).
  bool detect_dots = true;
  double dot_search_radius = 0.004;
  // Dense stereo depth: StereoSGBM's block size (odd, px), and the least
  // texture a matched pixel needs, as the mean |d/dx| of the left image
  // over the block (grey levels per pixel, 8-bit).
  int stereo_block_size = 5;
  double stereo_min_texture = 4.0;
};

// Runs marker detection and depth extraction on every view of the session.
Observations Observe(const Session& session,
                     const ObserveOptions& options = {});

// ---- Building blocks of Observe (also for the simulator's fast mode and
// tests); implemented in src/frontend/observe.cc.

// Radius of the board region used for depth: options.board_radius, or the
// largest dot radius + 10 mm.
double BoardRegionRadius(const Board& board, const ObserveOptions& options);

// Board points back-projected from a depth image (CV_16U, aligned to colour,
// 0 = hole) inside the board region predicted by T_camera_board (camera
// frame, m). Skipped: holes, pixels within options.edge_margin of the
// marker's outer edge or of the region's rim, readings far (> 20 mm + 5 %)
// from the predicted board plane, e.g. a tool in front of the board.
std::vector<Eigen::Vector3d> ExtractBoardDepthPoints(
    const cv::Mat& depth, const Camera& camera, const Board& board,
    const Rigid3& T_camera_board, const ObserveOptions& options);

// The rim of the board region (BoardRegionRadius, 64 points) in the camera
// frame at T_camera_board; empty when part of it is not in front of the
// camera.
std::vector<Eigen::Vector3d> BoardRegionRim(const Board& board,
                                            const Rigid3& T_camera_board,
                                            const ObserveOptions& options);

// The points z_i (x_i, y_i, 1) of normalised rays (x_i, y_i) with ranges
// z_i (camera frame) that ExtractBoardDepthPoints keeps: inside the board
// region predicted by T_camera_board, away from the marker's edge and the
// rim, near the predicted plane; at most options.max_depth_points of them
// (uniform subsample).
std::vector<Eigen::Vector3d> SelectBoardRegionPoints(
    const std::vector<Eigen::Vector2d>& rays, const std::vector<double>& z,
    const Board& board, const Rigid3& T_camera_board,
    const ObserveOptions& options);

// Dense stereo depth of the board region (depth.source stereo; implemented
// in src/frontend/stereo_depth.cc). The pair (grey images of the left and
// right eye) is rectified (cv::stereoRectify from both eyes' intrinsics and
// T_left_right, with the left eye's fx as the rectified focal length, so
// that z = fx b / disparity and DepthModel::SigmaZ(z, fx) with the pair's
// baseline b is the disparity noise model), OpenCV StereoSGBM matches the
// rectified board region over the disparity range the predicted
// T_camera_board gives (with a margin), and every valid disparity is
// back-projected into the left eye's frame and filtered by
// SelectBoardRegionPoints. Pixels with less texture than
// options.stereo_min_texture are dropped. matched_px (left, right pixels of
// the corners and dots both eyes saw) corrects the rows: the median
// vertical disparity of the matches after rectification (a stereo
// calibration's error in the vertical translation or the rotation about x,
// 0.3 px from 0.3 mrad, gives a row offset that biases the matching of
// slanted edges) shifts the right eye's rectified image; fewer than 3
// matches, no correction. Empty, with a reason in *warnings, when the pair
// cannot be matched (a vertical pair, the right eye on the left, the board
// out of the rectified images).
std::vector<Eigen::Vector3d> StereoBoardDepthPoints(
    const cv::Mat& left_grey, const cv::Mat& right_grey, const Camera& camera,
    const Board& board, const Rigid3& T_camera_board,
    const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matched_px,
    const ObserveOptions& options, std::vector<std::string>* warnings);

// The left and right pixels of every marker corner and dot centre that
// both eyes of a stereo view saw (corners_px / right_points, dots_px /
// right_dots_px): StereoBoardDepthPoints' matched_px.
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> MatchedStereoPixels(
    const ViewObservations& view);

// The depth model of a camera with stereo depth: its DepthModel with the
// pair's baseline (|T_left_right|) and no depth units (scale 0: depth is
// computed, not quantised). Other cameras are returned as they are.
Camera WithStereoDepthModel(const Camera& camera);

// RANSAC threshold for the depth plane at distance z: ransac_sigmas times
// the stereo sigma_z, and at least 2 depth quantisation steps.
double DepthPlaneThreshold(const Camera& camera, double z,
                           const ObserveOptions& options);

// Completes a view from view->corners_px (when marker_found) and
// view->depth_points: T_camera_board_pnp (IPPE_SQUARE), plane_in_camera
// (PCL RANSAC + least squares, normal towards the camera) and
// T_camera_board_aligned (the paper's alignment; the PnP pose when there is
// no usable plane, with a warning in view->warnings).
void CompleteViewGeometry(const Board& board, const Camera& camera,
                          const ObserveOptions& options,
                          ViewObservations* view);

}  // namespace touchcal
