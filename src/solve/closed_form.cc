// The seed paper's closed form (Algorithm 1), the Kabsch baseline, and the
// assembly of a Calibration for every seed method.
#include "touchcal/closed_form.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "touchcal/baselines.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/methods.h"
#include "touchcal/plane_fit.h"
#include "touchcal/rig.h"

namespace touchcal {
namespace {

// Points whose spread across their main line is below this fraction of the
// spread along it are called collinear: the rotation about that line is then
// determined by noise only.
constexpr double kCollinearRatio = 0.01;
// Board positions closer than this are the same dot.
constexpr double kSamePoint = 1e-6;
// Small sets go to the exhaustive RANSAC, larger ones to PCL.
constexpr size_t kSmallSet = 40;

size_t CountDistinct(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector3d> distinct;
  for (const auto& p : points) {
    bool seen = false;
    for (const auto& q : distinct) seen = seen || (p - q).norm() < kSamePoint;
    if (!seen) distinct.push_back(p);
  }
  return distinct.size();
}

// sqrt(lambda_2 / lambda_1) of the centred scatter: 0 for collinear points.
double SpreadRatio(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(points.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : points) S += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S);
  const Eigen::Vector3d ev = eig.eigenvalues();  // ascending
  if (!(ev(2) > 0)) return 0;
  return std::sqrt(std::max(ev(1), 0.0) / ev(2));
}

void CheckNonDegenerate(const std::string& tool,
                        const std::vector<Eigen::Vector3d>& in_tool,
                        const std::vector<Eigen::Vector3d>& in_board) {
  if (in_tool.size() != in_board.size()) {
    throw CalibrationError(tool + ": " + std::to_string(in_tool.size()) +
                           " points but " + std::to_string(in_board.size()) +
                           " board positions");
  }
  const size_t distinct = CountDistinct(in_board);
  if (distinct < 3) {
    throw CalibrationError(
        tool + ": only " + std::to_string(distinct) +
        " distinct dots touched; touch at least 3 dots that are not on one "
        "line");
  }
  if (SpreadRatio(in_board) < kCollinearRatio) {
    throw CalibrationError(tool +
                           ": the touched dots are collinear on the board; "
                           "touch at least 3 dots that are not on one line");
  }
  if (SpreadRatio(in_tool) < kCollinearRatio) {
    throw CalibrationError(tool +
                           ": the touched points are collinear in the tool "
                           "frame; check the recorded tip positions");
  }
}

// An orthonormal basis (u, v) of the plane with normal n, u x v = n.
void PlaneBasis(const Eigen::Vector3d& n, Eigen::Vector3d* u,
                Eigen::Vector3d* v) {
  const Eigen::Vector3d seed = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                     : Eigen::Vector3d::UnitY();
  *u = (seed - seed.dot(n) * n).normalized();
  *v = n.cross(*u);
}

Eigen::Vector3d Mean(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return c / static_cast<double>(points.size());
}

// ---- Tool points of arms and of the camera --------------------------------

ToolPoints ArmToolPoints(const Board& board, const ArmObservations& arm) {
  ToolPoints points;
  points.tool = arm.name;
  // Touch noise (per axis) plus the board's flatness, 3 sigma.
  points.inlier_threshold =
      3.0 * std::hypot(arm.touch_sigma, board.tolerance.flatness);
  std::vector<Eigen::Vector3d> tops;
  for (const auto& touch : arm.touches) {
    if (touch.is_top) {
      tops.push_back(touch.p_in_arm);
      continue;
    }
    if (touch.dot_index < 0 ||
        touch.dot_index >= static_cast<int>(board.dots.size())) {
      throw CalibrationError(arm.name + ": a touch names dot index " +
                             std::to_string(touch.dot_index) +
                             " that the board does not have");
    }
    points.points_in_tool.push_back(touch.p_in_arm);
    points.points_in_board.push_back(board.dots[touch.dot_index].xyz);
  }
  if (!tops.empty()) {
    points.top_in_tool = Mean(tops);
    if (board.top && board.top->xyz) points.top_in_board = *board.top->xyz;
  }
  return points;
}

// The camera's "touched points": every dot (and the top point when its
// position is known) generated in the camera frame from the aligned pose.
ToolPoints CameraToolPoints(const Board& board, const ViewObservations& view) {
  ToolPoints points;
  points.tool = "camera (view " + std::to_string(view.view_index) + ")";
  points.inlier_threshold = 1e-4;  // generated points are exactly planar
  for (const auto& dot : board.dots) {
    points.points_in_tool.push_back(view.T_camera_board_aligned * dot.xyz);
    points.points_in_board.push_back(dot.xyz);
  }
  if (board.top && board.top->xyz) {
    points.top_in_tool = view.T_camera_board_aligned * *board.top->xyz;
    points.top_in_board = *board.top->xyz;
  }
  return points;
}

Rigid3 KabschOnToolPoints(const ToolPoints& points) {
  std::vector<Eigen::Vector3d> a = points.points_in_tool;
  std::vector<Eigen::Vector3d> b = points.points_in_board;
  CheckNonDegenerate(points.tool, a, b);
  if (points.top_in_tool && points.top_in_board) {
    a.push_back(*points.top_in_tool);
    b.push_back(*points.top_in_board);
  }
  return KabschRegistration(a, b);
}

Rigid3 SolveTool(const ToolPoints& points, bool kabsch) {
  return kabsch ? KabschOnToolPoints(points) : ToolFrameClosedForm(points);
}

// Eye-to-hand: a fixed camera looks at a board carried by the tip of arm m.
// Per view T_board_camera(i) = T_board_tip * T_tip_m(i) * T_m_camera with
// T_tip_m(i) = T_m_tip(i)^-1, the same form as a camera on an arm
// (T_board_arm * T_arm_tip(i) * T_tip_camera) with the recorded poses
// inverted, so the hand-eye solvers apply as they are. hand_eye: the
// method's OpenCV solver, or empty (the closed form has none: Park).
void SolveTargetOnArm(const Observations& obs, const Rig& rig,
                      const std::string& hand_eye,
                      const std::vector<size_t>& views,
                      const std::vector<Rigid3>& T_board_camera,
                      Calibration* cal) {
  const std::string& arm = rig.carrier;
  std::vector<Rigid3> T_tip_arm, T_camera_board;
  for (size_t k = 0; k < views.size(); ++k) {
    T_tip_arm.push_back(obs.views[views[k]].T_arm_tip->inverse());
    T_camera_board.push_back(T_board_camera[k].inverse());
  }
  const std::string he = hand_eye.empty() ? "park" : hand_eye;
  const HandEyeResult r = SolveHandEye(T_tip_arm, T_camera_board, he);
  const Rigid3 T_arm_camera = r.T_tip_camera;
  const Rigid3 T_board_tip = r.T_board_arm;  // First of the rig's chain
  cal->reference = rig.Reference();
  const FramePair last = rig.CameraFrames();
  const FramePair first = *rig.FirstFrames();
  cal->Set({last.parent, last.child, T_arm_camera, std::nullopt});
  cal->Set({first.parent, first.child, T_board_tip.inverse(), std::nullopt});
  if (!hand_eye.empty()) {
    cal->status_detail = "T_" + arm + "_camera and T_" + arm +
                         "_tip_board by OpenCV (" + he + ")";
  } else {
    cal->warnings.push_back("the board rides on " + arm + ": T_" + arm +
                            "_camera and T_" + arm +
                            "_tip_board seeded by OpenCV's Park hand-eye");
  }
}

// Camera on an arm: T_board_mount * T_mount_tip(i) * X = T_board_camera(i).
void SolveCameraOnArm(const Observations& obs, const Rig& rig,
                      const std::string& hand_eye,
                      const std::vector<size_t>& views,
                      const std::vector<Rigid3>& T_board_camera,
                      Calibration* cal) {
  const std::string& mount = rig.carrier;
  std::vector<Rigid3> T_arm_tip, T_camera_board;
  for (size_t k = 0; k < views.size(); ++k) {
    T_arm_tip.push_back(*obs.views[views[k]].T_arm_tip);
    T_camera_board.push_back(T_board_camera[k].inverse());
  }
  const TransformEstimate* board_arm = cal->Find("board", mount);
  Rigid3 X;
  if (!hand_eye.empty() || !board_arm) {
    const std::string he = hand_eye.empty() ? "park" : hand_eye;
    const HandEyeResult r = SolveHandEye(T_arm_tip, T_camera_board, he);
    X = r.T_tip_camera;
    cal->Set({"board", mount, r.T_board_arm, std::nullopt});
    if (!hand_eye.empty()) {
      cal->status_detail = "T_" + mount + "_tip_camera and T_board_" + mount +
                           " by OpenCV (" + he +
                           "), the other arms by the closed form";
    } else {
      cal->warnings.push_back(
          mount + " touched no dots: T_" + mount + "_tip_camera and T_board_" +
          mount +
          " from OpenCV's Park hand-eye instead of the closed-form chain");
    }
  } else {
    // X(i) = (T_board_mount T_mount_tip(i))^-1 T_board_camera(i), averaged.
    const Rigid3 T_board_mount = board_arm->T_parent_child;
    std::vector<Rigid3> Xs;
    for (size_t k = 0; k < views.size(); ++k)
      Xs.push_back((T_board_mount * T_arm_tip[k]).inverse() *
                   T_board_camera[k]);
    X = AverageTransforms(Xs);
  }
  const FramePair last = rig.CameraFrames();
  cal->Set({last.parent, last.child, X, std::nullopt});
}

}  // namespace

// ---- Algorithm 1 ------------------------------------------------------------
//
// Tool points p_i (tool frame) with board positions b_i.
//  1. RANSAC plane over p_i -> inliers I, normal n (tool frame).
//  2. Orientation: n towards the top point when there is one (the top point
//     is on the board's +z side); otherwise from the dots' order: with the
//     in-plane coordinates a_i = [u v]^T (p_i - c) (u x v = n) and the board
//     ones b_i, the 2x2 cross-covariance sum b_i a_i^T must have a positive
//     determinant (same handedness, i.e. the same ccw order seen from +z);
//     if not, n is flipped.
//  3. Origin: c = centroid of p_i over I, mapped to c_b = centroid of b_i
//     over I.
//  4. In-plane rotation R2 from the least-squares 2D fit a_i -> b_i (board
//     plane basis u_b, v_b, n_b; n_b = +z for a flat board).
//  5. R_board_tool = [u_b v_b n_b] diag(R2, 1) [u v n]^T,
//     t = c_b + [u_b v_b] t2 - R c.
Rigid3 ToolFrameClosedForm(const ToolPoints& points) {
  const std::string& tool = points.tool.empty() ? "tool" : points.tool;
  CheckNonDegenerate(tool, points.points_in_tool, points.points_in_board);
  const double threshold = points.inlier_threshold;

  PlaneFit fit;
  try {
    fit = points.points_in_tool.size() <= kSmallSet
              ? FitPlaneRansacSmall(points.points_in_tool, threshold)
              : FitPlaneRansac(points.points_in_tool,
                               {threshold, 1000, 0.999, 3});
  } catch (const CalibrationError& e) {
    throw CalibrationError(tool + ": " + e.what());
  }
  std::vector<Eigen::Vector3d> p, b;
  for (size_t i : fit.inliers) {
    p.push_back(points.points_in_tool[i]);
    b.push_back(points.points_in_board[i]);
  }
  if (CountDistinct(b) < 3 || SpreadRatio(b) < kCollinearRatio ||
      SpreadRatio(p) < kCollinearRatio) {
    throw CalibrationError(tool +
                           ": fewer than 3 non-collinear touched points lie "
                           "on a common plane (inlier threshold " +
                           std::to_string(threshold * 1e3) + " mm)");
  }
  const Eigen::Vector3d c = Mean(p);
  const Eigen::Vector3d c_b = Mean(b);

  // Board plane of the inlier dots (+z side up).
  Eigen::Vector3d n_b = Eigen::Vector3d::UnitZ();
  if (SpreadRatio(b) > 0) {
    Plane board_plane = FitPlaneLeastSquares(b);
    n_b =
        board_plane.normal.z() >= 0 ? board_plane.normal : -board_plane.normal;
  }
  Eigen::Vector3d u_b, v_b;
  PlaneBasis(n_b, &u_b, &v_b);

  Eigen::Vector3d n = fit.plane.normal, u, v;
  auto in_plane = [&](const Eigen::Vector3d& q, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
    return Eigen::Vector2d((q - o).dot(e1), (q - o).dot(e2));
  };
  auto handedness = [&]() {
    PlaneBasis(n, &u, &v);
    Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
    for (size_t i = 0; i < p.size(); ++i)
      H += in_plane(b[i], c_b, u_b, v_b) * in_plane(p[i], c, u, v).transpose();
    return H.determinant();
  };
  const double det = handedness();
  if (points.top_in_tool) {
    const double height = n.dot(*points.top_in_tool - c);
    if (std::abs(height) <= threshold) {
      throw CalibrationError(
          tool + ": the top point is on the plane of the dots (" +
          std::to_string(height * 1e3) +
          " mm from it); it must be touched above the board");
    }
    if (height < 0) n = -n;
    if ((height < 0) != (det < 0)) {
      throw CalibrationError(
          tool +
          ": the top point and the order of the touched dots disagree "
          "on which side of the board is up; check the dot ids and the top "
          "touch");
    }
  } else if (det < 0) {
    n = -n;
  }
  PlaneBasis(n, &u, &v);

  std::vector<Eigen::Vector2d> a2, b2;
  for (size_t i = 0; i < p.size(); ++i) {
    a2.push_back(in_plane(p[i], c, u, v));
    b2.push_back(in_plane(b[i], c_b, u_b, v_b));
  }
  Eigen::Matrix2d R2;
  Eigen::Vector2d t2;
  Fit2DRigid(a2, b2, &R2, &t2);

  Eigen::Matrix3d A, B, D = Eigen::Matrix3d::Identity();
  A << u, v, n;
  B << u_b, v_b, n_b;
  D.topLeftCorner<2, 2>() = R2;
  const Eigen::Matrix3d R = B * D * A.transpose();
  const Eigen::Vector3d t = c_b + u_b * t2.x() + v_b * t2.y() - R * c;
  return Rigid3(R, t);
}

// Umeyama without scale: with centred a_i, b_i and H = sum a_i b_i^T = U S
// V^T, R = V diag(1, 1, det(V U^T)) U^T, t = mean(b) - R mean(a).
Rigid3 KabschRegistration(const std::vector<Eigen::Vector3d>& points_in_tool,
                          const std::vector<Eigen::Vector3d>& points_in_board) {
  if (points_in_tool.size() != points_in_board.size() ||
      points_in_tool.size() < 3) {
    throw CalibrationError("Kabsch: need at least 3 corresponding points");
  }
  if (SpreadRatio(points_in_tool) < kCollinearRatio ||
      SpreadRatio(points_in_board) < kCollinearRatio) {
    throw CalibrationError("Kabsch: the points are collinear");
  }
  const Eigen::Vector3d ca = Mean(points_in_tool), cb = Mean(points_in_board);
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < points_in_tool.size(); ++i)
    H += (points_in_tool[i] - ca) * (points_in_board[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) =
      (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  return Rigid3(R, Eigen::Vector3d(cb - R * ca));
}

// 2D Procrustes: with centred a_i, b_i the angle maximising
// sum b_i . R(theta) a_i is theta = atan2(sum a x b, sum a . b).
void Fit2DRigid(const std::vector<Eigen::Vector2d>& a,
                const std::vector<Eigen::Vector2d>& b, Eigen::Matrix2d* R,
                Eigen::Vector2d* t) {
  if (a.size() != b.size() || a.empty()) {
    throw CalibrationError("2D fit: need matching, non-empty point lists");
  }
  Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cb = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < a.size(); ++i) ca += a[i], cb += b[i];
  ca /= static_cast<double>(a.size());
  cb /= static_cast<double>(b.size());
  double s_cross = 0, s_dot = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector2d da = a[i] - ca, db = b[i] - cb;
    s_cross += da.x() * db.y() - da.y() * db.x();
    s_dot += da.dot(db);
  }
  if (s_cross == 0 && s_dot == 0) {
    throw CalibrationError("2D fit: the points coincide; no rotation defined");
  }
  const double theta = std::atan2(s_cross, s_dot);
  *R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  *t = cb - *R * ca;
}

MethodContext MethodContextOf(const Observations& obs) {
  MethodContext context;
  context.arm_link = Rig::Of(obs).HasArmLink();
  context.color_camera = obs.camera && obs.camera->has_color;
  context.stereo = context.color_camera && obs.camera->IsStereo();
  return context;
}

std::vector<std::string> AvailableSeedMethods(const Observations& obs) {
  std::vector<std::string> methods;
  const MethodContext context = MethodContextOf(obs);
  for (const auto& m : MethodTable())
    if (m.method != Method::kRefined && MethodApplies(m.method, context))
      methods.push_back(m.name);
  return methods;
}

Calibration SolveSeedMethod(const Observations& obs,
                            const std::string& method) {
  // A known method explains itself when it does not apply.
  if (const auto m = FindMethod(method)) return SolveSeedMethod(obs, *m);
  std::string list;
  for (const auto& m : AvailableSeedMethods(obs))
    list += (list.empty() ? "" : ", ") + m;
  throw InputError("", "method",
                   "unknown method '" + method + "'; expected one of: " + list);
}

namespace {

Calibration SolveFirstCamera(const Observations& obs, Method method);

}  // namespace

Calibration SolveSeedMethod(const Observations& obs, Method method) {
  Calibration cal = SolveFirstCamera(obs, method);
  // A further camera: its own chain against the same board and arms (a
  // hand-eye method only where the camera rides on an arm).
  for (size_t k = 0; k < obs.more_cameras.size(); ++k) {
    const Observations slice = obs.CameraSlice(k);
    const Rig rig = Rig::Of(slice);
    const bool applies = MethodApplies(method, MethodContextOf(slice));
    Calibration one;
    try {
      one = SolveFirstCamera(slice, applies ? method : Method::kClosedForm);
    } catch (const CalibrationError& e) {
      cal.warnings.push_back("camera " + slice.camera_frame +
                             ": not calibrated (" + e.what() + ")");
      continue;
    }
    if (!applies)
      cal.warnings.push_back("camera " + slice.camera_frame +
                             ": solved by the closed form (" +
                             MethodName(method) + " does not apply to it)");
    for (const std::string& w : one.warnings)
      cal.warnings.push_back("camera " + slice.camera_frame + ": " + w);
    for (const FramePair& f : {rig.CameraFrames(), rig.RightEyeFrames()})
      if (const TransformEstimate* t = one.Find(f.parent, f.child)) cal.Set(*t);
  }
  return cal;
}

namespace {

Calibration SolveFirstCamera(const Observations& obs, Method method) {
  const Rig rig = Rig::Of(obs);
  if (method == Method::kRefined ||
      !MethodApplies(method, MethodContextOf(obs))) {
    std::string why = "is not a seed method for a " +
                      std::string(MountName(rig.mount)) + " session";
    if (method == Method::kMono)
      why = "needs a camera with colour images, and this session has none";
    if (method == Method::kStereoTriangulation)
      why =
          "needs a stereo camera (a right eye: camera right: in "
          "session.yaml), and this session's camera has one eye";
    throw InputError("", "method",
                     "method '" + MethodName(method) + "' " + why);
  }
  const Board& board = obs.board;
  if (method == Method::kMono) {
    SeedChain chain;
    chain.hand_eye = kMonoHandEye;
    return SolveSeedChain(
        obs, method, chain,
        [](const ViewObservations& view,
           std::vector<std::string>*) -> std::optional<Rigid3> {
          return view.T_camera_board_pnp.inverse();
        });
  }
  if (method == Method::kStereoTriangulation) {
    const Camera& camera = *obs.camera;
    return SolveSeedChain(
        obs, method, SeedChain{},
        [&](const ViewObservations& view, std::vector<std::string>* why) {
          return StereoTriangulatedPose(board, camera, view, why);
        });
  }
  SeedChain chain;
  chain.kabsch = method == Method::kKabsch;
  if (IsHandEye(method)) chain.hand_eye = InfoOf(method).hand_eye;
  const bool kabsch = chain.kabsch;
  return SolveSeedChain(
      obs, method, chain,
      [&](const ViewObservations& view,
          std::vector<std::string>*) -> std::optional<Rigid3> {
        // Without dots the camera's generated points would be the target's
        // own: the per-view closed form is then exactly the inverse PnP
        // pose.
        if (board.dots.size() < 3) return view.T_camera_board_aligned.inverse();
        return SolveTool(CameraToolPoints(board, view), kabsch);
      });
}

}  // namespace

Calibration SolveSeedChain(const Observations& obs, Method method,
                           const SeedChain& chain, const ViewPose& view_pose) {
  const Rig rig = Rig::Of(obs);
  // The arm that carries the camera (its base may come from the hand-eye).
  const std::string mount = rig.mount == Mount::kCameraOnArm ? rig.carrier : "";

  Calibration cal;
  cal.method = MethodName(method);
  cal.status = SolveStatus::kDirect;

  // Arms.
  for (const auto& arm : obs.arms) {
    if (arm.touches.empty()) {
      if (arm.name != rig.carrier)
        cal.warnings.push_back(arm.name + ": no touches; not calibrated");
      continue;
    }
    // The hand-eye's own.
    if (!chain.hand_eye.empty() && arm.name == mount) continue;
    const Rigid3 T_board_arm =
        SolveTool(ArmToolPoints(obs.board, arm), chain.kabsch);
    cal.Set({"board", arm.name, T_board_arm, std::nullopt});
  }

  if (!rig.HasCamera()) return cal;

  // Camera: one T_board_camera per usable view.
  std::vector<size_t> views;
  std::vector<Rigid3> T_board_camera;
  std::vector<std::string> refused;  // views view_pose skipped
  for (const auto& view : obs.views) {
    const std::string name = "view " + std::to_string(view.view_index);
    if (!view.marker_found) {
      cal.warnings.push_back(name + ": marker not found; view skipped");
      continue;
    }
    if (rig.HasArmLink() && !view.T_arm_tip) {
      cal.warnings.push_back(name + ": no arm pose; view skipped");
      continue;
    }
    std::vector<std::string> why;
    const std::optional<Rigid3> pose = view_pose(view, &why);
    if (!pose) {
      std::string reason;
      for (const auto& w : why) reason += (reason.empty() ? "" : "; ") + w;
      refused.push_back(name + ": " + reason);
      cal.warnings.push_back(refused.back() + "; view skipped");
      continue;
    }
    views.push_back(&view - obs.views.data());
    T_board_camera.push_back(*pose);
  }
  if (views.empty() && !refused.empty()) {
    std::string list;
    for (const auto& r : refused) list += (list.empty() ? "" : "; ") + r;
    throw CalibrationError(MethodName(method) + ": no usable view of " +
                           std::to_string(obs.views.size()) + " (" + list +
                           ")");
  }
  if (views.empty()) {
    const std::string what = obs.board.target.IsMarker()
                                 ? "the marker (" +
                                       obs.board.marker.dictionary + " id " +
                                       std::to_string(obs.board.marker.id) + ")"
                                 : "the " + obs.board.target.type;
    throw CalibrationError(what + " was found in no usable view of " +
                           std::to_string(obs.views.size()) +
                           "; check the target description and the images");
  }
  switch (rig.mount) {
    case Mount::kTargetOnArm:
      SolveTargetOnArm(obs, rig, chain.hand_eye, views, T_board_camera, &cal);
      break;
    case Mount::kCameraOnArm:
      SolveCameraOnArm(obs, rig, chain.hand_eye, views, T_board_camera, &cal);
      break;
    default:
      cal.Set({"board", rig.CameraFrames().child,
               AverageTransforms(T_board_camera), std::nullopt});
      break;
  }
  return cal;
}

}  // namespace touchcal
