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

// Post-processing of the simulator's views: every view's depth field
// replaced by view 0's (a static field; the simulator draws one per view),
// then the depth read (1 + scale) times long.
void MakeWorld(const SimTruth& truth, bool static_field, double scale,
               Observations* obs) {
  const ColorIntrinsics& K = obs->camera->color;
  for (size_t i = 0; i < obs->views.size(); ++i) {
    for (auto& p : obs->views[i].depth_points) {
      if (static_field && i > 0 && i < truth.depth_fields.size()) {
        const double u = K.fx * p.x() / p.z() + K.cx,
                     v = K.fy * p.y() / p.z() + K.cy;
        const double dz = truth.depth_fields[0].Evaluate(K, u, v, p) -
                          truth.depth_fields[i].Evaluate(K, u, v, p);
        p *= (p.z() + dz) / p.z();
      }
      p *= 1 + scale;
    }
  }
}

Figures RunTrials(bool static_field, double scale, const RefineOptions& options,
                  unsigned seed, int trials) {
  std::mt19937 rng(seed);
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.correlated_depth = true;
  const auto workspace = WorkspacePoints();
  Figures f;
  double ms = 0;
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    Observations obs = SimulateObservations(scenario, rng, &truth);
    MakeWorld(truth, static_field, scale, &obs);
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
  const Figures free = RunTrials(false, 0.0, with, 1600, kTrials);
  Print("scale 0 %, estimated (seed 1600)", free);
  EXPECT_LE(free.warned, kTrials / 50) << "false misfit warnings";
  const Figures today_free = RunTrials(false, 0.0, without, 1600, kTrials);
  Print("scale 0 %, not estimated (seed 1600)", today_free);
  EXPECT_LE(today_free.warned, kTrials / 50) << "false misfit warnings";
  for (double scale : {0.015, 0.03}) {
    const Figures f = RunTrials(false, scale, with, 1600, kTrials);
    char label[64];
    std::snprintf(label, sizeof(label), "scale %.1f %%, estimated (seed 1600)",
                  scale * 100);
    Print(label, f);
    EXPECT_LE(f.camera_rms_mm, 1.2 * free.camera_rms_mm) << scale;
    EXPECT_GE(f.mean_nees, 4.5) << scale;
    EXPECT_LE(f.mean_nees, 7.5) << scale;
    EXPECT_LE(f.warned, kTrials / 50) << "false misfit warnings at " << scale;
    const Figures g = RunTrials(false, scale, without, 1600, kTrials);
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
      const Figures f = RunTrials(static_field, 0.015, options, 1700, kTrials);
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

}  // namespace
}  // namespace touchcal
