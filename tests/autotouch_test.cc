// autotouch::Controller against SimulatedArm in closed loop at 1 kHz: full
// runs on a flat and a divot board, and every safety case of issue 17.
#include "touchcal/autotouch.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/autotouch_bench.h"
#include "touchcal/errors.h"
#include "touchcal/pipeline.h"

namespace touchcal {
namespace {

using autotouch::Command;
using autotouch::Controller;
using autotouch_bench::Bench;
using autotouch_bench::MakeBench;
using autotouch_bench::RunLog;
using autotouch_bench::RunLoop;

constexpr double kDt = 0.001;

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// Distance of each autonomous touch from the true reference point.
std::vector<double> TouchErrors(const Bench& b, const Controller& c) {
  std::vector<double> e;
  for (const Touch& t : c.touches())
    e.push_back(
        (t.Mean() - b.T_arm_board * b.board.dots[b.board.DotIndex(t.dot)].xyz)
            .norm());
  return e;
}

void ExpectFullRun(bool divot, double max_error) {
  std::mt19937 rng(5);
  const Bench b = MakeBench(divot, rng);
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  double max_force = 0;
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 200.0, nullptr,
                             [&](const Command&, const SimulatedArm& a) {
                               max_force =
                                   std::max(max_force, a.contact_force());
                             });
  ASSERT_TRUE(log.finished) << log.message;
  EXPECT_FALSE(log.aborted);
  ASSERT_EQ(ctrl.touches().size(), 5u);  // 8 dots, 3 seeds
  const std::vector<int> expected = {1, 2, 4, 6, 7};
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(ctrl.touches()[i].dot, expected[i]);
    EXPECT_EQ(ctrl.touches()[i].samples.size(), 6u);
  }
  std::printf("%s board: %d moves, %.1f s simulated; touch errors (mm):",
              divot ? "divot" : "flat", log.moves, log.end_time);
  for (double e : TouchErrors(b, ctrl)) {
    std::printf(" %.3f", 1e3 * e);
    EXPECT_LT(e, max_error);
  }
  std::printf("; max force %.2f N\n", max_force);
  // Gentle: the press stays below 1 N.
  EXPECT_LT(max_force, 1.0);
  for (const autotouch::TouchRecord& r : ctrl.records())
    EXPECT_GT(r.end_time - r.start_time, 5.0);  // 10 mm at <= 2 mm/s
  EXPECT_GT(max_force, 0.05);
  // The arm ends retracted, above the board.
  const Eigen::Vector3d n = b.T_arm_board.rotation().col(2);
  EXPECT_GT((arm.true_tip() - b.T_arm_board.t).dot(n), 0.008);
}

TEST(Autotouch, FlatBoardTouchesEveryDot) { ExpectFullRun(false, 1.5e-3); }

TEST(Autotouch, DivotBoardTouchesEveryDotAtTheApex) {
  ExpectFullRun(true, 0.25e-3);
}

// A session of PSM1's touches on the board.
Session ArmSession(const Board& board, const std::vector<Touch>& touches,
                   double touch_sigma) {
  Session s;
  s.name = "autotouch";
  s.board = board;
  Arm a;
  a.name = "PSM1";
  a.touch_sigma = touch_sigma;
  a.touches = touches;
  s.arms.push_back(a);
  return s;
}

TEST(Autotouch, TouchesFitTheSessionTouchList) {
  // A divot board session with the seeds and the autonomous touches writes
  // and reads back exactly, and validates.
  std::mt19937 rng(14);
  const Bench b = MakeBench(true, rng);
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  ASSERT_TRUE(RunLoop(&ctrl, &arm, kDt, 200.0).finished);
  std::vector<Touch> touches = b.setup.seed_touches;
  for (const Touch& t : ctrl.touches()) touches.push_back(t);
  const Session s = ArmSession(b.board, touches, 0.15e-3);
  ASSERT_EQ(s.arms[0].touches.size(), 8u);
  EXPECT_NO_THROW(ValidateSession(s));
  const std::string yaml = SessionToYaml(s);
  const Session back = SessionFromYaml(yaml);
  EXPECT_EQ(SessionToYaml(back), yaml);
  ASSERT_TRUE(back.board.divot.has_value());
  EXPECT_EQ(back.arms[0].touches.size(), 8u);
  EXPECT_EQ(back.arms[0].touches[3].samples.size(), 6u);
}

// Issue 25 (U14): the divot centres the tip to a few hundredths of a mm,
// and the session's touch_sigma is measured on the touches instead of
// copying the plan's hand-guided 0.8 mm (a covariance ~100x too large).
TEST(Autotouch, DivotTouchSigmaFitsTheContact) {
  std::mt19937 rng(21);
  Bench b = MakeBench(true, rng);
  b.setup.retouch_seeds = true;
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  ASSERT_TRUE(RunLoop(&ctrl, &arm, kDt, 300.0).finished);
  const std::vector<Touch> touches = ctrl.touches();
  ASSERT_EQ(touches.size(), 8u);
  double sum = 0;
  for (double e : TouchErrors(b, ctrl)) sum += e * e;
  const double true_rms = std::sqrt(sum / (3.0 * touches.size()));
  const auto fit = autotouch::FitDivotTouchSigma(b.board, touches, 0.8e-3);
  ASSERT_TRUE(fit.has_value());
  std::printf("true per-axis RMS %.4f mm; %s\n", 1e3 * true_rms,
              fit->note.c_str());
  EXPECT_EQ(fit->dof, 18);
  EXPECT_GT(fit->sigma, 0.5 * true_rms);
  EXPECT_LT(fit->sigma, 2.0 * true_rms);
  EXPECT_LT(fit->sigma, 0.8e-3 / 5);
  EXPECT_GE(fit->sigma, fit->reading_spread);
  EXPECT_GT(fit->reading_spread, 0.0);
  EXPECT_TRUE(Contains(fit->note, "in place of the plan's 0.800 mm"))
      << fit->note;
  // The plan's value stays on a flat board, on fewer than 4 dots, and when
  // the touches scatter more than it says.
  EXPECT_FALSE(autotouch::FitDivotTouchSigma(MakeBench(false, rng).board,
                                             touches, 0.8e-3));
  EXPECT_FALSE(autotouch::FitDivotTouchSigma(
      b.board, {touches[0], touches[1], touches[2], touches[0]}, 0.8e-3));
  EXPECT_DOUBLE_EQ(
      autotouch::FitDivotTouchSigma(b.board, touches, 0.1 * true_rms)->sigma,
      0.1 * true_rms);
}

// End to end: the autonomous divot touches as an arm-only session. With
// the plan's 0.8 mm the refinement says the covariance is pessimistic; with
// the measured touch_sigma it does not, and board<-PSM1 claims a far
// smaller 1-sigma that still covers its error.
TEST(Autotouch, DivotSessionWithTheMeasuredTouchSigmaIsHonest) {
  std::mt19937 rng(22);
  Bench b = MakeBench(true, rng);
  b.setup.retouch_seeds = true;
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  ASSERT_TRUE(RunLoop(&ctrl, &arm, kDt, 300.0).finished);
  const auto fit =
      autotouch::FitDivotTouchSigma(b.board, ctrl.touches(), 0.8e-3);
  ASSERT_TRUE(fit.has_value());
  std::vector<double> claimed;
  for (const double sigma : {0.8e-3, fit->sigma}) {
    const Calibration cal =
        CalibrateSession(ArmSession(b.board, ctrl.touches(), sigma));
    const TransformEstimate* est = cal.Find("board", "PSM1");
    ASSERT_TRUE(est && est->covariance);
    int pessimistic = 0;
    for (const std::string& w : cal.warnings)
      pessimistic += Contains(w, "pessimistic noise model: touch");
    EXPECT_EQ(pessimistic, sigma == fit->sigma ? 0 : 1) << sigma;
    const Matrix6d& C = *est->covariance;
    claimed.push_back(std::sqrt(C(0, 0) + C(1, 1) + C(2, 2)));
    const Vector6d e = BoxMinus(b.T_arm_board.inverse(), est->T_parent_child);
    std::printf(
        "touch_sigma %.3f mm: board<-PSM1 off by %.4f mm, claimed "
        "1-sigma %.4f mm\n",
        1e3 * sigma, 1e3 * e.head<3>().norm(), 1e3 * claimed.back());
    for (int k = 0; k < 3; ++k)
      EXPECT_LT(std::abs(e[k]), 3 * std::sqrt(C(k, k)));
  }
  EXPECT_LT(claimed[1], claimed[0] / 3);
}

TEST(Autotouch, GoalOutsideTheWorkspaceIsRefusedNamingTheDotAndTheFlag) {
  std::mt19937 rng(6);
  Bench b = MakeBench(false, rng);
  // A 1 mm margin: the lowest goal (3 mm below the dot) is below the box.
  b.setup.workspace_points.clear();
  b.setup.limits.workspace_margin = 0.001;
  b.setup.dots = {0, 3, 5, 2};
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  const Rigid3 start = arm.setpoint_cp();
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 5.0);
  EXPECT_TRUE(log.aborted);
  EXPECT_EQ(log.moves, 0);  // nothing commanded
  EXPECT_TRUE(Contains(log.message, "dot 2: the lowest goal")) << log.message;
  EXPECT_TRUE(Contains(log.message, "outside the workspace")) << log.message;
  EXPECT_LT((arm.setpoint_cp().t - start.t).norm(), 1e-3);
  // The dry run flags it too, with the margin it needs, which the message
  // names with its flag.
  double need = 0;
  for (const autotouch::Goal& g : ctrl.PlannedGoals())
    if (g.dot == "dot 2" && g.kind == "lowest") {
      EXPECT_FALSE(g.inside_workspace);
      need = g.needed_margin;
    }
  EXPECT_GT(need, 0.001);
  EXPECT_LT(need, 0.004);
  char flag[64];
  std::snprintf(flag, sizeof flag, "needs --workspace_margin %.3f (now 0.001)",
                std::ceil(need * 1e3) / 1e3);
  EXPECT_TRUE(Contains(log.message, flag)) << flag << "\n" << log.message;
  // That margin takes it.
  b.setup.limits.workspace_margin = std::ceil(need * 1e3) / 1e3;
  for (const autotouch::Goal& g : Controller(b.setup).PlannedGoals())
    EXPECT_TRUE(g.inside_workspace) << g.dot << " " << g.kind;
}

// Issue 25 (U4): the box of three neighbouring seeds alone, with the
// default margin, reached only the dots near them; the registered board's
// dots now span the workspace.
TEST(Autotouch, DefaultWorkspaceTakesEveryDotOfTheBoard) {
  for (const std::vector<int>& seeds :
       {std::vector<int>{0, 1, 2}, std::vector<int>{0, 3, 5}}) {
    std::mt19937 rng(7);
    Bench b = MakeBench(false, rng);
    b.setup.workspace_points.clear();
    b.setup.seed_touches.clear();
    for (int id : seeds) {
      Touch t;
      t.dot = id;
      t.samples.push_back(b.T_arm_board *
                          b.board.dots[b.board.DotIndex(id)].xyz);
      b.setup.seed_touches.push_back(t);
    }
    const Controller ctrl(b.setup);
    const std::vector<autotouch::Goal> goals = ctrl.PlannedGoals();
    ASSERT_EQ(goals.size(), 5u * 4u);
    for (const autotouch::Goal& g : goals)
      EXPECT_TRUE(g.inside_workspace)
          << "seeds " << seeds[0] << seeds[1] << seeds[2] << ": " << g.dot
          << " " << g.kind;
  }
}

TEST(Autotouch, PedalReleaseHoldsOnTheNextStepAndStopsWithin50ms) {
  std::mt19937 rng(7);
  const Bench b = MakeBench(false, rng);
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  // Release 2 s in (moving towards dot 1), press again 1 s later.
  const double t_release = 2.0, t_press = 3.0;
  double released_at = -1, hold_at = -1, last_speed_above = -1;
  int moves_while_released = 0;
  Eigen::Vector3d prev = arm.true_tip();
  double speed_at_release = 0, speed = 0;
  const RunLog log = RunLoop(
      &ctrl, &arm, kDt, 200.0,
      [&](autotouch::Inputs* in) {
        in->pedal_held = !(in->now >= t_release && in->now < t_press);
        if (!in->pedal_held && released_at < 0) {
          released_at = in->now;
          speed_at_release = speed;
        }
      },
      [&](const Command& c, const SimulatedArm& a) {
        speed = (a.true_tip() - prev).norm() / kDt;
        prev = a.true_tip();
        if (released_at >= 0 && a.now() < t_press) {
          if (c.kind == Command::Kind::kHold && hold_at < 0) hold_at = a.now();
          if (c.kind == Command::Kind::kMoveCp) ++moves_while_released;
          if (speed > 0.5e-3) last_speed_above = a.now();
        }
      });
  // The arm was moving at about 10 mm/s when the pedal went up.
  EXPECT_GT(speed_at_release, 5e-3);
  ASSERT_GE(hold_at, 0);
  EXPECT_EQ(hold_at, released_at);  // the very step that saw the release
  EXPECT_EQ(moves_while_released, 0);
  // Stopped: the tip's speed stays below 0.5 mm/s (5 % of the approach
  // speed) from stop_latency after the release on.
  const double stop_latency = last_speed_above - released_at + kDt;
  EXPECT_LE(stop_latency, 0.050) << stop_latency;
  std::printf("pedal stop latency %.0f ms\n", 1000 * stop_latency);
  // Resumed, and finished.
  EXPECT_TRUE(log.finished) << log.message;
  EXPECT_EQ(ctrl.touches().size(), 5u);
}

TEST(Autotouch, PedalReleaseDuringAReadingDropsItAndRetouches) {
  std::mt19937 rng(15);
  const Bench b = MakeBench(false, rng);
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  // Release for 0.5 s in the middle of the first touch's readings: the
  // arm rests on the dot, touching.
  double released_at = -1;
  const RunLog log =
      RunLoop(&ctrl, &arm, kDt, 300.0, [&](autotouch::Inputs* in) {
        if (released_at < 0 && arm.in_contact() && ctrl.records().empty() &&
            arm.contact_force() > 0.1)
          released_at = in->now + 0.2;  // into the hold
        if (released_at >= 0 && in->now >= released_at &&
            in->now < released_at + 0.5)
          in->pedal_held = false;
      });
  ASSERT_GE(released_at, 0);
  ASSERT_TRUE(log.finished) << log.message;
  EXPECT_EQ(log.holds, 1);
  // Still one touch per dot, and the first one was taken after the pause.
  ASSERT_EQ(ctrl.touches().size(), 5u);
  EXPECT_EQ(ctrl.touches()[0].dot, 1);
  EXPECT_GT(ctrl.records()[0].end_time, released_at + 0.5);
  for (double e : TouchErrors(b, ctrl)) EXPECT_LT(e, 1.5e-3);
}

TEST(Autotouch, JointEffortsAloneDetectContact) {
  std::mt19937 rng(16);
  Bench b = MakeBench(false, rng);
  b.setup.limits.contact_gap = 0.05;  // 50 mm: never the gap
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  double max_force = 0;
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 200.0, nullptr,
                             [&](const Command&, const SimulatedArm& a) {
                               max_force =
                                   std::max(max_force, a.contact_force());
                             });
  ASSERT_TRUE(log.finished) << log.message;
  EXPECT_EQ(ctrl.touches().size(), 5u);
  // The effort threshold (0.25) is reached at about 0.25 N of contact.
  EXPECT_GT(max_force, 0.2);
  EXPECT_LT(max_force, 0.6);
  for (const autotouch::TouchRecord& r : ctrl.records())
    EXPECT_GT(r.max_effort, 0.2);
}

TEST(Autotouch, ObstacleAboveADotAbortsOnEarlyContact) {
  std::mt19937 rng(8);
  Bench b = MakeBench(false, rng);
  // A 6 mm post on dot 1 (the first autonomous dot).
  b.arm_options.obstacle_at = b.board.dots[b.board.DotIndex(1)].xyz;
  b.arm_options.obstacle_height = 0.006;
  b.arm_options.obstacle_radius = 0.004;
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 100.0);
  ASSERT_TRUE(log.aborted);
  EXPECT_TRUE(Contains(log.message, "dot 1")) << log.message;
  EXPECT_TRUE(Contains(log.message, "above the expected height"))
      << log.message;
  EXPECT_TRUE(ctrl.touches().empty());
  // Stopped on the post with a gentle force.
  for (int i = 0; i < 200; ++i) arm.Advance(kDt);
  EXPECT_LT(arm.contact_force(), 0.5);
}

TEST(Autotouch, LoweredBoardAbortsWithoutContact) {
  std::mt19937 rng(9);
  Bench b = MakeBench(false, rng);
  // The board sank 5 mm after the seed touches.
  const Eigen::Vector3d n = b.T_arm_board.rotation().col(2);
  b.arm_options.T_arm_board.t -= 0.005 * n;
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 100.0);
  ASSERT_TRUE(log.aborted);
  EXPECT_TRUE(Contains(log.message, "no contact 3.00 mm past")) << log.message;
  EXPECT_TRUE(Contains(log.message, "dot 1")) << log.message;
  EXPECT_FALSE(arm.in_contact());
}

TEST(Autotouch, SilentTopicAborts) {
  for (const std::string topic :
       {"measured_cp", "setpoint_cp", "measured_js"}) {
    std::mt19937 rng(10);
    const Bench b = MakeBench(false, rng);
    Controller ctrl(b.setup);
    SimulatedArm arm(b.arm_options, rng);
    const double t_silent = 1.5;
    const RunLog log =
        RunLoop(&ctrl, &arm, kDt, 100.0, [&](autotouch::Inputs* in) {
          if (in->now < t_silent) return;
          if (topic == "measured_cp") in->stamp_measured_cp = t_silent;
          if (topic == "setpoint_cp") in->stamp_setpoint_cp = t_silent;
          if (topic == "measured_js") in->stamp_measured_js = t_silent;
        });
    ASSERT_TRUE(log.aborted) << topic;
    EXPECT_TRUE(Contains(log.message, topic + " silent for 10")) << log.message;
    EXPECT_GT(log.end_time, t_silent + 0.100);
    EXPECT_LT(log.end_time, t_silent + 0.100 + 2 * kDt);
  }
}

TEST(Autotouch, TrackingErrorInFreeMotionAborts) {
  std::mt19937 rng(11);
  Bench b = MakeBench(false, rng);
  // Something holds the arm back: it lags its setpoint by 0.4 s (4 mm at
  // 10 mm/s).
  b.arm_options.tracking_tau = 0.4;
  Controller ctrl(b.setup);
  SimulatedArm arm(b.arm_options, rng);
  const RunLog log = RunLoop(&ctrl, &arm, kDt, 100.0);
  ASSERT_TRUE(log.aborted);
  EXPECT_TRUE(Contains(log.message, "tracking error")) << log.message;
  EXPECT_TRUE(ctrl.touches().empty());
  // A normal arm's lag (10 ms) is far below the bound: the flat run above.
}

TEST(Autotouch, DryRunListsEveryGoalAndSendsNothing) {
  std::mt19937 rng(12);
  const Bench b = MakeBench(false, rng);
  const Controller ctrl(b.setup);
  const std::vector<autotouch::Goal> goals = ctrl.PlannedGoals();
  ASSERT_EQ(goals.size(), 5u * 4u);
  const Eigen::Vector3d n = b.T_arm_board.rotation().col(2);
  for (const autotouch::Goal& g : goals) {
    EXPECT_TRUE(g.inside_workspace) << g.dot << " " << g.kind;
    const int id = std::stoi(g.dot.substr(4));
    const Eigen::Vector3d truth =
        b.T_arm_board * b.board.dots[b.board.DotIndex(id)].xyz;
    const double above = (g.pose.t - truth).dot(n);
    if (g.kind == "approach" || g.kind == "retract")
      EXPECT_NEAR(above, 0.010, 1.5e-3);
    if (g.kind == "lowest") EXPECT_NEAR(above, -0.003, 1.5e-3);
  }
  EXPECT_EQ(ctrl.current(), 0u);
  EXPECT_TRUE(ctrl.records().empty());
}

TEST(Autotouch, RejectsBadSetups) {
  std::mt19937 rng(13);
  Bench b = MakeBench(false, rng);
  autotouch::Setup s = b.setup;
  s.seed_touches.resize(2);
  EXPECT_THROW(Controller{s}, InputError);
  s = b.setup;
  s.dots.push_back(42);
  EXPECT_THROW(Controller{s}, InputError);
  s = b.setup;
  s.limits.approach_speed = 0.05;
  EXPECT_THROW(Controller{s}, InputError);
  // Collinear seeds: dots 0, 0 and 4 (opposite ends of a diameter).
  s = b.setup;
  s.seed_touches[2].dot = 4;
  s.seed_touches[1].dot = 0;
  EXPECT_THROW(Controller{s}, CalibrationError);
}

}  // namespace
}  // namespace touchcal
