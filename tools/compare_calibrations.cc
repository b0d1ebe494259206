// compare-calibrations: runs (or loads) calibration methods on one session
// and prints, for each, the errors against a ground truth, the residuals,
// leave-one-dot-out cross-validation and the paper's three checks, every
// number next to the value its covariance predicts (docs/reports.md).
//
//   compare-calibrations --session DIR [--truth ground_truth.yaml]
//       [--methods closed-form,kabsch,opencv-park,refined|none]
//       [--calibrations a.yaml,b.yaml] [--format table|csv|json|markdown]
//       [--output FILE [--force]] [--allow_output_in_session]
//       [--cross_validation=false] [--draws 1000]
//       [--exclude ARM:DOT_ID|ARM:top[,...]]...
//
// The table goes to stdout (or --output, checked before any work and
// written atomically); notes go to stderr. Exit codes: docs/tools.md (0 ok,
// 2 usage or refused output, 3 invalid input, 4 no method could calibrate
// the session, 1 internal error), via RunToolMain.
#include <gflags/gflags.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/compare.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/input_checks.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

DEFINE_string(session, "", "session folder (containing session.yaml)");
DEFINE_string(truth, "", "ground-truth calibration file (optional)");
DEFINE_string(methods, "",
              "comma-separated methods to run (default: closed-form, kabsch, "
              "mono and stereo-triangulation with a stereo camera, "
              "opencv-park when it applies, refined; none: only the "
              "--calibrations files); methods that do not apply to the "
              "session are skipped with a note");
DEFINE_string(calibrations, "",
              "comma-separated calibration files to compare as well (in "
              "addition to --methods)");
DEFINE_string(format, "table", "table, csv, json or markdown");
DEFINE_string(output, "", "file to write (default: stdout)");
DEFINE_bool(
    force, false,
    "overwrite an existing output file; also compare --calibrations whose "
    "session fingerprint is not this session's (with a warning)");
DEFINE_bool(allow_output_in_session, false,
            "allow writing the output inside the session folder");
DEFINE_bool(cross_validation, true,
            "leave-one-dot-out cross-validation (recalibrates once per dot)");
DEFINE_int32(draws, 1000,
             "draws of the covariance for the predicted max / std numbers");
DEFINE_string(exclude, "",
              "touches to leave out, ARM:DOT_ID (a dot id of the board) or "
              "ARM:top; comma-separated, and the flag may be repeated (e.g. "
              "--exclude PSM1:3 --exclude PSM2:top)");

namespace {

using namespace touchcal;
namespace fs = std::filesystem;

const char kUsage[] =
    "compare-calibrations --session DIR [--truth FILE] [--methods a,b|none] "
    "[--calibrations a.yaml,b.yaml] [--format table|csv|json|markdown] "
    "[--output FILE [--force]] [--allow_output_in_session] "
    "[--cross_validation=false] [--draws N] "
    "[--exclude ARM:DOT_ID|ARM:top[,...]]";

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
  ParseToolFlags(kUsage, &argc, &argv);
  // "-" is stdout, as no --output.
  if (IsStdoutOutput(FLAGS_output)) FLAGS_output.clear();
  if (FLAGS_session.empty()) {
    throw UsageError(
        "--session is required: the session folder (or its "
        "session.yaml)");
  }
  if (FLAGS_format != "table" && FLAGS_format != "csv" &&
      FLAGS_format != "json" && FLAGS_format != "markdown") {
    throw UsageError("--format: '" + FLAGS_format +
                     "' is not a format; expected table, csv, json or "
                     "markdown");
  }
  // (--force without --output only lets --calibrations of another session
  // through.)
  if (FLAGS_draws < 10) {
    throw UsageError("--draws: expected at least 10");
  }
  // --methods none: no method, only the --calibrations files.
  const bool no_methods = FLAGS_methods == "none";
  const std::vector<std::string> methods =
      no_methods ? std::vector<std::string>{} : SplitFlagList(FLAGS_methods);
  const auto known = KnownMethods();
  for (const auto& m : methods) {
    if (m == "none") {
      throw UsageError("--methods: 'none' cannot be combined with methods");
    }
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw UsageError("--methods: '" + m +
                       "' is not a method; expected one of " + list);
    }
  }
  const std::vector<std::string> files = SplitFlagList(FLAGS_calibrations);
  if (no_methods && files.empty()) {
    throw UsageError(
        "--methods none leaves nothing to compare: give "
        "--calibrations FILES");
  }

  // Refuse the output before reading anything, then again with every input
  // known (the session's files, the truth and the calibration files).
  if (!FLAGS_output.empty()) {
    CheckToolOutput(FLAGS_output, SessionFolderOf(FLAGS_session), FLAGS_force,
                    FLAGS_allow_output_in_session);
  }
  const Session session = LoadSession(FLAGS_session);
  if (!FLAGS_output.empty()) {
    std::vector<fs::path> inputs = SessionInputFiles(session);
    if (!FLAGS_truth.empty()) inputs.push_back(FLAGS_truth);
    for (const auto& f : files) inputs.push_back(f);
    CheckToolOutput(FLAGS_output, session.dir, FLAGS_force,
                    FLAGS_allow_output_in_session, inputs);
  }

  CompareOptions options;
  for (const auto& file : files) {
    Calibration cal = LoadCalibration(file);
    // Never judge a calibration against another session's data.
    const std::string mismatch =
        CheckSessionFingerprint(session, cal, file, FLAGS_force);
    if (!mismatch.empty())
      std::cerr << "compare-calibrations: warning: " << mismatch << "\n";
    options.calibrations.push_back(
        {fs::path(file).filename().string(), std::move(cal)});
  }
  if (!FLAGS_truth.empty()) options.truth = LoadCalibration(FLAGS_truth);
  options.cross_validation = FLAGS_cross_validation;
  options.draws = FLAGS_draws;
  Observations obs = Observe(session, options.pipeline.observe);
  // A calibration that puts the camera behind the board is refused (exit 3)
  // before anything is evaluated under it.
  for (size_t i = 0; i < files.size(); ++i)
    CheckCalibrationGeometry(obs, options.calibrations[i].second, files[i]);
  if (options.truth) CheckCalibrationGeometry(obs, *options.truth, FLAGS_truth);
  // The --calibrations files are compared as well as the methods: without
  // --methods, the default ones (CompareCalibrations itself would run none
  // next to files).
  options.methods =
      FLAGS_methods.empty() ? DefaultCompareMethods(obs) : methods;
  if (!exclude.empty()) {
    ExcludeTouches(&obs, exclude);
    std::string list;
    for (const auto& e : obs.excluded_touches)
      list += (list.empty() ? "" : ", ") + e;
    std::cerr << "note: touches left out: " << list << "\n";
  }
  CompareResult result = CompareCalibrations(obs, options);
  result.session_name = session.name.empty() ? FLAGS_session : session.name;
  for (const auto& n : result.notes) std::cerr << "note: " << n << "\n";
  const std::string text = FormatCompare(result, FLAGS_format);
  if (FLAGS_output.empty()) {
    std::cout << text << std::flush;
    if (!std::cout) throw OutputError("cannot write to stdout");
  } else {
    WriteFileAtomic(FLAGS_output, text, FLAGS_force);
    std::cerr << "wrote " << FLAGS_output << "\n";
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("compare-calibrations",
                               [&] { return Run(argc, argv); });
}
