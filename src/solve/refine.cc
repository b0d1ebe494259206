// The joint refinement (include/touchcal/refine.h): build the problem from
// the seed, solve, extract the covariance; with an arm-carried camera or
// board, variance-component estimation of the noise first.
#include "touchcal/refine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "problems/calibration_problem.h"
#include "src/core/text_util.h"
#include "touchcal/errors.h"
#include "touchcal/input_checks.h"
#include "touchcal/residuals.h"
#include "touchcal/rig.h"

namespace touchcal {

namespace {

using text::Fixed;

// chi^2/dof of a consistent model is ~ N(1, 2/dof) for large dof; above
// 1 + 3.1 sqrt(2/dof) (the 99.9 % one-sided quantile) the noise model is
// rejected and the covariance takes the observed scatter.
void ScaleCovarianceIfInconsistent(const CalibrationProblem& problem,
                                   const RefineOptions& options,
                                   Calibration* result) {
  // Only at the least-squares minimum is chi^2/dof an estimate of the noise
  // scale (evaluated at a seed, e.g. the truth for a Cramer-Rao bound, it is
  // not).
  if (!options.scale_covariance_by_variance_factor ||
      options.max_iterations == 0)
    return;
  const int dof = problem.NumResiduals() - problem.NumTangentParameters();
  if (dof <= 0 || !(result->variance_factor > 0)) return;
  const double limit = 1.0 + 3.1 * std::sqrt(2.0 / dof);
  if (result->variance_factor <= limit) return;
  const double f = result->variance_factor;
  for (auto& t : result->transforms)
    if (t.covariance) *t.covariance *= f;
  for (auto& t : result->relative_transforms)
    if (t.covariance) *t.covariance *= f;
  if (result->joint_covariance) result->joint_covariance->covariance *= f;
  if (result->depth_scale) result->depth_scale->sigma *= std::sqrt(f);
  std::ostringstream os;
  os.precision(3);
  os << "residuals are " << std::sqrt(f)
     << " times larger than the noise model (chi^2/dof " << f
     << "); covariances scaled by chi^2/dof. Check touch_sigma and "
        "corner_sigma_px, "
        "or the robot's kinematic accuracy";
  result->warnings.push_back(os.str());
}

// The noise model a solve ran under (declared, or estimated by the caller).
int NumViewsWithTargetPose(const Observations& obs) {
  int n = 0;
  for (const auto& v : obs.views) n += v.T_camera_board_measured ? 1 : 0;
  return n;
}

// The session's declared target-pose noise, when it declares one, replaces
// the options' (which are then not estimated).
RefineOptions WithDeclaredTargetPoseSigma(const Observations& obs,
                                          const RefineOptions& options) {
  RefineOptions o = options;
  if (obs.camera && obs.camera->target_pose_sigma) {
    o.target_pose_sigma_t = obs.camera->target_pose_sigma->translation;
    o.target_pose_sigma_r = obs.camera->target_pose_sigma->rotation;
  }
  return o;
}

NoiseModel DeclaredNoise(const Observations& obs,
                         const RefineOptions& options) {
  NoiseModel m;
  if (obs.camera)
    m.corner_sigma_px = obs.camera->corner_sigma_px * options.pixel_sigma_scale;
  if (Rig::Of(obs).HasArmLink()) {
    m.arm_pose_sigma_t = options.arm_pose_sigma_t;
    m.arm_pose_sigma_r = options.arm_pose_sigma_r;
  }
  if (NumViewsWithTargetPose(obs) > 0) {
    const RefineOptions o = WithDeclaredTargetPoseSigma(obs, options);
    m.target_pose_sigma_t = o.target_pose_sigma_t;
    m.target_pose_sigma_r = o.target_pose_sigma_r;
  }
  m.model_corner_sigma_px = m.corner_sigma_px;
  m.model_arm_pose_sigma_t = m.arm_pose_sigma_t;
  m.model_arm_pose_sigma_r = m.arm_pose_sigma_r;
  m.model_target_pose_sigma_t = m.target_pose_sigma_t;
  m.model_target_pose_sigma_r = m.target_pose_sigma_r;
  return m;
}

void StoreResiduals(const ResidualSet& set, Calibration* result) {
  result->residuals = set.groups;
  result->outliers = set.outliers;
  result->variance_factor = set.variance_factor;
}

}  // namespace

Calibration RefineOnce(const Observations& obs, const Calibration& seed,
                       const RefineOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CalibrationProblem problem(obs, seed, options);
  problem.Build();
  const ceres::Solver::Summary summary = problem.Solve();
  const bool solved = options.max_iterations == 0 || summary.IsSolutionUsable();
  if (!solved || summary.termination_type == ceres::NO_CONVERGENCE) {
    Calibration fallback = seed;
    fallback.status = SolveStatus::kSeedFallback;
    fallback.status_detail = "refinement did not converge: " + summary.message;
    fallback.warnings.push_back(
        "refinement did not converge; the result is the " + seed.method +
        " seed");
    return fallback;
  }
  Calibration result = problem.Result();
  result.status = options.max_iterations == 0 ? SolveStatus::kEvaluatedAtSeed
                                              : SolveStatus::kConverged;
  // A further camera that saw the board but has no seed pose is said, not
  // dropped silently.
  for (size_t k = 0; k < obs.more_cameras.size(); ++k) {
    const Observations slice = obs.CameraSlice(k);
    const FramePair frames = Rig::Of(slice).CameraFrames();
    if (slice.NumViewsWithMarker() > 0 &&
        !result.Find(frames.parent, frames.child))
      result.warnings.push_back("camera " + slice.camera_frame +
                                ": not calibrated (the " + seed.method +
                                " seed has no " + frames.parent + " <- " +
                                frames.child + ")");
  }
  result.noise = DeclaredNoise(obs, options);
  StoreResiduals(problem.Residuals(), &result);
  if (options.compute_covariance) {
    std::string message;
    if (!problem.ComputeCovariance(&result, &message))
      result.warnings.push_back(message);
    ScaleCovarianceIfInconsistent(problem, options, &result);
  }
  for (const auto& w : obs.warnings) result.warnings.push_back(w);
  result.solver_iterations = static_cast<int>(summary.iterations.size());
  result.solver_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return result;
}

namespace {

int NumViewsWithArmPose(const Observations& obs) {
  int n = 0;
  for (const auto& v : obs.views) n += v.marker_found && v.T_arm_tip ? 1 : 0;
  return n;
}

// Kinematic errors of a surgical or industrial arm's recorded tip pose are
// millimetres and tenths of a degree; an estimate far above that means the
// chain itself is wrong, not noisy.
constexpr double kPlausibleArmPoseSigmaT = 0.020;             // m
constexpr double kPlausibleArmPoseSigmaR = 5.0 * M_PI / 180;  // rad

// Warnings for a result that converged but cannot be right: the estimated
// arm-pose noise or the hand-eye 1-sigma far above any plausible value.
void WarnImplausibleChain(const Observations& obs, const NoiseModel& noise,
                          Calibration* result) {
  const Rig rig = Rig::Of(obs);
  if (!rig.HasArmLink()) return;
  const std::string likely =
      std::string("likely causes: the wrong mount (this session is ") +
      MountName(rig.mount) + "; try --mount " +
      (rig.mount == Mount::kCameraOnArm ? "target-on-arm" : "camera-on-arm") +
      " when importing), the wrong board frame, or tip poses in the wrong "
      "units (mm "
      "instead of m) or inverted (base<-tip vs tip<-base)";
  if (noise.arm_pose_sigma_t > kPlausibleArmPoseSigmaT ||
      noise.arm_pose_sigma_r > kPlausibleArmPoseSigmaR) {
    result->warnings.insert(
        result->warnings.begin(),
        "implausible chain: the recorded tip poses of " + rig.carrier +
            " would need errors of " + Fixed(noise.arm_pose_sigma_t * 1e3, 1) +
            " mm and " + Fixed(noise.arm_pose_sigma_r * 180 / M_PI, 2) +
            " deg per axis (1-sigma) to fit the images, far above any arm's "
            "kinematic error "
            "(a few mm, a fraction of a degree); " +
            likely);
    return;
  }
  // The hand-eye itself: a 1-sigma larger than a tenth of the camera's
  // distance from what it is mounted on says the data do not fix it.
  const FramePair frames = rig.CameraFrames();
  const TransformEstimate* eye = result->Find(frames.parent, frames.child);
  if (!eye || !eye->covariance) return;
  const Matrix6d& C = *eye->covariance;
  const double sigma_t = std::sqrt(C(0, 0) + C(1, 1) + C(2, 2));
  const double sigma_r = std::sqrt(C(3, 3) + C(4, 4) + C(5, 5));
  const double scale = std::max(eye->T_parent_child.t.norm(), 0.05);
  if (sigma_t > 0.1 * scale || sigma_r > 10.0 * M_PI / 180)
    result->warnings.insert(
        result->warnings.begin(),
        "implausible chain: " + frames.parent + "<-" + frames.child +
            " has a 1-sigma of " + Fixed(sigma_t * 1e3, 1) + " mm and " +
            Fixed(sigma_r * 180 / M_PI, 2) + " deg, against a distance of " +
            Fixed(scale * 1e3, 0) + " mm; " + likely);
}

// Upper tail P(chi2_dof > x) by the Wilson-Hilferty cube-root normal
// approximation (within a few per cent of the exact tail down to 1e-6 for
// dof >= 3, which is all a warning threshold needs).
double WilsonHilfertyZ(double x, double dof) {
  const double v = 2.0 / (9.0 * dof);
  return (std::cbrt(x / dof) - (1.0 - v)) / std::sqrt(v);
}
double ChiSquareUpperTail(double x, double dof) {
  if (!(dof > 0) || !(x > 0)) return 1.0;
  return 0.5 * std::erfc(WilsonHilfertyZ(x, dof) / std::sqrt(2.0));
}

// Lower tail P(chi2_dof < x), the same approximation: within a few per
// cent of the exact 1e-3 quantile for dof >= 10 (at 3 dof it is 13 times
// too small), hence kMinPessimisticDof.
double ChiSquareLowerTail(double x, double dof) {
  if (!(dof > 0) || !(x > 0)) return 0.0;
  return 0.5 * std::erfc(-WilsonHilfertyZ(x, dof) / std::sqrt(2.0));
}
constexpr double kMinPessimisticDof = 10;

// The symmetric test of WarnMisfits for the touches: chi^2 far below its
// dof says touch_sigma is pessimistic (a divot board's touches are ~100x
// tighter than a hand-guided touch_sigma), and the covariance with it.
// Tested against the group's redundancy r = n - sum of its leverages, not
// its share of the dof: the arm poses and the dot corrections absorb part
// of every touch, so the share over-counts the touches' dof, and a correct
// touch_sigma would look pessimistic. Warned when chi^2 is below its 1e-3
// lower quantile (misfit_p_value) and chi^2/r below 1 / misfit_ratio, on at
// least kMinPessimisticDof. Priors (board, depth-nuisance, depth-scale,
// arm-pose) may fit better than their tolerance, and the depth points are
// down-weighted on purpose (depth_effective_points): they are not tested.
void WarnPessimisticTouches(const Observations& obs,
                            const RefineOptions& options, Calibration* result) {
  if (options.max_iterations == 0 || result->status != SolveStatus::kConverged)
    return;
  const bool touched = std::any_of(
      result->residuals.begin(), result->residuals.end(),
      [](const ResidualGroup& g) { return g.name == "touch" && g.chi2 > 0; });
  if (!touched) return;
  CalibrationProblem problem(obs, *result,
                             ResidualModel(obs, *result, options));
  problem.Build();
  const auto vc = problem.VarianceComponents();
  const auto it = vc.find("touch");
  if (it == vc.end()) return;
  const double chi2 = it->second.chi2, dof = it->second.redundancy;
  if (!(dof >= kMinPessimisticDof) || !(chi2 > 0)) return;
  const double ratio = chi2 / dof;
  const double p = ChiSquareLowerTail(chi2, dof);
  if (!(ratio < 1.0 / options.misfit_ratio && p < options.misfit_p_value))
    return;
  std::ostringstream os;
  os << "pessimistic noise model: touch residuals are " << std::fixed
     << std::setprecision(0) << 1.0 / std::sqrt(ratio)
     << "x tighter than touch_sigma (chi^2/dof " << std::setprecision(4)
     << ratio << " on " << std::setprecision(1) << dof << " dof, p "
     << std::scientific << std::setprecision(1) << p
     << " of a chi^2 this small): the covariance is pessimistic; a "
        "touch_sigma "
     << std::fixed << std::setprecision(3) << std::sqrt(ratio)
     << " times the declared one fits the touches (a divot board's touches: "
        "docs/autotouch.md)";
  result->warnings.insert(result->warnings.begin(), os.str());
}

// What a group's misfit most likely means, for the warning.
std::string MisfitCause(const std::string& group, bool scale_estimated) {
  if (group == "depth-nuisance")
    return scale_estimated
               ? "the depth map disagrees with the marker beyond the "
                 "offset/tilt prior; the depth field is larger than "
                 "depth_offset_prior/depth_tilt_prior or changes between "
                 "frames more than depth_static_fraction allows, or the depth "
                 "is misregistered against the colour image"
               : "the depth map disagrees with the marker; a depth scale "
                 "error is likely (refine with the depth scale estimated)";
  if (group == "depth-scale")
    return "the depth scale is far outside its prior (depth_scale_prior); "
           "check the depth units (camera.depth.scale)";
  if (group == "depth")
    return "the depth points scatter about the board plane more than the "
           "stereo noise model; the board is not flat, or the depth is "
           "noisier than declared";
  if (group == "board")
    return "the dots are off their nominal positions by more than "
           "board.tolerance, or another unmodelled error (depth scale, "
           "camera model) pulls them";
  if (group == "touch")
    return "the touches scatter more than touch_sigma; check the arm's "
           "kinematics and the touching procedure";
  if (group == "corner" || group == "dot")
    return "the image points disagree with the camera model more than "
           "corner_sigma_px; check the intrinsics and distortion, or the "
           "detection";
  if (group == "arm-pose")
    return "the recorded tip poses are worse than "
           "arm_pose_sigma_t/arm_pose_sigma_r";
  return "a part of the data that the model does not explain";
}

// A named warning for each residual group whose chi^2 is far above its
// share of the dof: the overall chi^2/dof averages a misfit of a small
// group away (issue 16: 0.99 overall with depth-nuisance at 4.4). Groups
// whose sigma was estimated from these residuals (pixel and arm-pose under
// variance-component estimation) fit by construction and are skipped.
// The depth nuisance is tested per view, on its total (static plus own
// part) against the whole prior: the split between the parts
// (depth_static_fraction) is a modelling choice whose misfit on a field
// drawn per frame does not bias the result (tests/depth_scale_mc_test.cc),
// while a depth map that disagrees with the marker raises every view's
// total.
void WarnMisfits(const Observations& obs, const RefineOptions& options,
                 bool scale_estimated, Calibration* result) {
  if (options.max_iterations == 0 || result->status != SolveStatus::kConverged)
    return;
  double nuisance_chi2 = 0;
  int nuisance_dof = 0;
  bool has_nuisance = false;
  for (const auto& g : result->residuals)
    has_nuisance |= g.name == "depth-nuisance";
  if (has_nuisance && options.depth_offset_prior > 0 &&
      options.depth_tilt_prior > 0) {
    const ResidualSet set =
        EvaluateResiduals(obs, *result, ResidualModel(obs, *result, options));
    for (const auto& d : set.depth) {
      nuisance_chi2 += d.nuisance.cwiseQuotient(d.nuisance_sigma).squaredNorm();
      nuisance_dof += 3;
    }
  }
  const bool estimated = result->noise && result->noise->estimated;
  std::vector<std::string> warnings;
  for (const auto& g : result->residuals) {
    // Groups whose sigma was estimated fit by construction (their
    // redundancy, not the dof share, is what the estimate equalises).
    const bool declared_target =
        obs.camera && obs.camera->target_pose_sigma.has_value();
    if (estimated &&
        (g.name == "corner" || g.name == "dot" || g.name == "arm-pose" ||
         (g.name == "target-pose" && !declared_target)))
      continue;
    if (!(g.variance_factor > 0) || !(g.chi2 > 0)) continue;
    // The group's share of the dof; residuals already flagged as outliers
    // (named in the file's outliers) are left out of the test.
    double dof = g.chi2 / g.variance_factor;
    double chi2 = g.chi2;
    if (g.name == "depth-nuisance") {
      if (nuisance_dof == 0) continue;
      dof = nuisance_dof;
      chi2 = nuisance_chi2;
    }
    int flagged = 0;
    for (const auto& o : result->outliers) {
      if (o.group != g.name) continue;
      chi2 -= o.normalized_residual * o.normalized_residual;
      dof -= g.name == "touch" ? 3 : 2;
      ++flagged;
    }
    if (!(dof >= 1) || !(chi2 > 0)) continue;
    const double ratio = chi2 / dof;
    const double p = ChiSquareUpperTail(chi2, dof);
    if (!(ratio > options.misfit_ratio && p < options.misfit_p_value)) continue;
    const bool prior = g.name == "depth-nuisance" || g.name == "board" ||
                       g.name == "arm-pose" || g.name == "depth-scale";
    std::ostringstream os;
    os << "unmodelled misfit: " << g.name << " residuals " << std::fixed
       << std::setprecision(1) << ratio << "x their "
       << (prior ? "prior" : "noise model") << " (chi^2/dof " << ratio << " on "
       << std::setprecision(0) << dof << " dof";
    if (flagged > 0)
      os << " without the " << flagged << " flagged outlier"
         << (flagged > 1 ? "s" : "");
    os << ", p " << std::scientific << std::setprecision(1) << p
       << "): " << MisfitCause(g.name, scale_estimated);
    warnings.push_back(os.str());
  }
  result->warnings.insert(result->warnings.begin(), warnings.begin(),
                          warnings.end());
}

// With the depth scale held at 0, the group tests above see its misfit
// spread thinly over corners, depth and nuisance priors (a fixed camera's
// 1.5 % scale error moves the camera along the ray and raises no group far
// enough). A targeted test: the same problem with the scale free, from this
// result and under its noise model; when that s is significant (Wald test,
// |s| above 3.29 sigma, p < 1e-3 two-sided, and above 0.5 %) the warning
// names it.
void WarnUnestimatedDepthScale(const Observations& obs,
                               const RefineOptions& options,
                               Calibration* result) {
  if (options.estimate_depth_scale || !options.use_depth ||
      options.max_iterations == 0 ||
      result->status != SolveStatus::kConverged || !obs.camera)
    return;
  RefineOptions probe = ResidualModel(obs, *result, options);
  probe.estimate_depth_scale = true;
  probe.compute_covariance = true;
  probe.scale_covariance_by_variance_factor = false;
  const Calibration with = RefineOnce(obs, *result, probe);
  if (!with.depth_scale || !(with.depth_scale->sigma > 0)) return;
  const double s = with.depth_scale->value, sigma = with.depth_scale->sigma;
  if (!(std::abs(s) > 3.29 * sigma && std::abs(s) > 0.005)) return;
  std::ostringstream os;
  os << "unmodelled misfit: depth scale: the depth reads " << std::fixed
     << std::setprecision(1) << std::abs(s) * 100 << " % "
     << (s > 0 ? "long" : "short") << " against the marker ("
     << std::abs(s) / sigma
     << " sigma), and this refinement held the scale at 0: a depth "
     << "scale error is likely; refine with the depth scale estimated "
        "(estimate_depth_scale) "
     << "or run Intel's on-chip calibration";
  result->warnings.insert(result->warnings.begin(), os.str());
}

}  // namespace

// With a camera or board on an arm, the recorded tip poses carry an error of
// unknown size, and the pixel sigma of a real target is rarely known: both
// are estimated by variance-component estimation (Helmert / Foerstner):
// solve, then for each group g scale sigma_g^2 by chi2_g / r_g (r_g its
// redundancy), and repeat until every factor is within 5 % of 1.
Calibration Refine(const Observations& obs, const Calibration& seed,
                   const RefineOptions& options_in) {
  const RefineOptions options = WithDeclaredTargetPoseSigma(obs, options_in);
  const bool estimate_target_pose =
      NumViewsWithTargetPose(obs) > 0 &&
      !(obs.camera && obs.camera->target_pose_sigma);
  const Rig rig = Rig::Of(obs);
  // A seed with the camera behind the board has no meaningful residuals (the
  // projections flip) and would hand non-finite Jacobians to the solver and
  // the covariance: refused here, whoever calls.
  const std::string behind = CameraBehindBoard(obs, seed);
  if (!behind.empty())
    throw CalibrationError(
        "the " + (seed.method.empty() ? std::string("seed") : seed.method) +
        " calibration " + behind);
  const bool arm_noise =
      rig.HasArmLink() && options.arm_pose_sigma_t > 0 &&
      options.arm_pose_sigma_r > 0 &&
      NumViewsWithArmPose(obs) >= options.min_views_for_noise_estimation;
  const bool target_noise =
      estimate_target_pose &&
      NumViewsWithTargetPose(obs) >= options.min_views_for_noise_estimation;
  if (!options.estimate_noise || options.max_iterations == 0 ||
      !(arm_noise || target_noise)) {
    Calibration result = RefineOnce(obs, seed, options);
    WarnMisfits(obs, options, result.depth_scale.has_value(), &result);
    WarnPessimisticTouches(obs, options, &result);
    WarnUnestimatedDepthScale(obs, options, &result);
    if (result.noise) WarnImplausibleChain(obs, *result.noise, &result);
    return result;
  }

  const auto start = std::chrono::steady_clock::now();
  RefineOptions o = options;
  o.compute_covariance = false;
  // Every further camera's pixel scale, estimated on its own when its
  // views see the board from different poses (through an arm). The frames
  // of a camera that sees the board from one pose (fixed camera, fixed
  // board) repeat its detection errors, which the pose absorbs: their
  // scatter is the image noise only, and an estimate from it would claim
  // N independent detections; such a camera keeps its declared sigma, as
  // it does as the first camera of a session (no estimation without arm
  // poses).
  o.more_pixel_sigma_scales.resize(obs.more_cameras.size(),
                                   options.pixel_sigma_scale);
  std::vector<bool> pixel_estimable(obs.more_cameras.size());
  for (size_t k = 0; k < obs.more_cameras.size(); ++k)
    pixel_estimable[k] = Rig::Of(obs.CameraSlice(k)).HasArmLink();
  Calibration current = seed;
  bool settled = false;
  int rounds = 0;
  std::map<std::string, double> redundancy;  // group -> r_g of the last round
  constexpr int kMaxRounds = 10;
  for (; rounds < kMaxRounds && !settled; ++rounds) {
    CalibrationProblem problem(obs, current, o);
    problem.Build();
    const ceres::Solver::Summary summary = problem.Solve();
    if (!summary.IsSolutionUsable()) break;
    const auto vc = problem.VarianceComponents();
    settled = true;
    auto update = [&](const std::string& group, double* sigma,
                      double min_sigma) {
      auto it = vc.find(group);
      if (it == vc.end() || it->second.redundancy < 2) return;  // not estimable
      redundancy[group] = it->second.redundancy;
      const double f =
          std::clamp(it->second.chi2 / it->second.redundancy, 1e-4, 1e4);
      *sigma = std::max(*sigma * std::sqrt(f), min_sigma);
      if (std::abs(f - 1) > 0.05) settled = false;
    };
    update("pixel", &o.pixel_sigma_scale, 1e-3);
    for (size_t k = 0; k < o.more_pixel_sigma_scales.size(); ++k)
      if (pixel_estimable[k])
        update(PixelGroup(static_cast<int>(k + 1)),
               &o.more_pixel_sigma_scales[k], 1e-3);
    update("arm-pose-t", &o.arm_pose_sigma_t, 1e-7);
    update("arm-pose-r", &o.arm_pose_sigma_r, 1e-7);
    if (estimate_target_pose) {
      update("target-pose-t", &o.target_pose_sigma_t, 1e-7);
      update("target-pose-r", &o.target_pose_sigma_r, 1e-7);
    }
    Calibration next = problem.Result();
    next.method = seed.method;
    current = next;
  }
  // An estimated sigma^2 scatters like sigma^2 chi2(r) / r: a covariance
  // built on it is too small on average by E[r / chi2(r)] = r / (r - 2)
  // (the Student-t correction), which matters for the arm poses of a few
  // views. Each estimated group's variance takes that factor, so that the
  // covariance is honest over repeated recordings (tests/arm_chain_test.cc).
  o.compute_covariance = options.compute_covariance;
  auto inflate = [&](const std::string& group, double* sigma) {
    auto it = redundancy.find(group);
    if (it == redundancy.end()) return;
    *sigma *= std::sqrt(it->second / std::max(it->second - 2.0, 1.0));
  };
  const RefineOptions estimated = o;
  inflate("pixel", &o.pixel_sigma_scale);
  for (size_t k = 0; k < o.more_pixel_sigma_scales.size(); ++k)
    inflate(PixelGroup(static_cast<int>(k + 1)), &o.more_pixel_sigma_scales[k]);
  inflate("arm-pose-t", &o.arm_pose_sigma_t);
  inflate("arm-pose-r", &o.arm_pose_sigma_r);
  inflate("target-pose-t", &o.target_pose_sigma_t);
  inflate("target-pose-r", &o.target_pose_sigma_r);
  Calibration result = RefineOnce(obs, current, o);
  if (result.status == SolveStatus::kSeedFallback)
    return RefineOnce(obs, seed, options);
  // The noise model in the file: the estimates, and the sigmas the final
  // solve (and so the residuals and the covariance) used.
  NoiseModel noise = DeclaredNoise(obs, estimated);
  noise.estimated = true;
  noise.settled = settled;
  noise.rounds = rounds;
  noise.redundancy_pixel = redundancy["pixel"];
  noise.redundancy_arm_pose_t = redundancy["arm-pose-t"];
  noise.redundancy_arm_pose_r = redundancy["arm-pose-r"];
  const NoiseModel used = DeclaredNoise(obs, o);
  noise.model_corner_sigma_px = used.corner_sigma_px;
  noise.model_arm_pose_sigma_t = used.arm_pose_sigma_t;
  noise.model_arm_pose_sigma_r = used.arm_pose_sigma_r;
  noise.redundancy_target_pose_t = redundancy["target-pose-t"];
  noise.redundancy_target_pose_r = redundancy["target-pose-r"];
  noise.model_target_pose_sigma_t = used.target_pose_sigma_t;
  noise.model_target_pose_sigma_r = used.target_pose_sigma_r;
  result.noise = noise;
  result.warnings.insert(
      result.warnings.begin(),
      std::string(settled ? "noise estimated from the residuals"
                          : "noise estimation did not settle") +
          " (" + std::to_string(rounds) + " rounds): corner/dot 1-sigma " +
          Fixed(noise.corner_sigma_px, 3) + " px, arm pose 1-sigma " +
          Fixed(noise.arm_pose_sigma_t * 1e3, 3) + " mm, " +
          Fixed(noise.arm_pose_sigma_r * 180 / M_PI, 4) + " deg per axis" +
          " (redundancy " + Fixed(noise.redundancy_arm_pose_t, 1) + " and " +
          Fixed(noise.redundancy_arm_pose_r, 1) +
          (target_noise
               ? "; target pose 1-sigma " +
                     Fixed(noise.target_pose_sigma_t * 1e3, 3) + " mm, " +
                     Fixed(noise.target_pose_sigma_r * 180 / M_PI, 4) +
                     " deg per axis (redundancy " +
                     Fixed(noise.redundancy_target_pose_t, 1) + " and " +
                     Fixed(noise.redundancy_target_pose_r, 1) + ")"
               : std::string()) +
          "; covariances include the uncertainty of these estimates)");
  WarnMisfits(obs, options, result.depth_scale.has_value(), &result);
  WarnPessimisticTouches(obs, options, &result);
  WarnUnestimatedDepthScale(obs, options, &result);
  WarnImplausibleChain(obs, noise, &result);
  result.solver_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return result;
}

}  // namespace touchcal
