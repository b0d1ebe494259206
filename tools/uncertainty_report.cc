// uncertainty-report: one self-contained HTML page about a calibration's
// uncertainty on its session, plus the reprojection overlay PNG
// (docs/reports.md).
//
//   uncertainty-report --session DIR --calibration FILE --output report.html
//                      [--overlay overlay.png] [--force]
//                      [--allow_output_in_session] [--advice=false]
//                      [--overlay_view N] [--tolerance-mm 2]
//
// The overlay defaults to the report's name with .png. Both outputs are
// checked before any work (an existing file needs --force, the session
// folder needs --allow_output_in_session, an input is never replaced) and
// written atomically, as one output: both land or neither. Exit codes: docs/tools.md, via RunToolMain.
#include <gflags/gflags.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "touchcal/pipeline.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/input_checks.h"
#include "touchcal/observations.h"
#include "touchcal/png_io.h"
#include "touchcal/report.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

DEFINE_string(session, "", "session folder (containing session.yaml)");
DEFINE_string(calibration, "", "calibration file (touchcal-calibration/1)");
DEFINE_string(output, "", "HTML file to write");
DEFINE_string(overlay, "",
              "overlay PNG to write (default: the output with .png)");
DEFINE_bool(force, false,
            "overwrite existing outputs; also report on a calibration whose session "
            "fingerprint is not this session's (with a warning)");
DEFINE_bool(allow_output_in_session, false,
            "allow writing the outputs inside the session folder");
DEFINE_bool(advice, true, "estimate which extra observations help most");
DEFINE_int32(overlay_view, -1, "view of the overlay (-1: first usable view)");
DEFINE_double(tolerance_mm, 2.0,
              "the verdict box's tolerance: PASS when a pair's 95% "
              "point-transfer bound over the workspace is within it, mm");

namespace {

using namespace touchcal;
namespace fs = std::filesystem;

const char kUsage[] =
    "uncertainty-report --session DIR --calibration FILE --output report.html "
    "[--overlay overlay.png] [--force] [--allow_output_in_session] "
    "[--advice=false] [--overlay_view N] [--tolerance-mm 2]";

fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : c.lexically_normal();
}

int Run(int argc, char** argv) {
  ParseToolFlags(kUsage, &argc, &argv);
  if (FLAGS_session.empty())
    throw UsageError("--session is required: the session folder (or its "
                     "session.yaml)");
  if (FLAGS_calibration.empty())
    throw UsageError("--calibration is required: the calibration file");
  if (FLAGS_output.empty())
    throw UsageError("--output is required: the HTML file to write");
  const fs::path output = FLAGS_output;
  const fs::path overlay = FLAGS_overlay.empty()
                               ? fs::path(output).replace_extension(".png")
                               : fs::path(FLAGS_overlay);
  if (Canonical(overlay) == Canonical(output))
    throw UsageError("--overlay and --output name the same file");

  // Refuse either output before reading anything, then again with every
  // input known.
  for (const fs::path& p : {output, overlay})
    CheckToolOutput(p, SessionFolderOf(FLAGS_session), FLAGS_force,
                    FLAGS_allow_output_in_session, {FLAGS_calibration});
  const Session session = LoadSession(FLAGS_session);
  std::vector<fs::path> inputs = SessionInputFiles(session);
  inputs.push_back(FLAGS_calibration);
  for (const fs::path& p : {output, overlay})
    CheckToolOutput(p, session.dir, FLAGS_force,
                    FLAGS_allow_output_in_session, inputs);

  if (FLAGS_overlay_view >= static_cast<int>(session.views.size()))
    throw UsageError("--overlay_view " + std::to_string(FLAGS_overlay_view) +
                     ": the session has " +
                     std::to_string(session.views.size()) + " views");
  if (!(FLAGS_tolerance_mm > 0) || !std::isfinite(FLAGS_tolerance_mm))
    throw UsageError("--tolerance-mm " + std::to_string(FLAGS_tolerance_mm) +
                     ": must be a positive number of mm");
  const Calibration calibration = LoadCalibration(FLAGS_calibration);
  // Never judge a calibration against another session's data.
  const std::string mismatch =
      CheckSessionFingerprint(session, calibration, FLAGS_calibration, FLAGS_force);
  if (!mismatch.empty()) std::cerr << "uncertainty-report: warning: " << mismatch << "\n";
  const Observations obs = Observe(session);
  // Refused (exit 3) before the analysis: a camera behind the board has no
  // meaningful residuals or covariance.
  CheckCalibrationGeometry(obs, calibration, FLAGS_calibration);
  ReportOptions options;
  options.calibration_label = fs::path(FLAGS_calibration).filename().string();
  options.include_advice = FLAGS_advice;
  options.overlay_view = FLAGS_overlay_view;
  options.tolerance_m = FLAGS_tolerance_mm * 1e-3;
  options.session_fingerprint = SessionFingerprint(session);
  const UncertaintyReport report =
      BuildUncertaintyReport(session, obs, calibration, options);
  // The page and its PNG are one output: both are written to temporaries
  // first and renamed in only when both are complete, so that a full disk
  // leaves neither (WriteFilesAtomic).
  std::vector<std::pair<fs::path, std::string>> files;
  if (!report.overlay.empty()) {
    const std::vector<unsigned char> png = EncodePng(report.overlay);
    files.emplace_back(overlay, std::string(png.begin(), png.end()));
  }
  files.emplace_back(output, report.html);
  WriteFilesAtomic(files, FLAGS_force);
  if (!report.overlay.empty())
    std::cerr << "wrote " << output.string() << " and " << overlay.string()
              << "\n";
  else
    std::cerr << "wrote " << output.string() << " (no camera: no overlay)\n";
  for (const auto& t : report.tolerance) {
    char line[256];
    std::snprintf(line, sizeof(line),
                  "  %s %s (%s): 95%% bound %.2f mm %s %.2f mm\n",
                  t.pass ? "PASS" : "FAIL", t.pair.c_str(), t.what.c_str(),
                  t.bound_m * 1e3, t.pass ? "<=" : ">", t.tolerance_m * 1e3);
    std::cerr << line;
  }
  for (const auto& v : report.verdicts) std::cerr << "  " << v << "\n";
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("uncertainty-report",
                               [&] { return Run(argc, argv); });
}
