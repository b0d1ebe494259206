// Two classic camera baselines for comparison with the closed form and the
// joint problem (compare-calibrations, study-accuracy, refine-calibration
// --method):
//
//  mono: what jhu-dvrk's dvrk_camera_registration does. The left image
//    only: per view the target's PnP pose (IPPE_SQUARE for the single
//    marker, planar PnP for the other targets: T_camera_board_pnp), no
//    depth, no dots; an arm-carried camera or board by OpenCV's Horaud
//    hand-eye on the views alone (camera.py, calibrate_pose, uses
//    cv2.CALIB_HAND_EYE_HORAUD), a fixed camera by the average of the
//    views' inverse PnP poses. The arms by the closed form.
//  stereo-triangulation: per view every target point and reference dot seen
//    in both eyes, each eye's pixels undistorted with its own intrinsics,
//    triangulated linearly (DLT) in the left eye's frame, then registered on
//    the board positions by Kabsch; the views' poses then go through the
//    closed form's chain (fixed camera: average; camera on an arm: through
//    the carrier's touches, or OpenCV Park when it touched none).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {

// The linear (DLT) triangulation of one point from undistorted normalised
// coordinates (x/z, y/z) in the left and the right eye, the right eye's
// projection being [R | t] of T_right_left: the point in the left eye's
// frame. Exact for exact coordinates.
Eigen::Vector3d TriangulateNormalized(const Eigen::Vector2d& left,
                                      const Eigen::Vector2d& right,
                                      const Rigid3& T_right_left);

// A point of the board seen by both eyes.
struct StereoPoint {
  std::string label;                                    // "corner 2", "dot 5"
  Eigen::Vector3d in_camera = Eigen::Vector3d::Zero();  // left eye's frame
  Eigen::Vector3d in_board = Eigen::Vector3d::Zero();
};

// The target points (ImagePoints: marker corners or target_points, matched
// with ViewObservations::right_points by id) and the reference dots
// (dots_px with right_dots_px by dot index) of a view seen in both eyes of a
// stereo camera, triangulated. Board positions: the target's points and
// board.dots[i].xyz. Throws InputError when the camera has no right eye.
std::vector<StereoPoint> TriangulateView(const Board& board,
                                         const Camera& camera,
                                         const ViewObservations& view);

// The OpenCV hand-eye of mono (dvrk_camera_registration's camera.py,
// calibrate_pose: cv2.CALIB_HAND_EYE_HORAUD).
inline constexpr char kMonoHandEye[] = "horaud";

// stereo-triangulation's T_board_camera of a view: Kabsch of the view's
// triangulated points on their board positions; nullopt, with the reason in
// *why, when fewer than 3 points were seen in both eyes or they are
// collinear. (SolveSeedMethod runs both methods through SolveSeedChain.)
std::optional<Rigid3> StereoTriangulatedPose(const Board& board,
                                             const Camera& camera,
                                             const ViewObservations& view,
                                             std::vector<std::string>* why);

}  // namespace touchcal
