// Reading and writing touchcal-calibration/1 (docs/session-format.md).
// Results add extra keys (status, residuals, outliers, warnings,
// variance_factor, dot_corrections); they are read back, and keys this
// version does not know are ignored, as the format asks, with a warning
// that names the closest known key (a typo would otherwise go unseen).
#include "touchcal/calibration.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <utility>

#include "src/core/text_util.h"
#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"

namespace touchcal {

namespace fs = std::filesystem;
using yaml_io::Index;
using yaml_io::Join;
using yaml_io::Reader;

namespace {

constexpr char kCalibrationFormat[] = "touchcal-calibration/1";
constexpr double kMaxDistance = 10.0;  // m; farther is millimetres
// The largest variance of a covariance entry's diagonal (m^2, rad^2): a
// 1-sigma of 10 m or 10 rad says nothing; more is a unit or file error.
constexpr double kMaxVariance = 100.0;

// The top-level keys of a calibration file (docs/session-format.md);
// simulated_depth is the simulator's addition to ground_truth.yaml.
const std::vector<std::string> kCalibrationKeys = {"format",
                                                   "method",
                                                   "reference",
                                                   "status",
                                                   "status_detail",
                                                   "touchcal_version",
                                                   "session_fingerprint",
                                                   "variance_factor",
                                                   "transforms",
                                                   "relative_transforms",
                                                   "solver_iterations",
                                                   "solver_seconds",
                                                   "residuals",
                                                   "outliers",
                                                   "warnings",
                                                   "dot_corrections",
                                                   "noise",
                                                   "depth_scale",
                                                   "camera_depth_scales",
                                                   "arm_pose_errors",
                                                   "excluded_touches",
                                                   "views",
                                                   "simulated_depth"};

using text::Num;

std::string NonEmptyString(const Reader& r, const YAML::Node& map,
                           const std::string& path, const std::string& key,
                           const std::string& expected) {
  const YAML::Node n = r.Required(map, path, key, expected);
  const std::string s = r.String(n, Join(path, key));
  if (s.empty()) r.Fail(n, Join(path, key), "is empty; expected " + expected);
  return s;
}

Matrix6d ParseCovariance(const Reader& r, const YAML::Node& node,
                         const std::string& field) {
  const std::vector<double> c = r.Doubles(node, field, 36);
  Matrix6d cov;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) cov(i, j) = c[6 * i + j];
  }
  const double scale = cov.diagonal().cwiseAbs().maxCoeff();
  for (int i = 0; i < 6; ++i) {
    if (cov(i, i) > kMaxVariance) {
      r.Fail(node, field,
             "diagonal entry " + std::to_string(i) + " is " + Num(cov(i, i)) +
                 ", not a plausible variance (at most " + Num(kMaxVariance) +
                 ": a 1-sigma of 10 m or 10 rad; order [tx, ty, tz, rx, ry, "
                 "rz], m^2 and rad^2)");
    }
    if (cov(i, i) < 0) {
      r.Fail(node, field,
             "diagonal entry " + std::to_string(i) + " is " + Num(cov(i, i)) +
                 "; a covariance has non-negative variances (order [tx, ty, "
                 "tz, rx, ry, rz], 36 numbers row-major)");
    }
    for (int j = i + 1; j < 6; ++j) {
      // Relative to the largest variance: allows rounding in whoever
      // computed it, catches a transposed or mistyped entry.
      if (std::abs(cov(i, j) - cov(j, i)) > 1e-6 * scale) {
        r.Fail(node, field,
               "is not symmetric (entries (" + std::to_string(i) + "," +
                   std::to_string(j) + ") and (" + std::to_string(j) + "," +
                   std::to_string(i) +
                   ") differ); expected a symmetric 6x6 matrix, 36 numbers "
                   "row-major");
      }
    }
  }
  // Positive semi-definite within rounding: an indefinite matrix has a
  // direction of negative variance, and every sigma, bound or draw computed
  // from it is meaningless (sqrt of a sum that can be anything).
  const Matrix6d sym = 0.5 * (cov + cov.transpose());
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(sym,
                                                    Eigen::EigenvaluesOnly);
  const double smallest = eig.eigenvalues()(0);
  const double largest = eig.eigenvalues()(5);
  if (eig.info() != Eigen::Success ||
      smallest < -1e-9 * std::max(largest, 0.0)) {
    r.Fail(
        node, field,
        "is not positive semi-definite (smallest eigenvalue " + Num(smallest) +
            ", largest " + Num(largest) +
            "); a covariance has no direction of negative variance: check the "
            "off-diagonal entries (order [tx, ty, tz, rx, ry, rz], 36 numbers "
            "row-major)");
  }
  return cov;
}

// A translation read from a file: farther than kMaxDistance is either a
// length in millimetres (up to 1000 times the limit) or not a distance at
// all (1e308, whose length overflows to infinity).
std::string ImplausibleTranslation(const Eigen::Vector3d& t,
                                   const std::string& what) {
  const double longest = t.cwiseAbs().maxCoeff();
  const double length = longest * (t / longest).norm();  // no overflow
  if (std::isfinite(length) && length <= 1000 * kMaxDistance) {
    return "is " + Num(length) + " m " + what +
           "; looks like millimetres; the format uses metres (divide by 1000)";
  }
  return "is [" + Num(t.x()) + ", " + Num(t.y()) + ", " + Num(t.z()) + "] (" +
         (std::isfinite(length) ? Num(length) + " m"
                                : std::string("beyond 1e308 m")) +
         " " + what +
         "), not a plausible distance; the format uses metres and a "
         "calibration spans at most " +
         Num(kMaxDistance) + " m";
}

Calibration ParseCalibration(const Reader& r, const std::string& text) {
  const YAML::Node root = r.Parse(text);
  if (!root.IsDefined() || root.IsNull()) {
    r.Fail(root, "",
           "the file is empty; expected a calibration starting with "
           "'format: touchcal-calibration/1'");
  }
  r.ExpectMap(root, "");
  Calibration cal;
  if (!Reader::Has(root, "format")) {
    r.Fail(root, "format",
           "missing required field; a calibration file starts with "
           "'format: touchcal-calibration/1'");
  }
  cal.format = r.String(root["format"], "format");
  if (yaml_io::FormatMinorVersion(cal.format, "touchcal-calibration") >= 0) {
    cal.format = kCalibrationFormat;  // as read: version 1
  } else {
    std::string why = "expected 'touchcal-calibration/1'";
    if (cal.format.rfind("touchcal-session/", 0) == 0) {
      why = "this is a session file, not a calibration";
    } else if (cal.format.rfind("touchcal-calibration/", 0) == 0) {
      why = "this version is not supported; this touchcal reads " +
            std::string(kCalibrationFormat);
    }
    r.Fail(root["format"], "format", "'" + cal.format + "': " + why);
  }
  r.CheckKeys(root, "", kCalibrationKeys, "a calibration");
  if (Reader::Has(root, "method"))
    cal.method = r.String(root["method"], "method");
  if (Reader::Has(root, "reference")) {
    cal.reference = r.String(root["reference"], "reference");
  }

  // One parser for transforms and relative_transforms (same entry form).
  auto parse_list = [&](const YAML::Node& transforms, const std::string& key,
                        std::vector<TransformEstimate>* out) {
    r.ExpectSequence(transforms, key);
    std::set<std::pair<std::string, std::string>> seen;
    for (size_t i = 0; i < transforms.size(); ++i) {
      const std::string path = Index(key, i);
      const YAML::Node t = transforms[i];
      r.ExpectMap(t, path);
      TransformEstimate e;
      e.parent =
          NonEmptyString(r, t, path, "parent", "a frame name, e.g. board");
      e.child = NonEmptyString(r, t, path, "child", "a frame name, e.g. PSM1");
      if (e.parent == e.child) {
        r.Fail(t, path,
               "parent and child are both '" + e.parent +
                   "'; a transform links two different frames");
      }
      if (!seen.emplace(e.parent, e.child).second) {
        r.Fail(t, path,
               "a second transform " + e.parent + " -> " + e.child +
                   "; keep one entry per parent/child pair");
      }
      e.T_parent_child = r.Pose(t, path);
      if (e.T_parent_child.t.norm() > kMaxDistance) {
        r.Fail(t["xyz"], Join(path, "xyz"),
               ImplausibleTranslation(e.T_parent_child.t, "long"));
      }
      if (Reader::Has(t, "covariance")) {
        e.covariance =
            ParseCovariance(r, t["covariance"], Join(path, "covariance"));
      }
      out->push_back(e);
    }
  };
  parse_list(
      r.Required(
          root, "", "transforms",
          "a list of {parent, child, xyz, quat_xyzw, covariance (optional)}"),
      "transforms", &cal.transforms);
  if (Reader::Has(root, "relative_transforms"))
    parse_list(root["relative_transforms"], "relative_transforms",
               &cal.relative_transforms);
  if (Reader::Has(root, "solver_iterations")) {
    // An integer: casting an arbitrary double (.nan, 1e300) to int is
    // undefined behaviour.
    const YAML::Node n = root["solver_iterations"];
    cal.solver_iterations = r.Int(n, "solver_iterations");
    if (cal.solver_iterations < 0) {
      r.Fail(n, "solver_iterations",
             "is negative; expected the number of solver iterations");
    }
  }
  if (Reader::Has(root, "solver_seconds"))
    cal.solver_seconds =
        r.DoubleOrNan(root["solver_seconds"], "solver_seconds");

  // Extras.
  if (Reader::Has(root, "status")) {
    const std::string text = r.String(root["status"], "status");
    cal.status = ParseSolveStatus(text);
    if (text != SolveStatusName(cal.status))
      cal.status_detail = text;  // an older file's words
  }
  if (Reader::Has(root, "status_detail"))
    cal.status_detail = r.String(root["status_detail"], "status_detail");
  if (Reader::Has(root, "touchcal_version"))
    cal.touchcal_version =
        r.String(root["touchcal_version"], "touchcal_version");
  if (Reader::Has(root, "session_fingerprint"))
    cal.session_fingerprint =
        r.String(root["session_fingerprint"], "session_fingerprint");
  if (Reader::Has(root, "variance_factor")) {
    // Defined whenever written (0 when not computed): the covariances are
    // scaled by it.
    const YAML::Node n = root["variance_factor"];
    cal.variance_factor = r.Double(n, "variance_factor");
    if (cal.variance_factor < 0)
      r.Fail(n, "variance_factor",
             "is " + Num(cal.variance_factor) +
                 "; a variance factor (chi^2 / degrees of freedom) is >= 0");
  }
  if (Reader::Has(root, "residuals")) {
    const YAML::Node list = root["residuals"];
    r.ExpectSequence(list, "residuals");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string path = Index("residuals", i);
      const YAML::Node n = list[i];
      r.ExpectMap(n, path);
      ResidualGroup g;
      g.name = r.String(r.Required(n, path, "name", "the group's name"),
                        Join(path, "name"));
      if (Reader::Has(n, "unit"))
        g.unit = r.String(n["unit"], Join(path, "unit"));
      if (Reader::Has(n, "count"))
        g.count = r.Int(n["count"], Join(path, "count"));
      if (Reader::Has(n, "rms"))
        g.rms = r.DoubleOrNan(n["rms"], Join(path, "rms"));
      if (Reader::Has(n, "chi2")) {
        g.chi2 = r.DoubleOrNan(n["chi2"], Join(path, "chi2"));
      }
      if (Reader::Has(n, "variance_factor")) {
        g.variance_factor =
            r.DoubleOrNan(n["variance_factor"], Join(path, "variance_factor"));
      }
      cal.residuals.push_back(g);
    }
  }
  if (Reader::Has(root, "outliers")) {
    const YAML::Node list = root["outliers"];
    r.ExpectSequence(list, "outliers");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string path = Index("outliers", i);
      const YAML::Node n = list[i];
      r.ExpectMap(n, path);
      OutlierReport o;
      if (Reader::Has(n, "group"))
        o.group = r.String(n["group"], Join(path, "group"));
      if (Reader::Has(n, "what"))
        o.what = r.String(n["what"], Join(path, "what"));
      if (Reader::Has(n, "normalized_residual")) {
        o.normalized_residual = r.DoubleOrNan(
            n["normalized_residual"], Join(path, "normalized_residual"));
      }
      cal.outliers.push_back(o);
    }
  }
  if (Reader::Has(root, "warnings")) {
    const YAML::Node list = root["warnings"];
    r.ExpectSequence(list, "warnings");
    for (size_t i = 0; i < list.size(); ++i) {
      cal.warnings.push_back(r.String(list[i], Index("warnings", i)));
    }
  }
  if (Reader::Has(root, "dot_corrections")) {
    const YAML::Node list = root["dot_corrections"];
    r.ExpectSequence(list, "dot_corrections");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string path = Index("dot_corrections", i);
      const YAML::Node n = list[i];
      r.ExpectMap(n, path);
      const YAML::Node id = r.Required(n, path, "id", "a dot id");
      const int dot = r.Int(id, Join(path, "id"));
      const Eigen::Vector3d xyz = r.Vector3(
          r.Required(n, path, "xyz", "a correction [x, y, z] in metres"),
          Join(path, "xyz"));
      if (!cal.dot_corrections.emplace(dot, xyz).second) {
        r.Fail(id, Join(path, "id"),
               "dot " + std::to_string(dot) +
                   " has two corrections; keep one per dot");
      }
    }
  }
  if (Reader::Has(root, "noise")) {
    const YAML::Node n = root["noise"];
    r.ExpectMap(n, "noise");
    NoiseModel m;
    auto number = [&](const char* key, double* out, bool positive) {
      if (!Reader::Has(n, key)) return;
      const std::string field = Join("noise", key);
      *out = r.Double(n[key], field);
      if (*out < 0 || (positive && *out == 0))
        r.Fail(n[key], field,
               "is " + Num(*out) + "; expected a positive 1-sigma");
    };
    if (Reader::Has(n, "estimated"))
      m.estimated = r.Bool(n["estimated"], "noise.estimated");
    if (Reader::Has(n, "settled"))
      m.settled = r.Bool(n["settled"], "noise.settled");
    if (Reader::Has(n, "rounds")) m.rounds = r.Int(n["rounds"], "noise.rounds");
    number("corner_sigma_px", &m.corner_sigma_px, false);
    number("arm_pose_sigma_t", &m.arm_pose_sigma_t, false);
    number("arm_pose_sigma_r", &m.arm_pose_sigma_r, false);
    number("depth_sigma_scale", &m.depth_sigma_scale, true);
    number("redundancy_pixel", &m.redundancy_pixel, false);
    number("redundancy_arm_pose_t", &m.redundancy_arm_pose_t, false);
    number("redundancy_arm_pose_r", &m.redundancy_arm_pose_r, false);
    m.model_corner_sigma_px = m.corner_sigma_px;
    m.model_arm_pose_sigma_t = m.arm_pose_sigma_t;
    m.model_arm_pose_sigma_r = m.arm_pose_sigma_r;
    number("model_corner_sigma_px", &m.model_corner_sigma_px, false);
    number("model_arm_pose_sigma_t", &m.model_arm_pose_sigma_t, false);
    number("model_arm_pose_sigma_r", &m.model_arm_pose_sigma_r, false);
    number("target_pose_sigma_t", &m.target_pose_sigma_t, false);
    number("target_pose_sigma_r", &m.target_pose_sigma_r, false);
    number("redundancy_target_pose_t", &m.redundancy_target_pose_t, false);
    number("redundancy_target_pose_r", &m.redundancy_target_pose_r, false);
    m.model_target_pose_sigma_t = m.target_pose_sigma_t;
    m.model_target_pose_sigma_r = m.target_pose_sigma_r;
    number("model_target_pose_sigma_t", &m.model_target_pose_sigma_t, false);
    number("model_target_pose_sigma_r", &m.model_target_pose_sigma_r, false);
    cal.noise = m;
  }
  // A depth scale {value, sigma} under field.
  auto depth_scale = [&](const YAML::Node& n, const std::string& field) {
    r.ExpectMap(n, field);
    DepthScale d;
    d.value = r.Double(
        r.Required(n, field, "value",
                   "the relative depth scale error s (depth reads 1 + s times "
                   "the range)"),
        field + ".value");
    if (!(d.value > -0.5 && d.value < 0.5))
      r.Fail(n["value"], field + ".value",
             "is " + Num(d.value) +
                 "; expected a relative scale error between -0.5 and 0.5");
    if (Reader::Has(n, "sigma")) {
      d.sigma = r.Double(n["sigma"], field + ".sigma");
      if (d.sigma < 0)
        r.Fail(n["sigma"], field + ".sigma",
               "is " + Num(d.sigma) + "; expected a 1-sigma");
    }
    return d;
  };
  if (Reader::Has(root, "depth_scale"))
    cal.depth_scale = depth_scale(root["depth_scale"], "depth_scale");
  if (Reader::Has(root, "camera_depth_scales")) {
    const YAML::Node n = root["camera_depth_scales"];
    r.ExpectMap(n, "camera_depth_scales");
    for (const auto& kv : n) {
      if (!kv.first.IsScalar() || kv.first.Scalar().empty())
        r.Fail(kv.first, "camera_depth_scales",
               "expected camera names as keys");
      const std::string name = kv.first.Scalar();
      cal.camera_depth_scales[name] =
          depth_scale(kv.second, "camera_depth_scales." + name);
    }
  }
  if (Reader::Has(root, "arm_pose_errors")) {
    const YAML::Node list = root["arm_pose_errors"];
    r.ExpectSequence(list, "arm_pose_errors");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string path = Index("arm_pose_errors", i);
      const YAML::Node n = list[i];
      r.ExpectMap(n, path);
      const YAML::Node view = r.Required(n, path, "view", "a view index");
      const int v = r.Int(view, Join(path, "view"));
      if (v < 0)
        r.Fail(view, Join(path, "view"), "is negative; expected a view index");
      const std::vector<double> d = r.Doubles(
          r.Required(n, path, "delta", "[dx, dy, dz, rx, ry, rz] in m and rad"),
          Join(path, "delta"), 6);
      Vector6d delta;
      for (int k = 0; k < 6; ++k) delta[k] = d[k];
      if (!cal.arm_pose_errors.emplace(static_cast<size_t>(v), delta).second)
        r.Fail(view, Join(path, "view"),
               "view " + std::to_string(v) +
                   " has two arm-pose errors; keep one per view");
    }
  }
  if (Reader::Has(root, "excluded_touches")) {
    const YAML::Node list = root["excluded_touches"];
    r.ExpectSequence(list, "excluded_touches");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string field = Index("excluded_touches", i);
      const std::string item = r.String(list[i], field);
      std::vector<TouchSelector> sel;
      try {
        sel = ParseTouchSelectors(item, r.file());
      } catch (const InputError&) {
        sel.clear();
      }
      if (sel.size() != 1) {
        r.Fail(list[i], field,
               "'" + item +
                   "' is not a touch; expected ARM:DOT_ID (e.g. PSM1:3) or "
                   "ARM:top, one per entry");
      }
      cal.excluded_touches.push_back(sel[0].ToString());
    }
  }
  if (Reader::Has(root, "views")) {
    const YAML::Node list = root["views"];
    r.ExpectSequence(list, "views");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string path = Index("views", i);
      const YAML::Node n = list[i];
      r.ExpectMap(n, path);
      ViewTruth v;
      const YAML::Node index =
          r.Required(n, path, "view", "the view's index in the session");
      v.view = r.Int(index, Join(path, "view"));
      if (v.view < 0) {
        r.Fail(index, Join(path, "view"),
               "is negative; expected the view's index in the session (0 "
               "for the first view)");
      }
      if (!cal.views.empty() && v.view <= cal.views.back().view) {
        r.Fail(index, Join(path, "view"),
               "is " + std::to_string(v.view) + " after view " +
                   std::to_string(cal.views.back().view) +
                   "; expected one entry per view, in increasing order");
      }
      const std::string pose_field = Join(path, "T_board_camera");
      v.T_board_camera = r.Pose(
          r.Required(n, path, "T_board_camera",
                     "the camera pose {xyz, quat_xyzw} in the board frame"),
          pose_field);
      if (v.T_board_camera.t.norm() > kMaxDistance) {
        r.Fail(n["T_board_camera"]["xyz"], Join(pose_field, "xyz"),
               ImplausibleTranslation(v.T_board_camera.t, "long"));
      }
      if (Reader::Has(n, "T_arm_tip"))
        v.T_arm_tip = r.Pose(n["T_arm_tip"], Join(path, "T_arm_tip"));
      cal.views.push_back(v);
    }
  }
  return cal;
}

}  // namespace

const char* SolveStatusName(SolveStatus status) {
  switch (status) {
    case SolveStatus::kNone:
      return "";
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kEvaluatedAtSeed:
      return "evaluated-at-seed";
    case SolveStatus::kSeedFallback:
      return "seed-fallback";
    case SolveStatus::kDirect:
      return "direct";
    case SolveStatus::kSimulated:
      return "simulated";
  }
  return "";
}

SolveStatus ParseSolveStatus(const std::string& text) {
  for (SolveStatus s : {SolveStatus::kConverged, SolveStatus::kEvaluatedAtSeed,
                        SolveStatus::kSeedFallback, SolveStatus::kDirect,
                        SolveStatus::kSimulated})
    if (text == SolveStatusName(s)) return s;
  if (text.empty()) return SolveStatus::kNone;
  // Free-text statuses of files written before the status was typed.
  if (text == "evaluated at the seed") return SolveStatus::kEvaluatedAtSeed;
  if (text.find("did not converge") != std::string::npos)
    return SolveStatus::kSeedFallback;
  if (text.rfind("simulated", 0) == 0) return SolveStatus::kSimulated;
  return SolveStatus::kDirect;
}

const TransformEstimate* Calibration::Find(const std::string& parent,
                                           const std::string& child) const {
  for (const TransformEstimate& e : transforms) {
    if (e.parent == parent && e.child == child) return &e;
  }
  return nullptr;
}

void Calibration::Set(const TransformEstimate& estimate) {
  for (TransformEstimate& e : transforms) {
    if (e.parent == estimate.parent && e.child == estimate.child) {
      e = estimate;
      return;
    }
  }
  transforms.push_back(estimate);
}

int PoseJointCovariance::IndexOf(const std::string& parent,
                                 const std::string& child) const {
  for (size_t k = 0; k < poses.size(); ++k)
    if (poses[k].first == parent && poses[k].second == child)
      return static_cast<int>(k);
  return -1;
}

std::optional<Eigen::MatrixXd> PoseJointCovariance::Of(
    const std::vector<std::pair<std::string, std::string>>& wanted) const {
  std::vector<int> index;
  for (const auto& [parent, child] : wanted) {
    index.push_back(IndexOf(parent, child));
    if (index.back() < 0) return std::nullopt;
  }
  const int m = static_cast<int>(index.size());
  Eigen::MatrixXd out(6 * m, 6 * m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      out.block<6, 6>(6 * i, 6 * j) =
          covariance.block<6, 6>(6 * index[i], 6 * index[j]);
  return out;
}

Calibration LoadCalibration(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file, "pass a calibration file (format: touchcal-calibration/1)");
  return CalibrationFromYaml(text, file.string());
}

Calibration CalibrationFromYaml(const std::string& yaml,
                                const std::string& file_for_errors) {
  Reader reader(file_for_errors);
  // The format lets results add keys: an unknown one is a warning.
  reader.WarnOnUnknownKeys(
      "a calibration may carry keys of other touchcal versions "
      "(docs/session-format.md)");
  try {
    return ParseCalibration(reader, yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(file_for_errors, "",
                     std::string("unexpected YAML structure: ") + e.what());
  }
}

std::string CalibrationToYaml(const Calibration& cal) {
  using yaml_io::FormatDouble;
  using yaml_io::FormatQuaternion;
  using yaml_io::FormatString;
  using yaml_io::FormatVector3;
  std::ostringstream out;
  out << "format: " << FormatString(cal.format) << "\n";
  out << "method: " << FormatString(cal.method) << "\n";
  out << "reference: " << FormatString(cal.reference) << "\n";
  if (cal.status != SolveStatus::kNone)
    out << "status: " << SolveStatusName(cal.status) << "\n";
  if (!cal.status_detail.empty())
    out << "status_detail: " << FormatString(cal.status_detail) << "\n";
  if (!cal.touchcal_version.empty())
    out << "touchcal_version: " << FormatString(cal.touchcal_version) << "\n";
  if (!cal.session_fingerprint.empty())
    out << "session_fingerprint: " << FormatString(cal.session_fingerprint)
        << "\n";
  if (cal.variance_factor != 0) {
    out << "variance_factor: " << FormatDouble(cal.variance_factor) << "\n";
  }
  auto write_list = [&](const char* key,
                        const std::vector<TransformEstimate>& list) {
    out << key << ":" << (list.empty() ? " []" : "") << "\n";
    for (const TransformEstimate& e : list) {
      out << "  - {parent: " << FormatString(e.parent)
          << ", child: " << FormatString(e.child)
          << ", xyz: " << FormatVector3(e.T_parent_child.t)
          << ",\n     quat_xyzw: " << FormatQuaternion(e.T_parent_child.q);
      if (e.covariance) {
        // Row-major, one matrix row per line.
        out << ",\n     covariance: [";
        for (int i = 0; i < 6; ++i) {
          if (i) out << ",\n                  ";
          for (int j = 0; j < 6; ++j) {
            out << (j ? ", " : "") << FormatDouble((*e.covariance)(i, j));
          }
        }
        out << "]";
      }
      out << "}\n";
    }
  };
  write_list("transforms", cal.transforms);
  if (!cal.relative_transforms.empty())
    write_list("relative_transforms", cal.relative_transforms);
  if (cal.solver_iterations != 0)
    out << "solver_iterations: " << cal.solver_iterations << "\n";
  if (cal.solver_seconds != 0)
    out << "solver_seconds: " << FormatDouble(cal.solver_seconds) << "\n";
  if (!cal.residuals.empty()) {
    out << "residuals:\n";
    for (const ResidualGroup& g : cal.residuals) {
      out << "  - {name: " << FormatString(g.name)
          << ", unit: " << FormatString(g.unit) << ", count: " << g.count
          << ", rms: " << FormatDouble(g.rms)
          << ", chi2: " << FormatDouble(g.chi2)
          << ", variance_factor: " << FormatDouble(g.variance_factor) << "}\n";
    }
  }
  if (!cal.outliers.empty()) {
    out << "outliers:\n";
    for (const OutlierReport& o : cal.outliers) {
      out << "  - {group: " << FormatString(o.group)
          << ", what: " << FormatString(o.what)
          << ", normalized_residual: " << FormatDouble(o.normalized_residual)
          << "}\n";
    }
  }
  if (!cal.warnings.empty()) {
    out << "warnings:\n";
    for (const std::string& w : cal.warnings) {
      out << "  - " << FormatString(w) << "\n";
    }
  }
  if (!cal.dot_corrections.empty()) {
    out << "dot_corrections:\n";
    for (const auto& [id, xyz] : cal.dot_corrections) {
      out << "  - {id: " << id << ", xyz: " << FormatVector3(xyz) << "}\n";
    }
  }
  if (cal.noise) {
    const NoiseModel& m = *cal.noise;
    out << "noise:\n"
        << "  estimated: " << (m.estimated ? "true" : "false") << "\n"
        << "  settled: " << (m.settled ? "true" : "false") << "\n"
        << "  rounds: " << m.rounds << "\n"
        << "  corner_sigma_px: " << FormatDouble(m.corner_sigma_px) << "\n"
        << "  arm_pose_sigma_t: " << FormatDouble(m.arm_pose_sigma_t) << "\n"
        << "  arm_pose_sigma_r: " << FormatDouble(m.arm_pose_sigma_r) << "\n"
        << "  depth_sigma_scale: " << FormatDouble(m.depth_sigma_scale) << "\n"
        << "  redundancy_pixel: " << FormatDouble(m.redundancy_pixel) << "\n"
        << "  redundancy_arm_pose_t: " << FormatDouble(m.redundancy_arm_pose_t)
        << "\n"
        << "  redundancy_arm_pose_r: " << FormatDouble(m.redundancy_arm_pose_r)
        << "\n"
        << "  model_corner_sigma_px: " << FormatDouble(m.model_corner_sigma_px)
        << "\n"
        << "  model_arm_pose_sigma_t: "
        << FormatDouble(m.model_arm_pose_sigma_t) << "\n"
        << "  model_arm_pose_sigma_r: "
        << FormatDouble(m.model_arm_pose_sigma_r) << "\n";
    if (m.target_pose_sigma_t > 0)
      out << "  target_pose_sigma_t: " << FormatDouble(m.target_pose_sigma_t)
          << "\n"
          << "  target_pose_sigma_r: " << FormatDouble(m.target_pose_sigma_r)
          << "\n"
          << "  redundancy_target_pose_t: "
          << FormatDouble(m.redundancy_target_pose_t) << "\n"
          << "  redundancy_target_pose_r: "
          << FormatDouble(m.redundancy_target_pose_r) << "\n"
          << "  model_target_pose_sigma_t: "
          << FormatDouble(m.model_target_pose_sigma_t) << "\n"
          << "  model_target_pose_sigma_r: "
          << FormatDouble(m.model_target_pose_sigma_r) << "\n";
  }
  if (cal.depth_scale)
    out << "depth_scale: {value: " << FormatDouble(cal.depth_scale->value)
        << ", sigma: " << FormatDouble(cal.depth_scale->sigma) << "}\n";
  if (!cal.camera_depth_scales.empty()) {
    out << "camera_depth_scales:\n";
    for (const auto& [name, d] : cal.camera_depth_scales)
      out << "  " << FormatString(name) << ": {value: " << FormatDouble(d.value)
          << ", sigma: " << FormatDouble(d.sigma) << "}\n";
  }
  if (!cal.arm_pose_errors.empty()) {
    out << "arm_pose_errors:\n";
    for (const auto& [view, d] : cal.arm_pose_errors) {
      out << "  - {view: " << view << ", delta: [";
      for (int k = 0; k < 6; ++k) out << (k ? ", " : "") << FormatDouble(d[k]);
      out << "]}\n";
    }
  }
  if (!cal.excluded_touches.empty()) {
    out << "excluded_touches: [";
    for (size_t i = 0; i < cal.excluded_touches.size(); ++i)
      out << (i ? ", " : "") << FormatString(cal.excluded_touches[i]);
    out << "]\n";
  }
  if (!cal.views.empty()) {
    auto pose = [](const Rigid3& T) {
      return "{xyz: " + FormatVector3(T.t) +
             ", quat_xyzw: " + FormatQuaternion(T.q) + "}";
    };
    out << "views:\n";
    for (const ViewTruth& v : cal.views) {
      out << "  - {view: " << v.view
          << ",\n     T_board_camera: " << pose(v.T_board_camera);
      if (v.T_arm_tip) out << ",\n     T_arm_tip: " << pose(*v.T_arm_tip);
      out << "}\n";
    }
  }
  return out.str();
}

namespace {

// Throws naming what when any value is not finite.
template <typename Matrix>
void ExpectFinite(const Matrix& values, const std::string& what) {
  if (!values.allFinite())
    throw CalibrationError(
        "the result's " + what +
        " is not a finite number (NaN or infinity): the data and the "
        "session's sigmas do not give a usable value; check the sigmas "
        "(touch_sigma, corner_sigma_px, depth.subpixel) and the data; "
        "nothing was written");
}

void ExpectFinite(double value, const std::string& what) {
  ExpectFinite(Eigen::Matrix<double, 1, 1>::Constant(value), what);
}

void CheckTransforms(const std::vector<TransformEstimate>& list,
                     const std::string& key) {
  for (const TransformEstimate& e : list) {
    const std::string what = key + " " + e.parent + " -> " + e.child;
    ExpectFinite(e.T_parent_child.t, what + " translation");
    ExpectFinite(e.T_parent_child.q.coeffs(), what + " rotation");
    if (!e.covariance) continue;
    ExpectFinite(*e.covariance, what + " covariance");
    if (e.covariance->diagonal().maxCoeff() > kMaxVariance)
      throw CalibrationError(
          "the result's " + what + " covariance has a variance of " +
          Num(e.covariance->diagonal().maxCoeff()) +
          " (a 1-sigma above 10 m "
          "or 10 rad): the data do not determine this transform; check the "
          "sigmas and record more touches or views; nothing was written");
  }
}

}  // namespace

void CheckResultFinite(const Calibration& cal) {
  CheckTransforms(cal.transforms, "transform");
  CheckTransforms(cal.relative_transforms, "relative transform");
  ExpectFinite(cal.variance_factor, "variance_factor");
  for (const ResidualGroup& g : cal.residuals) {
    if (g.count == 0) continue;  // no residuals: statistics undefined
    ExpectFinite(g.rms, g.name + " residual rms");
    ExpectFinite(g.chi2, g.name + " residual chi^2");
  }
  if (cal.depth_scale) {
    ExpectFinite(cal.depth_scale->value, "depth_scale value");
    ExpectFinite(cal.depth_scale->sigma, "depth_scale sigma");
  }
  for (const auto& [name, d] : cal.camera_depth_scales) {
    ExpectFinite(d.value, "camera_depth_scales." + name + " value");
    ExpectFinite(d.sigma, "camera_depth_scales." + name + " sigma");
  }
  for (const auto& [id, xyz] : cal.dot_corrections)
    ExpectFinite(xyz, "dot correction of dot " + std::to_string(id));
  for (const auto& [view, error] : cal.arm_pose_errors)
    ExpectFinite(error, "arm-pose error of view " + std::to_string(view));
}

void SaveCalibration(const Calibration& calibration, const fs::path& file,
                     bool overwrite) {
  WriteFileAtomic(file, CalibrationToYaml(calibration), overwrite);
}

}  // namespace touchcal
