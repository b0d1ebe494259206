// The accuracy study engine (include/touchcal/study.h).
#include "touchcal/study.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "src/core/text_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/methods.h"
#include "touchcal/metrics.h"
#include "touchcal/rig.h"

namespace touchcal {
namespace {

using text::Fixed;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMm = kMetresToMm;
constexpr double kDeg = kRadToDeg;

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// What a metric measures, resolved once per study.
struct MetricPlan {
  enum Kind { kArmPair, kCameraArm, kHandEyeTranslation, kHandEyeRotation };
  Kind kind = kArmPair;
  std::string a, b;  // arm names (kArmPair: a<->b; kCameraArm: camera<->a)
  StudyMetric metric;
};

struct Plan {
  std::string mount;  // arm carrying the camera, "" for a fixed camera
  std::vector<MetricPlan> metrics;
  std::vector<std::string> methods;  // "refined" last
  std::vector<std::string> skipped;
};

// The parent frame of an arm-carried camera's hand-eye (rig.h).
std::string HandEyeParent(const std::string& carrier) {
  Rig rig;
  rig.mount = Mount::kCameraOnArm;
  rig.carrier = carrier;
  return rig.CameraFrames().parent;
}

std::string MountOf(const Scenario& s) {
  // The arm that carries the camera (rig.h), "" otherwise.
  const Rig rig = Rig::Of(
      s.board, s.has_camera ? std::optional<Camera>(s.camera) : std::nullopt);
  return rig.mount == Mount::kCameraOnArm ? rig.carrier : "";
}

std::vector<MetricPlan> PlanMetrics(const Scenario& s) {
  const std::string mount = MountOf(s);
  std::vector<std::string> arms;
  for (const SimArm& arm : s.arms)
    if (arm.name != mount && arms.size() < 2) arms.push_back(arm.name);
  std::vector<MetricPlan> plans;
  if (arms.size() == 2) {
    MetricPlan p;
    p.kind = MetricPlan::kArmPair;
    p.a = arms[0];
    p.b = arms[1];
    p.metric = {arms[0] + "<->" + arms[1] + " transfer", "mm", true};
    plans.push_back(p);
  }
  if (s.has_camera) {
    for (const std::string& arm : arms) {
      MetricPlan p;
      p.kind = MetricPlan::kCameraArm;
      p.a = arm;
      // Arm-mounted: the camera pose of a view chains T_board_<mount>, the
      // tip pose and the hand-eye; its bound propagates the refinement's
      // joint covariance of those blocks and the arm's base (MetricCrlb).
      p.metric = {"camera<->" + arm + " transfer", "mm", true};
      plans.push_back(p);
    }
    if (!mount.empty()) {
      MetricPlan t;
      t.kind = MetricPlan::kHandEyeTranslation;
      t.metric = {"hand-eye translation", "mm", true};
      plans.push_back(t);
      MetricPlan r;
      r.kind = MetricPlan::kHandEyeRotation;
      r.metric = {"hand-eye rotation", "deg", true};
      plans.push_back(r);
    }
  }
  return plans;
}

// The methods of the table (methods.h), "refined" last; when
// applicable_only, those MethodApplies to the scenario (the hand-eye ones
// only with an arm-carried camera, stereo-triangulation with a right eye).
std::vector<std::string> MethodsOf(const Scenario& s, bool applicable_only) {
  MethodContext context;
  context.arm_link = !MountOf(s).empty();
  context.color_camera = s.has_camera && s.camera.has_color;
  context.stereo = context.color_camera && s.camera.right.has_value();
  std::vector<std::string> methods;
  for (const auto& m : MethodTable())
    if (m.method != Method::kRefined &&
        (!applicable_only || MethodApplies(m.method, context)))
      methods.push_back(m.name);
  methods.push_back(MethodName(Method::kRefined));
  return methods;
}

std::vector<std::string> ApplicableMethods(const Scenario& s) {
  return MethodsOf(s, true);
}

Plan MakePlan(const Scenario& s, const std::vector<std::string>& requested) {
  Plan plan;
  plan.mount = MountOf(s);
  plan.metrics = PlanMetrics(s);
  const std::vector<std::string> applicable = ApplicableMethods(s);
  if (requested.empty()) {
    plan.methods = applicable;
    return plan;
  }
  const std::vector<std::string> all = MethodsOf(s, false);
  std::set<std::string> wanted;
  for (const std::string& m : requested) {
    if (m == "all") {
      wanted.insert(all.begin(), all.end());
    } else if (m == "opencv") {
      for (const std::string& a : all)
        if (IsHandEye(*FindMethod(a))) wanted.insert(a);
    } else if (std::find(all.begin(), all.end(), m) != all.end()) {
      wanted.insert(m);
    } else {
      std::string list;
      for (const std::string& a : all) list += a + ", ";
      throw InputError("(command line)", "methods",
                       "unknown method '" + m + "'; expected " + list +
                           "opencv (every OpenCV hand-eye method) or all");
    }
  }
  wanted.insert("refined");
  // Report order = the order of AllMethodNames().
  for (const std::string& m : all) {
    if (!wanted.count(m)) continue;
    if (std::find(applicable.begin(), applicable.end(), m) != applicable.end())
      plan.methods.push_back(m);
    else
      plan.skipped.push_back(m);
  }
  return plan;
}

// Ground truth needed by the metrics of one seed.
struct TruthContext {
  const SimTruth* truth = nullptr;
  const std::vector<Eigen::Vector3d>* workspace = nullptr;
  std::string mount;
};

Rigid3 TruthTransform(const TruthContext& ctx, const std::string& a,
                      const std::string& b) {
  return RelativeTransform(ctx.truth->truth, a, b);
}

// The chain of an arm-mounted camera to another arm in one calibration:
// T_camera_arm(tip) = (T_board_mount * tip * X)^-1 * T_board_arm.
struct MountedChain {
  Rigid3 board_mount, hand_eye, board_arm;

  MountedChain(const Calibration& c, const std::string& mount,
               const std::string& arm)
      : board_mount(RelativeTransform(c, "board", mount)),
        hand_eye(RelativeTransform(c, HandEyeParent(mount), "camera")),
        board_arm(RelativeTransform(c, "board", arm)) {}
  Rigid3 CameraArm(const Rigid3& tip) const {
    return (board_mount * tip * hand_eye).inverse() * board_arm;
  }
};

// Arm-mounted camera: mean squared transfer error of camera<->arm over the
// views, each view's camera pose chained with its true tip pose (the
// calibration's error only, not the kinematics').
double MountedCameraArmMs(const Calibration& est, const TruthContext& ctx,
                          const std::string& arm) {
  const MountedChain chain_est(est, ctx.mount, arm);
  const MountedChain chain(ctx.truth->truth, ctx.mount, arm);
  const Rigid3 T_arm_board = chain.board_arm.inverse();
  double ms = 0;
  const auto& tips = ctx.truth->T_arm_tip;
  for (const Rigid3& tip : tips) {
    const double rms =
        PointTransferError(chain_est.CameraArm(tip), chain.CameraArm(tip),
                           T_arm_board, *ctx.workspace)
            .rms;
    ms += rms * rms;
  }
  return tips.empty() ? kNaN : ms / tips.size();
}

// The bound of MountedCameraArmMs: the predicted mean squared transfer over
// the same views (true tip poses), each view's T_camera_arm covariance
// propagated from the joint covariance of T_board_<mount>, the hand-eye and
// T_board_<arm> at the truth (MountedCameraArmCovariance). NaN without it.
double MountedCameraArmPredictedMs(const Calibration& at_truth,
                                   const TruthContext& ctx,
                                   const std::string& arm) {
  if (!at_truth.joint_covariance) return kNaN;
  const std::optional<Eigen::MatrixXd> joint =
      at_truth.joint_covariance->Of({{"board", ctx.mount},
                                     {HandEyeParent(ctx.mount), "camera"},
                                     {"board", arm}});
  if (!joint) return kNaN;
  const MountedChain chain(ctx.truth->truth, ctx.mount, arm);
  const Rigid3 T_arm_board = chain.board_arm.inverse();
  double ms = 0;
  const auto& tips = ctx.truth->T_arm_tip;
  for (const Rigid3& tip : tips) {
    const Matrix6d C = MountedCameraArmCovariance(
        chain.board_mount, tip, chain.hand_eye, chain.board_arm, *joint);
    const double rms = PredictedTransferRms(chain.CameraArm(tip), C,
                                            T_arm_board, *ctx.workspace);
    ms += rms * rms;
  }
  return tips.empty() ? kNaN : ms / tips.size();
}

// The error of one metric of an estimate, in the metric's unit; NaN when
// the estimate lacks a transform the metric needs.
double MetricError(const MetricPlan& m, const Calibration& est,
                   const TruthContext& ctx) {
  try {
    switch (m.kind) {
      case MetricPlan::kArmPair:
        return kMm * PointTransferError(RelativeTransform(est, m.a, m.b),
                                        TruthTransform(ctx, m.a, m.b),
                                        TruthTransform(ctx, m.b, "board"),
                                        *ctx.workspace)
                         .rms;
      case MetricPlan::kCameraArm:
        if (!ctx.mount.empty())
          return kMm * std::sqrt(MountedCameraArmMs(est, ctx, m.a));
        return kMm * PointTransferError(RelativeTransform(est, "camera", m.a),
                                        TruthTransform(ctx, "camera", m.a),
                                        TruthTransform(ctx, m.a, "board"),
                                        *ctx.workspace)
                         .rms;
      case MetricPlan::kHandEyeTranslation:
      case MetricPlan::kHandEyeRotation: {
        const Rigid3 x_est =
            RelativeTransform(est, HandEyeParent(ctx.mount), "camera");
        const Rigid3 x =
            TruthTransform(ctx, HandEyeParent(ctx.mount), "camera");
        return m.kind == MetricPlan::kHandEyeTranslation
                   ? kMm * TranslationError(x_est, x)
                   : kDeg * RotationError(x_est, x);
      }
    }
  } catch (const CalibrationError&) {
  }
  return kNaN;
}

const TransformEstimate* FindRelative(const Calibration& c,
                                      const std::string& parent,
                                      const std::string& child) {
  for (const auto& r : c.relative_transforms)
    if (r.parent == parent && r.child == child && r.covariance) return &r;
  return nullptr;
}

// Predicted RMS of one metric from the covariance at the truth (NaN when
// it is not available).
double MetricCrlb(const MetricPlan& m, const Calibration& at_truth,
                  const TruthContext& ctx) {
  if (!m.metric.has_crlb) return kNaN;
  if (m.kind == MetricPlan::kCameraArm && !ctx.mount.empty()) {
    try {
      return kMm * std::sqrt(MountedCameraArmPredictedMs(at_truth, ctx, m.a));
    } catch (const CalibrationError&) {
      return kNaN;
    }
  }
  switch (m.kind) {
    case MetricPlan::kArmPair:
    case MetricPlan::kCameraArm: {
      const std::string parent =
          m.kind == MetricPlan::kArmPair ? m.a : "camera";
      const std::string child = m.kind == MetricPlan::kArmPair ? m.b : m.a;
      const TransformEstimate* r = FindRelative(at_truth, parent, child);
      if (!r) return kNaN;
      return kMm * PredictedTransferRms(r->T_parent_child, *r->covariance,
                                        TruthTransform(ctx, child, "board"),
                                        *ctx.workspace);
    }
    case MetricPlan::kHandEyeTranslation:
    case MetricPlan::kHandEyeRotation: {
      const TransformEstimate* x =
          at_truth.Find(HandEyeParent(ctx.mount), "camera");
      if (!x || !x->covariance) return kNaN;
      // E|dt|^2 = trace Sigma_tt; the rotation error angle is |r|, E|r|^2 =
      // trace Sigma_rr (geometry.h convention).
      return m.kind == MetricPlan::kHandEyeTranslation
                 ? kMm * std::sqrt(x->covariance->topLeftCorner<3, 3>().trace())
                 : kDeg * std::sqrt(
                              x->covariance->bottomRightCorner<3, 3>().trace());
    }
  }
  return kNaN;
}

// The problem of the bound: the refinement's model evaluated at the truth,
// with the noise levels the simulation actually used where the model has a
// knob for them (the refinement itself has to estimate those): the recorded
// tip poses' kinematic noise (0 = exact) and the pixel noise.
RefineOptions BoundOptions(const Scenario& scenario, RefineOptions options) {
  options.max_iterations = 0;
  options.loss = Loss::kNone;
  options.compute_covariance = true;
  options.arm_pose_sigma_t = scenario.arm_pose_noise_t;
  options.arm_pose_sigma_r = scenario.arm_pose_noise_r;
  if (scenario.corner_noise_px > 0 && scenario.camera.corner_sigma_px > 0)
    options.pixel_sigma_scale =
        scenario.corner_noise_px / scenario.camera.corner_sigma_px;
  return options;
}

struct SeedRecord {
  // errors[method index][metric index]
  std::vector<std::vector<double>> errors;
  std::map<std::string, double> refined_nees;  // TransformNees of "refined"
  std::vector<double> crlb;                    // per metric
  std::vector<double> seconds;                 // per method
  bool refined_converged = true;
  bool crlb_ok = false;
};

SeedRecord RunSeed(const Scenario& scenario, const Plan& plan,
                   const StudyOptions& options, unsigned seed,
                   const std::vector<Eigen::Vector3d>& workspace) {
  std::mt19937 rng(seed);
  SimTruth truth;
  const Observations obs = SimulateObservations(scenario, rng, &truth);
  TruthContext ctx{&truth, &workspace, plan.mount};

  SeedRecord rec;
  rec.errors.assign(plan.methods.size(),
                    std::vector<double>(plan.metrics.size(), kNaN));
  rec.seconds.assign(plan.methods.size(), 0.0);
  std::optional<Calibration> closed_form;
  double closed_form_seconds = 0;
  auto closed = [&]() -> const Calibration& {
    if (!closed_form) {
      const auto start = Clock::now();
      closed_form = SolveSeedMethod(obs, "closed-form");
      closed_form_seconds = Seconds(start);
    }
    return *closed_form;
  };
  for (size_t k = 0; k < plan.methods.size(); ++k) {
    const std::string& method = plan.methods[k];
    std::optional<Calibration> est;
    const auto start = Clock::now();
    try {
      if (method == "refined") {
        const Calibration& seed_cal = closed();
        const auto refine_start = Clock::now();
        est = Refine(obs, seed_cal, options.refine);
        rec.refined_converged = est->status == SolveStatus::kConverged;
        rec.refined_nees = TransformNees(*est, truth.truth);
        // The pipeline's cost: the closed-form seed plus the refinement.
        rec.seconds[k] = closed_form_seconds + Seconds(refine_start);
      } else if (method == "closed-form") {
        est = closed();
        rec.seconds[k] = closed_form_seconds;
      } else {
        est = SolveSeedMethod(obs, method);
        rec.seconds[k] = Seconds(start);
      }
    } catch (const CalibrationError&) {
      est.reset();
      if (method == "refined") rec.refined_converged = false;
    }
    if (!est) continue;
    for (size_t j = 0; j < plan.metrics.size(); ++j)
      rec.errors[k][j] = MetricError(plan.metrics[j], *est, ctx);
  }

  // The bound: the refinement's problem evaluated at the truth.
  const RefineOptions at_truth = BoundOptions(scenario, options.refine);
  rec.crlb.assign(plan.metrics.size(), kNaN);
  try {
    const Calibration c = Refine(obs, truth.truth, at_truth);
    bool any = false;
    for (size_t j = 0; j < plan.metrics.size(); ++j) {
      rec.crlb[j] = MetricCrlb(plan.metrics[j], c, ctx);
      any = any || std::isfinite(rec.crlb[j]);
    }
    rec.crlb_ok = any || plan.metrics.empty();
  } catch (const CalibrationError&) {
    rec.crlb_ok = false;
  }
  return rec;
}

// sqrt(mean x^2) over the finite entries; count of them in *n.
double Rms(const std::vector<double>& values, int* n) {
  double s = 0;
  int k = 0;
  for (double v : values)
    if (std::isfinite(v)) {
      s += v * v;
      ++k;
    }
  if (n) *n = k;
  return k > 0 ? std::sqrt(s / k) : kNaN;
}

}  // namespace

const MethodMetricResult* StudyResult::Find(const std::string& method,
                                            const std::string& metric) const {
  for (const auto& r : rows)
    if (r.method == method && r.metric == metric) return &r;
  return nullptr;
}

std::vector<StudyMetric> StudyMetrics(const Scenario& scenario) {
  std::vector<StudyMetric> metrics;
  for (const MetricPlan& p : PlanMetrics(scenario)) metrics.push_back(p.metric);
  return metrics;
}

std::map<std::string, double> TransformNees(const Calibration& estimate,
                                            const Calibration& truth) {
  std::map<std::string, double> out;
  for (const TransformEstimate& e : estimate.transforms) {
    if (!e.covariance) continue;
    const TransformEstimate* t = truth.Find(e.parent, e.child);
    if (!t) continue;
    const double nees =
        Nees(t->T_parent_child, e.T_parent_child, *e.covariance);
    if (std::isfinite(nees)) out[e.parent + "<-" + e.child] = nees;
  }
  return out;
}

Matrix6d MountedCameraArmCovariance(const Rigid3& T_board_mount,
                                    const Rigid3& T_mount_tip, const Rigid3& X,
                                    const Rigid3& T_board_arm,
                                    const Eigen::MatrixXd& joint) {
  if (joint.rows() != 18 || joint.cols() != 18)
    throw InputError("(joint covariance)", "covariance",
                     "expected an 18x18 matrix over [T_board_mount, X, "
                     "T_board_arm]");
  // T_board_camera = T_board_mount * (tip * X) = (T_board_mount * tip) * X,
  // T_camera_arm = T_board_camera^-1 * T_board_arm.
  const Rigid3 T_board_camera = T_board_mount * T_mount_tip * X;
  Matrix6d J_mount, J_unused, J_eye, J_camera_board, J_arm;
  ComposeJacobians(T_board_mount, T_mount_tip * X, &J_mount, &J_unused);
  ComposeJacobians(T_board_mount * T_mount_tip, X, &J_unused, &J_eye);
  ComposeJacobians(T_board_camera.inverse(), T_board_arm, &J_camera_board,
                   &J_arm);
  const Matrix6d J_through = J_camera_board * InverseJacobian(T_board_camera);
  Eigen::Matrix<double, 6, 18> J;
  J << J_through * J_mount, J_through * J_eye, J_arm;
  return J * joint * J.transpose();
}

StudyResult RunStudy(const Scenario& scenario, const StudyOptions& options) {
  if (options.seeds < 1)
    throw InputError("(command line)", "seeds", "expected at least 1 seed");
  const auto start = Clock::now();
  const Plan plan = MakePlan(scenario, options.methods);
  const std::vector<Eigen::Vector3d> workspace = WorkspacePoints();

  const int n = options.seeds;
  std::vector<SeedRecord> records(n);
  std::atomic<int> next{0};
  int done = 0;
  std::mutex mutex;
  std::exception_ptr failure;
  auto worker = [&]() {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= n) return;
      try {
        records[i] =
            RunSeed(scenario, plan, options,
                    options.first_seed + static_cast<unsigned>(i), workspace);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        next = n;  // stop the others
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      ++done;
      if (options.progress) options.progress(done, n);
    }
  };
  const int threads = std::clamp(options.threads, 1, n);
  if (threads == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  if (failure) std::rethrow_exception(failure);

  StudyResult result;
  result.scenario = scenario.name;
  result.seeds = n;
  result.first_seed = options.first_seed;
  result.methods = plan.methods;
  result.skipped_methods = plan.skipped;
  for (const MetricPlan& m : plan.metrics) result.metrics.push_back(m.metric);
  for (const SeedRecord& r : records) {
    if (!r.refined_converged) ++result.refined_not_converged;
    if (!r.crlb_ok) ++result.crlb_unavailable;
  }
  // NEES of the refined result, per transform (in the order of the names).
  std::set<std::string> nees_names;
  for (const SeedRecord& r : records)
    for (const auto& [name, value] : r.refined_nees) nees_names.insert(name);
  double nees_sum = 0;
  for (const std::string& name : nees_names) {
    auto& per_seed = result.refined_nees_per_seed[name];
    double sum = 0;
    int count = 0;
    for (const SeedRecord& r : records) {
      const auto it = r.refined_nees.find(name);
      per_seed.push_back(it != r.refined_nees.end() ? it->second : kNaN);
      if (it != r.refined_nees.end()) {
        sum += it->second;
        ++count;
      }
    }
    result.refined_nees[name] = sum / count;  // count >= 1 by construction
    nees_sum += sum / count;
  }
  if (!nees_names.empty())
    result.refined_mean_nees = nees_sum / nees_names.size();
  for (size_t j = 0; j < plan.metrics.size(); ++j) {
    auto& crlb = result.crlb_per_seed[plan.metrics[j].metric.name];
    for (const SeedRecord& r : records) crlb.push_back(r.crlb[j]);
  }
  for (size_t k = 0; k < plan.methods.size(); ++k) {
    double seconds = 0;
    for (const SeedRecord& r : records) seconds += r.seconds[k];
    result.mean_seconds[plan.methods[k]] = seconds / n;
    for (size_t j = 0; j < plan.metrics.size(); ++j) {
      auto& e = result.errors[plan.methods[k]][plan.metrics[j].metric.name];
      for (const SeedRecord& r : records) e.push_back(r.errors[k][j]);
    }
  }
  // Summaries, with the refined RMS as the reference of the ratios.
  for (const std::string& method : plan.methods)
    for (const StudyMetric& metric : result.metrics) {
      MethodMetricResult row;
      row.method = method;
      row.metric = metric.name;
      row.unit = metric.unit;
      row.rms = Rms(result.errors[method][metric.name], &row.trials);
      row.failures = n - row.trials;
      int bound_seeds = 0;
      const double crlb = Rms(result.crlb_per_seed[metric.name], &bound_seeds);
      row.crlb = bound_seeds > 0 ? crlb : kNaN;
      row.efficiency = row.crlb / row.rms;
      const double refined =
          Rms(result.errors["refined"][metric.name], nullptr);
      row.ratio_to_refined = row.rms / refined;
      result.rows.push_back(row);
    }
  result.wall_seconds = Seconds(start);
  return result;
}

// ---- Sweeps ---------------------------------------------------------------

std::vector<std::string> SweepNames() {
  return {
      "none",        "touch-noise",     "dots",           "views", "outlier",
      "depth-scale", "misregistration", "stereo-baseline"};
}

std::vector<double> DefaultSweepValues(const std::string& sweep) {
  if (sweep == "touch-noise") return {0.3, 0.5, 1.0, 1.5, 2.0};
  if (sweep == "dots") return {3, 4, 6, 8, 12, 16};
  if (sweep == "views") return {2, 3, 5, 8, 12, 20};
  if (sweep == "outlier") return {0, 2, 5, 8, 12, 20};
  if (sweep == "depth-scale") return {0, 0.5, 1, 1.5, 2, 3};
  if (sweep == "misregistration") return {0, 0.5, 1, 2};
  if (sweep == "stereo-baseline") return {3, 5, 10, 20, 35, 50};
  return {};
}

namespace {

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

int Count(double v, double lo, double hi, const std::string& what) {
  if (!(v >= lo && v <= hi) || std::abs(v - std::round(v)) > 1e-9)
    throw InputError("(command line)", "values",
                     what + " must be whole numbers in " + Number(lo) + ".." +
                         Number(hi) + ", got " + Number(v));
  return static_cast<int>(std::round(v));
}

}  // namespace

std::vector<SweepPoint> MakeSweep(const Scenario& base,
                                  const std::string& sweep,
                                  const std::vector<double>& values_in) {
  const auto names = SweepNames();
  if (std::find(names.begin(), names.end(), sweep) == names.end())
    throw InputError("(command line)", "sweep",
                     "unknown sweep '" + sweep +
                         "'; expected none, touch-noise, dots, views, "
                         "outlier, depth-scale, misregistration or "
                         "stereo-baseline");
  if (sweep == "none") return {SweepPoint{"", 0, base}};
  if (sweep == "stereo-baseline" &&
      !(base.has_camera && base.camera.right &&
        base.camera.right->T_left_right.t.norm() > 0))
    throw InputError(base.name, "sweep",
                     "the stereo-baseline sweep needs a stereo camera (a "
                     "right eye with a baseline); this scenario has none");
  const std::vector<double> values =
      values_in.empty() ? DefaultSweepValues(sweep) : values_in;
  std::vector<SweepPoint> points;
  for (double v : values) {
    SweepPoint p;
    p.value = v;
    p.scenario = base;
    Scenario& s = p.scenario;
    if (sweep == "touch-noise") {
      if (!(v > 0 && v <= 100))
        throw InputError(
            "(command line)", "values",
            "touch noise must be in (0, 100] mm, got " + Number(v));
      for (SimArm& arm : s.arms) arm.touch_noise = arm.touch_sigma = v * 1e-3;
      p.label = Number(v) + " mm";
    } else if (sweep == "dots") {
      // n dots on the base board's circle (its largest dot radius), dot 0
      // at +x, counter-clockwise; every arm touches all of them.
      const int count = Count(v, 3, 64, "dot counts");
      double radius = 0;
      for (const Dot& d : base.board.dots)
        radius = std::max(radius, d.xyz.head<2>().norm());
      s.board.dots.clear();
      for (int i = 0; i < count; ++i) {
        const double a = 2 * M_PI * i / count;
        s.board.dots.push_back(Dot{
            i, Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), 0)});
      }
      for (SimArm& arm : s.arms) {
        arm.touched_dots.clear();
        arm.outliers = std::min(arm.outliers, count);
      }
      p.label = std::to_string(count) + " dots";
    } else if (sweep == "views") {
      s.num_views = Count(v, 1, 1000, "view counts");
      p.label = std::to_string(s.num_views) + " views";
    } else if (sweep == "depth-scale") {
      if (!(std::abs(v) <= 10))
        throw InputError(
            "(command line)", "values",
            "depth scale biases must be in [-10, 10] %, got " + Number(v));
      s.depth_scale_bias = v * 1e-2;
      p.label = Number(v) + " %";
    } else if (sweep == "misregistration") {
      if (!(v >= 0 && v <= 20))
        throw InputError(
            "(command line)", "values",
            "misregistrations must be in [0, 20] px, got " + Number(v));
      s.depth_misregistration_px = v / std::sqrt(2.0) * Eigen::Vector2d(1, 1);
      p.label = Number(v) + " px";
    } else if (sweep == "stereo-baseline") {
      // The true T_left_right's translation scaled to v mm (its direction
      // and the declared stereo covariance kept), the right eye toed in by
      // the change of the vergence angle atan(b / camera_distance) about
      // t x z, so that both eyes keep the board in view at every baseline
      // (the base's own baseline gives the base scenario).
      if (!(v > 0 && v <= 200))
        throw InputError(
            "(command line)", "sweep",
            "stereo baselines must be in (0, 200] mm, got " + Number(v));
      Rigid3& T_left_right = s.camera.right->T_left_right;
      const Eigen::Vector3d dir = T_left_right.t.normalized();
      const double b0 = T_left_right.t.norm(), b = v * 1e-3;
      const double toe_in =
          std::atan(b / s.camera_distance) - std::atan(b0 / s.camera_distance);
      const Eigen::Vector3d axis = dir.cross(Eigen::Vector3d::UnitZ());
      Eigen::Matrix3d R = T_left_right.rotation();
      if (axis.norm() > 1e-9) R = ExpSO3(toe_in * axis.normalized()) * R;
      T_left_right = Rigid3(R, b * dir);
      p.label = Number(v) + " mm";
    } else {  // outlier
      if (!(v >= 0 && v <= 200))
        throw InputError(
            "(command line)", "values",
            "outlier sizes must be in [0, 200] mm, got " + Number(v));
      if (s.arms.empty())
        throw InputError(base.name, "arms", "the outlier sweep needs an arm");
      for (SimArm& arm : s.arms) arm.outliers = 0;
      s.arms[0].outliers = v > 0 ? 1 : 0;
      s.arms[0].outlier_size = v * 1e-3;
      p.label = Number(v) + " mm";
    }
    ValidateScenario(s, base.name + " (" + sweep + " " + p.label + ")");
    points.push_back(std::move(p));
  }
  return points;
}

// ---- Formatting -------------------------------------------------------------

namespace {

std::string Full(double v) {
  if (!std::isfinite(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// A table of strings rendered as markdown or as aligned text.
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  std::string Render(bool markdown) const {
    std::ostringstream os;
    if (markdown) {
      auto line = [&](const std::vector<std::string>& cells) {
        os << "|";
        for (const auto& c : cells) os << " " << c << " |";
        os << "\n";
      };
      line(header);
      os << "|";
      for (size_t i = 0; i < header.size(); ++i)
        os << (i == 0 ? "---|" : "---:|");
      os << "\n";
      for (const auto& r : rows) line(r);
      return os.str();
    }
    std::vector<size_t> width(header.size(), 0);
    for (size_t i = 0; i < header.size(); ++i) width[i] = header[i].size();
    for (const auto& r : rows)
      for (size_t i = 0; i < r.size() && i < width.size(); ++i)
        width[i] = std::max(width[i], r[i].size());
    auto line = [&](const std::vector<std::string>& cells) {
      for (size_t i = 0; i < cells.size(); ++i) {
        const size_t pad = width[i] - cells[i].size();
        if (i == 0)
          os << cells[i] << std::string(pad, ' ');
        else
          os << "  " << std::string(pad, ' ') << cells[i];
      }
      os << "\n";
    };
    line(header);
    size_t total = 0;
    for (size_t w : width) total += w + 2;
    os << std::string(total - 2, '-') << "\n";
    for (const auto& r : rows) line(r);
    return os.str();
  }
};

std::string Notes(const StudyResult& r) {
  std::ostringstream os;
  os << r.seeds << " seeds (" << r.first_seed << ".."
     << r.first_seed + r.seeds - 1 << ")";
  if (r.refined_not_converged > 0)
    os << "; refined kept its seed on " << r.refined_not_converged;
  if (r.crlb_unavailable > 0)
    os << "; no covariance at the truth on " << r.crlb_unavailable;
  os << "; mean time per seed:";
  for (const auto& m : r.methods) {
    auto it = r.mean_seconds.find(m);
    if (it != r.mean_seconds.end())
      os << " " << m << " " << Fixed(it->second * 1e3, 1) << " ms";
  }
  if (!r.skipped_methods.empty()) {
    os << "; not applicable:";
    for (const auto& m : r.skipped_methods) os << " " << m;
  }
  return os.str();
}

// "refined NEES (6 dof, 6 ideal): board<-PSM1 5.9, ...; mean 6.0", or ""
// without a refined covariance.
std::string NeesLine(const StudyResult& r) {
  if (r.refined_nees.empty()) return "";
  std::ostringstream os;
  os << "refined NEES (6 dof, 6 ideal):";
  bool first = true;
  for (const auto& [name, value] : r.refined_nees) {
    os << (first ? " " : ", ") << name << " " << Fixed(value, 2);
    first = false;
  }
  os << "; mean " << Fixed(r.refined_mean_nees, 2);
  return os.str();
}

// One result (no sweep): a row per (metric, method).
std::string FormatSingle(const StudyResult& r, bool markdown) {
  TextTable t;
  t.header = {"metric",     "method",           "RMS",     "CRLB",
              "efficiency", "ratio to refined", "failures"};
  for (const StudyMetric& m : r.metrics)
    for (const std::string& method : r.methods) {
      const MethodMetricResult* row = r.Find(method, m.name);
      if (!row) continue;
      t.rows.push_back({m.name, method, Fixed(row->rms, 3) + " " + m.unit,
                        Fixed(row->crlb, 3) + (m.has_crlb ? " " + m.unit : ""),
                        Fixed(row->efficiency, 2),
                        Fixed(row->ratio_to_refined, 2),
                        std::to_string(row->failures)});
    }
  std::ostringstream os;
  os << (markdown ? "### " : "== ") << r.scenario << "\n\n"
     << t.Render(markdown) << "\n";
  const std::string nees = NeesLine(r);
  if (!nees.empty()) os << nees << "\n\n";
  os << Notes(r) << "\n\n";
  return os.str();
}

// The points of one sweep: a table per metric, a row per value.
std::string FormatSweep(const std::vector<const StudyResult*>& points,
                        bool markdown) {
  const StudyResult& first = *points.front();
  std::ostringstream os;
  os << (markdown ? "### " : "== ") << first.scenario << ", sweep "
     << first.sweep << "\n\n";
  for (const StudyMetric& m : first.metrics) {
    TextTable t;
    t.header = {first.sweep};
    for (const std::string& method : first.methods)
      t.header.push_back(method + (method == "refined" ? "" : " (/refined)"));
    t.header.push_back("CRLB");
    t.header.push_back("refined eff.");
    for (const StudyResult* p : points) {
      std::vector<std::string> row = {p->sweep_value};
      for (const std::string& method : first.methods) {
        const MethodMetricResult* c = p->Find(method, m.name);
        std::string cell = "n/a";
        if (c) {
          cell = Fixed(c->rms, 3);
          if (method != "refined")
            cell += " (" + Fixed(c->ratio_to_refined, 2) + ")";
          if (c->failures > 0)
            cell += " [" + std::to_string(c->failures) + " failed]";
        }
        row.push_back(cell);
      }
      const MethodMetricResult* refined = p->Find("refined", m.name);
      row.push_back(refined ? Fixed(refined->crlb, 3) : "n/a");
      row.push_back(refined ? Fixed(refined->efficiency, 2) : "n/a");
      t.rows.push_back(row);
    }
    os << (markdown ? "**" : "") << m.name << ", RMS in " << m.unit
       << (markdown ? "**" : "") << "\n\n"
       << t.Render(markdown) << "\n";
  }
  // The refined NEES per transform, a row per value.
  std::set<std::string> nees_names;
  for (const StudyResult* p : points)
    for (const auto& kv : p->refined_nees) nees_names.insert(kv.first);
  if (!nees_names.empty()) {
    TextTable t;
    t.header = {first.sweep};
    for (const std::string& name : nees_names) t.header.push_back(name);
    t.header.push_back("mean");
    for (const StudyResult* p : points) {
      std::vector<std::string> row = {p->sweep_value};
      for (const std::string& name : nees_names) {
        const auto it = p->refined_nees.find(name);
        row.push_back(it != p->refined_nees.end() ? Fixed(it->second, 2)
                                                  : "n/a");
      }
      row.push_back(Fixed(p->refined_mean_nees, 2));
      t.rows.push_back(row);
    }
    os << (markdown ? "**" : "")
       << "refined NEES per transform (6 dof, 6 ideal)"
       << (markdown ? "**" : "") << "\n\n"
       << t.Render(markdown) << "\n";
  }
  os << Notes(first) << " (first point)\n\n";
  return os.str();
}

std::string FormatCsv(const std::vector<StudyResult>& results) {
  std::ostringstream os;
  os << "scenario,sweep,value,value_unit,seeds,first_seed,metric,unit,method,"
        "trials,failures,rms,crlb,efficiency,ratio_to_refined,mean_seconds,"
        "refined_mean_nees\n";
  for (const StudyResult& r : results)
    for (const MethodMetricResult& row : r.rows) {
      auto it = r.mean_seconds.find(row.method);
      const auto [value, value_unit] = SplitSweepValue(r.sweep_value);
      os << r.scenario << "," << r.sweep << "," << Full(value) << ","
         << value_unit << "," << r.seeds << "," << r.first_seed << ",\""
         << row.metric << "\"," << row.unit << "," << row.method << ","
         << row.trials << "," << row.failures << "," << Full(row.rms) << ","
         << Full(row.crlb) << "," << Full(row.efficiency) << ","
         << Full(row.ratio_to_refined) << ","
         << (it != r.mean_seconds.end() ? Full(it->second) : "") << ","
         << Full(r.refined_mean_nees) << "\n";
    }
  return os.str();
}

}  // namespace

std::pair<double, std::string> SplitSweepValue(const std::string& label) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (label.empty()) return {nan, ""};
  const char* begin = label.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin) return {nan, label};
  std::string unit = end;
  unit.erase(0, unit.find_first_not_of(' '));
  return {v, unit};
}

std::string FormatStudy(const std::vector<StudyResult>& results,
                        const std::string& format) {
  if (format == "csv") return FormatCsv(results);
  if (format != "table" && format != "markdown")
    throw InputError(
        "(command line)", "format",
        "unknown format '" + format + "'; expected table, markdown or csv");
  const bool markdown = format == "markdown";
  std::string out;
  for (size_t i = 0; i < results.size();) {
    if (results[i].sweep == "none") {
      out += FormatSingle(results[i], markdown);
      ++i;
      continue;
    }
    // Consecutive points of the same scenario and sweep.
    std::vector<const StudyResult*> points;
    size_t j = i;
    while (j < results.size() && results[j].scenario == results[i].scenario &&
           results[j].sweep == results[i].sweep)
      points.push_back(&results[j++]);
    out += FormatSweep(points, markdown);
    i = j;
  }
  return out;
}

}  // namespace touchcal
