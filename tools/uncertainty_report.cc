// uncertainty-report: one self-contained HTML page about a calibration's
// uncertainty on its session, plus the reprojection overlay PNG
// (docs/reports.md).
//
//   uncertainty-report --session DIR --calibration FILE --output report.html
//                      [--overlay overlay.png] [--force]
//                      [--allow_output_in_session] [--advice=false]
//                      [--overlay_view N] [--tolerance_mm 2]
//
// The overlay defaults to the report's name with .png. A session with
// several cameras or a stereo camera gets one more PNG per camera and eye
// beside it: <overlay stem>-<camera>.png for a further camera's (left)
// image and <overlay stem>-<camera>-right.png for a right eye (e.g.
// report-endoscope-right.png, report-d435.png). Every output is checked
// before any work (an existing file needs --force, the session folder needs
// --allow_output_in_session, an input is never replaced) and written
// atomically, as one output: all land or none. Exit codes: docs/tools.md, via
// RunToolMain.
#include <gflags/gflags.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/input_checks.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/png_io.h"
#include "touchcal/report.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

DEFINE_string(session, "", "session folder (containing session.yaml)");
DEFINE_string(calibration, "", "calibration file (touchcal-calibration/1)");
DEFINE_string(output, "", "HTML file to write");
DEFINE_string(overlay, "",
              "overlay PNG to write (default: the output with .png); the "
              "other cameras and eyes get <stem>-<camera>.png and "
              "<stem>-<camera>-right.png beside it");
DEFINE_bool(
    force, false,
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
    "[--advice=false] [--overlay_view N] [--tolerance_mm 2]";

// The overlay file of a camera and eye: the main overlay's stem with the
// report's suffix (ReportOverlay::file_suffix).
fs::path OverlayPath(const fs::path& main, const std::string& suffix) {
  return main.parent_path() /
         (main.stem().string() + suffix + main.extension().string());
}

fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : c.lexically_normal();
}

int Run(int argc, char** argv) {
  ParseToolFlags(kUsage, &argc, &argv);
  if (FLAGS_session.empty())
    throw UsageError(
        "--session is required: the session folder (or its "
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
  // Every overlay the session can give (the report names the same files).
  std::vector<fs::path> outputs = {output, overlay};
  const std::vector<const Camera*> cameras = session.Cameras();
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (c > 0) outputs.push_back(OverlayPath(overlay, "-" + cameras[c]->name));
    if (cameras[c]->right)
      outputs.push_back(
          OverlayPath(overlay, "-" + cameras[c]->name + "-right"));
  }
  for (size_t i = 2; i < outputs.size(); ++i)
    if (Canonical(outputs[i]) == Canonical(output))
      throw UsageError("the overlay " + outputs[i].string() +
                       " would replace --output");
  for (const fs::path& p : outputs)
    CheckToolOutput(p, session.dir, FLAGS_force, FLAGS_allow_output_in_session,
                    inputs);

  if (FLAGS_overlay_view >= static_cast<int>(session.views.size()))
    throw UsageError("--overlay_view " + std::to_string(FLAGS_overlay_view) +
                     ": the session has " +
                     std::to_string(session.views.size()) + " views");
  if (!(FLAGS_tolerance_mm > 0) || !std::isfinite(FLAGS_tolerance_mm))
    throw UsageError("--tolerance-mm " + std::to_string(FLAGS_tolerance_mm) +
                     ": must be a positive number of mm");
  const Calibration calibration = LoadCalibration(FLAGS_calibration);
  // Never judge a calibration against another session's data.
  const std::string mismatch = CheckSessionFingerprint(
      session, calibration, FLAGS_calibration, FLAGS_force);
  if (!mismatch.empty())
    std::cerr << "uncertainty-report: warning: " << mismatch << "\n";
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
  for (const ReportOverlay& o : report.overlays) {
    const std::vector<unsigned char> png = EncodePng(o.image);
    files.emplace_back(OverlayPath(overlay, o.file_suffix),
                       std::string(png.begin(), png.end()));
  }
  files.emplace_back(output, report.html);
  WriteFilesAtomic(files, FLAGS_force);
  if (!report.overlays.empty()) {
    std::cerr << "wrote " << output.string() << " and "
              << files[0].first.string();
    for (size_t i = 1; i + 1 < files.size(); ++i)
      std::cerr << ", " << files[i].first.string();
    std::cerr << "\n";
  } else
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
  // A FAIL verdict is a result, not an error: the report is written, and
  // the exit code says so (docs/tools.md).
  for (const auto& t : report.tolerance)
    if (!t.pass) {
      std::cerr << "uncertainty-report: FAIL: a 95% bound exceeds "
                   "--tolerance-mm "
                << FLAGS_tolerance_mm << " (exit " << kExitToleranceFailed
                << ")\n";
      return kExitToleranceFailed;
    }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("uncertainty-report",
                               [&] { return Run(argc, argv); });
}
