// autotouch against sim-dvrk-arm through a real ROS master on the loopback
// (docs/recording.md, "Autonomous touching (autotouch)"). The test process
// is the operator: it moves the simulated arm for the seed touches (move_cp
// to the true dot, as a teleoperated tip would rest there), presses COAG
// for them, and holds or releases the dead-man pedal. Each rig is one
// simulated arm with its own topics (/<ARM>/..., its own pedals), so that
// the rigs of a test run side by side.
//
// FullRunsAndSafetyStops:
// - a whole 8-dot arm on a flat and on a divot board; each session, with
//   the simulated session's camera views, calibrates end to end with
//   refine-calibration;
// - while these two move, SafetyStops, seven more rigs side by side: an
//   obstacle, no contact, a silent topic, a tracking error (each an abort,
//   exit 5, the arm told to hold), a goal outside the workspace (refused
//   naming the dot, the arm not moved), --dry_run (every goal printed,
//   nothing on move_cp), and the dead-man pedal: the hold (and move_cp to
//   the measured pose) follows the release message within 50 ms and the
//   arm stays put; then SIGINT, and --resume finishes that arm from the
//   journal.
#include <cstdio>
#include <sstream>

#include "src/ros/autotouch_node.h"
#include "src/ros/recorder.h"
#include "tests/ros_autotouch_rig.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

class AutotouchTest : public AutotouchRigTest {
 protected:
  // Each abort through ROS, side by side; a refused goal; the dry run; the
  // dead-man pedal.
  static void SafetyStops(const fs::path& dir);
};

// The autonomous touches' errors against the truth, mm.
std::vector<double> TouchErrors(Rig& r, const Session& s,
                                const std::vector<int>& order) {
  std::vector<double> e;
  const Arm* arm = s.FindArm(r.arm);
  if (!arm) return e;
  for (size_t k = 3; k < arm->touches.size(); ++k) {
    EXPECT_EQ(arm->touches[k].dot, order[k]);
    e.push_back((arm->touches[k].Mean() - r.dots.at(order[k])).norm() * 1e3);
  }
  return e;
}

// The pedal rig of SafetyStops. Releasing the dead-man pedal: hold and move_cp
// to the measured pose within 50 ms of the release message, five times over;
// the arm stays.
void PedalReleaseChecks(Rig* r) {
  ASSERT_TRUE(r->WaitLog("hold the dead-man pedal", 5)) << r->AtLog();
  double worst = 0;
  for (int k = 0; k < 5; ++k) {
    r->Pedal(r->clutch, true);
    Sleep(0.6);  // moving (rise, transit or descent)
    const size_t moves_before = r->Moves();
    ASSERT_GT(moves_before, 0u) << r->AtLog();
    const double t0 = WallNow();
    r->Pedal(r->clutch, false);
    ASSERT_TRUE(WaitUntil(
        [&] {
          std::lock_guard<std::mutex> lock(r->m);
          return !r->holds.empty() && r->holds.back() >= t0;
        },
        1.0, 0.001))
        << r->AtLog();
    double t_hold = 0;
    Eigen::Vector3d stop_goal;
    {
      std::lock_guard<std::mutex> lock(r->m);
      for (double t : r->holds)
        if (t >= t0) {
          t_hold = t;
          break;
        }
      ASSERT_GT(r->moves.size(), moves_before);
      stop_goal = r->moves[moves_before].second;  // move_cp to the pose
    }
    const double latency = t_hold - t0;
    worst = std::max(worst, latency);
    EXPECT_LE(latency, 0.050) << "release " << k;
    Sleep(0.3);
    const Eigen::Vector3d tip0 = r->Tip();
    EXPECT_LE((stop_goal - tip0).norm(), 5e-4) << "release " << k;
    const size_t moves_after = r->Moves();
    Sleep(0.4);
    EXPECT_LE((r->Tip() - tip0).norm(), 1e-4) << "the arm moved after "
                                                 "the release "
                                              << k;
    EXPECT_EQ(r->Moves(), moves_after) << "move_cp sent while released";
  }
  std::printf("dead-man pedal: release -> hold, worst of 5: %.1f ms\n",
              worst * 1e3);
  EXPECT_NE(r->AtLog().find("pedal released"), std::string::npos);
  ::kill(r->at, SIGINT);
  EXPECT_EQ(WaitFor(r->at, 10), 128 + SIGINT) << r->AtLog();
  r->at = -1;
  // The seeds (and any finished touch) are kept for --resume ...
  const RecordJournal journal =
      LoadJournal(r->out / ".record" / "journal.yaml");
  ASSERT_GE(journal.touches.size(), 3u);
  // ... which goes on without asking for them again and writes the session.
  std::vector<std::string> resume = r->at_argv;
  resume.push_back("--resume");
  r->at_log = r->dir / "autotouch-resumed.log";
  r->at = Spawn(resume, r->at_log);
  ASSERT_TRUE(r->WaitLog("hold the dead-man pedal", 20)) << r->AtLog();
  EXPECT_EQ(r->AtLog().find("by hand"), std::string::npos) << r->AtLog();
  r->Pedal(r->clutch, true);
  EXPECT_EQ(WaitFor(r->at, 90), 0) << r->AtLog();
  r->at = -1;
  const Session s = LoadSession(r->out);
  ASSERT_EQ(s.arms.size(), 1u);
  ASSERT_EQ(s.arms[0].touches.size(), 8u);
  for (const JournalTouch& t : journal.touches)
    EXPECT_EQ(s.arms[0].touches[t.slot].samples, t.touch.samples) << t.slot;
}

// Each abort through ROS, side by side; a refused goal; the dry run.
void AutotouchTest::SafetyStops(const fs::path& dir) {
  std::vector<RigSpec> specs(7);
  specs[0].arm = "OBSTACLE";  // an obstacle disc 6 mm above dot 1
  specs[0].sim_args = {"--obstacle_dot", "1"};
  specs[1].arm = "NOCONTACT";  // the board drops 6 mm after the seeds
  specs[2].arm = "SILENT";     // measured_js stops
  specs[2].topic_timeout = "0.1";
  specs[3].arm = "TRACKING";  // the tip stops following
  for (int k = 0; k < 4; ++k) specs[k].at_args = {"--workspace_margin", "0.02"};
  specs[4].arm = "OUTSIDE";  // a 2 mm margin: dot 4's lowest goal is out
  specs[4].order = {0, 1, 2, 4, 3};
  specs[4].at_args = {"--workspace_margin", "0.002"};
  specs[5].arm = "DRYRUN";
  specs[5].at_args = {"--dry_run"};
  specs[6].arm = "PEDAL";  // five releases of the dead-man pedal
  specs[6].at_args = {"--workspace_margin", "0.02"};
  std::vector<std::unique_ptr<Rig>> rigs;
  for (const RigSpec& s : specs) rigs.push_back(StartRig(s, dir));
  std::vector<std::thread> ops;
  std::vector<std::string> notes(specs.size());
  for (size_t k = 0; k < rigs.size(); ++k) {
    ops.emplace_back([&, k] {
      Rig& r = *rigs[k];
      r.Seeds(specs[k].order);
      if (k == 5) return;  // the dry run needs no pedal
      if (k == 6) return PedalReleaseChecks(&r);
      if (!r.WaitLog("hold the dead-man pedal", 5)) return;
      if (k == 1) {
        std_msgs::String f;
        f.data = "drop_board 0.006";
        r.fault.publish(f);
        Sleep(0.1);
      }
      r.Pedal(r.clutch, true);
      if (k == 2 || k == 3) {
        Sleep(0.5);  // moving freely: the rise or transit to dot 1
        std_msgs::String f;
        f.data = k == 2 ? "silence measured_js" : "stall";
        r.fault.publish(f);
      }
    });
  }
  for (auto& t : ops) t.join();
  const char* expect[] = {"contact",        "no contact", "measured_js silent",
                          "tracking error", "dot 4: the", ""};
  for (size_t k = 0; k < 6; ++k) {
    Rig& r = *rigs[k];
    const int code = WaitFor(r.at, 30);
    r.at = -1;
    const std::string log = r.AtLog();
    if (k == 5) {
      EXPECT_EQ(code, 0) << log;
      for (int id : {1, 2, 4, 6, 7})
        for (const char* kind : {"approach", "contact", "lowest", "retract"})
          EXPECT_NE(log.find("dot " + std::to_string(id) + " " + kind),
                    std::string::npos)
              << kind << " " << id << "\n"
              << log;
      EXPECT_NE(log.find("dry run: nothing sent"), std::string::npos) << log;
      EXPECT_EQ(r.Moves(), 0u) << "the dry run published on move_cp";
      continue;
    }
    EXPECT_EQ(code, kExitAborted) << r.arm << "\n" << log;
    EXPECT_NE(log.find("ABORTED: "), std::string::npos) << log;
    EXPECT_NE(log.find(expect[k]), std::string::npos)
        << r.arm << " expects '" << expect[k] << "'\n"
        << log;
    if (k != 4) {  // (OUTSIDE stops at once: our hold subscriber may be
                   // connecting still; the log says the hold went out)
      std::lock_guard<std::mutex> lock(r.m);
      EXPECT_FALSE(r.holds.empty()) << r.arm << ": no hold sent";
    }
    EXPECT_NE(log.find("the arm was told to hold"), std::string::npos) << log;
    if (k == 4) {
      EXPECT_NE(log.find("outside the workspace"), std::string::npos) << log;
      EXPECT_NE(log.find("needs --workspace_margin 0.00"), std::string::npos)
          << log;
      // Nothing but the stop at the measured pose was sent.
      std::lock_guard<std::mutex> lock(r.m);
      for (const auto& [t, p] : r.moves)
        EXPECT_LE((p - r.tip).norm(), 1e-3) << "a goal was sent";
    }
    if (k == 0) {  // the obstacle abort names the dot
      EXPECT_NE(log.find("dot 1: contact"), std::string::npos) << log;
    }
    // The seeds are kept for --resume.
    EXPECT_EQ(LoadJournal(r.out / ".record" / "journal.yaml").touches.size(),
              3u)
        << r.arm;
  }
}

// A whole arm on a flat and on a divot board, side by side; each session
// with the camera views calibrates end to end. While they move, the safety
// rigs run (SafetyStops), so that the binary stays near a minute and a
// half.
TEST_F(AutotouchTest, FullRunsAndSafetyStops) {
  TempDir dir;
  RigSpec flat;
  flat.arm = "PSM1";
  // The shortest tour of the dots left after the seeds 0, 3, 5.
  flat.order = {0, 3, 5, 6, 7, 1, 2, 4};
  // The operator widens the workspace with two presses at the board's
  // corners; the divot rig uses a 20 mm margin instead.
  flat.at_args = {"--workspace_points", "2"};
  RigSpec divot;
  divot.arm = "PSM2";
  divot.truth_arm = "PSM2";
  divot.board = "divot";
  divot.order = flat.order;
  divot.at_args = {"--workspace_margin", "0.02"};
  auto a = StartRig(flat, dir.path());
  auto b = StartRig(divot, dir.path());
  a->Seeds(flat.order);
  for (double sx : {-1.0, 1.0}) {
    ASSERT_TRUE(a->WaitLog("move the tip to workspace point", 5)) << a->AtLog();
    const Eigen::Vector3d corner =
        a->T_arm_board * Eigen::Vector3d(0.065 * sx, 0.065 * sx, 0.005);
    a->Move(corner);
    Sleep(0.2);
    a->Pedal(a->coag, true);
    Sleep(0.1);
    a->Pedal(a->coag, false);
    Sleep(0.05);
  }
  b->Seeds(divot.order);
  for (Rig* r : {a.get(), b.get()}) {
    ASSERT_TRUE(r->WaitLog("hold the dead-man pedal", 5)) << r->AtLog();
    r->Pedal(r->clutch, true);
  }
  const double start = WallNow();
  {
    TempDir safety_dir;
    SafetyStops(safety_dir.path());
  }
  const int code_a = WaitFor(a->at, 90);
  const double time_a = WallNow() - start;
  const int code_b = WaitFor(b->at, 90);
  a->at = b->at = -1;
  ASSERT_EQ(code_a, 0) << a->AtLog();
  ASSERT_EQ(code_b, 0) << b->AtLog();
  std::printf("8-dot arm (3 seeds by hand + 5 autonomous): %.1f s of motion\n",
              time_a);

  for (auto [r, spec, limit_mm] : {std::make_tuple(a.get(), &flat, 1.0),
                                   std::make_tuple(b.get(), &divot, 0.3)}) {
    const Session s = LoadSession(r->out);
    ASSERT_EQ(s.arms.size(), 1u);
    ASSERT_EQ(s.arms[0].touches.size(), spec->order.size());
    EXPECT_FALSE(fs::exists(r->out / ".record"));
    const std::vector<double> e = TouchErrors(*r, s, spec->order);
    double worst = 0, sum = 0;
    for (double v : e) {
      worst = std::max(worst, v);
      sum += v;
    }
    std::printf("%s board: autonomous touch error mean %.3f mm, max %.3f mm\n",
                spec->board.c_str(), sum / e.size(), worst);
    EXPECT_LE(worst, limit_mm) << spec->board;
    const std::string log = r->AtLog();
    EXPECT_NE(log.find("autonomous touches in"), std::string::npos) << log;
    std::istringstream lines(log);
    for (std::string line; std::getline(lines, line);)
      if (line.find("rise to retract") != std::string::npos ||
          line.find("autonomous touches in") != std::string::npos)
        std::printf("%s %s\n", spec->board.c_str(), line.c_str());

    // The simulated session's camera views with these touches.
    const fs::path e2e = r->dir / "e2e";
    fs::copy(*data_ / spec->board, e2e, fs::copy_options::recursive);
    Session with_views = LoadSession(e2e);
    with_views.arms = s.arms;
    SaveSession(with_views, e2e, true);
    const fs::path cal_file = r->dir / "cal.yaml";
    const RunResult run = RunTool(
        "refine-calibration",
        {"--session", e2e.string(), "--output", cal_file.string()}, r->dir);
    ASSERT_EQ(run.code, 0) << run.err;
    const Calibration cal = LoadCalibration(cal_file);
    const TransformEstimate* got = cal.Find("board", r->arm);
    ASSERT_NE(got, nullptr);
    const Rigid3 want = r->T_arm_board.inverse();
    const double dt = TranslationError(got->T_parent_child, want) * 1e3;
    const double dr =
        got->T_parent_child.q.angularDistance(want.q) * 180 / M_PI;
    std::printf(
        "%s board: refine-calibration board->%s off by %.3f mm, "
        "%.3f deg\n",
        spec->board.c_str(), r->arm.c_str(), dt, dr);
    EXPECT_LE(dt, 1.0) << spec->board;
    EXPECT_LE(dr, 0.5) << spec->board;
  }
}

}  // namespace
}  // namespace touchcal
