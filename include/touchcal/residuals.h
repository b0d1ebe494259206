// The one residual model: every residual of a calibration on a session's
// observations, computed by the joint problem's own cost terms
// (problems/*.h) at the calibration's transforms, with the per-view
// nuisance blocks (each view's arm-pose error, each view's depth offset and
// tilt) solved with the shared transforms held fixed. For a refined
// calibration these are the refinement's own values, so that its file,
// refine-calibration's summary, compare-calibrations and uncertainty-report
// all state the same residuals. refine's statistics, compare and report use
// it; a new cost term or mount changes the problem, not them.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"

namespace touchcal {

// The residual groups of the problem, with one table of names
// (ResidualKindName): "touch", "corner", "dot", "depth", "depth-nuisance",
// "board", "arm-pose", "depth-scale" (the prior on the camera's depth scale).
enum class ResidualKind {
  kTouch,
  kCorner,
  kDot,
  kDepth,
  kDepthNuisance,
  kBoard,
  kArmPose,
  kDepthScale,
  kTargetPose,
  kStereoPrior  // a stereo camera's T_left_right against its calibration
};
const char* ResidualKindName(ResidualKind kind);

// One touch: predicted - measured (problems/touch_cost.h):
// T_board_arm^-1 (d + c) - p_in_arm.
struct TouchResidual {
  std::string arm;
  int touch_index = 0;  // into ArmObservations::touches
  int dot_index = -1;   // -1: the top point
  int dot_id = -1;      // -1: the top point
  Eigen::Vector3d error_in_arm = Eigen::Vector3d::Zero();    // m
  Eigen::Vector3d error_in_board = Eigen::Vector3d::Zero();  // m, rotated
  double sigma = 1e-3;  // the arm's touch_sigma, m per axis
  double Whitened() const { return error_in_arm.norm() / sigma; }
};

// A target point or dot centre: reprojection minus detection (pixels, raw
// distorted image), through the view's corrected camera pose.
struct PixelResidual {
  size_t view = 0;
  // The camera (0 = the first, k = Session::more_cameras[k-1]) and, for a
  // stereo camera, whether the pixel is in the right eye's image.
  int camera = 0;
  bool right_eye = false;
  std::string kind;  // "corner" or "dot"
  int index = 0;     // target point id or dot id
  Eigen::Vector2d detected = Eigen::Vector2d::Zero();
  Eigen::Vector2d predicted = Eigen::Vector2d::Zero();
  double sigma_px = 0.3;  // the model's pixel sigma
  Eigen::Vector2d Error() const { return predicted - detected; }
};

// A measured target pose (pose-pair sessions): predicted - measured
// T_camera_board (problems/target_pose_cost.h), camera frame.
struct TargetPoseResidual {
  size_t view = 0;
  Eigen::Vector3d error_t = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d error_r = Eigen::Vector3d::Zero();  // rad, rotation vector
  double sigma_t = 0, sigma_r = 0;                    // the model's sigmas
  double Whitened() const {
    return std::sqrt((error_t / sigma_t).squaredNorm() +
                     (error_r / sigma_r).squaredNorm());
  }
};

// Depth points of one view against the board plane, after the view's
// offset/tilt nuisance (problems/depth_plane_cost.h).
struct DepthResiduals {
  size_t view = 0;
  int camera = 0;                      // as PixelResidual::camera
  std::vector<Eigen::Vector2d> pixel;  // where each point is in the image
  std::vector<double> residual;        // m, signed distance to the plane
  std::vector<double> sigma;           // m, noise model (before the cap)
  // [o, a, b], m: the view's part plus the static part of its camera pose.
  Eigen::Vector3d nuisance = Eigen::Vector3d::Zero();
  // Its prior's 1-sigma [o, a, b], m (the refinement's depth_offset_prior
  // and depth_tilt_prior, with a stereo camera's calibration error).
  Eigen::Vector3d nuisance_sigma = Eigen::Vector3d::Zero();
  double raw_rms = 0;  // m, without the nuisance (with the depth scale)
  // The depth cap's inflation of every sigma, sqrt(points / cap) (>= 1;
  // 1 when the view has no more points than RefineOptions::
  // depth_effective_points allows): the model's allowance for correlated
  // depth errors, which TestDepthPattern weighs the correlation against.
  double inflation = 1;
};

struct ResidualSet {
  std::vector<TouchResidual> touches;
  std::vector<PixelResidual> pixels;
  std::vector<TargetPoseResidual> target_poses;
  std::vector<DepthResiduals> depth;
  // Statistics per group in the refinement's convention (calibration.h).
  std::vector<ResidualGroup> groups;
  // Touches, target points and dot centres above the options' outlier
  // threshold (in sigmas, whitened norm of the residual block).
  std::vector<OutlierReport> outliers;
  double variance_factor = 0;  // overall chi2 / dof
  const ResidualGroup* Group(const std::string& name) const;
};

// The refinement options under which a calibration's residuals hold: base,
// with the noise model the calibration states (Calibration::noise: its
// pixel and arm-pose sigmas); base unchanged when it states none.
RefineOptions ResidualModel(const Observations& obs,
                            const Calibration& calibration,
                            const RefineOptions& base = {});

// The residuals of calibration on obs under options (use ResidualModel()
// to take the calibration's own noise model). Transforms, dot corrections
// and arm-pose errors come from the calibration; the per-view blocks are
// re-solved at them (a refined calibration's values are reproduced).
ResidualSet EvaluateResiduals(const Observations& obs,
                              const Calibration& calibration,
                              const RefineOptions& options);
// With the calibration's own noise model.
ResidualSet EvaluateResiduals(const Observations& obs,
                              const Calibration& calibration);

}  // namespace touchcal
