// Per-stage speed of the pipeline on the default session
// (datasets/paper-fixed-camera: 640x480, 3 frames, 3 arms).
//
//   speed_benchmark [--session DIR] [Google Benchmark flags]
//
// Stages, in pipeline order: session YAML load, image decode (colour PNG ->
// grey, 16-bit depth PNG), marker detection (ArUco + edge-line corners),
// depth extraction (board pixels -> points), RANSAC plane (PCL + least
// squares), PnP + plane + alignment, dot centres, the whole front end
// (Observe, 3 views), closed form, problem build, Ceres solve, covariance,
// and CalibrateSession (all of it in-process, without the file write).
// Run it pinned to one core: taskset -c 0 speed_benchmark.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/plane_fit.h"
#include "touchcal/refine.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

std::string g_session_dir = "datasets/paper-fixed-camera";

// Everything the stages need, computed once.
struct Fixture {
  Session session;
  cv::Mat grey;
  cv::Mat depth;
  Rigid3 T_camera_board_pnp;
  std::vector<Eigen::Vector3d> depth_points;
  double ransac_threshold = 0;
  ViewObservations view;  // view 0 with corners and depth points, incomplete
  Observations obs;
  Calibration closed_form;
  Calibration refined;

  Fixture() {
    session = LoadSession(g_session_dir);
    const Camera& camera = *session.camera;
    grey = LoadColorImage(session, 0);
    depth = LoadDepthImage(session, 0);
    const MarkerDetection d =
        DetectMarker(grey, session.board.marker, camera.color);
    if (!d.found) throw CalibrationError("benchmark: marker not found");
    T_camera_board_pnp =
        SolveMarkerPose(d.corners_px, session.board.marker.size, camera.color);
    const ObserveOptions options;
    depth_points = ExtractBoardDepthPoints(depth, camera, session.board,
                                           T_camera_board_pnp, options);
    ransac_threshold =
        DepthPlaneThreshold(camera, T_camera_board_pnp.t.z(), options);
    view.marker_found = true;
    view.corners_px = d.corners_px;
    view.depth_points = depth_points;
    obs = Observe(session);
    closed_form = SolveSeedMethod(obs, "closed-form");
    RefineOptions no_cov;
    no_cov.compute_covariance = false;
    refined = Refine(obs, closed_form, no_cov);
  }
};

Fixture& F() {
  static Fixture fixture;
  return fixture;
}

void BM_LoadSession(benchmark::State& state) {
  F();
  for (auto _ : state) benchmark::DoNotOptimize(LoadSession(g_session_dir));
}
BENCHMARK(BM_LoadSession)->Unit(benchmark::kMillisecond);

void BM_DecodeColor(benchmark::State& state) {
  const Session& s = F().session;
  for (auto _ : state) benchmark::DoNotOptimize(LoadColorImage(s, 0));
}
BENCHMARK(BM_DecodeColor)->Unit(benchmark::kMillisecond);

void BM_DecodeDepth(benchmark::State& state) {
  const Session& s = F().session;
  for (auto _ : state) benchmark::DoNotOptimize(LoadDepthImage(s, 0));
}
BENCHMARK(BM_DecodeDepth)->Unit(benchmark::kMillisecond);

// Arg 1: with the edge-line corner refinement (the default), 0: OpenCV's
// sub-pixel corners only.
void BM_DetectMarker(benchmark::State& state) {
  const Fixture& f = F();
  MarkerDetectionOptions options;
  options.edge_line_refinement = state.range(0) != 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(DetectMarker(f.grey, f.session.board.marker,
                                          f.session.camera->color, options));
}
BENCHMARK(BM_DetectMarker)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_ExtractDepthPoints(benchmark::State& state) {
  const Fixture& f = F();
  const ObserveOptions options;
  for (auto _ : state)
    benchmark::DoNotOptimize(
        ExtractBoardDepthPoints(f.depth, *f.session.camera, f.session.board,
                                f.T_camera_board_pnp, options));
  state.counters["points"] = static_cast<double>(f.depth_points.size());
}
BENCHMARK(BM_ExtractDepthPoints)->Unit(benchmark::kMillisecond);

void BM_RansacPlane(benchmark::State& state) {
  const Fixture& f = F();
  PlaneRansacOptions options;
  options.threshold = f.ransac_threshold;
  for (auto _ : state)
    benchmark::DoNotOptimize(FitPlaneRansac(f.depth_points, options));
  state.counters["points"] = static_cast<double>(f.depth_points.size());
}
BENCHMARK(BM_RansacPlane)->Unit(benchmark::kMillisecond);

// PnP (IPPE_SQUARE) + RANSAC plane + the paper's alignment of one view.
void BM_ViewGeometry(benchmark::State& state) {
  const Fixture& f = F();
  const ObserveOptions options;
  for (auto _ : state) {
    ViewObservations view = f.view;
    CompleteViewGeometry(f.session.board, *f.session.camera, options, &view);
    benchmark::DoNotOptimize(view);
  }
}
BENCHMARK(BM_ViewGeometry)->Unit(benchmark::kMillisecond);

void BM_DetectDots(benchmark::State& state) {
  const Fixture& f = F();
  const ViewObservations& view = f.obs.views[0];
  std::vector<Eigen::Vector3d> p;
  std::vector<double> radius_px;
  for (const auto& dot : f.session.board.dots) {
    p.push_back(view.T_camera_board_aligned * dot.xyz);
    radius_px.push_back(f.session.camera->color.fx * 0.004 / p.back().z());
  }
  const auto predicted = ProjectPoints(p, f.session.camera->color);
  for (auto _ : state)
    benchmark::DoNotOptimize(DetectDotCentres(f.grey, predicted, radius_px));
}
BENCHMARK(BM_DetectDots)->Unit(benchmark::kMillisecond);

// The whole front end: 3 views (decode, marker, depth, plane, dots).
void BM_Observe(benchmark::State& state) {
  const Session& s = F().session;
  for (auto _ : state) benchmark::DoNotOptimize(Observe(s));
}
BENCHMARK(BM_Observe)->Unit(benchmark::kMillisecond);

void BM_ClosedForm(benchmark::State& state) {
  const Observations& obs = F().obs;
  for (auto _ : state)
    benchmark::DoNotOptimize(SolveSeedMethod(obs, "closed-form"));
}
BENCHMARK(BM_ClosedForm)->Unit(benchmark::kMillisecond);

// Refine with no iteration and no covariance: problem build (the depth QR
// factors) and residual statistics: the fixed cost under the two below.
void BM_RefineBuild(benchmark::State& state) {
  const Fixture& f = F();
  RefineOptions options;
  options.max_iterations = 0;
  options.compute_covariance = false;
  for (auto _ : state)
    benchmark::DoNotOptimize(Refine(f.obs, f.refined, options));
}
BENCHMARK(BM_RefineBuild)->Unit(benchmark::kMillisecond);

// Build + Ceres solve from the closed form, no covariance.
void BM_CeresSolve(benchmark::State& state) {
  const Fixture& f = F();
  RefineOptions options;
  options.compute_covariance = false;
  int iterations = 0;
  for (auto _ : state) {
    const Calibration c = Refine(f.obs, f.closed_form, options);
    iterations = c.solver_iterations;
    benchmark::DoNotOptimize(c);
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_CeresSolve)->Unit(benchmark::kMillisecond);

// Build + covariance at the solution (no iteration): covariance alone is
// this minus BM_RefineBuild.
void BM_Covariance(benchmark::State& state) {
  const Fixture& f = F();
  RefineOptions options;
  options.max_iterations = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(Refine(f.obs, f.refined, options));
}
BENCHMARK(BM_Covariance)->Unit(benchmark::kMillisecond);

// Build + solve + covariance, as refine-calibration runs it.
void BM_RefineFull(benchmark::State& state) {
  const Fixture& f = F();
  for (auto _ : state)
    benchmark::DoNotOptimize(Refine(f.obs, f.closed_form, RefineOptions()));
}
BENCHMARK(BM_RefineFull)->Unit(benchmark::kMillisecond);

// Load + front end + closed form + refinement with covariance, in-process.
void BM_CalibrateSession(benchmark::State& state) {
  F();
  for (auto _ : state)
    benchmark::DoNotOptimize(CalibrateSession(LoadSession(g_session_dir)));
}
BENCHMARK(BM_CalibrateSession)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace touchcal

int main(int argc, char** argv) {
  // --session DIR (ours) before Google Benchmark parses the rest.
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--session") == 0 && i + 1 < argc) {
      touchcal::g_session_dir = argv[++i];
    } else if (std::strncmp(argv[i], "--session=", 10) == 0) {
      touchcal::g_session_dir = argv[i] + 10;
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  if (!std::filesystem::exists(touchcal::g_session_dir)) {
    std::fprintf(stderr,
                 "speed_benchmark: no session at %s (run from the repository "
                 "root or pass --session DIR)\n",
                 touchcal::g_session_dir.c_str());
    return 2;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  try {
    benchmark::RunSpecifiedBenchmarks();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "speed_benchmark: %s\n", e.what());
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
