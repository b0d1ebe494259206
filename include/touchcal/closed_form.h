// The seed paper's closed form (Roberti et al., "Improving rigid 3D
// calibration for robotic surgery", Algorithm 1) and the classic baselines.
#pragma once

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

// Hand-eye baselines (src/solve/hand_eye.cc) for a camera carried by an arm. Per
// view: T_arm_tip[i] = T_<arm>_<arm>_tip and T_camera_board[i]. method:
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

// Methods: "closed-form", "kabsch", and with an arm-mounted camera the
// OpenCV hand-eye methods "opencv-tsai", "opencv-park", "opencv-horaud",
// "opencv-andreff", "opencv-daniilidis", "opencv-shah", "opencv-li".
std::vector<std::string> AvailableSeedMethods(const Observations& obs);

// Runs one of the methods above. The result holds T_board_<arm> for every
// arm with at least 3 touched dots, and T_board_camera (fixed camera) or
// T_<arm>_tip_camera (arm-mounted camera).
Calibration SolveSeedMethod(const Observations& obs, const std::string& method);
Calibration SolveSeedMethod(const Observations& obs, Method method);

}  // namespace touchcal
