// Monte-Carlo of the depth scale and the static depth field (issue 16):
// fast observation-level sessions of the paper setup (fixed camera), depth
// read 0, 1.5 and 3 % long, and a depth field that is the same in every
// frame. Prints the figures of docs/accuracy.md.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>

#include "touchcal/closed_form.h"
#include "touchcal/metrics.h"
#include "touchcal/refine.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

struct Figures {
  double camera_rms_mm = 0;  // camera<->PSM1 point transfer over the workspace
  double mean_nees = 0;      // over the transforms
  std::map<std::string, double> nees;
  int warned = 0;  // trials with an "unmodelled misfit" warning
};

// The simulated world: the depth read (1 + scale) times long, its
// correlated field static (the same in every frame) or drawn per frame, and
// the depth map shifted against colour by misregistration_px.
struct World {
  bool static_field = false;
  double scale = 0;
  Eigen::Vector2d misregistration_px = Eigen::Vector2d::Zero();
};

Figures RunTrials(const World& world, const RefineOptions& options,
                  unsigned seed, int trials) {
  std::mt19937 rng(seed);
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.correlated_depth = true;
  scenario.depth_error.is_static = world.static_field;
  scenario.depth_scale_bias = world.scale;
  scenario.depth_misregistration_px = world.misregistration_px;
  const auto workspace = WorkspacePoints();
  Figures f;
  double ms = 0;
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    Observations obs = SimulateObservations(scenario, rng, &truth);
    const Calibration refined =
        Refine(obs, SolveSeedMethod(obs, "closed-form"), options);
    const Rigid3 Tc1 = RelativeTransform(truth.truth, "camera", "PSM1");
    const Rigid3 T1b = RelativeTransform(truth.truth, "PSM1", "board");
    ms += std::pow(
        PointTransferError(RelativeTransform(refined, "camera", "PSM1"), Tc1,
                           T1b, workspace)
            .rms,
        2);
    for (const auto& w : refined.warnings)
      if (w.rfind("unmodelled misfit", 0) == 0) {
        ++f.warned;
        break;
      }
    for (const auto& t : refined.transforms) {
      const TransformEstimate* tt = truth.truth.Find(t.parent, t.child);
      if (tt && t.covariance)
        f.nees[t.parent + "<-" + t.child] +=
            Nees(tt->T_parent_child, t.T_parent_child, *t.covariance) / trials;
    }
  }
  f.camera_rms_mm = std::sqrt(ms / trials) * 1e3;
  for (const auto& [name, n] : f.nees) f.mean_nees += n / f.nees.size();
  return f;
}

void Print(const char* label, const Figures& f) {
  std::printf("%-44s camera<->PSM1 %.3f mm RMS, mean NEES %.2f (", label,
              f.camera_rms_mm, f.mean_nees);
  for (const auto& [name, n] : f.nees) std::printf(" %s %.2f", name.c_str(), n);
  std::printf(" ), misfit warned in %d trials\n", f.warned);
}

constexpr int kTrials = 200;

TEST(DepthScaleMonteCarlo, ScaleBiasUpTo3PercentHonestAndNearBiasFree) {
  const RefineOptions with;  // the defaults: scale estimated
  RefineOptions without;
  without.estimate_depth_scale = false;
  const Figures free = RunTrials(World{}, with, 1600, kTrials);
  Print("scale 0 %, estimated (seed 1600)", free);
  EXPECT_LE(free.warned, kTrials / 50) << "false misfit warnings";
  EXPECT_GE(free.mean_nees, 4.5);
  EXPECT_LE(free.mean_nees, 7.5);
  EXPECT_GE(free.nees.at("board<-camera"), 4.5);
  EXPECT_LE(free.nees.at("board<-camera"), 7.5);
  const Figures today_free = RunTrials(World{}, without, 1600, kTrials);
  Print("scale 0 %, not estimated (seed 1600)", today_free);
  EXPECT_LE(today_free.warned, kTrials / 50) << "false misfit warnings";
  for (double scale : {0.015, 0.03}) {
    const Figures f = RunTrials(World{false, scale}, with, 1600, kTrials);
    char label[64];
    std::snprintf(label, sizeof(label), "scale %.1f %%, estimated (seed 1600)",
                  scale * 100);
    Print(label, f);
    EXPECT_LE(f.camera_rms_mm, 1.2 * free.camera_rms_mm) << scale;
    EXPECT_GE(f.mean_nees, 4.5) << scale;
    EXPECT_LE(f.mean_nees, 7.5) << scale;
    EXPECT_GE(f.nees.at("board<-camera"), 4.5) << scale;
    EXPECT_LE(f.nees.at("board<-camera"), 7.5) << scale;
    EXPECT_LE(f.warned, kTrials / 50) << "false misfit warnings at " << scale;
    const Figures g = RunTrials(World{false, scale}, without, 1600, kTrials);
    std::snprintf(label, sizeof(label),
                  "scale %.1f %%, not estimated (seed 1600)", scale * 100);
    Print(label, g);
    EXPECT_GT(g.mean_nees, 7.5)
        << "today's model is over-confident at " << scale;
  }
}

// The depth field the same in every frame of the fixed camera, or drawn
// per frame: the default split of the nuisance prior (depth_static_fraction)
// keeps both honest; the other splits are printed for docs/accuracy.md.
TEST(DepthScaleMonteCarlo, StaticAndPerViewDepthFieldHonest) {
  for (double fraction : {0.0, 0.75, 1.0}) {
    RefineOptions options;
    options.depth_static_fraction = fraction;
    for (bool static_field : {false, true}) {
      const Figures f =
          RunTrials(World{static_field, 0.015}, options, 1700, kTrials);
      char label[96];
      std::snprintf(label, sizeof(label),
                    "%s field, scale 1.5 %%, static fraction %.2f",
                    static_field ? "static" : "per-view", fraction);
      Print(label, f);
      if (fraction != RefineOptions().depth_static_fraction) continue;
      EXPECT_GE(f.mean_nees, 4.5) << label;
      EXPECT_LE(f.mean_nees, 7.5) << label;
      EXPECT_LE(f.warned, kTrials / 50) << label;
      for (const auto& [name, nees] : f.nees) {
        EXPECT_GE(nees, 4.5) << label << " " << name;
        EXPECT_LE(nees, 7.5) << label << " " << name;
      }
    }
  }
}

// Depth shifted against colour (the factory depth-to-colour extrinsics off
// by a fraction of a pixel to a pixel or two) in the world of an
// uncalibrated D435 (static field, depth 1.8 % short, as
// datasets/d435-uncalibrated): not modelled, absorbed by the depth nuisance
// and the scale. Up to 1 px the refined camera stays within 1.2x its
// unshifted error and NEES stays honest; 2 px is printed.
TEST(DepthScaleMonteCarlo, MisregistrationAbsorbedWithoutBias) {
  const RefineOptions options;
  const Figures none = RunTrials(World{true, -0.018}, options, 1800, kTrials);
  Print("static field, scale -1.8 %, no shift", none);
  for (const double shift : {0.5, 1.0, 2.0}) {
    const Eigen::Vector2d d = Eigen::Vector2d(1, 1).normalized() * shift;
    const Figures f = RunTrials(World{true, -0.018, d}, options, 1800, kTrials);
    char label[96];
    std::snprintf(label, sizeof(label),
                  "static field, scale -1.8 %%, shift %.1f px", shift);
    Print(label, f);
    if (shift > 1.0) continue;
    EXPECT_LE(f.camera_rms_mm, 1.2 * none.camera_rms_mm) << label;
    EXPECT_GE(f.mean_nees, 4.5) << label;
    EXPECT_LE(f.mean_nees, 7.5) << label;
    EXPECT_GE(f.nees.at("board<-camera"), 4.5) << label;
    EXPECT_LE(f.nees.at("board<-camera"), 7.5) << label;
  }
}

}  // namespace
}  // namespace touchcal
