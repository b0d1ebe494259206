// record-session against a real ROS master on the loopback: a bundled
// dataset is written as a bag (WriteSessionBag), played with `rosbag play`
// to the recorder, and the session it writes must equal ImportBag's for the
// same bag; the raw --bag must hold the same messages (a RealSense-style
// camera and the stereo endoscope). Another test stops the recorder with
// SIGINT midway and resumes it.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <map>
#include <thread>

#include "src/ros/recorder.h"
#include "tests/ros_test_util.h"
#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/acquisition.h"
#include "touchcal/plan.h"
#include "touchcal/png_io.h"
#include "touchcal/ros_bag.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using RecorderTest = RosMasterTest;

struct BagFixture {
  fs::path bag, plan;
  AcquiredSession imported;
};

BagFixture WriteDatasetBag(const std::string& dataset, const fs::path& dir) {
  const Session s =
      LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / dataset);
  std::vector<cv::Mat> color, depth;
  for (const View& v : s.views) {
    color.push_back(ReadPngFile(s.dir / v.color));
    depth.push_back(ReadPngFile(s.dir / v.depth));
  }
  BagFixture f;
  f.bag = dir / (dataset + ".bag");
  f.plan = dir / (dataset + "-plan.yaml");
  WriteSessionBag(s, color, depth, f.bag, f.plan);
  f.imported = ImportBag(f.bag, LoadPlan(f.plan));
  return f;
}

std::string Log(const fs::path& log) { return ReadText(log); }

pid_t StartRecorder(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> argv = {
      (fs::path(TOUCHCAL_BINARY_DIR) / "bin" / "record-session").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  const pid_t pid = Spawn(argv, log);
  WaitUntil([&] { return Log(log).find("subscribed to") != std::string::npos; },
            20);
  return pid;
}

RunResult Play(const fs::path& bag, const std::vector<std::string>& extra,
               const fs::path& scratch) {
  std::vector<std::string> argv = {"/usr/bin/rosbag",        "play", "-q",
                                   "--wait-for-subscribers", "-r",   "5"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  argv.push_back(bag.string());
  return RunCommand(argv, scratch);
}

void ExpectSameSession(const AcquiredSession& expected, const fs::path& dir) {
  const Session got = LoadSession(dir);
  const Session& want = expected.session;
  EXPECT_EQ(got.name, want.name);
  ASSERT_EQ(got.arms.size(), want.arms.size());
  for (size_t a = 0; a < want.arms.size(); ++a) {
    ASSERT_EQ(got.arms[a].touches.size(), want.arms[a].touches.size())
        << want.arms[a].name;
    for (size_t t = 0; t < want.arms[a].touches.size(); ++t) {
      const Touch& g = got.arms[a].touches[t];
      const Touch& w = want.arms[a].touches[t];
      EXPECT_EQ(g.is_top, w.is_top);
      EXPECT_EQ(g.dot, w.dot);
      ASSERT_EQ(g.samples.size(), w.samples.size());
      for (size_t k = 0; k < w.samples.size(); ++k)
        EXPECT_EQ(g.samples[k], w.samples[k]) << want.arms[a].name << " " << t;
    }
  }
  ASSERT_TRUE(got.camera && want.camera);
  EXPECT_EQ(got.camera->mount, want.camera->mount);
  EXPECT_EQ(got.camera->color.fx, want.camera->color.fx);
  EXPECT_EQ(got.camera->depth.scale, want.camera->depth.scale);
  // A stereo pair: the right eye in place of depth.
  const bool stereo = want.camera->IsStereo();
  ASSERT_EQ(got.camera->IsStereo(), stereo);
  if (stereo) {
    EXPECT_EQ(got.camera->depth_source, DepthSource::kNone);
    EXPECT_EQ(got.camera->right->color.fx, want.camera->right->color.fx);
    EXPECT_EQ(got.camera->right->color.distortion,
              want.camera->right->color.distortion);
    EXPECT_LE(
        (got.camera->right->T_left_right.t - want.camera->right->T_left_right.t)
            .norm(),
        1e-12);
  }
  ASSERT_EQ(got.views.size(), want.views.size());
  for (size_t v = 0; v < want.views.size(); ++v) {
    ASSERT_EQ(got.views[v].arm_pose.has_value(),
              want.views[v].arm_pose.has_value());
    if (want.views[v].arm_pose) {
      EXPECT_LE((got.views[v].arm_pose->t - want.views[v].arm_pose->t).norm(),
                1e-12);
      EXPECT_LE(
          got.views[v].arm_pose->q.angularDistance(want.views[v].arm_pose->q),
          1e-12);
    }
    const cv::Mat c = ReadPngFile(dir / got.views[v].color);
    const cv::Mat d =
        ReadPngFile(dir / (stereo ? got.views[v].right : got.views[v].depth));
    const cv::Mat& want_d = stereo ? expected.right[v] : expected.depth[v];
    ASSERT_EQ(c.type(), expected.color[v].type());
    ASSERT_EQ(d.type(), want_d.type());
    EXPECT_EQ(cv::norm(c, expected.color[v], cv::NORM_INF), 0) << v;
    EXPECT_EQ(cv::norm(d, want_d, cv::NORM_INF), 0) << v;
  }
  EXPECT_FALSE(fs::exists(dir / ".record")) << "the journal is left";
}

std::map<std::string, size_t> MessageCounts(const fs::path& bag_path) {
  rosbag::Bag bag(bag_path.string(), rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::map<std::string, size_t> n;
  for (const rosbag::MessageInstance& m : view) ++n[m.getTopic()];
  return n;
}

// Records the whole bag of f; returns the recorder's log.
std::string RecordBag(const BagFixture& f, int views, const fs::path& dir) {
  const fs::path out = dir / "recorded";
  const fs::path raw = dir / "raw.bag";
  const fs::path log = dir / "recorder.log";
  const pid_t rec = StartRecorder(
      {"--plan", f.plan.string(), "--output", out.string(), "--bag",
       raw.string(), "--views", std::to_string(views), "--timeout", "30"},
      log);
  const RunResult play = Play(f.bag, {}, dir);
  EXPECT_EQ(play.code, 0) << play.err;
  const int code = WaitFor(rec, 30);
  const std::string text = Log(log);
  EXPECT_EQ(code, 0) << text;
  if (code != 0) return text;
  EXPECT_NE(text.find("press CAMERA for view 1 of " + std::to_string(views)),
            std::string::npos);
  EXPECT_NE(text.find("closed-form residual"), std::string::npos);
  ExpectSameSession(f.imported, out);
  EXPECT_EQ(MessageCounts(raw), MessageCounts(f.bag));
  return text;
}

void RecordWholeBag(const std::string& dataset, int views,
                    const fs::path& dir) {
  const std::string text = RecordBag(WriteDatasetBag(dataset, dir), views, dir);
  EXPECT_NE(text.find(": touch dot 3, press COAG"), std::string::npos) << text;
  EXPECT_NE(text.find("marker found at"), std::string::npos) << text;
}

TEST_F(RecorderTest, FixedCameraEqualsImport) {
  TempDir dir;
  RecordWholeBag("paper-fixed-camera", 3, dir.path());
}

TEST_F(RecorderTest, ArmCarriedCameraEqualsImport) {
  TempDir dir;
  RecordWholeBag("ecm-mounted", 8, dir.path());
}

// The dVRK endoscope (a stereo plan, issue 14): left and right eye with a
// camera_info each, the right eye's frames paired with the left's as in
// the importer; the session equals ImportBag's (right eye, T_left_right).
BagFixture WriteStereoBag(const fs::path& dir) {
  const SimulatedSession sim = SmallStereo();
  BagFixture f;
  f.bag = dir / "stereo.bag";
  f.plan = dir / "stereo-plan.yaml";
  WriteStereoSessionBag(sim.session, sim.color, sim.right, f.bag, f.plan);
  f.imported = ImportBag(f.bag, LoadPlan(f.plan));
  return f;
}

TEST_F(RecorderTest, StereoEndoscopeEqualsImport) {
  TempDir dir;
  const BagFixture f = WriteStereoBag(dir.path());
  ASSERT_TRUE(f.imported.session.camera->IsStereo());
  const std::string text = RecordBag(f, 3, dir.path());
  EXPECT_NE(text.find("view 3 of 3"), std::string::npos) << text;
}

// A recording of f's bag interrupted at cut (s into the bag): the first
// part is played, the recorder stopped with SIGINT once reached(journal)
// holds; Resume() records the rest with --resume.
struct Interrupted {
  const BagFixture& f;
  double cut;
  fs::path dir;
  fs::path out = dir / "recorded";
  fs::path log = dir / "recorder.log";
  fs::path journal = out / ".record" / "journal.yaml";
  std::vector<std::string> args = {"--plan",     f.plan.string(), "--output",
                                   out.string(), "--timeout",     "30"};

  // Returns the recorder's log.
  std::string Stop(const std::function<bool(const RecordJournal&)>& reached) {
    const pid_t rec = StartRecorder(args, log);
    const RunResult play = Play(f.bag, {"-u", std::to_string(cut)}, dir);
    EXPECT_EQ(play.code, 0) << play.err;
    EXPECT_TRUE(WaitUntil(
        [&] {
          try {
            return reached(LoadJournal(journal));
          } catch (...) {
            return false;
          }
        },
        10))
        << Log(log);
    ::kill(rec, SIGINT);
    EXPECT_EQ(WaitFor(rec, 10), 128 + SIGINT) << Log(log);
    return Log(log);
  }
  // Returns the exit code.
  int Resume() {
    std::vector<std::string> resume = args;
    resume.push_back("--resume");
    const pid_t rec = StartRecorder(resume, log);
    const RunResult play = Play(f.bag, {"-s", std::to_string(cut)}, dir);
    EXPECT_EQ(play.code, 0) << play.err;
    return WaitFor(rec, 30);
  }
};

// A stereo recording stopped after its first view and resumed: the
// journal's right frame (right/000.png) comes back, the right eye's
// intrinsics and T_left_right come from the camera_infos again.
TEST_F(RecorderTest, StereoInterruptAndResume) {
  TempDir dir;
  const BagFixture f = WriteStereoBag(dir.path());
  const Plan plan = LoadPlan(f.plan);
  const RecordedStreams streams = ReadBag(f.bag, plan);
  const std::vector<PedalPress> views =
      PedalPresses(streams.view_pedal, streams, plan.topics.view_pedal);
  ASSERT_EQ(views.size(), 3u);
  Interrupted run{f, (views[0].release + views[1].press) / 2, dir.path()};
  run.Stop([](const RecordJournal& j) { return j.views.size() == 1; });
  const RecordJournal j = LoadJournal(run.journal);
  ASSERT_EQ(j.views.size(), 1u);
  EXPECT_EQ(j.views[0].depth, "right/000.png");
  EXPECT_EQ(cv::norm(ReadPngFile(run.out / ".record" / j.views[0].depth),
                     f.imported.right[0], cv::NORM_INF),
            0);
  ASSERT_EQ(run.Resume(), 0) << Log(run.log);
  ExpectSameSession(f.imported, run.out);
}

// SIGINT after the 10th touch (the bag played up to midway between the
// 10th release and the 11th press), then --resume with the rest of the bag
// (rosbag play -s from the same time): a resumed recording goes on at the
// next planned touch, as the user would after a restart.
TEST_F(RecorderTest, InterruptAndResume) {
  TempDir dir;
  const BagFixture f = WriteDatasetBag("paper-fixed-camera", dir.path());
  const Plan plan = LoadPlan(f.plan);
  const RecordedStreams streams = ReadBag(f.bag, plan);
  const std::vector<PedalPress> presses =
      PedalPresses(streams.touch_pedal, streams, plan.topics.touch_pedal);
  ASSERT_GT(presses.size(), 11u);
  Interrupted run{f, (presses[9].release + presses[10].press) / 2, dir.path()};
  const std::string text =
      run.Stop([](const RecordJournal& j) { return j.touches.size() == 10; });
  EXPECT_NE(text.find("10 of " + std::to_string(presses.size()) +
                      " touches and 0 views recorded; go on with: "
                      "record-session --plan "),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("--resume"), std::string::npos);
  // The journal holds the first 10 planned touches, exactly.
  const RecordJournal j = LoadJournal(run.journal);
  ASSERT_EQ(j.touches.size(), 10u);
  const Arm& psm1 = f.imported.session.arms[0];
  ASSERT_GE(psm1.touches.size(), 9u);
  for (size_t k = 0; k < 9; ++k) {
    EXPECT_EQ(j.touches[k].slot, k);
    EXPECT_EQ(j.touches[k].arm, "PSM1");
    EXPECT_EQ(j.touches[k].touch.samples, psm1.touches[k].samples);
  }
  EXPECT_EQ(j.touches[9].touch.samples,
            f.imported.session.arms[1].touches[0].samples);
  EXPECT_FALSE(fs::exists(run.out / "session.yaml"));

  // Resume with the rest.
  ASSERT_EQ(run.Resume(), 0) << Log(run.log);
  EXPECT_NE(Log(run.log).find("PSM2: touch dot 1, press COAG"),
            std::string::npos);
  ExpectSameSession(f.imported, run.out);
}

// Without --resume, an unfinished recording is refused (exit 2), and
// --resume without a journal is an input error (exit 3); neither needs
// messages.
TEST_F(RecorderTest, RefusesUnfinishedAndMissingJournal) {
  TempDir dir;
  const BagFixture f = WriteDatasetBag("paper-fixed-camera", dir.path());
  const fs::path out = dir.path() / "recorded";
  fs::create_directories(out / ".record");
  WriteText(out / ".record" / "journal.yaml", "format: x\n");
  RunResult r = RunTool("record-session",
                        {"--plan", f.plan.string(), "--output", out.string()},
                        dir.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  r = RunTool("record-session",
              {"--plan", f.plan.string(), "--output",
               (dir.path() / "none").string(), "--resume"},
              dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
}

}  // namespace
}  // namespace touchcal
