// refine-calibration: a recorded session in, a calibration file out.
//
//   refine-calibration --session DIR [--method refined|closed-form|kabsch|opencv-<name>]
//                      [--output FILE [--force]] [--loss huber|cauchy|none]
//
// Without --output the calibration file goes to stdout; the summary always
// goes to stderr. Exit codes: docs/tools.md (0 ok, 2 usage, 3 invalid
// input, 4 calibration failed).
#include <gflags/gflags.h>

#include <filesystem>
#include <iostream>

#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"
#include "touchcal/summary.h"

DEFINE_string(session, "", "session folder (containing session.yaml)");
DEFINE_string(method, "refined",
              "refined, closed-form, kabsch, or (arm-mounted camera) opencv-tsai, "
              "opencv-park, opencv-horaud, opencv-andreff, opencv-daniilidis, "
              "opencv-shah, opencv-li");
DEFINE_string(output, "", "calibration file to write (default: stdout)");
DEFINE_bool(force, false, "overwrite an existing output file");
DEFINE_bool(allow_output_in_session, false,
            "allow writing the output inside the session folder");
DEFINE_string(loss, "huber", "robust loss of the refinement: huber, cauchy, soft-l1, none");
DEFINE_double(loss_scale, 3.0, "robust loss scale, in sigmas");
DEFINE_double(outlier_threshold, 4.0, "flag residuals above this many sigmas");
DEFINE_bool(use_depth, true, "use the depth points in the refinement");
DEFINE_bool(covariance, true, "compute the covariance");
DEFINE_bool(quiet, false, "no summary on stderr");

int main(int argc, char** argv) {
  gflags::SetUsageMessage("refine-calibration --session DIR [--output FILE]");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  using namespace touchcal;
  if (FLAGS_session.empty() || argc > 1) {
    std::cerr << "usage: refine-calibration --session DIR [--method M] [--output FILE]\n";
    return kExitUsage;
  }
  try {
    const Session session = LoadSession(FLAGS_session);
    if (!FLAGS_output.empty()) {
      if (!FLAGS_allow_output_in_session) CheckOutputOutsideSession(FLAGS_output, session.dir);
      if (std::filesystem::exists(FLAGS_output) && !FLAGS_force)
        throw OutputError(FLAGS_output + ": exists; pass --force to overwrite it");
    }
    PipelineOptions options;
    options.method = FLAGS_method;
    options.refine.loss = FLAGS_loss;
    options.refine.loss_scale_sigmas = FLAGS_loss_scale;
    options.refine.outlier_threshold_sigmas = FLAGS_outlier_threshold;
    options.refine.use_depth = FLAGS_use_depth;
    options.refine.compute_covariance = FLAGS_covariance;
    const Calibration calibration = CalibrateSession(session, options);
    if (!FLAGS_quiet) std::cerr << FormatSummary(calibration);
    if (FLAGS_output.empty()) {
      std::cout << CalibrationToYaml(calibration);
    } else {
      SaveCalibration(calibration, FLAGS_output, FLAGS_force);
    }
    return kExitOk;
  } catch (const InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitInvalidInput;
  } catch (const CalibrationError& e) {
    std::cerr << "calibration failed: " << e.what() << "\n";
    return kExitCalibrationFailed;
  } catch (const OutputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return kExitFailure;
  }
}
