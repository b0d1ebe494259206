// The joint refinement on observation-level simulations (fixed seeds):
// exact recovery, efficiency against the Cramér-Rao bound, honest
// covariance (NEES) and robustness to a mis-touch.
#include "touchcal/refine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

Calibration PerturbedSeed(const Calibration& truth, std::mt19937& rng,
                          double dt, double dr) {
  std::normal_distribution<double> n(0, 1);
  Calibration seed = truth;
  seed.method = "perturbed";
  for (auto& t : seed.transforms) {
    Vector6d d;
    for (int k = 0; k < 3; ++k) d[k] = dt * n(rng);
    for (int k = 3; k < 6; ++k) d[k] = dr * n(rng);
    t.T_parent_child = Perturb(t.T_parent_child, d);
  }
  seed.dot_corrections.clear();
  return seed;
}

void ExpectRecovered(const std::string& scenario_name) {
  std::mt19937 rng(11);
  SimTruth truth;
  const Observations obs =
      SimulateObservations(BuiltinScenario(scenario_name), rng, &truth);
  const Calibration seed = PerturbedSeed(truth.truth, rng, 0.005, 0.02);
  RefineOptions options;
  options.loss = Loss::kNone;
  const Calibration result = Refine(obs, seed, options);
  ASSERT_EQ(result.status, SolveStatus::kConverged);
  ASSERT_EQ(result.transforms.size(), truth.truth.transforms.size());
  for (const auto& t : truth.truth.transforms) {
    const TransformEstimate* est = result.Find(t.parent, t.child);
    ASSERT_NE(est, nullptr) << t.parent << " <- " << t.child;
    EXPECT_LT(TranslationError(est->T_parent_child, t.T_parent_child), 1e-7)
        << scenario_name << " " << t.parent << " <- " << t.child;
    EXPECT_LT(RotationError(est->T_parent_child, t.T_parent_child), 1e-6)
        << scenario_name << " " << t.parent << " <- " << t.child;
    EXPECT_TRUE(est->covariance.has_value());
  }
}

TEST(Refine, NoiseFreeFixedCameraRecoveredFromPerturbedSeed) {
  ExpectRecovered("noise-free-fixed");
}

TEST(Refine, NoiseFreeEcmMountedCameraRecoveredFromPerturbedSeed) {
  ExpectRecovered("noise-free-ecm");
}

TEST(Refine, RankDeficientCovarianceNamesTheWeakDirection) {
  // Depth alone fixes the board plane in the camera, not the camera's
  // position along the board or its rotation about the normal.
  std::mt19937 rng(3);
  SimTruth truth;
  const Observations obs = SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  RefineOptions options;
  options.use_corners = false;
  options.use_dot_centres = false;
  options.depth_nuisance = false;
  const Calibration result = Refine(obs, truth.truth, options);
  const TransformEstimate* camera = result.Find("board", "camera");
  ASSERT_NE(camera, nullptr);
  EXPECT_FALSE(camera->covariance.has_value());
  bool named = false;
  for (const auto& w : result.warnings)
    if (w.find("rank-deficient") != std::string::npos &&
        (w.find("camera along the board") != std::string::npos ||
         w.find("camera about the board normal") != std::string::npos))
      named = true;
  EXPECT_TRUE(named) << (result.warnings.empty() ? "" : result.warnings.front());
}

// Monte-Carlo over the paper setup: per trial the closed form, the refined
// result, and the covariance evaluated at the truth (the CRLB).
struct MonteCarlo {
  double refined_ms_12 = 0, closed_ms_12 = 0, crlb_ms_12 = 0;
  double refined_ms_c1 = 0, closed_ms_c1 = 0, crlb_ms_c1 = 0;
  std::map<std::string, double> nees;  // mean per transform
  int trials = 0;
};

MonteCarlo RunMonteCarlo(const Scenario& scenario, const RefineOptions& options, int trials,
                         unsigned seed) {
  std::mt19937 rng(seed);
  MonteCarlo mc;
  const auto workspace = WorkspacePoints();
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    const Observations obs = SimulateObservations(scenario, rng, &truth);
    const Calibration closed = SolveSeedMethod(obs, "closed-form");
    const Calibration refined = Refine(obs, closed, options);
    RefineOptions at_truth = options;
    at_truth.max_iterations = 0;
    at_truth.loss = Loss::kNone;
    const Calibration crlb = Refine(obs, truth.truth, at_truth);

    const Rigid3 T12 = RelativeTransform(truth.truth, "PSM1", "PSM2");
    const Rigid3 T2b = RelativeTransform(truth.truth, "PSM2", "board");
    const Rigid3 Tc1 = RelativeTransform(truth.truth, "camera", "PSM1");
    const Rigid3 T1b = RelativeTransform(truth.truth, "PSM1", "board");
    auto sq = [](double x) { return x * x; };
    mc.refined_ms_12 +=
        sq(PointTransferError(RelativeTransform(refined, "PSM1", "PSM2"), T12,
                              T2b, workspace)
               .rms);
    mc.closed_ms_12 +=
        sq(PointTransferError(RelativeTransform(closed, "PSM1", "PSM2"), T12,
                              T2b, workspace)
               .rms);
    mc.refined_ms_c1 +=
        sq(PointTransferError(RelativeTransform(refined, "camera", "PSM1"), Tc1,
                              T1b, workspace)
               .rms);
    mc.closed_ms_c1 +=
        sq(PointTransferError(RelativeTransform(closed, "camera", "PSM1"), Tc1,
                              T1b, workspace)
               .rms);
    for (const auto& r : crlb.relative_transforms) {
      if (r.parent == "PSM1" && r.child == "PSM2")
        mc.crlb_ms_12 += sq(PredictedTransferRms(
            r.T_parent_child, *r.covariance, T2b, workspace));
      if (r.parent == "camera" && r.child == "PSM1")
        mc.crlb_ms_c1 += sq(PredictedTransferRms(
            r.T_parent_child, *r.covariance, T1b, workspace));
    }
    for (const auto& t : refined.transforms) {
      const TransformEstimate* tt = truth.truth.Find(t.parent, t.child);
      if (tt && t.covariance)
        mc.nees[t.parent + "<-" + t.child] +=
            Nees(tt->T_parent_child, t.T_parent_child, *t.covariance) / trials;
    }
    ++mc.trials;
  }
  return mc;
}

void ExpectEfficientAndHonest(const Scenario& scenario, const RefineOptions& options,
                              unsigned seed) {
  const int trials = 200;
  const MonteCarlo mc = RunMonteCarlo(scenario, options, trials, seed);
  const double refined12 = std::sqrt(mc.refined_ms_12 / trials) * 1e3;
  const double crlb12 = std::sqrt(mc.crlb_ms_12 / trials) * 1e3;
  const double closed12 = std::sqrt(mc.closed_ms_12 / trials) * 1e3;
  const double refinedc1 = std::sqrt(mc.refined_ms_c1 / trials) * 1e3;
  const double crlbc1 = std::sqrt(mc.crlb_ms_c1 / trials) * 1e3;
  const double closedc1 = std::sqrt(mc.closed_ms_c1 / trials) * 1e3;
  std::printf(
      "[%s] PSM1<->PSM2 transfer RMS: refined %.3f mm, CRLB %.3f mm, closed "
      "form %.3f mm\n",
      scenario.name.c_str(), refined12, crlb12, closed12);
  std::printf(
      "[%s] camera<->PSM1 transfer RMS: refined %.3f mm, CRLB %.3f mm, closed "
      "form %.3f mm\n",
      scenario.name.c_str(), refinedc1, crlbc1, closedc1);
  // Within 10% of the bound (200 trials: the RMS itself is known to ~5%).
  EXPECT_NEAR(refined12 / crlb12, 1.0, 0.10);
  EXPECT_NEAR(refinedc1 / crlbc1, 1.0, 0.10);
  EXPECT_LE(refined12, closed12);
  EXPECT_LE(refinedc1, closedc1);
  for (const auto& [name, nees] : mc.nees) {
    std::printf("[%s] mean NEES %s = %.2f (6 dof)\n", scenario.name.c_str(),
                name.c_str(), nees);
    EXPECT_GE(nees, 4.5) << name;
    EXPECT_LE(nees, 7.5) << name;
  }
}

TEST(RefineMonteCarlo, PaperSetupEfficientAndHonest) {
  // A world without a correlated depth field: the model says so (no depth
  // nuisance, no cap on the depth information); quantisation stays.
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.correlated_depth = false;
  RefineOptions options;
  options.depth_nuisance = false;
  options.depth_effective_points = 0;
  // Nor a depth scale error: the closed form's assumption holds, and the
  // scale estimated (it costs the camera the depth's range information) is
  // tested in depth_scale_mc_test.cc.
  options.estimate_depth_scale = false;
  ExpectEfficientAndHonest(scenario, options, 2024);
}

TEST(RefineMonteCarlo, PaperSetupWithCorrelatedDepthFieldHonest) {
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.correlated_depth = true;
  // The defaults, but the model of this world: no depth scale error, and a
  // field drawn independently per view (the defaults' split into a static
  // and a per-view part is conservative here; both worlds with the defaults
  // are in depth_scale_mc_test.cc).
  RefineOptions options;
  options.estimate_depth_scale = false;
  options.depth_static_fraction = 0;
  ExpectEfficientAndHonest(scenario, options, 2025);
}

TEST(RefineMonteCarlo, OneMisTouchIsDownWeightedAndFlagged) {
  // Paired trials: the same observations with and without one PSM1 touch
  // displaced by 8 mm along the board (a mis-touch on the neighbouring spot).
  const Scenario scenario = BuiltinScenario("paper-fixed-camera");
  const int trials = 100;
  const auto workspace = WorkspacePoints();
  double clean_ms = 0, dirty_ms = 0;
  int flagged = 0;
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI);
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    const Observations clean = SimulateObservations(scenario, rng, &truth);
    Observations dirty = clean;
    ArmObservations* psm1 = nullptr;
    for (auto& arm : dirty.arms)
      if (arm.name == "PSM1") psm1 = &arm;
    ASSERT_NE(psm1, nullptr);
    const Rigid3 T_board_psm1 =
        truth.truth.Find("board", "PSM1")->T_parent_child;
    const double phi = angle(rng);
    const Eigen::Vector3d d_in_board(8e-3 * std::cos(phi), 8e-3 * std::sin(phi),
                                     0);
    const size_t k = i % psm1->touches.size();
    psm1->touches[k].p_in_arm +=
        T_board_psm1.rotation().transpose() * d_in_board;

    const Calibration rc = Refine(clean, SolveSeedMethod(clean, "closed-form"));
    const Calibration rd = Refine(dirty, SolveSeedMethod(dirty, "closed-form"));
    auto err = [&](const Calibration& est) {
      return PointTransferError(RelativeTransform(est, "PSM1", "PSM2"),
                                RelativeTransform(truth.truth, "PSM1", "PSM2"),
                                RelativeTransform(truth.truth, "PSM2", "board"),
                                workspace)
          .rms;
    };
    clean_ms += std::pow(err(rc), 2);
    dirty_ms += std::pow(err(rd), 2);
    for (const auto& o : rd.outliers)
      if (o.group == "touch" && o.what.rfind("PSM1", 0) == 0) {
        ++flagged;
        break;
      }
  }
  const double clean_rms = std::sqrt(clean_ms / trials),
               dirty_rms = std::sqrt(dirty_ms / trials);
  std::printf(
      "PSM1<->PSM2 transfer RMS: outlier-free %.3f mm, one 8 mm mis-touch %.3f "
      "mm; "
      "flagged in %d/%d trials\n",
      clean_rms * 1e3, dirty_rms * 1e3, flagged, trials);
  EXPECT_LE(dirty_rms, 1.2 * clean_rms);
  EXPECT_GE(flagged,
            trials * 95 / 100);  // a 8 sigma touch is flagged nearly always
}

// ---- Excluding touches (--exclude) -----------------------------------------

TEST(TouchSelectors, ParseOneListAndTop) {
  const auto one = ParseTouchSelectors("PSM1:3");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].arm, "PSM1");
  EXPECT_FALSE(one[0].is_top);
  EXPECT_EQ(one[0].dot_id, 3);
  EXPECT_EQ(one[0].ToString(), "PSM1:3");
  const auto list = ParseTouchSelectors(" PSM1:3 , PSM2:top,ECM:12,");
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[1].arm, "PSM2");
  EXPECT_TRUE(list[1].is_top);
  EXPECT_EQ(list[1].ToString(), "PSM2:top");
  EXPECT_EQ(list[2].dot_id, 12);
}

TEST(TouchSelectors, MalformedSelectorsNameTheItem) {
  for (const std::string bad :
       {"PSM1", ":3", "PSM1:", "PSM1:x", "PSM1:-1", "PSM1:3.5", "PSM1:TOP"}) {
    try {
      ParseTouchSelectors("PSM2:1," + bad, "--exclude");
      ADD_FAILURE() << bad << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "--exclude") << bad;
      EXPECT_EQ(e.field(), bad) << e.what();
      EXPECT_NE(std::string(e.what()).find("ARM:DOT_ID"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(ParseTouchSelectors(""), InputError);
  EXPECT_THROW(ParseTouchSelectors(" , "), InputError);
}

// A session with one injected 8 mm mis-touch of PSM1: the refinement flags
// it; excluding it (by the dot the simulator displaced) removes the
// outlier, lowers the touch residuals and changes the estimate, and the
// result records the exclusion.
TEST(ExcludeTouches, LeavingOutTheMisTouchRemovesTheOutlier) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.arms[0].outliers = 1;
  sc.arms[0].outlier_size = 8e-3;
  ASSERT_EQ(sc.arms[0].name, "PSM1");
  std::mt19937 rng(31);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  ASSERT_EQ(truth.outliers.size(), 1u);
  const std::string bad = "PSM1:" + std::to_string(truth.outliers[0].dot);
  const std::string bad_what =
      "PSM1 dot " + std::to_string(truth.outliers[0].dot);

  const Calibration with = CalibrateObservations(obs);
  Observations cleaned = obs;
  ExcludeTouches(&cleaned, ParseTouchSelectors(bad));
  EXPECT_EQ(cleaned.excluded_touches, std::vector<std::string>{bad});
  EXPECT_EQ(cleaned.FindArm("PSM1")->touches.size() + 1,
            obs.FindArm("PSM1")->touches.size());
  EXPECT_EQ(cleaned.FindArm("PSM2")->touches.size(),
            obs.FindArm("PSM2")->touches.size());
  const Calibration without = CalibrateObservations(cleaned);
  EXPECT_TRUE(with.excluded_touches.empty());
  EXPECT_EQ(without.excluded_touches, std::vector<std::string>{bad});

  auto flagged = [&](const Calibration& c) {
    for (const OutlierReport& o : c.outliers)
      if (o.group == "touch" && o.what == bad_what) return true;
    return false;
  };
  auto touch_rms = [](const Calibration& c) {
    for (const ResidualGroup& g : c.residuals)
      if (g.name == "touch") return g.rms;
    return -1.0;
  };
  std::printf("mis-touch %s: touch RMS %.3f -> %.3f mm\n", bad.c_str(),
              touch_rms(with), touch_rms(without));
  EXPECT_NE(without.Find("board", "PSM1")->T_parent_child.t,
            with.Find("board", "PSM1")->T_parent_child.t);
  EXPECT_TRUE(flagged(with));
  EXPECT_FALSE(flagged(without));
  EXPECT_TRUE(without.outliers.empty() ||
              std::none_of(without.outliers.begin(), without.outliers.end(),
                           [](const OutlierReport& o) {
                             return o.group == "touch" &&
                                    o.what.rfind("PSM1", 0) == 0;
                           }));
  EXPECT_LT(touch_rms(without), 0.7 * touch_rms(with));
}

// Without the robust loss a mis-touch pulls PSM1 away; leaving it out brings
// it back (RMS over 20 sessions; with the default Huber loss it is
// down-weighted already, see RefineMonteCarlo.OneMisTouchIsDownWeighted...).
TEST(ExcludeTouches, LeavingOutTheMisTouchUndoesItsBias) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.arms[0].outliers = 1;
  sc.arms[0].outlier_size = 8e-3;
  PipelineOptions plain;
  plain.refine.loss = Loss::kNone;
  const int trials = 20;
  double ms_with = 0, ms_without = 0;
  std::mt19937 rng(32);
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    ASSERT_EQ(truth.outliers.size(), 1u);
    Observations cleaned = obs;
    ExcludeTouches(&cleaned, {{"PSM1", false, truth.outliers[0].dot}});
    const Rigid3& T_true = truth.truth.Find("board", "PSM1")->T_parent_child;
    // Over the workspace (metrics.h): the translation of board -> PSM1 is the
    // arm base, far from the board.
    auto error = [&](const Observations& o) {
      const Calibration c = CalibrateObservations(o, plain);
      return PointTransferError(c.Find("board", "PSM1")->T_parent_child, T_true,
                                T_true.inverse(), WorkspacePoints())
          .rms;
    };
    ms_with += std::pow(error(obs), 2) / trials;
    ms_without += std::pow(error(cleaned), 2) / trials;
  }
  std::printf(
      "board->PSM1 workspace RMS without robust loss: with the mis-touch "
      "%.3f mm, excluded %.3f mm\n",
      std::sqrt(ms_with) * 1e3, std::sqrt(ms_without) * 1e3);
  EXPECT_LT(std::sqrt(ms_without), 0.7 * std::sqrt(ms_with));
}

TEST(ExcludeTouches, TopAndEveryTouchOfADot) {
  Scenario sc = BuiltinScenario("noise-free-fixed");
  sc.arms[0].touch_top = true;
  std::mt19937 rng(3);
  SimTruth truth;
  Observations obs = SimulateObservations(sc, rng, &truth);
  ArmObservations& psm1 = obs.arms[0];
  ASSERT_EQ(psm1.name, "PSM1");
  // A second touch of the first dot: both go.
  ASSERT_FALSE(psm1.touches.empty());
  psm1.touches.push_back(psm1.touches[0]);
  const int dot = obs.board.dots[psm1.touches[0].dot_index].id;
  const size_t before = psm1.touches.size();
  ASSERT_TRUE(std::any_of(psm1.touches.begin(), psm1.touches.end(),
                          [](const TouchObservation& t) { return t.is_top; }));
  ExcludeTouches(
      &obs, ParseTouchSelectors("PSM1:" + std::to_string(dot) + ",PSM1:top"));
  EXPECT_EQ(obs.arms[0].touches.size(), before - 3);
  for (const TouchObservation& t : obs.arms[0].touches) {
    EXPECT_FALSE(t.is_top);
    EXPECT_NE(obs.board.dots[t.dot_index].id, dot);
  }
  EXPECT_EQ(
      obs.excluded_touches,
      (std::vector<std::string>{"PSM1:" + std::to_string(dot), "PSM1:top"}));
}

TEST(ExcludeTouches, SelectorMatchingNothingIsAnErrorAndChangesNothing) {
  Scenario sc = BuiltinScenario("noise-free-fixed");
  sc.arms[0].touch_top = false;
  std::mt19937 rng(4);
  SimTruth truth;
  const Observations obs = SimulateObservations(sc, rng, &truth);
  const int dot = obs.board.dots[obs.arms[0].touches[0].dot_index].id;
  const std::string good = obs.arms[0].name + ":" + std::to_string(dot);
  struct Case {
    std::string selector, expected;
  };
  for (const Case& c :
       std::vector<Case>{{"PSM9:" + std::to_string(dot), "no arm 'PSM9'"},
                         {obs.arms[0].name + ":999", "matches no touch"},
                         {obs.arms[0].name + ":top", "matches no touch"}}) {
    Observations o = obs;
    try {
      ExcludeTouches(&o, ParseTouchSelectors(good + "," + c.selector));
      ADD_FAILURE() << c.selector << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.selector);
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
          << e.what();
    }
    // The valid selector before it was not applied either.
    EXPECT_EQ(o.arms[0].touches.size(), obs.arms[0].touches.size());
    EXPECT_TRUE(o.excluded_touches.empty());
  }
}

}  // namespace
}  // namespace touchcal
