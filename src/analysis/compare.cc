// The comparison engine of compare-calibrations (include/touchcal/compare.h)
// (the residuals come from the one model, include/touchcal/residuals.h; the
// output formats are in compare_format.cc).
#include "touchcal/compare.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "src/core/text_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"

namespace touchcal {

namespace {

constexpr double kMm = kMetresToMm;
constexpr double kDeg = kRadToDeg;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

bool IsCameraName(const std::string& name) { return name == "camera"; }

std::string Arrow(const std::string& parent, const std::string& child) {
  return parent + "<-" + child;
}

std::string Pair(const std::string& a, const std::string& b) {
  return a + "<->" + b;
}

}  // namespace

namespace {

Eigen::Vector3d DotCorrection(const Calibration& cal, const Board& board,
                              int dot_index) {
  if (dot_index < 0) return Eigen::Vector3d::Zero();
  auto it = cal.dot_corrections.find(board.dots[dot_index].id);
  return it == cal.dot_corrections.end() ? Eigen::Vector3d::Zero() : it->second;
}

}  // namespace

// ---- Predicted statistics
// ----------------------------------------------------

std::vector<Vector6d> CovarianceDraws(const Matrix6d& C, int n, uint32_t seed) {
  // The Cholesky factor depends continuously on C, so that two runs whose
  // covariances differ in the last bits draw the same sample (eigenvectors
  // of nearly equal eigenvalues would rotate freely and change it); a
  // covariance that is only semi-definite falls back to the eigenvectors.
  const Matrix6d sym = 0.5 * (C + C.transpose());
  Matrix6d L;
  Eigen::LLT<Matrix6d> llt(sym);
  if (llt.info() == Eigen::Success) {
    L = llt.matrixL();
  } else {
    Eigen::SelfAdjointEigenSolver<Matrix6d> eig(sym);
    L = eig.eigenvectors();
    for (int k = 0; k < 6; ++k)
      L.col(k) *= std::sqrt(std::max(0.0, eig.eigenvalues()[k]));
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vector6d> draws(std::max(0, n));
  for (auto& d : draws) {
    Vector6d z;
    for (int k = 0; k < 6; ++k) z[k] = normal(rng);
    d = L * z;
  }
  return draws;
}

double PredictedStatistic(const Rigid3& T_hat, const Matrix6d& C,
                          const std::function<double(const Rigid3&)>& stat,
                          int draws, uint32_t seed) {
  const auto deltas = CovarianceDraws(C, draws, seed);
  if (deltas.empty()) return kNaN;
  double sum = 0;
  for (const auto& d : deltas) {
    const double s = stat(Perturb(T_hat, d));
    sum += s * s;
  }
  return std::sqrt(sum / deltas.size());
}

std::optional<Matrix6d> CovarianceOf(const Calibration& cal,
                                     const std::string& parent,
                                     const std::string& child) {
  auto look = [&](const std::vector<TransformEstimate>& list)
      -> std::optional<Matrix6d> {
    for (const auto& t : list) {
      if (!t.covariance) continue;
      if (t.parent == parent && t.child == child) return *t.covariance;
      if (t.parent == child && t.child == parent)
        return InverseCovariance(t.T_parent_child, *t.covariance);
    }
    return std::nullopt;
  };
  if (auto c = look(cal.transforms)) return c;
  return look(cal.relative_transforms);
}

std::vector<std::string> BoardTools(const Calibration& cal) {
  std::vector<std::string> tools;
  for (const auto& t : cal.transforms)
    if (t.parent == "board") tools.push_back(t.child);
  return tools;
}

// ---- Methods
// -------------------------------------------------------------------

std::vector<std::string> KnownMethods() {
  std::vector<std::string> m;
  for (const auto& info : MethodTable())
    if (info.method != Method::kRefined) m.push_back(info.name);
  m.push_back(MethodName(Method::kRefined));
  return m;
}

std::vector<std::string> ApplicableMethods(const Observations& obs) {
  std::vector<std::string> m = AvailableSeedMethods(obs);
  m.push_back("refined");
  return m;
}

std::vector<std::string> DefaultCompareMethods(const Observations& obs) {
  const auto applicable = ApplicableMethods(obs);
  std::vector<std::string> m;
  // Pose-pair sessions: the hand-eye methods MoveIt and easy_handeye call.
  const std::vector<const char*> names =
      obs.board.target.IsExternal()
          ? std::vector<const char*>{"opencv-tsai", "opencv-park",
                                     "opencv-daniilidis", "refined"}
      : obs.camera && obs.camera->IsStereo()
          // A stereo endoscope: also the classic baselines of its images.
          ? std::vector<const char*>{"closed-form", "kabsch",
                                     "mono",        "stereo-triangulation",
                                     "opencv-park", "refined"}
          : std::vector<const char*>{"closed-form", "kabsch", "opencv-park",
                                     "refined"};
  for (const char* name : names)
    if (std::find(applicable.begin(), applicable.end(), name) !=
        applicable.end())
      m.push_back(name);
  return m;
}

std::vector<std::pair<std::string, std::string>> CompareSections() {
  return {
      {"transform-error", "Transform error against the ground truth"},
      {"transfer",
       "Point transfer between tools against the ground truth "
       "(workspace: within 50 mm of the board centre, 0-50 mm "
       "above)"},
      {"residual", "Residuals on the session (predicted: the noise model)"},
      {"cross-validation",
       "Leave-one-dot-out: each dot dropped from every arm, recalibrated, "
       "where the arm touched it predicted (3D distance)"},
      {"same-point",
       "Check 1: both arms sent to the same points 50 mm above "
       "the board, distance between them"},
      {"grasp",
       "Check 2: workspace points seen by the camera mapped into "
       "each arm, distance from the point"},
      {"circles",
       "Check 3: both arms trace the same circle in the board's "
       "x-z plane, distance between them"},
  };
}

const CompareRow* CompareResult::Find(const std::string& section,
                                      const std::string& source,
                                      const std::string& item,
                                      const std::string& quantity) const {
  for (const auto& r : rows)
    if (r.section == section && r.source == source && r.item == item &&
        r.quantity == quantity)
      return &r;
  return nullptr;
}

// ---- The comparison
// ------------------------------------------------------------

namespace {

struct Context {
  const Observations& obs;
  const CompareOptions& options;
  std::vector<Eigen::Vector3d> workspace;
  CompareResult* result;

  void Row(const std::string& section, const std::string& source,
           const std::string& item, const std::string& quantity,
           const std::string& unit, double value, double predicted,
           const std::string& note = "") {
    if (std::isnan(value) && std::isnan(predicted)) return;
    result->rows.push_back(
        {section, source, item, quantity, unit, value, predicted, note});
  }
  void Note(const std::string& text) {
    if (std::find(result->notes.begin(), result->notes.end(), text) ==
        result->notes.end())
      result->notes.push_back(text);
  }
};

// Arms first (sorted), the camera last: one order for every source.
std::vector<std::string> OrderedTools(const Calibration& cal) {
  std::vector<std::string> arms;
  bool camera = false;
  for (const auto& t : BoardTools(cal)) {
    if (IsCameraName(t))
      camera = true;
    else
      arms.push_back(t);
  }
  std::sort(arms.begin(), arms.end());
  if (camera) arms.push_back("camera");
  return arms;
}

double RmsDistance(const Rigid3& T_est, const Rigid3& T_true,
                   const std::vector<Eigen::Vector3d>& p) {
  double s = 0;
  for (const auto& x : p) s += (T_est * x - T_true * x).squaredNorm();
  return p.empty() ? 0 : std::sqrt(s / p.size());
}

double MaxDistance(const Rigid3& T_est, const Rigid3& T_true,
                   const std::vector<Eigen::Vector3d>& p) {
  double m = 0;
  for (const auto& x : p) m = std::max(m, (T_est * x - T_true * x).norm());
  return m;
}

double StdDistance(const Rigid3& T_est, const Rigid3& T_true,
                   const std::vector<Eigen::Vector3d>& p) {
  if (p.empty()) return 0;
  double s = 0, s2 = 0;
  for (const auto& x : p) {
    const double d = (T_est * x - T_true * x).norm();
    s += d;
    s2 += d * d;
  }
  const double mean = s / p.size();
  return std::sqrt(std::max(0.0, s2 / p.size() - mean * mean));
}

void TransformErrors(Context& ctx, const std::string& source,
                     const Calibration& cal, const Calibration& truth) {
  for (const auto& t : cal.transforms) {
    const auto* tt = truth.Find(t.parent, t.child);
    if (!tt) {
      ctx.Note("the ground truth has no " + Arrow(t.parent, t.child) +
               "; its error is not shown");
      continue;
    }
    const std::string item = Arrow(t.parent, t.child);
    double pt = kNaN, pr = kNaN;
    if (t.covariance) {
      pt = std::sqrt(t.covariance->topLeftCorner<3, 3>().trace()) * kMm;
      pr = std::sqrt(t.covariance->bottomRightCorner<3, 3>().trace()) * kDeg;
    }
    ctx.Row("transform-error", source, item, "translation", "mm",
            TranslationError(t.T_parent_child, tt->T_parent_child) * kMm, pt);
    ctx.Row("transform-error", source, item, "rotation", "deg",
            RotationError(t.T_parent_child, tt->T_parent_child) * kDeg, pr);
  }
}

void TransferErrors(Context& ctx, const std::string& source,
                    const Calibration& cal, const Calibration& truth) {
  const auto tools = OrderedTools(cal);
  const auto truth_tools = BoardTools(truth);
  for (size_t i = 0; i < tools.size(); ++i)
    for (size_t j = i + 1; j < tools.size(); ++j) {
      const std::string &a = tools[i], &b = tools[j];
      if (std::find(truth_tools.begin(), truth_tools.end(), a) ==
              truth_tools.end() ||
          std::find(truth_tools.begin(), truth_tools.end(), b) ==
              truth_tools.end())
        continue;
      const Rigid3 T_ab = RelativeTransform(cal, a, b);
      const Rigid3 T_ab_true = RelativeTransform(truth, a, b);
      const Rigid3 T_b_board_true = RelativeTransform(truth, b, "board");
      const Rigid3 T_b_board = RelativeTransform(cal, b, "board");
      const TransferError e =
          PointTransferError(T_ab, T_ab_true, T_b_board_true, ctx.workspace);
      double prms = kNaN, pmax = kNaN;
      if (const auto C = CovarianceOf(cal, a, b)) {
        prms = PredictedTransferRms(T_ab, *C, T_b_board, ctx.workspace) * kMm;
        std::vector<Eigen::Vector3d> pb;
        for (const auto& x : ctx.workspace) pb.push_back(T_b_board * x);
        pmax = PredictedStatistic(
                   T_ab, *C,
                   [&](const Rigid3& T) { return MaxDistance(T_ab, T, pb); },
                   ctx.options.draws) *
               kMm;
      }
      ctx.Row("transfer", source, Pair(a, b), "rms", "mm", e.rms * kMm, prms);
      ctx.Row("transfer", source, Pair(a, b), "max", "mm", e.max * kMm, pmax);
    }
}

void Residuals(Context& ctx, const std::string& source,
               const Calibration& cal) {
  const ResidualSet set = EvaluateResiduals(
      ctx.obs, cal, ResidualModel(ctx.obs, cal, ctx.options.pipeline.refine));
  // Touches per arm: RMS per component, as the refinement reports them;
  // expected sigma * sqrt((n - 6) / n) for n components and a 6-dof pose.
  for (const auto& arm : ctx.obs.arms) {
    double s2 = 0;
    int n = 0;
    for (const auto& t : set.touches)
      if (t.arm == arm.name) {
        s2 += t.error_in_arm.squaredNorm();
        n += 3;
      }
    if (n == 0) continue;
    const double expected =
        arm.touch_sigma * std::sqrt(std::max(0.0, (n - 6.0) / n)) * kMm;
    ctx.Row("residual", source, "touch " + arm.name, "rms", "mm",
            std::sqrt(s2 / n) * kMm, expected);
  }
  // With a camera or board on an arm, through each view's solved arm-pose
  // error (the calibration's, or fitted at its transforms).
  const bool carried = Rig::Of(ctx.obs).HasArmLink();
  const std::string carried_note =
      carried ? "with the per-view arm-pose errors" : "";
  for (const char* name : {"corner", "dot"}) {
    const ResidualGroup* g = set.Group(name);
    if (!g || g->count == 0 || !ctx.obs.camera) continue;
    const double n = g->count;
    ctx.Row("residual", source, name, "rms", "px", g->rms,
            ctx.obs.camera->corner_sigma_px *
                std::sqrt(std::max(0.0, (n - 6.0) / n)),
            carried_note);
  }
  if (const ResidualGroup* g = set.Group("depth")) {
    double s2 = 0;
    size_t n = 0;
    for (const auto& d : set.depth)
      for (double s : d.sigma) {
        s2 += s * s;
        ++n;
      }
    ctx.Row("residual", source, "depth", "rms", "mm", g->rms,
            n ? std::sqrt(s2 / n) * kMm : kNaN,
            "after the per-view offset/tilt fit" +
                (carried ? ", " + carried_note : std::string()));
  }
  for (const auto& g : set.groups) {
    if (g.name == "board" || g.name == "depth-nuisance") continue;
    ctx.Row("residual", source, g.name, "chi2/dof", "", g.variance_factor, 1.0);
  }
  ctx.Row("residual", source, "all", "chi2/dof", "", set.variance_factor, 1.0);
}

// Leave-one-dot-out: see CompareSections().
void CrossValidation(Context& ctx, const std::string& source,
                     const std::string& method) {
  const Observations& obs = ctx.obs;
  std::set<int> dots;
  for (const auto& arm : obs.arms)
    for (const auto& t : arm.touches)
      if (!t.is_top) dots.insert(t.dot_index);
  struct Acc {
    double s2 = 0, p2 = 0;
    int n = 0, np = 0;
    double worst = -1, worst_pred = kNaN;
    int worst_dot = -1;
  };
  std::map<std::string, Acc> acc;
  Observations o = obs;
  PipelineOptions po = ctx.options.pipeline;
  po.method = ParseMethod(method);
  for (int k : dots) {
    o.arms = obs.arms;
    for (auto& arm : o.arms)
      arm.touches.erase(std::remove_if(arm.touches.begin(), arm.touches.end(),
                                       [&](const TouchObservation& t) {
                                         return !t.is_top && t.dot_index == k;
                                       }),
                        arm.touches.end());
    Calibration cal;
    try {
      cal = CalibrateObservations(o, po);
    } catch (const CalibrationError& e) {
      ctx.Note(source + ": cross-validation without dot " +
               std::to_string(obs.board.dots[k].id) + " failed: " + e.what());
      continue;
    }
    const Eigen::Vector3d x =
        obs.board.dots[k].xyz + DotCorrection(cal, obs.board, k);
    for (const auto& arm : obs.arms) {
      const auto* est = cal.Find("board", arm.name);
      for (const auto& t : arm.touches) {
        if (t.is_top || t.dot_index != k) continue;
        if (!est) {
          ctx.Note(source + ": without dot " +
                   std::to_string(obs.board.dots[k].id) + ", " + arm.name +
                   " could not be calibrated (too few dots left)");
          continue;
        }
        const Rigid3 T_arm_board = est->T_parent_child.inverse();
        const double e = (T_arm_board * x - t.p_in_arm).norm();
        double pred = kNaN;
        if (est->covariance) {
          // Predicted: the estimate's spread at the point plus the touch's
          // own noise (3 axes).
          const Matrix6d C =
              InverseCovariance(est->T_parent_child, *est->covariance);
          const auto J = TransformPointJacobian(T_arm_board, x);
          pred = std::sqrt((J * C * J.transpose()).trace() +
                           3 * arm.touch_sigma * arm.touch_sigma);
        }
        Acc& a = acc[arm.name];
        a.s2 += e * e;
        ++a.n;
        if (!std::isnan(pred)) {
          a.p2 += pred * pred;
          ++a.np;
        }
        if (e > a.worst) {
          a.worst = e;
          a.worst_pred = pred;
          a.worst_dot = obs.board.dots[k].id;
        }
      }
    }
  }
  for (const auto& arm : obs.arms) {
    auto it = acc.find(arm.name);
    if (it == acc.end() || it->second.n == 0) continue;
    const Acc& a = it->second;
    ctx.Row("cross-validation", source, arm.name, "rms", "mm",
            std::sqrt(a.s2 / a.n) * kMm,
            a.np == a.n ? std::sqrt(a.p2 / a.np) * kMm : kNaN,
            std::to_string(a.n) + " dots");
    ctx.Row("cross-validation", source, arm.name, "worst", "mm", a.worst * kMm,
            a.worst_pred * kMm, "dot " + std::to_string(a.worst_dot));
  }
}

// The points of check 1: the workspace grid's horizontal layer at height h.
std::vector<Eigen::Vector3d> Layer(const CompareOptions& o, double h) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& x :
       WorkspacePoints(o.workspace_radius, 0.0, o.workspace_step))
    p.push_back(Eigen::Vector3d(x.x(), x.y(), h));
  return p;
}

std::vector<Eigen::Vector3d> Circle(double r, double h) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < 72; ++k) {
    const double a = 2 * M_PI * k / 72;
    p.push_back(Eigen::Vector3d(r * std::cos(a), 0, h + r * std::sin(a)));
  }
  return p;
}

// Two arms a, b commanded to the same board points x: b goes to
// p_b = T_b_board x, a to p_a = T_a_board x = T_ab p_b (estimates). Where
// they end up differs by |T_ab p_b - T_ab_true p_b| (rigid motion by the
// true T_board_a does not change a distance).
void PairChecks(Context& ctx, const std::string& source, const Calibration& cal,
                const Calibration* truth) {
  std::vector<std::string> arms;
  for (const auto& t : OrderedTools(cal))
    if (!IsCameraName(t)) arms.push_back(t);
  std::vector<std::string> circle_arms = ctx.options.circle_arms;
  if (circle_arms.empty()) {
    for (const auto& a : arms)
      if (a.rfind("PSM", 0) == 0) circle_arms.push_back(a);
    if (circle_arms.size() < 2) circle_arms = arms;
  }
  auto in_circle_set = [&](const std::string& a) {
    return std::find(circle_arms.begin(), circle_arms.end(), a) !=
           circle_arms.end();
  };
  const int draws = ctx.options.draws;
  for (size_t i = 0; i < arms.size(); ++i)
    for (size_t j = i + 1; j < arms.size(); ++j) {
      const std::string &a = arms[i], &b = arms[j];
      const Rigid3 T_ab = RelativeTransform(cal, a, b);
      const Rigid3 T_b_board = RelativeTransform(cal, b, "board");
      std::optional<Rigid3> T_ab_true;
      if (truth && truth->Find("board", a) && truth->Find("board", b))
        T_ab_true = RelativeTransform(*truth, a, b);
      const auto C = CovarianceOf(cal, a, b);
      auto in_b = [&](const std::vector<Eigen::Vector3d>& x) {
        std::vector<Eigen::Vector3d> p;
        for (const auto& v : x) p.push_back(T_b_board * v);
        return p;
      };
      using Stat = double (*)(const Rigid3&, const Rigid3&,
                              const std::vector<Eigen::Vector3d>&);
      auto row = [&](const std::string& section, const std::string& item,
                     const std::string& quantity,
                     const std::vector<Eigen::Vector3d>& pb, Stat stat) {
        const double value =
            T_ab_true ? stat(T_ab, *T_ab_true, pb) * kMm : kNaN;
        const double pred =
            C ? PredictedStatistic(
                    T_ab, *C,
                    [&](const Rigid3& T) { return stat(T_ab, T, pb); }, draws) *
                    kMm
              : kNaN;
        ctx.Row(section, source, item, quantity, "mm", value, pred);
      };
      const auto same = in_b(Layer(ctx.options, ctx.options.same_point_height));
      row("same-point", Pair(a, b), "rms", same, RmsDistance);
      row("same-point", Pair(a, b), "max", same, MaxDistance);
      if (!in_circle_set(a) || !in_circle_set(b)) continue;
      for (double r : ctx.options.circle_radii) {
        char item[96];
        std::snprintf(item, sizeof(item), "%s r=%.0fmm", Pair(a, b).c_str(),
                      r * kMm);
        const auto c = in_b(Circle(r, ctx.options.circle_centre_height));
        row("circles", item, "rms", c, RmsDistance);
        row("circles", item, "std", c, StdDistance);
        row("circles", item, "max", c, MaxDistance);
      }
    }
}

// Check 2. The camera sees workspace point x at p_c = T_camera_board_true x;
// arm a is sent to p_a = T_a_camera_est p_c and ends up
// T_board_a_true p_a; the error is |T_a_camera_est p_c - T_a_camera_true p_c|.
void GraspCheck(Context& ctx, const std::string& source, const Calibration& cal,
                const Calibration* truth) {
  const Observations& obs = ctx.obs;
  const Rig rig = Rig::Of(obs);
  if (rig.mount != Mount::kFixedCamera && rig.mount != Mount::kCameraOnArm)
    return;
  std::vector<std::string> arms;
  for (const auto& t : OrderedTools(cal))
    if (!IsCameraName(t)) arms.push_back(t);
  const int draws = ctx.options.draws;
  const auto& ws = ctx.workspace;

  if (rig.mount == Mount::kFixedCamera) {
    if (!cal.Find("board", "camera")) return;
    const bool truth_ok = truth && truth->Find("board", "camera");
    for (const auto& a : arms) {
      const Rigid3 T_ac = RelativeTransform(cal, a, "camera");
      const Rigid3 T_c_board = RelativeTransform(cal, "camera", "board");
      double rms = kNaN, mx = kNaN, prms = kNaN, pmax = kNaN;
      if (truth_ok && truth->Find("board", a)) {
        const TransferError e = PointTransferError(
            T_ac, RelativeTransform(*truth, a, "camera"),
            RelativeTransform(*truth, "camera", "board"), ws);
        rms = e.rms * kMm;
        mx = e.max * kMm;
      }
      if (const auto C = CovarianceOf(cal, a, "camera")) {
        prms = PredictedTransferRms(T_ac, *C, T_c_board, ws) * kMm;
        std::vector<Eigen::Vector3d> pc;
        for (const auto& x : ws) pc.push_back(T_c_board * x);
        pmax = PredictedStatistic(
                   T_ac, *C,
                   [&](const Rigid3& T) { return MaxDistance(T_ac, T, pc); },
                   draws) *
               kMm;
      }
      ctx.Row("grasp", source, a, "rms", "mm", rms, prms);
      ctx.Row("grasp", source, a, "max", "mm", mx, pmax);
    }
    return;
  }

  // Arm-mounted camera: per view, pooled. The covariance of the chain to
  // another arm needs cross-covariances the file does not hold; for the
  // carrier itself it is the hand-eye's alone.
  const std::string& mount = rig.carrier;
  const FramePair eye_frames = rig.CameraFrames();
  const auto* eye = cal.Find(eye_frames.parent, eye_frames.child);
  if (!eye) return;
  for (const auto& a : arms) {
    if (!cal.Find("board", a)) continue;
    double s2 = 0, mx = 0, p2 = 0;
    size_t n = 0;
    bool have_truth = truth != nullptr,
         have_pred = a == mount && eye->covariance;
    for (const auto& view : obs.views) {
      const auto pose = rig.CameraPose(cal, view);
      if (!pose || !view.marker_found) continue;
      std::optional<Rigid3> pose_true;
      if (truth && truth->Find("board", a))
        pose_true = rig.CameraPose(*truth, view);
      if (!pose_true) have_truth = false;
      const Rigid3 T_a_board = RelativeTransform(cal, a, "board");
      for (const auto& x : ws) {
        if (pose_true) {
          const Eigen::Vector3d p_c = pose_true->inverse() * x;
          const Eigen::Vector3d actual =
              truth->Find("board", a)->T_parent_child *
              (T_a_board * (*pose * p_c));
          const double d = (actual - x).norm();
          s2 += d * d;
          mx = std::max(mx, d);
        }
        ++n;
      }
      if (have_pred) {
        const Rigid3 T_camera_board = pose->inverse();
        const double r = PredictedTransferRms(
            eye->T_parent_child, *eye->covariance, T_camera_board, ws);
        p2 += r * r * ws.size();
      }
    }
    if (n == 0) continue;
    ctx.Row("grasp", source, a, "rms", "mm",
            have_truth ? std::sqrt(s2 / n) * kMm : kNaN,
            have_pred ? std::sqrt(p2 / n) * kMm : kNaN, "all views pooled");
    ctx.Row("grasp", source, a, "max", "mm", have_truth ? mx * kMm : kNaN, kNaN,
            "all views pooled");
    if (a != mount && eye->covariance)
      ctx.Note("grasp check with the camera on " + mount +
               ": no predicted sigma for the other arms (the file has no "
               "cross-covariance between " +
               mount + "'s base and its hand-eye)");
  }
}

}  // namespace

CompareResult CompareCalibrations(const Observations& obs,
                                  const CompareOptions& options) {
  CompareResult result;
  Context ctx{obs, options,
              WorkspacePoints(options.workspace_radius,
                              options.workspace_height, options.workspace_step),
              &result};
  const auto known = KnownMethods();
  const auto applicable = ApplicableMethods(obs);
  const std::vector<std::string> methods =
      options.methods.empty() && options.calibrations.empty()
          ? DefaultCompareMethods(obs)
          : options.methods;
  std::map<std::string, std::string> method_of;  // source -> rerunnable method
  for (const auto& m : methods) {
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError("(command line)", "methods",
                       "unknown method '" + m + "'; expected one of: " + list);
    }
    if (std::find(applicable.begin(), applicable.end(), m) ==
        applicable.end()) {
      const Method method = ParseMethod(m);
      const std::string needs =
          method == Method::kStereoTriangulation
              ? "stereo-triangulation needs a stereo camera with a right eye"
          : method == Method::kMono
              ? "mono needs a camera with colour images"
              : "the OpenCV hand-eye methods need a camera or a board on an "
                "arm";
      ctx.Note(m + ": skipped, it does not apply to this session (" + needs +
               ")");
      continue;
    }
    if (std::find(result.sources.begin(), result.sources.end(), m) !=
        result.sources.end())
      continue;
    PipelineOptions po = options.pipeline;
    po.method = ParseMethod(m);
    try {
      Calibration cal = CalibrateObservations(obs, po);
      result.sources.push_back(m);
      result.calibrations.push_back({m, std::move(cal)});
      method_of[m] = m;
    } catch (const CalibrationError& e) {
      ctx.Note(m + ": calibration failed: " + e.what());
    }
  }
  for (const auto& [label, cal] : options.calibrations) {
    std::string name = label;
    for (int k = 2; std::find(result.sources.begin(), result.sources.end(),
                              name) != result.sources.end();
         ++k)
      name = label + "#" + std::to_string(k);
    result.sources.push_back(name);
    result.calibrations.push_back({name, cal});
    if (std::find(applicable.begin(), applicable.end(), cal.method) !=
        applicable.end())
      method_of[name] = cal.method;
  }
  if (result.sources.empty())
    throw CalibrationError(
        "no method could calibrate this session" +
        (result.notes.empty() ? std::string() : ": " + result.notes.back()));

  const Calibration* truth = options.truth ? &*options.truth : nullptr;
  result.has_truth = truth != nullptr;
  for (const auto& [source, cal] : result.calibrations) {
    if (cal.reference != "board") {
      ctx.Note(source + ": reference frame is '" + cal.reference +
               "', not the board: only residuals are compared");
      Residuals(ctx, source, cal);
      continue;
    }
    if (truth) {
      TransformErrors(ctx, source, cal, *truth);
      TransferErrors(ctx, source, cal, *truth);
    }
    Residuals(ctx, source, cal);
    if (options.cross_validation) {
      auto it = method_of.find(source);
      if (it != method_of.end()) {
        if (it->first != it->second)
          ctx.Note(source + ": cross-validation reruns its method '" +
                   it->second + "' with default options");
        CrossValidation(ctx, source, it->second);
      } else {
        ctx.Note(source + ": no cross-validation (its method '" + cal.method +
                 "' cannot be rerun on this session)");
      }
    }
    PairChecks(ctx, source, cal, truth);
    GraspCheck(ctx, source, cal, truth);
    bool any_cov = false;
    for (const auto& t : cal.transforms) any_cov |= t.covariance.has_value();
    if (!any_cov && !truth)
      ctx.Note(source +
               ": no covariance and no ground truth, so the paper's "
               "checks have no numbers for it");
  }
  return result;
}

}  // namespace touchcal
