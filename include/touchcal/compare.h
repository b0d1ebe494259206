// compare-calibrations: how good is a calibration, and how do methods
// compare on one session? Every number is observed on the session (or, with
// a ground truth, against it) and, when the calibration carries a
// covariance, printed next to the value the covariance predicts for it.
//
// Also the building blocks shared with uncertainty-report (report.h):
// per-element residuals of a calibration on a session's observations, the
// camera pose of a view, and predicted statistics from a covariance.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"

namespace touchcal {

// ---- Residuals of a calibration on observations --------------------------

// T_board_camera of one view: board <- camera (fixed camera), or
// board <- mount * recorded tip pose * mount_tip <- camera (arm-mounted).
// Empty when the calibration lacks a transform of the chain or the view has
// no tip pose.
std::optional<Rigid3> ViewCameraPose(const Observations& obs,
                                     const Calibration& calibration,
                                     const ViewObservations& view);

// One touch: predicted - measured, as in the refinement's touch term
// (problems/touch_cost.h): T_board_arm^-1 (d + c) - p_in_arm.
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

// A marker corner or dot centre: reprojection with the calibration minus
// detection (pixels, raw distorted image).
struct PixelResidual {
  size_t view = 0;
  std::string kind;  // "corner" or "dot"
  int index = 0;     // corner 0-3 or dot id
  Eigen::Vector2d detected = Eigen::Vector2d::Zero();
  Eigen::Vector2d predicted = Eigen::Vector2d::Zero();
  double sigma_px = 0.3;
  Eigen::Vector2d Error() const { return predicted - detected; }
};

// Depth points of one view against the board plane, after the per-view
// offset/tilt nuisance (problems/depth_plane_cost.h) is fitted at the
// calibration's poses with the refinement's prior, so that a refined
// calibration's numbers match its file.
struct DepthResiduals {
  size_t view = 0;
  std::vector<Eigen::Vector2d> pixel;  // where each point is in the image
  std::vector<double> residual;        // m, signed distance to the plane
  std::vector<double> sigma;           // m, noise model (before the cap)
  Eigen::Vector3d nuisance = Eigen::Vector3d::Zero();  // [o, a, b], m
  double raw_rms = 0;  // m, without the nuisance
};

struct ResidualSet {
  std::vector<TouchResidual> touches;
  std::vector<PixelResidual> pixels;
  std::vector<DepthResiduals> depth;
  // Statistics per group in the refinement's convention (calibration.h):
  // "touch", "corner", "dot", "depth", and with dot corrections "board",
  // with a fitted nuisance "depth-nuisance".
  std::vector<ResidualGroup> groups;
  double variance_factor = 0;  // overall chi2 / dof
  const ResidualGroup* Group(const std::string& name) const;
};

struct ResidualOptions {
  // As RefineOptions: the depth nuisance prior and the correlation cap
  // (they only matter for the nuisance fit and the chi2 bookkeeping).
  bool depth_nuisance = true;
  double depth_offset_prior = 0.3e-3;
  double depth_tilt_prior = 0.7e-3;
  int depth_effective_points = 500;
};

ResidualSet EvaluateResiduals(const Observations& obs,
                              const Calibration& calibration,
                              const ResidualOptions& options = {});

// ---- Predicted statistics ------------------------------------------------

// n draws of a 6-vector from N(0, C) (eigen-decomposition, so a
// semi-definite C works), reproducible: the generator is seeded with seed.
std::vector<Vector6d> CovarianceDraws(const Matrix6d& C, int n, uint32_t seed);

// sqrt(E[stat(T)^2]) over T = Perturb(T_hat, delta), delta ~ N(0, C): the
// RMS value that the covariance predicts for an error statistic that is
// zero at T_hat (linearised, by draws).
double PredictedStatistic(const Rigid3& T_hat, const Matrix6d& C,
                          const std::function<double(const Rigid3&)>& stat,
                          int draws = 1000, uint32_t seed = 1);

// Covariance of T_parent_child from a calibration: the transform itself,
// its inverse, or a relative transform (either direction). Empty when
// absent or without covariance.
std::optional<Matrix6d> CovarianceOf(const Calibration& calibration,
                                     const std::string& parent,
                                     const std::string& child);

// Tools with a board-parented transform (arms, fixed camera), in the
// calibration's order.
std::vector<std::string> BoardTools(const Calibration& calibration);

// ---- The comparison -------------------------------------------------------

// One number of the comparison. value is observed (NaN when it cannot be
// observed, e.g. a check without ground truth); predicted is what the
// calibration's covariance predicts for it, as an RMS (NaN without
// covariance); for residual rows, the RMS expected from the noise model.
// Units: mm, deg or px.
struct CompareRow {
  std::string section;   // see CompareSections()
  std::string source;    // method name or calibration label
  std::string item;      // e.g. "board<-PSM1", "PSM1<->PSM2", "touch PSM1"
  std::string quantity;  // e.g. "translation error", "rms", "max"
  std::string unit;      // "mm", "deg", "px"
  double value = std::numeric_limits<double>::quiet_NaN();
  double predicted = std::numeric_limits<double>::quiet_NaN();
  std::string note;
};

// Sections in output order, with a one-line title each.
std::vector<std::pair<std::string, std::string>> CompareSections();

struct CompareOptions {
  // Methods to run: "refined", "closed-form", "kabsch", "opencv-<name>".
  // Empty: DefaultCompareMethods() when calibrations is empty too, else no
  // method (compare-calibrations passes the defaults explicitly next to
  // --calibrations files). A method that does not apply to the
  // session (opencv-* with a fixed camera) is skipped with a note.
  std::vector<std::string> methods;
  // Calibrations loaded from files: (label, calibration).
  std::vector<std::pair<std::string, Calibration>> calibrations;
  std::optional<Calibration> truth;
  bool cross_validation = true;
  PipelineOptions pipeline;  // refine/observe options (method is set per run)
  int draws = 1000;          // draws for predicted max / std statistics
  // Workspace of the transfer checks (metrics.h WorkspacePoints).
  double workspace_radius = 0.050;
  double workspace_height = 0.050;
  double workspace_step = 0.010;
  std::vector<double> circle_radii = {0.010, 0.020, 0.030, 0.040, 0.050};
  double circle_centre_height = 0.050;  // circle centre above the board
  // Arms of check 3 (pairs of them). Empty: the arms named PSM* when there
  // are two or more (the paper's dual-arm test), else every arm.
  std::vector<std::string> circle_arms;
  double same_point_height = 0.050;     // check (1)
};

struct CompareResult {
  std::string session_name;
  std::vector<std::string> sources;  // column order
  std::vector<CompareRow> rows;
  std::vector<std::string> notes;    // skipped methods, missing data, ...
  std::vector<std::pair<std::string, Calibration>> calibrations;  // by source
  bool has_truth = false;
  const CompareRow* Find(const std::string& section, const std::string& source,
                         const std::string& item,
                         const std::string& quantity) const;
};

// closed-form, kabsch, (opencv-park with an arm-mounted camera), refined.
std::vector<std::string> DefaultCompareMethods(const Observations& obs);
// Every method name compare accepts for these observations.
std::vector<std::string> ApplicableMethods(const Observations& obs);
// Every method name compare knows (applicable or not).
std::vector<std::string> KnownMethods();

// Throws InputError for an unknown method name (field "methods"), and
// CalibrationError when no source could be calibrated at all.
CompareResult CompareCalibrations(const Observations& obs,
                                  const CompareOptions& options);

// "table" (aligned text), "csv", "json", "markdown". Throws InputError
// (field "format") for another name.
std::string FormatCompare(const CompareResult& result,
                          const std::string& format);

}  // namespace touchcal
