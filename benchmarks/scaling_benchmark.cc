// How the refinement's time grows with the data: depth points per view and
// views, on synthetic observations (the simulator's fast mode, drawn once
// per size outside the timed loop).
//
//   scaling_benchmark [Google Benchmark flags]
//
// Families (argument = the size n):
//   SolvePoints/n, BuildPoints/n, CovariancePoints/n:
//       paper-fixed-camera, 3 frames, n depth points per frame;
//   SolveViews/n, SolveOnceViews/n, BuildViews/n, CovarianceViews/n:
//       ecm-mounted (camera on the ECM), n views of 10k depth points;
//       from 4 views on, Refine estimates the arm-pose and pixel noise by
//       re-solving (RefineOptions::estimate_noise); SolveOnce switches that
//       off (one solve);
//   Large/<fixed|ecm>: 20 views x 100k depth points, solve + covariance
//       (target: < 10 s on one core).
// Solve = Refine from the closed form without covariance (build, Ceres
// solve, residual statistics); Build = Refine with no iteration and no
// covariance (build + statistics); Covariance = Refine at the solution with
// no iteration and the covariance (build + statistics + covariance).
// Counters: views, points, the final solve's iterations and the
// noise-estimation rounds (0 when the noise is not estimated).
// At the end the log-log slope of time against n of every family is printed
// (least squares over the sizes; 1 = linear): the refinement must grow no
// worse than linearly.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "touchcal/closed_form.h"
#include "touchcal/refine.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

struct Case {
  Observations obs;
  Calibration closed_form;
  Calibration refined;
};

// One synthetic case per (scenario, views, points), drawn once (seed 7).
const Case& GetCase(const std::string& scenario, int views, int points) {
  static std::map<std::string, std::unique_ptr<Case>> cache;
  const std::string key =
      scenario + "/" + std::to_string(views) + "/" + std::to_string(points);
  auto& slot = cache[key];
  if (!slot) {
    Scenario s = BuiltinScenario(scenario);
    s.num_views = views;
    s.fast_depth_points = points;
    std::mt19937 rng(7);
    SimTruth truth;
    slot = std::make_unique<Case>();
    slot->obs = SimulateObservations(s, rng, &truth);
    slot->closed_form = SolveSeedMethod(slot->obs, "closed-form");
    RefineOptions no_cov;
    no_cov.compute_covariance = false;
    slot->refined = Refine(slot->obs, slot->closed_form, no_cov);
  }
  return *slot;
}

enum class Stage {
  kSolve,
  kSolveOnce,  // one solve: the arm-pose and pixel noise not estimated
  kBuild,
  kCovariance,
  kSolveAndCovariance
};

// The number of variance-component rounds Refine reports in its first
// warning ("noise estimated from the residuals (N rounds): ..."), 0 if none.
int NoiseRounds(const Calibration& r) {
  for (const std::string& w : r.warnings) {
    if (w.rfind("noise estimat", 0) != 0) continue;
    const size_t open = w.find('(');
    if (open != std::string::npos) return std::atoi(w.c_str() + open + 1);
  }
  return 0;
}

void RunStage(benchmark::State& state, const Case& c, Stage stage) {
  RefineOptions options;
  const Calibration* seed = &c.closed_form;
  switch (stage) {
    case Stage::kSolve:
      options.compute_covariance = false;
      break;
    case Stage::kSolveOnce:
      options.compute_covariance = false;
      options.estimate_noise = false;
      break;
    case Stage::kBuild:
      options.compute_covariance = false;
      options.max_iterations = 0;
      seed = &c.refined;
      break;
    case Stage::kCovariance:
      options.max_iterations = 0;
      seed = &c.refined;
      break;
    case Stage::kSolveAndCovariance:
      break;
  }
  int iterations = 0;
  int rounds = 0;  // noise-estimation rounds (0: not estimated)
  bool ok = true;
  for (auto _ : state) {
    const Calibration r = Refine(c.obs, *seed, options);
    iterations = r.solver_iterations;
    rounds = NoiseRounds(r);
    const bool solves = stage == Stage::kSolve || stage == Stage::kSolveOnce ||
                        stage == Stage::kSolveAndCovariance;
    ok = ok && (!solves || r.status == "converged");
    if (stage == Stage::kCovariance || stage == Stage::kSolveAndCovariance)
      ok = ok && !r.transforms.empty() && r.transforms[0].covariance;
    benchmark::DoNotOptimize(r);
  }
  if (!ok) state.SkipWithError("refinement did not converge or no covariance");
  size_t points = 0;
  for (const auto& v : c.obs.views) points += v.depth_points.size();
  state.counters["views"] = static_cast<double>(c.obs.views.size());
  state.counters["points"] = static_cast<double>(points);
  state.counters["iterations"] = iterations;
  state.counters["rounds"] = rounds;
}

void BM_SolvePoints(benchmark::State& s) {
  RunStage(s, GetCase("paper-fixed-camera", 3, s.range(0)), Stage::kSolve);
}
void BM_BuildPoints(benchmark::State& s) {
  RunStage(s, GetCase("paper-fixed-camera", 3, s.range(0)), Stage::kBuild);
}
void BM_CovariancePoints(benchmark::State& s) {
  RunStage(s, GetCase("paper-fixed-camera", 3, s.range(0)), Stage::kCovariance);
}
void BM_SolveViews(benchmark::State& s) {
  RunStage(s, GetCase("ecm-mounted", s.range(0), 10000), Stage::kSolve);
}
void BM_SolveOnceViews(benchmark::State& s) {
  RunStage(s, GetCase("ecm-mounted", s.range(0), 10000), Stage::kSolveOnce);
}
void BM_BuildViews(benchmark::State& s) {
  RunStage(s, GetCase("ecm-mounted", s.range(0), 10000), Stage::kBuild);
}
void BM_CovarianceViews(benchmark::State& s) {
  RunStage(s, GetCase("ecm-mounted", s.range(0), 10000), Stage::kCovariance);
}
void BM_LargeFixed(benchmark::State& s) {
  RunStage(s, GetCase("paper-fixed-camera", 20, 100000),
           Stage::kSolveAndCovariance);
}
void BM_LargeEcm(benchmark::State& s) {
  RunStage(s, GetCase("ecm-mounted", 20, 100000), Stage::kSolveAndCovariance);
}

void PointSizes(benchmark::internal::Benchmark* b) {
  for (int n : {1000, 3000, 10000, 30000, 100000, 300000}) b->Arg(n);
  b->Unit(benchmark::kMillisecond);
}
void ViewSizes(benchmark::internal::Benchmark* b) {
  for (int n : {1, 2, 5, 10, 20, 50}) b->Arg(n);
  b->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_SolvePoints)->Apply(PointSizes);
BENCHMARK(BM_BuildPoints)->Apply(PointSizes);
BENCHMARK(BM_CovariancePoints)->Apply(PointSizes);
BENCHMARK(BM_SolveViews)->Apply(ViewSizes);
BENCHMARK(BM_SolveOnceViews)->Apply(ViewSizes);
BENCHMARK(BM_BuildViews)->Apply(ViewSizes);
BENCHMARK(BM_CovarianceViews)->Apply(ViewSizes);
BENCHMARK(BM_LargeFixed)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_LargeEcm)->Unit(benchmark::kMillisecond)->Iterations(2);

// Console output as usual, plus the slopes at the end.
class SlopeReporter : public benchmark::ConsoleReporter {
 public:
  // No colour codes: the output is kept in files and grepped.
  SlopeReporter() : ConsoleReporter(OO_Tabular) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.error_occurred) continue;
      // With --benchmark_repetitions the median aggregate is used.
      const bool median =
          run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      if (run.run_type == Run::RT_Aggregate && !median) continue;
      const std::string family = run.run_name.function_name;
      const double seconds = run.GetAdjustedRealTime() /
                             benchmark::GetTimeUnitMultiplier(run.time_unit);
      const double cpu = run.GetAdjustedCPUTime() /
                         benchmark::GetTimeUnitMultiplier(run.time_unit);
      double n = 0;
      if (!run.run_name.args.empty()) n = std::stod(run.run_name.args);
      Sample& sample = samples_[family][n];
      if (median || !sample.median) sample = {seconds, cpu, median};
    }
  }

  void Finalize() override {
    ConsoleReporter::Finalize();
    std::FILE* out = stdout;
    std::fprintf(out,
                 "\nlog-log slope of time vs size (least squares over the "
                 "sizes; <= 1: no worse than linear)\n");
    std::fprintf(out, "%-22s %6s %10s %10s %12s %12s\n", "family", "sizes",
                 "slope", "slope cpu", "first (ms)", "last (ms)");
    for (const auto& [family, by_n] : samples_) {
      if (by_n.size() < 2) {
        for (const auto& [n, s] : by_n) {
          // The target is wall time on one core; on a shared machine the
          // CPU time is the honest figure, so both are judged.
          char target[128] = "";
          if (family.rfind("BM_Large", 0) == 0)
            std::snprintf(target, sizeof target,
                          "(target < 10 s: wall %s; cpu %.1f ms, %s)",
                          s.real < 10.0 ? "met" : "NOT met", s.cpu * 1e3,
                          s.cpu < 10.0 ? "met" : "NOT met");
          std::fprintf(out, "%-22s %6s %10s %10s %12.1f %12s  %s\n",
                       family.c_str(), "1", "-", "-", s.real * 1e3, "-",
                       target);
        }
        continue;
      }
      std::fprintf(out, "%-22s %6zu %10.2f %10.2f %12.1f %12.1f\n",
                   family.c_str(), by_n.size(), Slope(by_n, false),
                   Slope(by_n, true), by_n.begin()->second.real * 1e3,
                   by_n.rbegin()->second.real * 1e3);
    }
    std::fflush(out);
  }

 private:
  struct Sample {
    double real = 0, cpu = 0;
    bool median = false;
  };
  // Least-squares slope of log(time) against log(n).
  static double Slope(const std::map<double, Sample>& by_n, bool cpu) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double k = static_cast<double>(by_n.size());
    for (const auto& [n, s] : by_n) {
      const double x = std::log(n), y = std::log(cpu ? s.cpu : s.real);
      sx += x, sy += y, sxx += x * x, sxy += x * y;
    }
    return (k * sxy - sx * sy) / (k * sxx - sx * sx);
  }
  std::map<std::string, std::map<double, Sample>> samples_;
};

}  // namespace
}  // namespace touchcal

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  touchcal::SlopeReporter reporter;
  try {
    benchmark::RunSpecifiedBenchmarks(&reporter);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scaling_benchmark: %s\n", e.what());
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
