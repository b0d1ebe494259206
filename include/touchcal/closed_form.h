// The seed paper's closed form (Roberti et al., "Improving rigid 3D
// calibration for robotic surgery", Algorithm 1) and the classic baselines.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/methods.h"
#include "touchcal/observations.h"

namespace touchcal {

// Per-tool frame from points with known board positions (Algorithm 1):
// RANSAC plane over the points, origin at the centroid of the plane inliers
// mapped to the centroid of their board positions, normal oriented by the
// top point (or the order of the dots), in-plane rotation by a least-squares
// 2D fit. points_in_tool[i] corresponds to points_in_board[i].
// Returns T_board_tool. Throws CalibrationError on degenerate input (fewer
// than 3 points, collinear points, top point on the plane); tool names the
// tool in that message.
struct ToolPoints {
  std::string tool;
  std::vector<Eigen::Vector3d> points_in_tool;
  std::vector<Eigen::Vector3d> points_in_board;
  // Optional top point (tool frame) and its board position when known.
  std::optional<Eigen::Vector3d> top_in_tool;
  std::optional<Eigen::Vector3d> top_in_board;
  double inlier_threshold = 3e-3;  // RANSAC plane threshold, m
};
Rigid3 ToolFrameClosedForm(const ToolPoints& points);

// Horn/Umeyama least-squares point-set registration (no scale):
// T minimising sum |points_in_board - T * points_in_tool|^2.
Rigid3 KabschRegistration(const std::vector<Eigen::Vector3d>& points_in_tool,
                          const std::vector<Eigen::Vector3d>& points_in_board);

// Least-squares 2D rigid fit: (R2, t2) minimising |b - (R2 a + t2)|^2.
void Fit2DRigid(const std::vector<Eigen::Vector2d>& a,
                const std::vector<Eigen::Vector2d>& b, Eigen::Matrix2d* R,
                Eigen::Vector2d* t);

// Hand-eye baselines (src/solve/hand_eye.cc) for a camera carried by an arm.
// Per view: T_arm_tip[i] = T_<arm>_<arm>_tip and T_camera_board[i]. method:
// "tsai", "park", "horaud", "andreff", "daniilidis" (cv::calibrateHandEye,
// AX = XB; T_board_arm then follows from the chain averaged over views) or
// "shah", "li" (cv::calibrateRobotWorldHandEye, AX = ZB, both unknowns).
// Throws CalibrationError for fewer than 3 views or when OpenCV fails.
struct HandEyeResult {
  Rigid3 T_tip_camera;  // T_<arm>_tip_camera
  Rigid3 T_board_arm;   // T_board_<arm>
};
HandEyeResult SolveHandEye(const std::vector<Rigid3>& T_arm_tip,
                           const std::vector<Rigid3>& T_camera_board,
                           const std::string& method);
// The method names SolveHandEye accepts.
std::vector<std::string> HandEyeMethodNames();

// What the observations offer the methods (methods.h, MethodApplies).
MethodContext MethodContextOf(const Observations& obs);

// Methods: "closed-form", "kabsch", "mono" with colour images,
// "stereo-triangulation" with a stereo camera, and with an arm-mounted
// camera the OpenCV hand-eye methods "opencv-tsai", "opencv-park",
// "opencv-horaud", "opencv-andreff", "opencv-daniilidis", "opencv-shah",
// "opencv-li".
std::vector<std::string> AvailableSeedMethods(const Observations& obs);

// Runs one of the methods above. The result holds T_board_<arm> for every
// arm with at least 3 touched dots, and T_board_camera (fixed camera) or
// T_<arm>_tip_camera (arm-mounted camera). A method that does not apply to
// the session is an InputError saying what it needs.
Calibration SolveSeedMethod(const Observations& obs, const std::string& method);
Calibration SolveSeedMethod(const Observations& obs, Method method);

// ---- The chain every seed method shares (also src/solve/baselines.cc) ----

// One view's T_board_camera for a seed method, or nullopt to skip the view
// (the reason appended to *why).
using ViewPose = std::function<std::optional<Rigid3>(
    const ViewObservations& view, std::vector<std::string>* why)>;

struct SeedChain {
  bool kabsch = false;  // the tools by Kabsch instead of Algorithm 1
  // The OpenCV solver (SolveHandEye's name) that places an arm-carried
  // camera or board from the views alone, the carrier's touches unused.
  // Empty: the closed-form chain through the carrier's touches (OpenCV Park
  // when it touched no dots, or when it carries the board).
  std::string hand_eye;
};

// The Calibration of a seed method: T_board_<arm> of every arm with touches
// (Algorithm 1 or Kabsch), view_pose on every view with the target found
// (and an arm pose where the rig needs one), then the camera: fixed, the
// average of the views' T_board_camera; on an arm or carrying the board,
// chain. Throws CalibrationError when no view is usable (naming the reasons
// view_pose gave).
Calibration SolveSeedChain(const Observations& obs, Method method,
                           const SeedChain& chain, const ViewPose& view_pose);

}  // namespace touchcal
