// refine-calibration: a recorded session in, a calibration file out.
//
//   refine-calibration --session DIR [--method
//   refined|closed-form|kabsch|opencv-<name>]
//                      [--output FILE [--force]] [--allow_output_in_session]
//                      [--loss huber|cauchy|soft-l1|none]
//                      [--exclude ARM:DOT_ID|ARM:top[,...]]...
//
// Without --output the calibration file goes to stdout; the summary always
// goes to stderr. The output is checked before any work (an existing file
// needs --force, the session folder needs --allow_output_in_session, the
// session's own files are never replaced) and written atomically. Exit
// codes: docs/tools.md (0 ok, 2 usage or refused output, 3 invalid input,
// 4 calibration failed, 1 internal error), via RunToolMain.
#include <gflags/gflags.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/methods.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/rig.h"
#include "touchcal/session.h"
#include "touchcal/summary.h"
#include "touchcal/tool_main.h"

DEFINE_string(session, "", "session folder (containing session.yaml)");
DEFINE_string(method, "refined",
              "refined, closed-form, kabsch, mono, (stereo camera) "
              "stereo-triangulation, or (arm-mounted camera) opencv-tsai, "
              "opencv-park, opencv-horaud, opencv-andreff, opencv-daniilidis, "
              "opencv-shah, opencv-li");
DEFINE_string(output, "", "calibration file to write (default: stdout)");
DEFINE_bool(force, false, "overwrite an existing output file");
DEFINE_bool(allow_output_in_session, false,
            "allow writing the output inside the session folder");
DEFINE_string(loss, "huber",
              "robust loss of the refinement: huber, cauchy, soft-l1, none");
DEFINE_double(loss_scale, 3.0, "robust loss scale, in sigmas");
DEFINE_double(outlier_threshold, 4.0, "flag residuals above this many sigmas");
DEFINE_bool(use_depth, true, "use the depth points in the refinement");
DEFINE_bool(covariance, true, "compute the covariance");
DEFINE_double(arm_pose_sigma_mm, 1.0,
              "camera or board on an arm: prior 1-sigma of each recorded tip "
              "pose's translation error, mm per axis (0 = poses exact)");
DEFINE_double(arm_pose_sigma_deg, 2.0e-3 * 180 / M_PI,
              "camera or board on an arm: prior 1-sigma of each recorded tip "
              "pose's rotation error, deg per axis (0 = poses exact)");
DEFINE_bool(estimate_noise, true,
            "camera or board on an arm: estimate the arm-pose and pixel "
            "sigmas from the residuals (variance components)");
DEFINE_bool(estimate_depth_scale, true,
            "estimate the depth scale error of the camera (an uncalibrated "
            "RealSense reads up to +-2 % long or short); false holds it at 0");
DEFINE_double(depth_scale_prior_percent, 3.0,
              "1-sigma prior of the depth scale error, in percent");
DEFINE_double(depth_static_fraction, 0.75,
              "share of the depth field's prior that is the same in every "
              "view of one camera pose (0: independent per view, 1: static)");
DEFINE_bool(quiet, false, "no summary on stderr");
DEFINE_string(exclude, "",
              "touches to leave out, ARM:DOT_ID (a dot id of the board) or "
              "ARM:top; comma-separated, and the flag may be repeated (e.g. "
              "--exclude PSM1:3 --exclude PSM2:top)");

namespace {

using namespace touchcal;

// Command-line values the library would only reject after the (slow)
// observation step, or with a less helpful message.
void CheckFlagValues(const Session& session) {
  const bool carried = Rig::Of(session).HasArmLink();
  const auto method = FindMethod(FLAGS_method);
  if (!method)
    throw UsageError("--method: '" + FLAGS_method +
                     "' is not a method; expected one of " + MethodNameList());
  if (IsHandEye(*method) && !carried) {
    throw UsageError("--method " + FLAGS_method +
                     ": the OpenCV hand-eye methods need a camera or a board "
                     "carried by an arm, and this session's camera and board "
                     "are fixed; use refined, closed-form, kabsch or mono");
  }
  if (*method == Method::kStereoTriangulation &&
      !(session.camera && session.camera->IsStereo())) {
    throw UsageError(
        "--method stereo-triangulation needs a stereo camera (a "
        "right eye: camera right: in session.yaml), and this "
        "session's camera has one eye");
  }
  if (FLAGS_loss != "huber" && FLAGS_loss != "cauchy" &&
      FLAGS_loss != "soft-l1" && FLAGS_loss != "none") {
    throw UsageError("--loss: '" + FLAGS_loss +
                     "' is not a loss; expected huber, cauchy, soft-l1 or "
                     "none");
  }
  if (!(FLAGS_loss_scale > 0) || !std::isfinite(FLAGS_loss_scale)) {
    throw UsageError("--loss_scale: expected a positive number of sigmas");
  }
  if (!(FLAGS_outlier_threshold > 0) ||
      !std::isfinite(FLAGS_outlier_threshold)) {
    throw UsageError(
        "--outlier_threshold: expected a positive number of sigmas");
  }
}

// The --exclude values (the flag may be repeated), parsed before any work.
std::vector<TouchSelector> ExcludeSelectors(
    const std::vector<std::string>& values) {
  std::vector<TouchSelector> selectors;
  for (const std::string& v : values) {
    try {
      for (const TouchSelector& s : ParseTouchSelectors(v, "--exclude"))
        selectors.push_back(s);
    } catch (const InputError& e) {
      throw UsageError(e.what());
    }
  }
  return selectors;
}

int Run(int argc, char** argv) {
  const std::vector<TouchSelector> exclude =
      ExcludeSelectors(TakeRepeatedFlag("exclude", &argc, &argv));
  ParseToolFlags(
      "refine-calibration --session DIR [--method M] [--output FILE "
      "[--force]] [--allow_output_in_session] [--exclude ARM:DOT_ID|ARM:top]",
      &argc, &argv);
  // "-" is stdout, as no --output.
  if (IsStdoutOutput(FLAGS_output)) FLAGS_output.clear();
  if (FLAGS_session.empty()) {
    throw UsageError(
        "--session is required: the session folder (or its "
        "session.yaml)");
  }
  if (FLAGS_output.empty() && FLAGS_force) {
    throw UsageError("--force without --output: nothing to overwrite");
  }
  // Refuse an existing output before reading anything, then again with the
  // session's own files known.
  const std::filesystem::path session_dir = SessionFolderOf(FLAGS_session);
  if (!FLAGS_output.empty()) {
    CheckToolOutput(FLAGS_output, session_dir, FLAGS_force,
                    FLAGS_allow_output_in_session);
  }
  const Session session = LoadSession(FLAGS_session);
  if (!FLAGS_output.empty()) {
    CheckToolOutput(FLAGS_output, session.dir, FLAGS_force,
                    FLAGS_allow_output_in_session, SessionInputFiles(session));
  }
  CheckFlagValues(session);
  PipelineOptions options;
  options.method = ParseMethod(FLAGS_method, "--method");
  options.refine.loss = ParseLoss(FLAGS_loss, "--loss");
  options.refine.loss_scale_sigmas = FLAGS_loss_scale;
  options.refine.outlier_threshold_sigmas = FLAGS_outlier_threshold;
  options.refine.use_depth = FLAGS_use_depth;
  options.refine.compute_covariance = FLAGS_covariance;
  if (!(FLAGS_arm_pose_sigma_mm >= 0) || !(FLAGS_arm_pose_sigma_deg >= 0))
    throw UsageError(
        "--arm_pose_sigma_mm and --arm_pose_sigma_deg must be >= 0");
  options.refine.arm_pose_sigma_t = FLAGS_arm_pose_sigma_mm * 1e-3;
  options.refine.arm_pose_sigma_r = FLAGS_arm_pose_sigma_deg * M_PI / 180;
  options.refine.estimate_noise = FLAGS_estimate_noise;
  if (!(FLAGS_depth_scale_prior_percent > 0) ||
      !(FLAGS_depth_scale_prior_percent <= 50))
    throw UsageError("--depth_scale_prior_percent must be in (0, 50]");
  if (!(FLAGS_depth_static_fraction >= 0) ||
      !(FLAGS_depth_static_fraction <= 1))
    throw UsageError("--depth_static_fraction must be in [0, 1]");
  options.refine.estimate_depth_scale = FLAGS_estimate_depth_scale;
  options.refine.depth_scale_prior = FLAGS_depth_scale_prior_percent / 100;
  options.refine.depth_static_fraction = FLAGS_depth_static_fraction;
  Observations obs = Observe(session, options.observe);
  if (!exclude.empty()) ExcludeTouches(&obs, exclude);
  Calibration calibration = CalibrateObservations(obs, options);
  calibration.session_fingerprint = SessionFingerprint(session);
  if (!FLAGS_quiet) std::cerr << FormatSummary(calibration);
  if (FLAGS_output.empty()) {
    std::cout << CalibrationToYaml(calibration) << std::flush;
    if (!std::cout) throw OutputError("cannot write to stdout");
  } else {
    // Atomic: a temporary file beside the output, then a rename.
    SaveCalibration(calibration, FLAGS_output, FLAGS_force);
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("refine-calibration",
                               [&] { return Run(argc, argv); });
}
