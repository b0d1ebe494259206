// study-accuracy: Monte-Carlo accuracy of every calibration method on
// simulated sessions, against the Cramér-Rao bound (include/touchcal/study.h).
//
//   study-accuracy [--scenario NAME|FILE[,NAME|FILE...]] [--seeds 100]
//                  [--first_seed 1] [--sweep none|touch-noise|dots|views|
//                  outlier|depth-scale|misregistration|stereo-baseline]
//                  [--values v1,v2,...] [--methods m1,m2,...]
//                  [--format table|markdown|csv] [--output FILE [--force]]
//                  [--csv FILE] [--raw FILE] [--plot FILE.svg] [--threads 1]
//                  [--quiet]
//
// Deterministic: the same scenario, seeds and methods give the same numbers
// (whatever --threads). A progress line goes to stderr on long runs.
// Exit codes: docs/tools.md (0 ok, 2 usage or refused output, 3 invalid
// scenario, 4 a simulation or solve failed, 1 internal error), via
// RunToolMain.
#include <gflags/gflags.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/methods.h"
#include "touchcal/study.h"
#include "touchcal/tool_main.h"

DEFINE_string(scenario, "paper-fixed-camera",
              "comma-separated built-in scenario names or scenario YAML files");
DEFINE_int32(seeds, 100, "simulated sessions per scenario (and sweep value)");
DEFINE_uint64(first_seed, 1, "seed i uses std::mt19937(first_seed + i)");
DEFINE_string(sweep, "none",
              "none, touch-noise, dots, views, outlier, depth-scale, "
              "misregistration or stereo-baseline (a stereo camera's "
              "baseline)");
DEFINE_string(values, "",
              "comma-separated sweep values (mm for touch-noise, outlier and "
              "stereo-baseline, counts for dots and views, % for depth-scale, "
              "px for misregistration); default: the built-in list");
DEFINE_string(methods, "",
              "comma-separated: closed-form, kabsch, mono, "
              "stereo-triangulation, opencv-<name>, opencv, refined, all; "
              "default: every applicable method");
DEFINE_string(format, "table", "table, markdown or csv");
DEFINE_string(output, "", "file to write (default: stdout)");
DEFINE_bool(force, false, "overwrite an existing --output / --raw file");
DEFINE_string(csv, "", "also write the summary as CSV to this file");
DEFINE_string(raw, "", "also write every seed's errors as CSV to this file");
DEFINE_string(plot, "",
              "with --sweep: also write an SVG plot to this file (RMS per "
              "method and the CRLB against the sweep value, a panel per "
              "metric)");
DEFINE_int32(threads, 1, "seeds in parallel (the same numbers, bit for bit)");
DEFINE_string(loss, "huber", "robust loss of the refinement");
DEFINE_bool(estimate_depth_scale, true,
            "refined estimates the depth scale error (false: held at 0, the "
            "model before it was a parameter)");
DEFINE_bool(quiet, false, "no progress line");

namespace {

using namespace touchcal;
using Clock = std::chrono::steady_clock;

std::vector<double> ParseValues(const std::string& s) {
  std::vector<double> values;
  for (const std::string& item : SplitFlagList(s)) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size())
      throw UsageError("--values: '" + item + "' is not a number");
    values.push_back(v);
  }
  return values;
}

// "point 2/5, seed 37/200, 12 s elapsed, ~20 s left" at most every second,
// after the first two seconds (short runs stay quiet).
class Progress {
 public:
  Progress(int total_seeds, bool enabled)
      : total_(total_seeds), enabled_(enabled), tty_(isatty(2)) {}
  void Update(const std::string& where, int done_total) {
    if (!enabled_) return;
    const double elapsed = Since(start_);
    if (elapsed < 2.0 || Since(last_) < 1.0) return;
    last_ = Clock::now();
    const double left = elapsed / done_total * (total_ - done_total);
    std::fprintf(stderr, "%s%s, %.0f s elapsed, ~%.0f s left%s",
                 tty_ ? "\r" : "", where.c_str(), elapsed, left,
                 tty_ ? "   " : "\n");
    printed_ = true;
  }
  void Finish() {
    if (!enabled_ || !printed_) return;
    std::fprintf(stderr, "%sdone in %.1f s\n", tty_ ? "\n" : "", Since(start_));
  }

 private:
  static double Since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  int total_;
  bool enabled_, tty_, printed_ = false;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_ = Clock::now() - std::chrono::hours(1);
};

std::string RawCsv(const std::vector<StudyResult>& results) {
  std::ostringstream os;
  os << "scenario,sweep,value,value_unit,seed,metric,unit,method,error,"
        "crlb\n";
  char buf[64];
  auto num = [&](double v) -> std::string {
    if (!std::isfinite(v)) return "";
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
  };
  for (const StudyResult& r : results)
    for (const StudyMetric& m : r.metrics) {
      const auto& crlb = r.crlb_per_seed.at(m.name);
      for (const std::string& method : r.methods) {
        const auto& e = r.errors.at(method).at(m.name);
        const auto [value, value_unit] = SplitSweepValue(r.sweep_value);
        for (size_t i = 0; i < e.size(); ++i)
          os << r.scenario << "," << r.sweep << "," << num(value) << ","
             << value_unit << "," << r.first_seed + i << ",\"" << m.name
             << "\"," << m.unit << "," << method << "," << num(e[i]) << ","
             << num(crlb[i]) << "\n";
      }
    }
  return os.str();
}

int Run(int argc, char** argv) {
  ParseToolFlags(
      "study-accuracy --scenario NAME|FILE --seeds N --sweep none|touch-noise|"
      "dots|views|outlier|depth-scale|misregistration|stereo-baseline "
      "--methods ... --format table|csv|markdown --output F --plot F.svg",
      &argc, &argv);
  // "-" is stdout, as no --output.
  if (IsStdoutOutput(FLAGS_output)) FLAGS_output.clear();
  if (FLAGS_seeds < 1) throw UsageError("--seeds: expected at least 1");
  if (FLAGS_threads < 1) throw UsageError("--threads: expected at least 1");
  if (FLAGS_format != "table" && FLAGS_format != "markdown" &&
      FLAGS_format != "csv")
    throw UsageError("--format: expected table, markdown or csv");
  const auto sweeps = SweepNames();
  if (std::find(sweeps.begin(), sweeps.end(), FLAGS_sweep) == sweeps.end())
    throw UsageError(
        "--sweep: expected none, touch-noise, dots, views, outlier, "
        "depth-scale, misregistration or stereo-baseline");
  if (!FLAGS_values.empty() && FLAGS_sweep == "none")
    throw UsageError("--values needs a --sweep");
  if (!FLAGS_plot.empty() && FLAGS_sweep == "none")
    throw UsageError(
        "--plot needs a --sweep (it plots against the sweep value)");
  if (FLAGS_output.empty() && FLAGS_raw.empty() && FLAGS_csv.empty() &&
      FLAGS_plot.empty() && FLAGS_force)
    throw UsageError(
        "--force without --output, --csv, --raw or --plot: nothing to "
        "overwrite");
  // Refused outputs cost nothing: checked before the run.
  for (const std::string& out :
       {FLAGS_output, FLAGS_raw, FLAGS_csv, FLAGS_plot})
    if (!out.empty()) CheckToolOutput(out, {}, FLAGS_force, false);
  const std::vector<std::string> scenarios = SplitFlagList(FLAGS_scenario);
  if (scenarios.empty())
    throw UsageError("--scenario: expected a name or a scenario file");
  const std::vector<double> values = ParseValues(FLAGS_values);
  std::vector<std::string> known = {"opencv", "all"};
  for (const MethodInfo& m : MethodTable()) known.push_back(m.name);
  for (const std::string& m : SplitFlagList(FLAGS_methods))
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      throw UsageError("--methods: '" + m + "' is not a method; expected " +
                       list);
    }

  StudyOptions options;
  options.seeds = FLAGS_seeds;
  options.first_seed = static_cast<unsigned>(FLAGS_first_seed);
  options.methods = SplitFlagList(FLAGS_methods);
  options.threads = FLAGS_threads;
  options.refine.loss = ParseLoss(FLAGS_loss, "--loss");
  options.refine.estimate_depth_scale = FLAGS_estimate_depth_scale;

  // Resolve everything first, so that a bad scenario fails before the run.
  std::vector<std::vector<SweepPoint>> plans;
  int total_seeds = 0;
  for (const std::string& name : scenarios) {
    const Scenario base = ResolveScenario(name);
    // Valid but implausible values: most likely a unit mistake.
    for (const std::string& w : ScenarioWarnings(base, name)) {
      std::cerr << "study-accuracy: warning: " << w << "\n";
    }
    plans.push_back(MakeSweep(base, FLAGS_sweep, values));
    total_seeds += static_cast<int>(plans.back().size()) * FLAGS_seeds;
  }
  const int total_points = total_seeds / FLAGS_seeds;

  Progress progress(total_seeds, !FLAGS_quiet);
  std::vector<StudyResult> results;
  int point = 0, seeds_before = 0;
  for (const auto& sweep : plans)
    for (const SweepPoint& p : sweep) {
      ++point;
      std::string where = p.scenario.name;
      if (!p.label.empty()) where += " " + p.label;
      if (total_points > 1)
        where = "point " + std::to_string(point) + "/" +
                std::to_string(total_points) + " (" + where + ")";
      options.progress = [&](int done, int n) {
        progress.Update(
            where + ", seed " + std::to_string(done) + "/" + std::to_string(n),
            seeds_before + done);
      };
      StudyResult r = RunStudy(p.scenario, options);
      r.sweep = FLAGS_sweep;
      r.sweep_value = p.label;
      results.push_back(std::move(r));
      seeds_before += FLAGS_seeds;
    }
  progress.Finish();

  const std::string text = FormatStudy(results, FLAGS_format);
  if (FLAGS_output.empty()) {
    std::cout << text << std::flush;
    if (!std::cout) throw OutputError("cannot write to stdout");
  } else {
    WriteFileAtomic(FLAGS_output, text, FLAGS_force);
  }
  if (!FLAGS_csv.empty())
    WriteFileAtomic(FLAGS_csv, FormatStudy(results, "csv"), FLAGS_force);
  if (!FLAGS_raw.empty())
    WriteFileAtomic(FLAGS_raw, RawCsv(results), FLAGS_force);
  if (!FLAGS_plot.empty())
    WriteFileAtomic(FLAGS_plot, StudySweepSvg(results), FLAGS_force);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("study-accuracy",
                               [&] { return Run(argc, argv); });
}
