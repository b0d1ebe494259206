// The camera's depth scale and the static depth field (issue 16): exact
// recovery of the scale, the misfit warning without it, and the file and
// summary that carry it. The Monte-Carlo is in depth_scale_mc_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/refine.h"
#include "touchcal/report.h"
#include "touchcal/residuals.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"
#include "touchcal/summary.h"

namespace touchcal {
namespace {

// Depth that reads (1 + s) times the true range.
void ScaleDepth(double s, Observations* obs) {
  for (auto& v : obs->views)
    for (auto& p : v.depth_points) p *= 1 + s;
}

// Every view's depth field replaced by view 0's: the field of a real D435,
// the same in every frame of a fixed camera (the simulator draws one per
// view).
void MakeFieldStatic(const SimTruth& truth, Observations* obs) {
  const ColorIntrinsics& K = obs->camera->color;
  for (size_t i = 1; i < obs->views.size() && i < truth.depth_fields.size();
       ++i)
    for (auto& p : obs->views[i].depth_points) {
      const double u = K.fx * p.x() / p.z() + K.cx,
                   v = K.fy * p.y() / p.z() + K.cy;
      p *= (p.z() + truth.depth_fields[0].Evaluate(K, u, v, p) -
            truth.depth_fields[i].Evaluate(K, u, v, p)) /
           p.z();
    }
}

bool HasWarning(const Calibration& cal, const std::string& a,
                const std::string& b = "") {
  for (const auto& w : cal.warnings)
    if (w.find(a) != std::string::npos && w.find(b) != std::string::npos)
      return true;
  return false;
}

TEST(DepthScale, NoiseFreeScaleRecovered) {
  std::mt19937 rng(17);
  SimTruth truth;
  Observations obs =
      SimulateObservations(BuiltinScenario("noise-free-fixed"), rng, &truth);
  ScaleDepth(0.02, &obs);
  RefineOptions options;
  options.loss = Loss::kNone;
  options.depth_scale_prior = 10;  // no pull towards 0
  const Calibration result =
      Refine(obs, SolveSeedMethod(obs, "closed-form"), options);
  ASSERT_EQ(result.status, SolveStatus::kConverged);
  ASSERT_TRUE(result.depth_scale.has_value());
  EXPECT_NEAR(result.depth_scale->value, 0.02, 1e-7);
  EXPECT_GT(result.depth_scale->sigma, 0);
  for (const auto& t : truth.truth.transforms) {
    const TransformEstimate* est = result.Find(t.parent, t.child);
    ASSERT_NE(est, nullptr);
    EXPECT_LT(TranslationError(est->T_parent_child, t.T_parent_child), 1e-7)
        << t.child;
    EXPECT_LT(RotationError(est->T_parent_child, t.T_parent_child), 1e-6)
        << t.child;
  }
}

// Issue 16: depth 1.5 % long on the paper setup (a static depth field). Today's
// model (s fixed at 0) fits it with the depth nuisance and says so in a named
// warning; with the scale estimated the misfit is gone and s is found.
TEST(DepthScale, UnmodelledScaleIsNamedAndEstimatedScaleRemovesIt) {
  std::mt19937 rng(2026);
  SimTruth truth;
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  Observations obs = SimulateObservations(scenario, rng, &truth);
  MakeFieldStatic(truth, &obs);
  ScaleDepth(0.015, &obs);
  const Calibration closed = SolveSeedMethod(obs, "closed-form");
  RefineOptions fixed;
  fixed.estimate_depth_scale = false;
  const Calibration without = Refine(obs, closed, fixed);
  ASSERT_EQ(without.status, SolveStatus::kConverged);
  EXPECT_FALSE(without.depth_scale.has_value());
  EXPECT_TRUE(HasWarning(without, "unmodelled misfit: depth",
                         "a depth scale error is likely"))
      << (without.warnings.empty() ? "no warnings" : without.warnings.front());
  // The warning is in the file and the summary.
  EXPECT_TRUE(HasWarning(CalibrationFromYaml(CalibrationToYaml(without)),
                         "unmodelled misfit"));
  EXPECT_NE(FormatSummary(without).find("warning: unmodelled misfit: depth"),
            std::string::npos);

  const Calibration with = Refine(obs, closed, RefineOptions());
  ASSERT_EQ(with.status, SolveStatus::kConverged);
  for (const auto& w : with.warnings)
    EXPECT_EQ(w.find("unmodelled misfit"), std::string::npos) << w;
  ASSERT_TRUE(with.depth_scale.has_value());
  EXPECT_GT(with.depth_scale->sigma, 0);
  EXPECT_LT(with.depth_scale->sigma, 0.005);
  EXPECT_LT(std::abs(with.depth_scale->value - 0.015),
            3 * with.depth_scale->sigma)
      << with.depth_scale->value << " +- " << with.depth_scale->sigma;
  const std::string summary = FormatSummary(with);
  EXPECT_NE(summary.find("depth reads 1."), std::string::npos) << summary;
  EXPECT_NE(summary.find("% long (\u00b1"), std::string::npos) << summary;
}

// The group test: touches that scatter twice as much as declared are named
// (the overall chi^2/dof, dominated by 6000 depth points, hides them).
TEST(MisfitWarnings, TouchesNoisierThanDeclaredAreNamed) {
  std::mt19937 rng(31);
  SimTruth truth;
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  for (auto& arm : scenario.arms) arm.touch_noise = 2 * arm.touch_sigma;
  const Observations obs = SimulateObservations(scenario, rng, &truth);
  const Calibration result = Refine(obs, SolveSeedMethod(obs, "closed-form"));
  EXPECT_TRUE(
      HasWarning(result, "unmodelled misfit: touch residuals", "touch_sigma"))
      << (result.warnings.empty() ? "no warnings" : result.warnings.front());
  EXPECT_FALSE(HasWarning(result, "unmodelled misfit: depth"));
  // As declared: no misfit warning.
  std::mt19937 rng2(31);
  const Observations fine =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng2, &truth);
  EXPECT_FALSE(
      HasWarning(Refine(fine, SolveSeedMethod(fine, "closed-form")), "misfit"));
}

// A flagged mis-touch is named as an outlier, not as a group misfit.
TEST(MisfitWarnings, FlaggedOutliersAreLeftOutOfTheGroupTest) {
  std::mt19937 rng(5);
  SimTruth truth;
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.arms[0].outliers = 1;
  scenario.arms[0].outlier_size = 0.012;
  const Observations obs = SimulateObservations(scenario, rng, &truth);
  const Calibration result = Refine(obs, SolveSeedMethod(obs, "closed-form"));
  ASSERT_FALSE(result.outliers.empty());
  // With the mis-touch, the group's chi^2/dof is far above 1.5.
  for (const auto& g : result.residuals)
    if (g.name == "touch") EXPECT_GT(g.variance_factor, 3.0);
  EXPECT_FALSE(HasWarning(result, "unmodelled misfit: touch"))
      << result.warnings.front();
}

// The static part is shared by the views of one camera pose: with the whole
// prior static, a fixed camera's views have one nuisance; a camera on an
// arm at distinct tip poses keeps one per view.
TEST(StaticDepthField, SharedByTheViewsOfOneCameraPose) {
  RefineOptions options;
  options.depth_static_fraction = 1;
  for (const char* name : {"paper-fixed-camera", "ecm-mounted"}) {
    std::mt19937 rng(12);
    SimTruth truth;
    const Observations obs =
        SimulateObservations(BuiltinScenario(name), rng, &truth);
    const Calibration result =
        Refine(obs, SolveSeedMethod(obs, "closed-form"), options);
    const ResidualSet set =
        EvaluateResiduals(obs, result, ResidualModel(obs, result, options));
    ASSERT_GE(set.depth.size(), 3u) << name;
    double spread = 0;
    for (const auto& d : set.depth)
      spread = std::max(spread, (d.nuisance - set.depth[0].nuisance).norm());
    if (std::string(name) == "paper-fixed-camera")
      EXPECT_LT(spread, 1e-12) << name;
    else
      EXPECT_GT(spread, 1e-5) << name;
  }
}

// The residual evaluator reproduces a refined result's residuals with its
// depth scale (held at the file's value, like the transforms).
TEST(DepthScale, EvaluatorReproducesTheRefinedResiduals) {
  std::mt19937 rng(2027);
  SimTruth truth;
  Observations obs =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  ScaleDepth(0.02, &obs);
  const Calibration refined = Refine(obs, SolveSeedMethod(obs, "closed-form"));
  ASSERT_TRUE(refined.depth_scale.has_value());
  const Calibration back = CalibrationFromYaml(CalibrationToYaml(refined));
  const ResidualSet set = EvaluateResiduals(obs, back);
  for (const char* group : {"depth", "depth-nuisance", "corner"}) {
    const ResidualGroup* g = set.Group(group);
    ASSERT_NE(g, nullptr) << group;
    const ResidualGroup* f = nullptr;
    for (const auto& r : refined.residuals)
      if (r.name == group) f = &r;
    ASSERT_NE(f, nullptr) << group;
    // The depth whitening is taken at the seed (closed form here, the
    // refined result there): equal to a fraction of a per cent.
    EXPECT_NEAR(g->chi2, f->chi2, 2e-3 * f->chi2) << group;
  }
  // Without the scale (a file that does not state it), the nuisance priors
  // take the 2 % range error.
  Calibration no_scale = back;
  no_scale.depth_scale.reset();
  EXPECT_GT(EvaluateResiduals(obs, no_scale).Group("depth-nuisance")->chi2,
            10 * set.Group("depth-nuisance")->chi2);
}

// The report shows the scale line and the named misfit.
TEST(DepthScale, ReportShowsTheScaleAndTheMisfit) {
  std::mt19937 rng(2026);
  SimTruth truth;
  Observations obs =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  MakeFieldStatic(truth, &obs);
  ScaleDepth(0.015, &obs);
  const Calibration closed = SolveSeedMethod(obs, "closed-form");
  Session session;
  session.name = "scaled";
  ReportOptions options;
  options.include_advice = false;
  const UncertaintyReport with =
      BuildUncertaintyReport(session, obs, Refine(obs, closed), options);
  bool scale_line = false;
  for (const auto& v : with.verdicts)
    scale_line |= v.rfind("depth reads 1.", 0) == 0;
  EXPECT_TRUE(scale_line);
  EXPECT_NE(with.html.find("depth reads 1."), std::string::npos);
  RefineOptions fixed;
  fixed.estimate_depth_scale = false;
  const UncertaintyReport without =
      BuildUncertaintyReport(session, obs, Refine(obs, closed, fixed), options);
  bool misfit = false;
  for (const auto& v : without.verdicts)
    misfit |= v.find("unmodelled misfit: depth") != std::string::npos;
  EXPECT_TRUE(misfit);
}

TEST(DepthScale, FileRoundTripAndNoBlockWithoutDepth) {
  Calibration cal;
  cal.method = "refined";
  cal.transforms.push_back({"board", "camera", Rigid3(), std::nullopt});
  cal.depth_scale = DepthScale{0.0172, 0.0021};
  const std::string yaml = CalibrationToYaml(cal);
  EXPECT_NE(yaml.find("depth_scale: {value: 0.0172"), std::string::npos)
      << yaml;
  const Calibration back = CalibrationFromYaml(yaml);
  ASSERT_TRUE(back.depth_scale.has_value());
  EXPECT_DOUBLE_EQ(back.depth_scale->value, 0.0172);
  EXPECT_DOUBLE_EQ(back.depth_scale->sigma, 0.0021);
  // Errors name the field.
  try {
    CalibrationFromYaml(yaml + "depth_scale_typo: 1\n");
  } catch (...) {
    ADD_FAILURE() << "unknown keys are ignored";
  }
  bool named = false;
  try {
    std::string bad = yaml;
    bad.replace(bad.find("value: 0.0172"), 13, "value: 3");
    CalibrationFromYaml(bad, "cal.yaml");
  } catch (const std::exception& e) {
    named =
        std::string(e.what()).find("depth_scale.value") != std::string::npos;
  }
  EXPECT_TRUE(named);

  // A session without a camera: no depth, no scale block.
  std::mt19937 rng(4);
  SimTruth truth;
  Scenario touches = BuiltinScenario("paper-fixed-camera");
  touches.has_camera = false;
  const Observations obs = SimulateObservations(touches, rng, &truth);
  const Calibration refined = Refine(obs, SolveSeedMethod(obs, "closed-form"));
  EXPECT_FALSE(refined.depth_scale.has_value());
  EXPECT_EQ(CalibrationToYaml(refined).find("depth_scale"), std::string::npos);
  // Depth switched off: no scale either.
  Observations with_camera =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  RefineOptions no_depth;
  no_depth.use_depth = false;
  EXPECT_FALSE(
      Refine(with_camera, SolveSeedMethod(with_camera, "closed-form"), no_depth)
          .depth_scale);
}

TEST(DepthScale, SummaryWordsAndAdvice) {
  Calibration cal;
  cal.depth_scale = DepthScale{0.017, 0.002};
  std::string line = FormatDepthScale(cal);
  EXPECT_EQ(line.rfind("depth reads 1.7 % long (\u00b10.2 %)", 0), 0u) << line;
  EXPECT_NE(line.find("on-chip calibration"), std::string::npos);
  cal.depth_scale = DepthScale{-0.004, 0.002};
  line = FormatDepthScale(cal);
  EXPECT_EQ(line, "depth reads 0.4 % short (\u00b10.2 %)");
  cal.depth_scale = DepthScale{0.015, 0.006};  // large but not significant
  EXPECT_EQ(FormatDepthScale(cal).find("on-chip"), std::string::npos);
  cal.depth_scale = DepthScale{0.0002, 0.0004};  // a precise scale
  EXPECT_EQ(FormatDepthScale(cal), "depth reads 0.02 % long (\u00b10.04 %)");
  cal.depth_scale.reset();
  EXPECT_EQ(FormatDepthScale(cal), "");
}

}  // namespace
}  // namespace touchcal
