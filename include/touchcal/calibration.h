// A calibration result or ground truth (touchcal-calibration/1).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"

namespace touchcal {

struct TransformEstimate {
  std::string parent;
  std::string child;
  Rigid3 T_parent_child;
  // Convention of geometry.h: [tx, ty, tz, rx, ry, rz], parent frame.
  std::optional<Matrix6d> covariance;
};

// Statistics of one group of residuals (touches, corners, depth, ...).
struct ResidualGroup {
  std::string name;
  std::string unit;     // unit of rms: "mm" or "px"
  int count = 0;        // number of scalar residuals
  double rms = 0;       // in unit
  double chi2 = 0;      // sum of squared whitened residuals
  double variance_factor = 0;  // chi2 / group's share of the dof
};

struct OutlierReport {
  std::string group;  // e.g. "touch"
  std::string what;   // e.g. "PSM1 dot 3"
  double normalized_residual = 0;  // in sigmas
};

// The true pose of one view of a simulated session (ground_truth.yaml,
// under views).
struct ViewTruth {
  int view = 0;  // index into the session's views
  Rigid3 T_board_camera;
  // Arm-mounted camera: the carrying arm's true tip pose T_<arm>_<arm>_tip
  // (the session's views[].arm_pose is this pose with the recorded noise).
  std::optional<Rigid3> T_arm_tip;
};

struct Calibration {
  std::string format = "touchcal-calibration/1";
  std::string method;
  std::string reference = "board";
  std::vector<TransformEstimate> transforms;

  // Optional extras (results only).
  std::string status;  // e.g. "converged", "closed-form (solve did not converge)"
  std::vector<ResidualGroup> residuals;
  std::vector<OutlierReport> outliers;
  std::vector<std::string> warnings;
  double variance_factor = 0;  // overall chi2 / dof, 0 when not computed
  std::map<int, Eigen::Vector3d> dot_corrections;  // board frame, m, by dot id
  // Derived transforms between tools (e.g. PSM2 <- PSM1) with covariances
  // from the joint cross-covariances; written under relative_transforms.
  std::vector<TransformEstimate> relative_transforms;
  int solver_iterations = 0;
  double solver_seconds = 0;  // build + solve + covariance, wall
  // Touches left out of the calibration (ExcludeTouches, --exclude), as
  // selectors "ARM:DOT_ID" or "ARM:top"; written as excluded_touches.
  std::vector<std::string> excluded_touches;
  // Ground truth of a simulated session: the true pose of every view,
  // ordered by view; written as views.
  std::vector<ViewTruth> views;

  const TransformEstimate* Find(const std::string& parent,
                                const std::string& child) const;
  // Adds or replaces the transform parent->child.
  void Set(const TransformEstimate& estimate);
};

Calibration LoadCalibration(const std::filesystem::path& file);
// Parses and validates calibration YAML held in memory; errors name
// file_for_errors.
Calibration CalibrationFromYaml(
    const std::string& yaml,
    const std::string& file_for_errors = "calibration.yaml");
std::string CalibrationToYaml(const Calibration& calibration);
// Atomic write (temporary file + rename). Refuses to overwrite an existing
// file unless overwrite is true (throws OutputError).
void SaveCalibration(const Calibration& calibration,
                     const std::filesystem::path& file, bool overwrite = true);

}  // namespace touchcal
