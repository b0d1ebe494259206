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
#include "touchcal/residuals.h"
#include "touchcal/rig.h"

namespace touchcal {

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
  double same_point_height = 0.050;  // check (1)
};

struct CompareResult {
  std::string session_name;
  std::vector<std::string> sources;  // column order
  std::vector<CompareRow> rows;
  std::vector<std::string> notes;  // skipped methods, missing data, ...
  std::vector<std::pair<std::string, Calibration>> calibrations;  // by source
  bool has_truth = false;
  const CompareRow* Find(const std::string& section, const std::string& source,
                         const std::string& item,
                         const std::string& quantity) const;
};

// closed-form, kabsch, (mono and stereo-triangulation with a stereo camera),
// (opencv-park with an arm-mounted camera), refined.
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
