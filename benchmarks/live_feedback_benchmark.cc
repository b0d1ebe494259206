// Per-frame live feedback of record-session (include/touchcal/live_feedback.h):
// EvaluateFrame (marker detection with edge-line corners, board depth
// points, RANSAC plane) on a simulated 640x480 colour + depth frame of the
// paper-fixed-camera scenario, and the per-touch closed-form feedback.
// Budget: 33 ms per frame on one core (30 fps).
//
//   taskset -c 0 live_feedback_benchmark [Google Benchmark flags]
#include <benchmark/benchmark.h>

#include <random>

#include "touchcal/errors.h"
#include "touchcal/live_feedback.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

const SimulatedSession& Frame() {
  static const SimulatedSession sim = [] {
    Scenario scenario = BuiltinScenario("paper-fixed-camera");
    scenario.num_views = 1;
    std::mt19937 rng(7);
    return SimulateSession(scenario, rng);
  }();
  return sim;
}

void BM_EvaluateFrame(benchmark::State& state) {
  const SimulatedSession& sim = Frame();
  const Camera& camera = *sim.session.camera;
  for (auto _ : state) {
    const FrameFeedback fb =
        EvaluateFrame(sim.session.board, camera, sim.color[0], sim.depth[0]);
    if (!fb.marker_found || !fb.plane_rms)
      throw CalibrationError("benchmark: " + fb.Line());
    benchmark::DoNotOptimize(fb);
  }
  state.SetLabel(std::to_string(sim.color[0].cols) + "x" +
                 std::to_string(sim.color[0].rows));
}
BENCHMARK(BM_EvaluateFrame)->Unit(benchmark::kMillisecond);

void BM_FitArmTouches(benchmark::State& state) {
  const SimulatedSession& sim = Frame();
  const Arm& arm = sim.session.arms[0];
  std::vector<FitTouch> touches;
  for (const Touch& t : arm.touches) {
    FitTouch f;
    f.p_arm = t.Mean();
    f.in_model = !t.is_top;
    if (f.in_model)
      f.p_board = sim.session.board.dots[sim.session.board.DotIndex(t.dot)].xyz;
    touches.push_back(f);
  }
  for (auto _ : state) benchmark::DoNotOptimize(FitArmTouches(touches));
}
BENCHMARK(BM_FitArmTouches)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace touchcal

BENCHMARK_MAIN();
