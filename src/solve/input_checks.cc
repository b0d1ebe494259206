#include "touchcal/input_checks.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cstdio>
#include <set>

#include "src/core/text_util.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/methods.h"
#include "touchcal/rig.h"

namespace touchcal {

namespace {

using text::Fixed;

// A number for a message: 3 significant digits.
std::string Num(double v) { return text::Sig(v, 3); }

// "views 0, 1, 2" / "view 3", shortened after a dozen.
std::string ViewList(const std::vector<size_t>& views) {
  std::string s = views.size() == 1 ? "view " : "views ";
  for (size_t i = 0; i < views.size(); ++i) {
    if (i == 12) return s + ", ... (" + std::to_string(views.size()) + ")";
    s += (i ? ", " : "") + std::to_string(views[i]);
  }
  return s;
}

std::string TargetName(const Board& board) {
  const Target& t = board.target;
  if (t.IsMarker()) {
    return "the marker " + board.marker.dictionary + " id " +
           std::to_string(board.marker.id) + " (board.marker)";
  }
  return "the " + t.type + " target " + std::to_string(t.nx) + "x" +
         std::to_string(t.ny) + " (board.target)";
}

// The carrier arm, "" when camera and board are fixed.
std::string CarrierArm(const Observations& obs) { return Rig::Of(obs).carrier; }

// Distinct dots an arm touched (the top point does not count).
std::set<int> DistinctDots(const ArmObservations& arm) {
  std::set<int> dots;
  for (const TouchObservation& t : arm.touches) {
    if (!t.is_top) dots.insert(t.dot_index);
  }
  return dots;
}

// RMS distance of points from their best-fit line (second and third
// singular values of the centred points).
double DistanceFromLine(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::MatrixXd centred(3, points.size());
  for (size_t i = 0; i < points.size(); ++i) centred.col(i) = points[i] - mean;
  const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::MatrixXd>(centred)
                                .singularValues()
                                .head<3>()
                                .eval();
  return std::sqrt((s(1) * s(1) + s(2) * s(2)) /
                   static_cast<double>(points.size()));
}

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }
bool AllFinite(const Rigid3& T) {
  return T.t.allFinite() && T.q.coeffs().allFinite();
}

void CheckFinite(const Observations& obs) {
  for (const ArmObservations& arm : obs.arms) {
    for (size_t k = 0; k < arm.touches.size(); ++k) {
      if (!AllFinite(arm.touches[k].p_in_arm)) {
        throw CalibrationError(arm.name + " touch " + std::to_string(k) +
                               ": the reading is not finite (NaN or "
                               "infinity); re-record or remove the touch");
      }
    }
  }
  for (const ViewObservations& v : obs.views) {
    const std::string label = "view " + std::to_string(v.view_index);
    if (v.T_arm_tip && !AllFinite(*v.T_arm_tip)) {
      throw CalibrationError(label +
                             ": the arm pose is not finite; re-record it");
    }
    // The points of whichever target the board has (corners_px belongs to
    // the single marker only).
    for (const TargetPoint& p : ImagePoints(obs.board, v)) {
      if (!p.px.allFinite()) {
        throw CalibrationError(label + ": a detected corner is not finite");
      }
    }
  }
}

// The touches of one arm: enough distinct dots, not on one line, readings
// in the same unit as the dots.
void CheckArm(const Board& board, const ArmObservations& arm,
              const InputCheckOptions& options) {
  if (arm.touches.empty()) return;
  const std::set<int> dots = DistinctDots(arm);
  for (const int d : dots) {
    if (d < 0 || d >= static_cast<int>(board.dots.size())) {
      throw CalibrationError(arm.name + ": a touch names dot index " +
                             std::to_string(d) + ", but the board has " +
                             std::to_string(board.dots.size()) + " dots");
    }
  }
  std::string ids;
  for (const int d : dots) {
    ids += (ids.empty() ? "" : ", ") + std::to_string(board.dots[d].id);
  }
  if (dots.size() < 3) {
    throw CalibrationError(arm.name + " touched " +
                           std::to_string(dots.size()) + " distinct dot(s) (" +
                           ids +
                           "); an arm's pose needs at least 3 dots that are "
                           "not on one line: touch more dots");
  }
  // Board positions of the touched points and the readings, top included
  // when its position is known.
  std::vector<Eigen::Vector3d> in_board, in_arm;
  for (const TouchObservation& t : arm.touches) {
    if (t.is_top) {
      if (!board.top || !board.top->xyz) continue;
      in_board.push_back(*board.top->xyz);
    } else {
      in_board.push_back(board.dots[t.dot_index].xyz);
    }
    in_arm.push_back(t.p_in_arm);
  }
  std::vector<Eigen::Vector3d> dot_points;
  for (const int d : dots) dot_points.push_back(board.dots[d].xyz);
  if (DistanceFromLine(dot_points) < options.collinear_tolerance_m) {
    throw CalibrationError(
        arm.name + " touched dots " + ids +
        ", which lie on one line: the rotation about that line is "
        "undetermined. Touch at least one dot off that line");
  }
  if (DistanceFromLine(in_arm) < options.collinear_tolerance_m) {
    throw CalibrationError(
        arm.name +
        ": the touch readings lie on one line (or at one point) "
        "although the dots " +
        ids + " do not; the tool-tip positions were not recorded correctly");
  }
  // Pairwise distances: a rigid transform keeps them, so readings and dots
  // must agree up to the touch noise. The median ratio ignores a mis-touch.
  std::vector<double> ratios;
  for (size_t i = 0; i < in_board.size(); ++i) {
    for (size_t j = i + 1; j < in_board.size(); ++j) {
      const double d_board = (in_board[i] - in_board[j]).norm();
      if (d_board < 0.01) continue;  // short pairs are dominated by noise
      ratios.push_back((in_arm[i] - in_arm[j]).norm() / d_board);
    }
  }
  if (!ratios.empty()) {
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2,
                     ratios.end());
    const double ratio = ratios[ratios.size() / 2];
    if (!(ratio < options.max_scale_ratio &&
          ratio > 1.0 / options.max_scale_ratio)) {
      throw CalibrationError(
          arm.name + ": its touch readings are " + Num(ratio) +
          " times as far apart as the dots they name (median over pairs of "
          "touches); a rigid transform keeps distances, so the readings and "
          "board.dots are in different units or the dot ids are wrong. Both "
          "must be in metres");
    }
  }
}

// Does the solve need the carrier's poses to determine a hand-eye
// transform? Yes for a board on an arm, for the OpenCV hand-eye methods and
// when the carrier touched no dots; no when the carrier's base is fixed by
// its touches (the closed-form chain then places the camera from any view).
bool NeedsHandEye(const Observations& obs, const std::string& method,
                  const std::string& carrier) {
  if (Rig::Of(obs).mount == Mount::kTargetOnArm) return true;
  if (const auto m = FindMethod(method); m && UsesViewsHandEye(*m)) return true;
  const ArmObservations* arm = obs.FindArm(carrier);
  return !arm || DistinctDots(*arm).size() < 3;
}

std::vector<std::string> CheckArmPoses(const Observations& obs,
                                       const std::string& method,
                                       const InputCheckOptions& options) {
  std::vector<std::string> warnings;
  const std::string carrier = CarrierArm(obs);
  if (carrier.empty()) return warnings;
  const bool board_on_arm = Rig::Of(obs).mount == Mount::kTargetOnArm;
  const std::string unknown = board_on_arm ? "T_" + carrier + "_tip_board"
                                           : "T_" + carrier + "_tip_camera";
  std::vector<size_t> used, missing;
  std::vector<Rigid3> poses;
  for (const ViewObservations& v : obs.views) {
    if (!v.marker_found) continue;
    if (!v.T_arm_tip) {
      missing.push_back(v.view_index);
      continue;
    }
    used.push_back(v.view_index);
    poses.push_back(*v.T_arm_tip);
  }
  if (!missing.empty()) {
    throw CalibrationError(ViewList(missing) + ": no " + carrier +
                           " tip pose (arm_pose), but " +
                           (board_on_arm ? "the board" : "the camera") +
                           " is carried by " + carrier + "; record T_" +
                           carrier + "_" + carrier + "_tip with every view");
  }
  const bool needed = NeedsHandEye(obs, method, carrier);
  const ArmPoseDiagnosis d = DiagnoseArmPoses(poses, options);
  const std::string why =
      board_on_arm ? "the board rides on " + carrier + ", so " + unknown +
                         " comes from the views alone"
      : FindMethod(method) && UsesViewsHandEye(*FindMethod(method))
          ? "the " + method + " hand-eye method uses the views alone"
          : carrier + " touched no dots, so " + unknown +
                " comes from a hand-eye calibration on the views alone";
  const std::string record =
      "record views with the " + carrier +
      " tip rotated about at least two different axes (e.g. tilt it by 10 "
      "degrees or more in two directions), the marker visible in each";
  std::string problem;
  if (d.distinct_poses < 3) {
    problem = "the arm_pose of " + ViewList(used) +
              " (the views with the marker found) gives " +
              std::to_string(d.distinct_poses) + " distinct " + carrier +
              " tip pose(s); a hand-eye calibration needs at least 3";
  } else if (d.off_axis_rotation < options.min_off_axis_rotation_rad) {
    const Eigen::Vector3d& a = d.main_axis;
    problem = "the arm_pose of " + ViewList(used) +
              ": between these views the " + carrier +
              " tip rotates only about one axis ([" + Fixed(a.x(), 2) + ", " +
              Fixed(a.y(), 2) + ", " + Fixed(a.z(), 2) + "] in the " + carrier +
              "_tip frame; " + Fixed(d.off_axis_rotation * kRadToDeg, 2) +
              " deg RMS about any other axis), which leaves " + unknown +
              " undetermined along that axis";
  }
  if (problem.empty()) return warnings;
  if (needed) throw CalibrationError(problem + ". " + why + "; " + record);
  warnings.push_back(problem + "; " + unknown + " rests on " + carrier +
                     "'s touches alone (no hand-eye cross-check)");
  return warnings;
}

}  // namespace

ArmPoseDiagnosis DiagnoseArmPoses(const std::vector<Rigid3>& T_arm_tip,
                                  const InputCheckOptions& options) {
  ArmPoseDiagnosis d;
  std::vector<Rigid3> distinct;
  for (const Rigid3& T : T_arm_tip) {
    bool same = false;
    for (const Rigid3& U : distinct) {
      if (RotationError(T, U) < options.same_pose_rotation_rad &&
          TranslationError(T, U) < options.same_pose_translation_m) {
        same = true;
        break;
      }
    }
    if (!same) distinct.push_back(T);
  }
  d.distinct_poses = static_cast<int>(distinct.size());
  if (distinct.size() < 2) return d;
  // Columns r_ij = Log(R_i^T R_j) over the distinct poses (capped so that
  // a long recording stays cheap: 60 poses = 1770 pairs).
  const size_t n = std::min<size_t>(distinct.size(), 60);
  Eigen::MatrixXd M(3, n * (n - 1) / 2);
  int col = 0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const Eigen::Vector3d r =
          LogSO3(distinct[i].rotation().transpose() * distinct[j].rotation());
      d.max_relative_rotation = std::max(d.max_relative_rotation, r.norm());
      M.col(col++) = r;
    }
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeThinU);
  d.main_axis = svd.matrixU().col(0);
  // Sign: largest component positive, for readable messages.
  Eigen::Index k = 0;
  d.main_axis.cwiseAbs().maxCoeff(&k);
  if (d.main_axis(k) < 0) d.main_axis = -d.main_axis;
  const Eigen::VectorXd s = svd.singularValues();
  d.off_axis_rotation =
      s.size() > 1 ? s(1) / std::sqrt(static_cast<double>(M.cols())) : 0;
  return d;
}

std::vector<std::string> CheckObservations(const Observations& obs,
                                           const std::string& method,
                                           const InputCheckOptions& options) {
  std::vector<std::string> warnings;
  CheckFinite(obs);
  bool any_touches = false;
  for (const ArmObservations& arm : obs.arms) {
    CheckArm(obs.board, arm, options);
    any_touches = any_touches || !arm.touches.empty();
  }
  if (!obs.camera) {
    if (!any_touches) {
      throw CalibrationError(
          "nothing to calibrate: no arm touched any dot and there is no "
          "camera; record touches or camera views");
    }
    return warnings;
  }
  if (obs.views.empty()) {
    throw CalibrationError(
        "the session has a camera but no views; record at least one view of "
        "the board");
  }
  if (obs.NumViewsWithMarker() == 0) {
    std::vector<size_t> all;
    for (const ViewObservations& v : obs.views) all.push_back(v.view_index);
    throw CalibrationError(
        TargetName(obs.board) + " was found in none of the " +
        std::to_string(obs.views.size()) + " views (" + ViewList(all) +
        "). Check that the dictionary and id in session.yaml match the "
        "printed marker, and record views in which the whole marker is "
        "visible, in focus and not covered by a tool");
  }
  for (std::string& w : CheckArmPoses(obs, method, options)) {
    warnings.push_back(std::move(w));
  }
  return warnings;
}

}  // namespace touchcal

namespace touchcal {

namespace {

// The transforms that make up T_board_camera, as "board<-camera" or
// "board<-ECM, ECM_tip<-camera".
std::string CameraChainNames(const Rig& rig) {
  std::string names;
  if (const auto first = rig.FirstFrames())
    names = first->parent + "<-" + first->child + ", ";
  const FramePair last = rig.CameraFrames();
  return names + last.parent + "<-" + last.child;
}

}  // namespace

std::string CameraBehindBoard(const Observations& obs,
                              const Calibration& calibration) {
  const Rig rig = Rig::Of(obs);
  if (!rig.HasCamera() || !obs.camera) return "";
  for (const ViewObservations& v : obs.views) {
    const bool seen =
        v.marker_found || !v.target_points.empty() || !v.dots_px.empty();
    if (!seen) continue;
    const std::optional<Rigid3> T_board_camera = rig.CameraPose(calibration, v);
    if (!T_board_camera) continue;
    const Rigid3 T_camera_board = T_board_camera->inverse();
    std::vector<Eigen::Vector3d> points;
    if (v.marker_found && obs.board.target.IsMarker()) {
      for (const auto& c : MarkerCornersInBoard(obs.board.marker.size))
        points.push_back(c);
    }
    for (const auto& tp : v.target_points) points.push_back(tp.p_board);
    for (const auto& [i, px] : v.dots_px) {
      if (i >= 0 && static_cast<size_t>(i) < obs.board.dots.size())
        points.push_back(obs.board.SeenPoint(obs.board.dots[i].xyz));
    }
    for (const Eigen::Vector3d& x : points) {
      const double z = (T_camera_board * x).z();
      if (std::isfinite(z) && z > 0) continue;
      return "puts the camera behind the board in view " +
             std::to_string(v.view_index) +
             ": a board point the camera detected there lies " +
             (std::isfinite(z) ? Fixed(z * 1e3, 1) + " mm"
                               : std::string("at a non-finite depth")) +
             " along the camera's optical axis (it must be in front, > 0), so "
             "the "
             "transforms " +
             CameraChainNames(rig) +
             " are geometrically impossible for this session; check the signs "
             "of xyz "
             "and the direction (parent<-child) of each";
    }
  }
  return "";
}

void CheckCalibrationGeometry(const Observations& obs,
                              const Calibration& calibration,
                              const std::string& file) {
  const std::string why = CameraBehindBoard(obs, calibration);
  if (!why.empty()) {
    throw InputError(
        file, "transforms (" + CameraChainNames(Rig::Of(obs)) + ")", why);
  }
}

}  // namespace touchcal
