// The accuracy study engine: Monte-Carlo over simulated sessions (the
// simulator's fast observation-level mode) of every calibration method,
// against the Cramér-Rao bound of the refinement's own model.
//
// Per seed i the study draws one session with std::mt19937(first_seed + i)
// (so a seed gives the same session whatever the other seeds, the thread
// count or the sweep point: sweeps are paired), runs every method, and
// records per metric the error against the truth. The bound of a seed is the
// covariance of the refinement's problem evaluated at the truth (Refine
// seeded with the truth, max_iterations = 0, no robust loss), propagated to
// the metric:
//   transfer metrics: PredictedTransferRms (metrics.h) of the relative
//                     transform's covariance over the workspace (an
//                     arm-mounted camera: per view, of T_camera_arm's
//                     covariance propagated from the joint covariance of
//                     the mount's base, the hand-eye and the arm's base,
//                     MountedCameraArmCovariance; mean square over the
//                     views),
//   hand-eye translation: sqrt(trace Sigma_tt), rotation: sqrt(trace Sigma_rr)
//                     (the error norms of the covariance convention).
// Over the seeds: RMS = sqrt(mean e^2), CRLB = sqrt(mean predicted e^2),
// efficiency = CRLB / RMS (1 = attains the bound), ratio = RMS / RMS of
// "refined".
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "touchcal/refine.h"
#include "touchcal/simulator.h"

namespace touchcal {

// One scalar accuracy metric of a study.
struct StudyMetric {
  std::string name;  // e.g. "PSM1<->PSM2 transfer", "hand-eye rotation"
  std::string unit;  // "mm" or "deg" (reports only)
  // The bound is computed for this metric (every metric of StudyMetrics
  // today; an arm-mounted camera's camera<->arm transfer propagates the
  // refinement's joint covariance, Calibration::joint_covariance).
  bool has_crlb = true;
};

struct StudyOptions {
  int seeds = 100;
  unsigned first_seed = 1;  // seed i uses std::mt19937(first_seed + i)
  // Methods to run: "closed-form", "kabsch", "opencv-<name>", "opencv" (all
  // OpenCV hand-eye methods), "refined", or empty = every applicable one.
  // "refined" (seeded by the closed form) is always run: it is the
  // reference of the ratios. Methods that do not apply to the scenario (the
  // OpenCV hand-eye with a fixed camera) are skipped and listed in
  // StudyResult::skipped_methods.
  std::vector<std::string> methods;
  RefineOptions refine;  // for "refined" and (with loss none) for the bound
  int threads = 1;       // seeds in parallel; the same numbers, bit for bit
  // Called after every finished seed (under a lock, from a worker thread).
  std::function<void(int done, int total)> progress;
};

struct MethodMetricResult {
  std::string method;
  std::string metric;
  std::string unit;
  int trials = 0;    // seeds with a result of this method
  int failures = 0;  // seeds where the method threw (no result)
  double rms = std::numeric_limits<double>::quiet_NaN();   // in unit
  double crlb = std::numeric_limits<double>::quiet_NaN();  // in unit
  double efficiency = std::numeric_limits<double>::quiet_NaN();
  double ratio_to_refined = std::numeric_limits<double>::quiet_NaN();
};

struct StudyResult {
  std::string scenario;
  std::string sweep = "none";  // the sweep this point belongs to
  std::string sweep_value;     // e.g. "0.5 mm"; empty without a sweep
  int seeds = 0;
  unsigned first_seed = 1;
  std::vector<std::string> methods;  // run, in report order
  std::vector<std::string> skipped_methods;
  std::vector<StudyMetric> metrics;
  // methods x metrics, method-major.
  std::vector<MethodMetricResult> rows;
  // Per seed and method and metric, the error in the metric's unit (NaN when
  // the method failed on that seed): errors[method][metric][seed].
  std::map<std::string, std::map<std::string, std::vector<double>>> errors;
  // Per seed and metric, the predicted RMS at the truth (NaN when the
  // covariance was rank-deficient or the metric has no bound).
  std::map<std::string, std::vector<double>> crlb_per_seed;
  // NEES of "refined" per transform of its result ("board<-PSM1",
  // "board<-camera", ...; TransformNees): per seed (NaN when the seed's
  // result has no covariance for it) and the mean over the seeds with one.
  // 6 is ideal (6 dof); refined_mean_nees is the mean over the transforms.
  std::map<std::string, std::vector<double>> refined_nees_per_seed;
  std::map<std::string, double> refined_nees;
  double refined_mean_nees = std::numeric_limits<double>::quiet_NaN();
  int refined_not_converged = 0;  // seeds where Refine kept its seed
  int crlb_unavailable = 0;       // seeds without a covariance at the truth
  std::map<std::string, double> mean_seconds;  // per method, per seed
  double wall_seconds = 0;

  const MethodMetricResult* Find(const std::string& method,
                                 const std::string& metric) const;
};

// The metrics of a scenario: the point transfer between the first two arms
// that do not carry the camera ("PSM1<->PSM2 transfer"), the point transfer
// between the camera and each of them ("camera<->PSM1 transfer"; for an
// arm-mounted camera per view, with the true tip poses, RMS over the views;
// its bound is the same mean over the views of the predicted squared
// transfer, MountedCameraArmCovariance),
// and for an arm-mounted camera the hand-eye T_<arm>_tip_camera errors
// ("hand-eye translation" in mm, "hand-eye rotation" in deg).
std::vector<StudyMetric> StudyMetrics(const Scenario& scenario);

// NEES = e^T Sigma^-1 e of every transform of estimate that has a
// covariance and is in truth (same parent and child), keyed "parent<-child":
// e = BoxMinus(T_true, T_estimated) = [dt, r] with R_true = Exp(r) R_hat,
// t_true = t_hat + dt (the covariance convention of geometry.h), Sigma the
// estimate's covariance of that transform. 6 dof: its mean is 6 when the
// covariance is honest.
std::map<std::string, double> TransformNees(const Calibration& estimate,
                                            const Calibration& truth);

// Arm-mounted camera: the covariance (geometry.h convention) of one view's
// T_camera_arm = (T_board_mount * T_mount_tip * X)^-1 * T_board_arm, X the
// hand-eye T_<mount>_tip_camera and T_mount_tip the view's tip pose (exact),
// from the joint 18x18 covariance of [T_board_mount, X, T_board_arm] (the
// refinement's PoseJointCovariance, blocks in that order). First order:
// J joint J^T with the analytic Jacobians of geometry.h.
Matrix6d MountedCameraArmCovariance(const Rigid3& T_board_mount,
                                    const Rigid3& T_mount_tip, const Rigid3& X,
                                    const Rigid3& T_board_arm,
                                    const Eigen::MatrixXd& joint);

// Runs the study. Throws InputError for an unknown method or seeds < 1.
StudyResult RunStudy(const Scenario& scenario, const StudyOptions& options);

// ---- Sweeps ---------------------------------------------------------------

struct SweepPoint {
  std::string label;  // e.g. "0.5 mm", "12 dots"
  double value = 0;   // in the sweep's unit (mm, count)
  Scenario scenario;
};

// "none", "touch-noise", "dots", "views", "outlier", "depth-scale",
// "misregistration", "stereo-baseline".
std::vector<std::string> SweepNames();
// The default values of a sweep:
//   touch-noise: 0.3 0.5 1.0 1.5 2.0 mm, actual and declared, every arm;
//   dots:        3 4 6 8 12 16 dots on the board's circle (same radius),
//                all touched by every arm;
//   views:       2 3 5 8 12 20 views (camera frames, or poses of an
//                arm-mounted camera);
//   outlier:     one mis-touch of the first arm of 0 2 5 8 12 20 mm;
//   depth-scale: depth_scale_bias of 0 0.5 1 1.5 2 3 % (the depth reads
//                long by that much; values in percent, |v| <= 10);
//   misregistration: a depth-to-colour shift of 0 0.5 1 2 px along the
//                image diagonal (depth_misregistration_px = v [1, 1] /
//                sqrt 2; 0..20 px);
//   stereo-baseline: a stereo camera's baseline of 3 5 10 20 35 50 mm (the
//                true T_left_right's translation scaled to that length, its
//                direction and the declared stereo covariance kept; the
//                right eye toed in by atan(b / camera_distance) - atan(b0 /
//                camera_distance) about t x z, b0 the base's baseline, so
//                that both eyes see the board; values in (0, 200] mm).
std::vector<double> DefaultSweepValues(const std::string& sweep);
// The scenarios of a sweep ("none": the base itself). Empty values = the
// defaults. Throws InputError (field "sweep") for an unknown sweep, a
// stereo-baseline sweep of a scenario without a right eye or a baseline out
// of range, and (field "values") for other values out of range.
std::vector<SweepPoint> MakeSweep(const Scenario& base,
                                  const std::string& sweep,
                                  const std::vector<double>& values = {});

// A sweep point's label split into its number and unit, for the CSV
// columns value and value_unit: "0.5 mm" -> {0.5, "mm"}, "12 dots" ->
// {12, "dots"}; "" (no sweep) -> {NaN, ""}. A label that does not start with
// a number gives {NaN, label}.
std::pair<double, std::string> SplitSweepValue(const std::string& label);

// Tables of results: format "table" (aligned text), "markdown" or "csv".
// One sweep's points are pivoted (a row per value) in table and markdown;
// csv always has one row per (scenario, value, metric, method), the sweep
// value as a number (value) and its unit (value_unit: mm, dots, views).
std::string FormatStudy(const std::vector<StudyResult>& results,
                        const std::string& format);

// A self-contained SVG of the points of one sweep (the first sweep of
// results, its scenario's points): one panel per metric, the RMS of every
// method and the CRLB (dashed) against the sweep value, log y (log x when the
// values are positive and span 8x or more). Throws InputError (field "plot")
// without a sweep.
std::string StudySweepSvg(const std::vector<StudyResult>& results);

}  // namespace touchcal
