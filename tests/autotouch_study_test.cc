// The autonomous-touching study of issue 17 (docs/performance.md,
// "Autonomous touching (issue 17)"), over 100 fixed seeds, on the paper's
// fixed-camera scenario with a flat and with a divot board:
//   - touch error against the truth: the simulator's teleoperated touches
//     (touch_noise 0.5 mm per axis for the PSMs) against autonomous touches
//     (Controller + SimulatedArm, seeded by 3 of those manual touches, all
//     8 dots touched autonomously);
//   - what it gives the calibration: the PSM1<->PSM2 point transfer of the
//     refined calibration (fast observation-level mode, closed form seed,
//     Refine) with the arms' touches manual or autonomous;
//   - speed: time per touch and per 8-dot arm.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/autotouch_bench.h"
#include "touchcal/closed_form.h"
#include "touchcal/metrics.h"
#include "touchcal/refine.h"

namespace touchcal {
namespace {

using autotouch::Controller;

constexpr double kDt = 0.004;  // 250 Hz, a ROS node's rate
constexpr int kSeeds = 100;

struct Stats {
  double manual_ss = 0, manual_plane_ss = 0, manual_normal_ss = 0;
  int manual_n = 0;
  double auto_ss = 0, auto_plane_ss = 0, auto_normal_ss = 0;
  int auto_n = 0;
  double transfer_manual_ss = 0, transfer_auto_ss = 0;
  int transfers = 0, auto_better = 0;
  double touch_time = 0, arm_time = 0;
  int touch_count = 0, arm_count = 0, failed_runs = 0;
  double max_force = 0;

  void AddTouch(const Eigen::Vector3d& e_board, bool manual) {
    const double plane = e_board.head<2>().squaredNorm();
    const double normal = e_board.z() * e_board.z();
    if (manual) {
      manual_ss += plane + normal;
      manual_plane_ss += plane;
      manual_normal_ss += normal;
      ++manual_n;
    } else {
      auto_ss += plane + normal;
      auto_plane_ss += plane;
      auto_normal_ss += normal;
      ++auto_n;
    }
  }
};

double Rms(double ss, int n) { return n ? 1e3 * std::sqrt(ss / n) : 0; }

// Replaces the arm's touches with autonomous ones: 3 of its manual touches
// seed the run (dots 0, 3, 5), then every dot is touched autonomously
// (retouch_seeds). The top touch is dropped (not touched autonomously).
bool AutoTouchArm(ArmObservations* arm, const Board& board,
                  const std::vector<Eigen::Vector3d>& true_dots,
                  const Rigid3& T_board_arm, double declared_sigma,
                  std::mt19937& rng, Stats* stats) {
  const Rigid3 T_arm_board = T_board_arm.inverse();
  autotouch::Setup setup;
  setup.board = board;
  setup.arm = arm->name;
  for (const Dot& d : board.dots) setup.dots.push_back(d.id);
  setup.retouch_seeds = true;
  for (const TouchObservation& t : arm->touches) {
    if (t.is_top) continue;
    const int id = board.dots[t.dot_index].id;
    if (id != 0 && id != 3 && id != 5) continue;
    Touch touch;
    touch.dot = id;
    touch.samples = {t.p_in_arm};
    setup.seed_touches.push_back(touch);
  }
  for (double x : {-0.065, 0.065})
    for (double y : {-0.065, 0.065})
      setup.workspace_points.push_back(T_arm_board *
                                       Eigen::Vector3d(x, y, 0.0));
  SimulatedArmOptions o;
  o.T_arm_board = T_arm_board;
  o.dots = true_dots;
  o.divot = board.divot;
  const Eigen::Vector3d n = T_arm_board.rotation().col(2);
  o.initial_pose =
      Rigid3(Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), -n),
             T_arm_board * true_dots[board.DotIndex(5)] + 0.005 * n);
  Controller ctrl(setup);
  SimulatedArm sim(o, rng);
  const autotouch_bench::RunLog log = autotouch_bench::RunLoop(
      &ctrl, &sim, kDt, 400.0, nullptr,
      [&](const autotouch::Command&, const SimulatedArm& a) {
        stats->max_force = std::max(stats->max_force, a.contact_force());
      });
  if (!log.finished || ctrl.touches().size() != board.dots.size()) {
    std::printf("%s: run failed: %s\n", arm->name.c_str(), log.message.c_str());
    ++stats->failed_runs;
    return false;
  }
  arm->touches.clear();
  arm->touch_sigma = declared_sigma;
  for (const autotouch::TouchRecord& r : ctrl.records()) {
    TouchObservation t;
    t.dot_index = board.DotIndex(r.touch.dot);
    t.p_in_arm = r.touch.Mean();
    t.num_samples = static_cast<int>(r.touch.samples.size());
    arm->touches.push_back(t);
    stats->AddTouch(T_board_arm * t.p_in_arm - true_dots[t.dot_index], false);
    stats->touch_time += r.end_time - r.start_time;
    ++stats->touch_count;
  }
  stats->arm_time += ctrl.records().back().end_time;
  ++stats->arm_count;
  return true;
}

Stats RunStudy(bool divot, unsigned seed) {
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.board = autotouch_bench::PaperBoard(divot);
  // Autonomous touches: the declared sigma of what the study measures
  // (docs/performance.md): the flat board's is the estimate's error.
  const double declared = divot ? 0.15e-3 : 0.5e-3;
  Stats stats;
  std::mt19937 rng(seed);
  const auto workspace = WorkspacePoints();
  for (int trial = 0; trial < kSeeds; ++trial) {
    SimTruth truth;
    const Observations manual = SimulateObservations(scenario, rng, &truth);
    Observations autonomous = manual;
    bool ok = true;
    for (ArmObservations& arm : autonomous.arms) {
      if (arm.name == "ECM") continue;
      const Rigid3 T_board_arm =
          truth.truth.Find("board", arm.name)->T_parent_child;
      for (const TouchObservation& t : arm.touches)
        if (!t.is_top)
          stats.AddTouch(
              T_board_arm * t.p_in_arm - truth.true_dots[t.dot_index], true);
      ok &= AutoTouchArm(&arm, scenario.board, truth.true_dots, T_board_arm,
                         declared, rng, &stats);
    }
    if (!ok) continue;
    const Rigid3 T12 = RelativeTransform(truth.truth, "PSM1", "PSM2");
    const Rigid3 T2b = RelativeTransform(truth.truth, "PSM2", "board");
    double e[2];
    int k = 0;
    for (const Observations* obs :
         std::vector<const Observations*>{&manual, &autonomous}) {
      const Calibration closed = SolveSeedMethod(*obs, "closed-form");
      const Calibration refined = Refine(*obs, closed, RefineOptions());
      e[k++] = PointTransferError(RelativeTransform(refined, "PSM1", "PSM2"),
                                  T12, T2b, workspace)
                   .rms;
    }
    stats.transfer_manual_ss += e[0] * e[0];
    stats.transfer_auto_ss += e[1] * e[1];
    stats.auto_better += e[1] < e[0];
    ++stats.transfers;
  }
  std::printf(
      "[%s board, %d seeds] touch error RMS (3D / in plane / normal), mm:\n"
      "  manual     %.3f / %.3f / %.3f  (%d touches)\n"
      "  autonomous %.3f / %.3f / %.3f  (%d touches)\n"
      "  PSM1<->PSM2 transfer RMS, refined: manual %.3f mm, autonomous "
      "%.3f mm (autonomous better in %d of %d)\n"
      "  time per touch %.1f s, per 8-dot arm %.1f s; max contact force "
      "%.2f N; failed runs %d\n",
      divot ? "divot" : "flat", kSeeds, Rms(stats.manual_ss, stats.manual_n),
      Rms(stats.manual_plane_ss, stats.manual_n),
      Rms(stats.manual_normal_ss, stats.manual_n), stats.manual_n,
      Rms(stats.auto_ss, stats.auto_n), Rms(stats.auto_plane_ss, stats.auto_n),
      Rms(stats.auto_normal_ss, stats.auto_n), stats.auto_n,
      Rms(stats.transfer_manual_ss, stats.transfers),
      Rms(stats.transfer_auto_ss, stats.transfers), stats.auto_better,
      stats.transfers, stats.touch_time / std::max(1, stats.touch_count),
      stats.arm_time / std::max(1, stats.arm_count), stats.max_force,
      stats.failed_runs);
  return stats;
}

TEST(AutotouchStudy, DivotBoardAutonomousTouchesBeatManual) {
  const Stats s = RunStudy(true, 1717);
  EXPECT_EQ(s.failed_runs, 0);
  EXPECT_EQ(s.transfers, kSeeds);
  // Measured ~0.1 mm against ~0.87 mm: a margin far beyond the 100-seed
  // spread of either RMS.
  EXPECT_LT(Rms(s.auto_ss, s.auto_n), 0.5 * Rms(s.manual_ss, s.manual_n));
  EXPECT_LT(Rms(s.transfer_auto_ss, s.transfers),
            Rms(s.transfer_manual_ss, s.transfers));
  EXPECT_LT(s.max_force, 1.0);
}

TEST(AutotouchStudy, FlatBoardAutonomousTouchesAreConsistentNotBetter) {
  const Stats s = RunStudy(false, 1718);
  EXPECT_EQ(s.failed_runs, 0);
  EXPECT_EQ(s.transfers, kSeeds);
  // Out of plane the autonomous contact is exact (the arm's own signals);
  // in plane it is the estimate's error, about a manual touch's.
  EXPECT_LT(Rms(s.auto_normal_ss, s.auto_n),
            0.5 * Rms(s.manual_normal_ss, s.manual_n));
}

}  // namespace
}  // namespace touchcal
