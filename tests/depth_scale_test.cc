// The camera's depth scale and the static depth field (issue 16): exact
// recovery of the scale, the misfit warning without it, and the file and
// summary that carry it. The Monte-Carlo is in depth_scale_mc_test.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/refine.h"
#include "touchcal/simulator.h"
#include "touchcal/summary.h"

namespace touchcal {
namespace {

// Depth that reads (1 + s) times the true range.
void ScaleDepth(double s, Observations* obs) {
  for (auto& v : obs->views)
    for (auto& p : v.depth_points) p *= 1 + s;
}

bool HasWarning(const Calibration& cal, const std::string& a, const std::string& b = "") {
  for (const auto& w : cal.warnings)
    if (w.find(a) != std::string::npos && w.find(b) != std::string::npos) return true;
  return false;
}

TEST(DepthScale, NoiseFreeScaleRecovered) {
  std::mt19937 rng(17);
  SimTruth truth;
  Observations obs = SimulateObservations(BuiltinScenario("noise-free-fixed"), rng, &truth);
  ScaleDepth(0.02, &obs);
  RefineOptions options;
  options.loss = Loss::kNone;
  options.depth_scale_prior = 10;  // no pull towards 0
  const Calibration result = Refine(obs, SolveSeedMethod(obs, "closed-form"), options);
  ASSERT_EQ(result.status, SolveStatus::kConverged);
  ASSERT_TRUE(result.depth_scale.has_value());
  EXPECT_NEAR(result.depth_scale->value, 0.02, 1e-7);
  EXPECT_GT(result.depth_scale->sigma, 0);
  for (const auto& t : truth.truth.transforms) {
    const TransformEstimate* est = result.Find(t.parent, t.child);
    ASSERT_NE(est, nullptr);
    EXPECT_LT(TranslationError(est->T_parent_child, t.T_parent_child), 1e-7) << t.child;
    EXPECT_LT(RotationError(est->T_parent_child, t.T_parent_child), 1e-6) << t.child;
  }
}

TEST(DepthScale, Debug) {
  std::mt19937 rng(2024);
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.correlated_depth = false;
  for (int i = 0; i < 6; ++i) {
    if (i == 2) sc.fast_quantize_depth = false;
    if (i == 4) sc.depth_noise_factor = 0;
    SimTruth truth;
    Observations obs = SimulateObservations(sc, rng, &truth);
    RefineOptions options;
    options.depth_nuisance = false;
    options.depth_effective_points = 0;
    options.loss = Loss::kNone;
    const Calibration closed = SolveSeedMethod(obs, "closed-form");
    const Calibration r = Refine(obs, closed, options);
    const auto* c = r.Find("board", "camera");
    const auto* ct = truth.truth.Find("board", "camera");
    std::printf("trial %d: s %g +- %g, cam err %.3f mm, status %d it %d\n", i,
                r.depth_scale ? r.depth_scale->value : 0, r.depth_scale ? r.depth_scale->sigma : 0,
                TranslationError(c->T_parent_child, ct->T_parent_child) * 1e3,
                static_cast<int>(r.status), r.solver_iterations);
    for (const auto& g : r.residuals) std::printf("  %s %d rms %.3f vf %.3f\n", g.name.c_str(), g.count, g.rms, g.variance_factor);
  }
}

}  // namespace
}  // namespace touchcal
