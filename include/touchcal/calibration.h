// A calibration result or ground truth (touchcal-calibration/1).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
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
  std::string unit;            // unit of rms: "mm" or "px"
  int count = 0;               // number of scalar residuals
  double rms = 0;              // in unit
  double chi2 = 0;             // sum of squared whitened residuals
  double variance_factor = 0;  // chi2 / group's share of the dof
};

struct OutlierReport {
  std::string group;               // e.g. "touch"
  std::string what;                // e.g. "PSM1 dot 3"
  double normalized_residual = 0;  // in sigmas
};

// How a result came about (written as `status:` with its name).
enum class SolveStatus {
  kNone,             // not stated (e.g. a hand-written file)
  kConverged,        // the joint refinement converged
  kEvaluatedAtSeed,  // the joint problem evaluated at its seed (0 iterations)
  kSeedFallback,     // the refinement failed; the result is its seed
  kDirect,           // a non-iterative method (closed form, Kabsch, OpenCV)
  kSimulated,        // ground truth of a simulated session
};
// "", "converged", "evaluated-at-seed", "seed-fallback", "direct",
// "simulated".
const char* SolveStatusName(SolveStatus status);
// The status of a name above; also reads the free-text statuses of earlier
// files ("closed-form (refinement did not converge ...)", ...).
SolveStatus ParseSolveStatus(const std::string& text);

// The noise model under which a result's residuals and covariance hold:
// declared in the session, or estimated from the residuals by
// variance-component estimation (docs/refinement.md). The evaluator of
// residuals (include/touchcal/residuals.h) reads it back from the file.
struct NoiseModel {
  bool estimated = false;  // false: the session's declared values
  bool settled = true;     // the estimation converged
  int rounds = 0;          // re-solves of the estimation
  // Estimates (or declared values): 1-sigma per coordinate of a corner or
  // dot centre (px); per axis of a recorded tip pose's error (m, rad), 0
  // when the session has no arm-carried camera or board.
  double corner_sigma_px = 0;
  double arm_pose_sigma_t = 0;
  double arm_pose_sigma_r = 0;
  double depth_sigma_scale =
      1;  // multiplies the depth noise model (not estimated)
  // Redundancy of each estimated group (0 when not estimated).
  double redundancy_pixel = 0;
  double redundancy_arm_pose_t = 0;
  double redundancy_arm_pose_r = 0;
  // The sigmas of the final solve: the estimates times the Student-t
  // factor sqrt(r / (r - 2)) (equal to the estimates when declared).
  double model_corner_sigma_px = 0;
  double model_arm_pose_sigma_t = 0;
  double model_arm_pose_sigma_r = 0;
  // Pose-pair sessions: the measured target poses' 1-sigma per axis (m,
  // rad, camera frame), its redundancy and the final solve's sigma; all 0
  // when no view has a target pose (and then not written).
  double target_pose_sigma_t = 0;
  double target_pose_sigma_r = 0;
  double redundancy_target_pose_t = 0;
  double redundancy_target_pose_r = 0;
  double model_target_pose_sigma_t = 0;
  double model_target_pose_sigma_r = 0;
};

// The camera's depth scale error, estimated by the refinement: the depth
// reads (1 + value) times the true range (written as depth_scale: {value,
// sigma}; sigma 0 when no covariance was computed).
struct DepthScale {
  double value = 0;
  double sigma = 0;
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

// The joint covariance of a refinement's pose blocks, with the
// cross-covariances between them (in memory only: never written to files).
// poses[k] = (parent, child) of block k as the problem holds it
// (T_parent_child; for a target-on-arm session board<-<arm>_tip, the inverse of
// the file's transform); covariance is 6n x 6n, block k at rows and columns
// 6k..6k+5, each in the convention of geometry.h.
struct PoseJointCovariance {
  std::vector<std::pair<std::string, std::string>> poses;
  Eigen::MatrixXd covariance;

  // The index of pose parent<-child in poses, -1 when absent.
  int IndexOf(const std::string& parent, const std::string& child) const;
  // The joint covariance of the listed poses (6m x 6m, in that order); empty
  // optional when one of them is absent.
  std::optional<Eigen::MatrixXd> Of(
      const std::vector<std::pair<std::string, std::string>>& wanted) const;
};

struct Calibration {
  std::string format = "touchcal-calibration/1";
  std::string method;
  std::string reference = "board";
  std::vector<TransformEstimate> transforms;

  // Optional extras (results only).
  SolveStatus status = SolveStatus::kNone;
  std::string status_detail;  // e.g. why a refinement fell back to its seed
  // touchcal version and commit that wrote the result ("0.2.0 (abc1234)").
  std::string touchcal_version;
  // SessionFingerprint() of the session the result was computed from;
  // compare-calibrations and uncertainty-report refuse another session's.
  std::string session_fingerprint;
  std::optional<NoiseModel> noise;
  // Solved error of each view's recorded tip pose (camera or board on an
  // arm), [dt, r] in the arm's base frame, by view index (rig.h).
  std::map<size_t, Vector6d> arm_pose_errors;
  // Depth scale of the session's camera (refinements with depth only).
  std::optional<DepthScale> depth_scale;
  // The further cameras' depth scales, by camera name (several-camera
  // sessions; written as camera_depth_scales).
  std::map<std::string, DepthScale> camera_depth_scales;
  std::vector<ResidualGroup> residuals;
  std::vector<OutlierReport> outliers;
  std::vector<std::string> warnings;
  double variance_factor = 0;  // overall chi2 / dof, 0 when not computed
  std::map<int, Eigen::Vector3d> dot_corrections;  // board frame, m, by dot id
  // Derived transforms between tools (e.g. PSM2 <- PSM1) with covariances
  // from the joint cross-covariances; written under relative_transforms.
  std::vector<TransformEstimate> relative_transforms;
  // The joint covariance of the pose blocks (refinements that computed a
  // covariance; not written to files, absent after LoadCalibration).
  std::optional<PoseJointCovariance> joint_covariance;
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
