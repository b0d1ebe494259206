// Checks on observations before solving, for problems the session parser
// cannot see because they need the whole data set (or the detector's
// results): a marker found in no view, arm poses that cannot determine a
// hand-eye calibration, touched dots on one line, readings in the wrong
// unit. CalibrateObservations() runs them first, so that degenerate data
// fail with a message that names the views or touches and says what to
// record, instead of a solver failure or a silently wrong calibration.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/observations.h"

namespace touchcal {

// Thresholds of the checks (see docs/robustness.md for the reasoning).
struct InputCheckOptions {
  // Two tip poses closer than both of these are the same pose.
  double same_pose_rotation_rad = 1.0 * M_PI / 180.0;
  double same_pose_translation_m = 1.0e-3;
  // A hand-eye calibration needs the tip to rotate about two different
  // axes: the RMS rotation off the main axis, over all pairs of views, must
  // exceed this (well above the kinematic noise of a surgical arm, ~0.1 deg).
  double min_off_axis_rotation_rad = 2.0 * M_PI / 180.0;
  // Touched points closer to a line than this (RMS, m) are collinear.
  double collinear_tolerance_m = 1.0e-3;
  // Median ratio of reading distances to dot distances outside
  // [1 / max_scale_ratio, max_scale_ratio]: a unit mix-up, not noise.
  double max_scale_ratio = 1.25;
};

// What the recorded tip poses of the arm that carries the camera (or the
// board) can determine.
struct ArmPoseDiagnosis {
  int distinct_poses = 0;
  // Largest rotation between two views, rad.
  double max_relative_rotation = 0;
  // Principal axis of the relative rotations (tip frame) and the RMS
  // rotation about the other two axes, rad.
  Eigen::Vector3d main_axis = Eigen::Vector3d::UnitZ();
  double off_axis_rotation = 0;
};

// Relative rotations r_ij = Log(R_i^T R_j) for every pair of poses i < j,
// stacked as the columns of a 3 x P matrix M. With all rotations about one
// axis a, every r_ij is parallel to a and M has rank 1; the second singular
// value s2 of M, as an RMS over the pairs (s2 / sqrt(P)), measures how much
// the tip turns about any other axis. main_axis is M's first left singular
// vector.
ArmPoseDiagnosis DiagnoseArmPoses(const std::vector<Rigid3>& T_arm_tip,
                                  const InputCheckOptions& options = {});

// Runs every check for the given method ("refined", "closed-form",
// "kabsch", "opencv-..."). Throws CalibrationError when the data cannot
// determine the calibration; returns warnings for data that are usable but
// weak (to be added to the result's warnings).
std::vector<std::string> CheckObservations(
    const Observations& obs, const std::string& method = "refined",
    const InputCheckOptions& options = {});

}  // namespace touchcal

namespace touchcal {

struct Calibration;

// A calibration that puts the camera behind the board: in some view whose
// target was detected, a detected board point (marker corner, target point
// or reference dot) lies at or behind the camera's image plane (z <= 0 in
// the camera frame) under T_board_camera(view) = Rig::Of(obs).CameraPose.
// The camera saw those points, so such a calibration is geometrically
// impossible. Returns a sentence naming the view, the point's depth and the
// transforms of the chain; empty when every view is consistent (or no view
// has a pose under the calibration).
std::string CameraBehindBoard(const Observations& obs,
                              const Calibration& calibration);

// CameraBehindBoard as an InputError naming file (the calibration file) and
// the transforms of the camera chain; exit 3 in the tools.
void CheckCalibrationGeometry(const Observations& obs,
                              const Calibration& calibration,
                              const std::string& file);

}  // namespace touchcal
