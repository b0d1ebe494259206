// autotouch against sim-dvrk-arm through a real ROS master, the short
// cases of issue 25 (a few seconds each; the whole runs and the aborts are
// ros_autotouch_test's, labelled slow):
// - an arm with no hold topic (the dVRK 2.0 API lists none): autotouch
//   starts, says it stops with move_cp, and a pedal release stops the arm;
// - a dry run on three neighbouring seed dots with the default margin:
//   every goal is inside the workspace, the top touch is named as skipped,
//   and nothing is written (a real run may follow in the same folder).
#include <csignal>

#include "tests/ros_autotouch_rig.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

using AutotouchQuickTest = AutotouchRigTest;

TEST_F(AutotouchQuickTest, ArmWithoutHoldIsStoppedWithMoveCp) {
  TempDir dir;
  RigSpec spec;
  spec.arm = "NOHOLD";
  spec.sim_args = {"--no_hold"};
  spec.watch_hold = false;
  auto r = StartRig(spec, dir.path());
  r->Seeds(spec.order);
  ASSERT_TRUE(r->WaitLog("hold the dead-man pedal", 5)) << r->AtLog();
  EXPECT_NE(r->AtLog().find("nobody subscribes to /NOHOLD/hold: a stop sends "
                            "/NOHOLD/move_cp to the measured pose"),
            std::string::npos)
      << r->AtLog();
  r->Pedal(r->clutch, true);
  Sleep(0.6);  // moving: the rise or the transit
  const size_t before = r->Moves();
  ASSERT_GT(before, 0u) << r->AtLog();
  const double t0 = WallNow();
  r->Pedal(r->clutch, false);
  ASSERT_TRUE(r->WaitLog("dead-man pedal released: stop sent", 1))
      << r->AtLog();
  Sleep(0.3);
  Eigen::Vector3d stop_goal;
  {
    std::lock_guard<std::mutex> lock(r->m);
    ASSERT_GT(r->moves.size(), before);
    // The last goal is the stop at the measured pose, sent after the release.
    EXPECT_GE(r->moves.back().first, t0);
    stop_goal = r->moves.back().second;
  }
  const Eigen::Vector3d tip = r->Tip();
  EXPECT_LE((stop_goal - tip).norm(), 5e-4);
  const size_t after = r->Moves();
  Sleep(0.4);
  EXPECT_LE((r->Tip() - tip).norm(), 1e-4) << "the arm moved after the stop";
  EXPECT_EQ(r->Moves(), after) << "move_cp sent while released";
  ::kill(r->at, SIGINT);
  EXPECT_EQ(WaitFor(r->at, 10), 128 + SIGINT) << r->AtLog();
  r->at = -1;
}

TEST_F(AutotouchQuickTest, DryRunOnNeighbourSeedsWritesNothing) {
  TempDir dir;
  RigSpec spec;
  spec.arm = "DRY";
  spec.order = {0, 1, 2, 3, 4, 5, 6, 7};  // seeds: neighbours on the circle
  spec.top = true;
  spec.at_args = {"--dry_run"};
  auto r = StartRig(spec, dir.path());
  r->Seeds(spec.order);
  EXPECT_EQ(WaitFor(r->at, 10), 0) << r->AtLog();
  r->at = -1;
  const std::string log = r->AtLog();
  EXPECT_NE(log.find("every goal is inside the workspace"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("OUTSIDE"), std::string::npos) << log;
  EXPECT_NE(log.find("the plan's top touch of DRY is skipped"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("nothing written"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(r->out)) << "the dry run wrote " << r->out;
  EXPECT_EQ(r->Moves(), 0u);
}

}  // namespace
}  // namespace touchcal
