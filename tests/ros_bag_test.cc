// ROS 1 bags (include/touchcal/ros_bag.h, docs/recording.md): the
// simulator's bags round-trip to the same calibration, bags from an
// independent writer (scripts/session-to-bag: Python's rosbag, no touchcal
// code) import and calibrate like the session they came from, and every
// bad bag is refused by name with nothing written.
#include "touchcal/ros_bag.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/test_util.h"
#include "touchcal/acquisition.h"
#include "touchcal/pipeline.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

fs::path Dataset(const std::string& name) {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name;
}

// Session YAML without the lines that may differ (name).
std::string Content(const Session& s) {
  Session c = s;
  c.name = "";
  return SessionToYaml(c);
}

void ExpectSameImages(const Session& a, const Session& b) {
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t v = 0; v < a.views.size(); ++v) {
    EXPECT_EQ(
        cv::norm(LoadColorImage(a, v), LoadColorImage(b, v), cv::NORM_INF), 0)
        << v;
    EXPECT_EQ(
        cv::norm(LoadDepthImage(a, v), LoadDepthImage(b, v), cv::NORM_INF), 0)
        << v;
  }
}

// Every transform of a and b agrees to tol (m, and rad of the relative
// rotation), and so do the covariances (relative to their size).
void ExpectSameCalibration(const Calibration& a, const Calibration& b,
                           double tol) {
  ASSERT_EQ(a.transforms.size(), b.transforms.size());
  for (const auto& t : a.transforms) {
    const auto* u = b.Find(t.parent, t.child);
    ASSERT_NE(u, nullptr) << t.parent << "<-" << t.child;
    EXPECT_LT((t.T_parent_child.t - u->T_parent_child.t).norm(), tol)
        << t.parent << "<-" << t.child;
    EXPECT_LT(t.T_parent_child.q.angularDistance(u->T_parent_child.q), tol)
        << t.parent << "<-" << t.child;
    ASSERT_EQ(t.covariance.has_value(), u->covariance.has_value());
    if (t.covariance)
      EXPECT_LT((*t.covariance - *u->covariance).norm(),
                tol * t.covariance->norm() + 1e-30);
  }
}

// The simulator's bag (WriteSessionBag) gives back the session it was
// written from: the same YAML, the same pixels, the same refined
// calibration to 1e-9 (the PNG bytes differ: the simulator compresses at
// level 9, the importer at 3; the fingerprint hashes the bytes and so
// differs too).
class SimulatedBag : public ::testing::TestWithParam<std::string> {};

TEST_P(SimulatedBag, RoundTripsToTheSameCalibration) {
  TempDir dir;
  std::mt19937 rng(7);
  const SimulatedSession sim =
      SimulateSession(BuiltinScenario(GetParam()), rng);
  const fs::path bag = dir.path() / "sim.bag";
  const fs::path plan_file = dir.path() / "sim.plan.yaml";
  WriteSessionBag(sim.session, sim.color, sim.depth, bag, plan_file);
  WriteSimulatedSession(sim, dir.path() / "direct", false);
  const Session direct = LoadSession(dir.path() / "direct");

  const AcquiredSession acquired = ImportBag(bag, LoadPlan(plan_file));
  const Session imported =
      WriteAcquiredSession(acquired, dir.path() / "imported", false);
  EXPECT_EQ(imported.name, sim.session.name);
  EXPECT_EQ(Content(imported), Content(direct));
  ExpectSameImages(imported, direct);

  const Calibration a = CalibrateSession(direct);
  const Calibration b = CalibrateSession(imported);
  ExpectSameCalibration(a, b, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, SimulatedBag,
                         ::testing::Values("paper-fixed-camera",
                                           "ecm-mounted"));

TEST(RosBag, TransformStampedOnlyAndPoseStampedOnlyReadAlike) {
  TempDir dir;
  std::mt19937 rng(8);
  const SimulatedSession sim =
      SimulateSession(BuiltinScenario("ecm-mounted"), rng);
  std::string yaml[2];
  int i = 0;
  for (const char* type : {"pose", "transform"}) {
    BagWriteOptions o;
    o.pose_type = type;
    o.color_encoding = "bgr8";
    const fs::path bag = dir.path() / (std::string(type) + ".bag");
    WriteSessionBag(sim.session, sim.color, sim.depth, bag,
                    dir.path() / (std::string(type) + ".plan.yaml"), o);
    const AcquiredSession a = ImportBag(
        bag, LoadPlan(dir.path() / (std::string(type) + ".plan.yaml")));
    yaml[i++] = Content(a.session);
    EXPECT_EQ(cv::norm(a.color[0], sim.color[0], cv::NORM_INF), 0);
  }
  EXPECT_EQ(yaml[0], yaml[1]);
  EXPECT_EQ(yaml[0], Content(sim.session));
}

// ---- The independent writer ------------------------------------------------

fs::path Writer() {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "scripts" / "session-to-bag";
}

RunResult WriteBag(const fs::path& session, const fs::path& bag,
                   const std::vector<std::string>& knobs,
                   const fs::path& scratch) {
  std::vector<std::string> argv = {"/usr/bin/python3", Writer().string(),
                                   "--quiet"};
  argv.insert(argv.end(), knobs.begin(), knobs.end());
  argv.push_back(session.string());
  argv.push_back(bag.string());
  return RunCommand(argv, scratch);
}

RunResult Import(const fs::path& bag, const fs::path& out,
                 const fs::path& scratch, std::vector<std::string> extra = {}) {
  fs::path plan = bag;
  plan.replace_extension(".plan.yaml");
  std::vector<std::string> args = {"--format",   "rosbag",    "--input",
                                   bag.string(), "--plan",    plan.string(),
                                   "--output",   out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunTool("import-session", args, scratch);
}

// Done-when line 1: mixed PoseStamped / TransformStamped arms, rgb8
// colour, 16UC1 depth, written by Python's rosbag; imported by the tool;
// calibrated to the same accuracy as the bundled session it came from.
class IndependentBag : public ::testing::TestWithParam<std::string> {};

TEST_P(IndependentBag, ImportsAndCalibratesLikeItsSession) {
  TempDir dir;
  const fs::path bag = dir.path() / "rec.bag";
  const RunResult w = WriteBag(Dataset(GetParam()), bag, {}, dir.path());
  ASSERT_EQ(w.code, 0) << w.err;
  const RunResult r = Import(bag, dir.path() / "session", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("imported 27 touches"), std::string::npos) << r.err;

  const Session original = LoadSession(Dataset(GetParam()));
  const Session imported = LoadSession(dir.path() / "session");
  EXPECT_EQ(Content(imported), Content(original));
  ExpectSameImages(imported, original);

  const Calibration truth =
      LoadCalibration(Dataset(GetParam()) / "ground_truth.yaml");
  const Calibration a = CalibrateSession(original);
  const Calibration b = CalibrateSession(imported);
  ExpectSameCalibration(a, b, 1e-9);
  // The same accuracy: every transform's error against the truth.
  for (const auto& t : b.transforms) {
    const auto* g = truth.Find(t.parent, t.child);
    if (!g) continue;
    const double err_b = (t.T_parent_child.t - g->T_parent_child.t).norm();
    const double err_a =
        (a.Find(t.parent, t.child)->T_parent_child.t - g->T_parent_child.t)
            .norm();
    EXPECT_NEAR(err_b, err_a, 1e-9) << t.parent << "<-" << t.child;
    EXPECT_LT(err_b, 0.005) << t.parent << "<-" << t.child;
  }
}

INSTANTIATE_TEST_SUITE_P(Datasets, IndependentBag,
                         ::testing::Values("paper-fixed-camera",
                                           "ecm-mounted"));

TEST(IndependentBagVariants, FloatDepthRationalModelAndNoViewPresses) {
  TempDir dir;
  const Session original = LoadSession(Dataset("paper-fixed-camera"));
  {
    // 32FC1 metres: stored at 0.1 mm per unit, the same depths in metres.
    const fs::path bag = dir.path() / "f32.bag";
    ASSERT_EQ(WriteBag(Dataset("paper-fixed-camera"), bag,
                       {"--depth-encoding", "32FC1", "--rational"}, dir.path())
                  .code,
              0);
    const RunResult r = Import(bag, dir.path() / "f32", dir.path());
    ASSERT_EQ(r.code, 0) << r.err;
    const Session s = LoadSession(dir.path() / "f32");
    EXPECT_DOUBLE_EQ(s.camera->depth.scale, 1e-4);
    for (size_t v = 0; v < s.views.size(); ++v) {
      cv::Mat a, b;
      LoadDepthImage(original, v)
          .convertTo(a, CV_64F, original.camera->depth.scale);
      LoadDepthImage(s, v).convertTo(b, CV_64F, s.camera->depth.scale);
      EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1e-12) << v;
    }
    // The same metric depths, but not the same calibration bit for bit:
    // the depth plane's RANSAC threshold has a floor of two depth units
    // (src/frontend/observe.cc), 2 mm at 16UC1 and 0.2 mm here, so the
    // inliers differ. Measured: the camera moves by 0.51 mm / 0.10 deg,
    // the arms by < 5 um. Both are as accurate against the truth.
    const Calibration truth =
        LoadCalibration(Dataset("paper-fixed-camera") / "ground_truth.yaml");
    const Calibration a = CalibrateSession(original), b = CalibrateSession(s);
    for (const auto& t : b.transforms) {
      const auto* g = truth.Find(t.parent, t.child);
      const auto* u = a.Find(t.parent, t.child);
      ASSERT_TRUE(g && u) << t.child;
      EXPECT_LT((t.T_parent_child.t - u->T_parent_child.t).norm(), 1e-3)
          << t.child;
      EXPECT_LT(t.T_parent_child.q.angularDistance(u->T_parent_child.q),
                0.2 * M_PI / 180)
          << t.child;
      EXPECT_LT((t.T_parent_child.t - g->T_parent_child.t).norm(), 0.005)
          << t.child;
    }
  }
  {
    // No view-pedal press, fixed camera: --views pairs evenly spread over
    // the frames that have depth (the writer's decoy frames have none).
    const fs::path bag = dir.path() / "nopress.bag";
    ASSERT_EQ(WriteBag(Dataset("paper-fixed-camera"), bag,
                       {"--no-view-presses"}, dir.path())
                  .code,
              0);
    const RunResult r = Import(bag, dir.path() / "nopress", dir.path());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("no view-pedal press: took 3 of 3"), std::string::npos)
        << r.err;
    ExpectSameImages(LoadSession(dir.path() / "nopress"), original);
    const RunResult two =
        Import(bag, dir.path() / "two", dir.path(), {"--views", "2"});
    ASSERT_EQ(two.code, 0) << two.err;
    EXPECT_EQ(LoadSession(dir.path() / "two").views.size(), 2u);
  }
}

// Every bad-bag case of docs/recording.md: exit 3, the file and what is
// wrong named, and no output folder (nothing half-written).
TEST(IndependentBagVariants, BadBagsAreRefusedByName) {
  TempDir dir;
  struct Case {
    std::string dataset;
    std::vector<std::string> knobs;
    std::vector<std::string> expect;
  } cases[] = {
      {"paper-fixed-camera",
       {"--drop-topic", "/PSM2/measured_cp"},
       {"/PSM2/measured_cp: missing: the plan needs PSM2 poses",
        "the bag has 7 topics:",
        "/PSM1/measured_cp (geometry_msgs/PoseStamped)",
        "/camera/color/image_raw (sensor_msgs/Image)"}},
      {"paper-fixed-camera",
       {"--drop-topic", "/camera/color/camera_info"},
       {"/camera/color/camera_info: missing: the plan needs the colour "
        "camera_info (sensor_msgs/CameraInfo)"}},
      {"paper-fixed-camera",
       {"--wrong-type", "/PSM1/measured_cp"},
       {"/PSM1/measured_cp: has messages of type std_msgs/String; PSM1 poses "
        "must be geometry_msgs/PoseStamped or geometry_msgs/TransformStamped"}},
      {"paper-fixed-camera",
       {"--wrong-type", "/camera/color/image_raw"},
       {"/camera/color/image_raw: has messages of type std_msgs/String"}},
      {"paper-fixed-camera",
       {"--color-encoding", "yuv422"},
       {"colour encoding 'yuv422' is not supported; record rgb8, bgr8 or "
        "mono8"}},
      {"paper-fixed-camera",
       {"--depth-offset-ms", "50"},
       {"view press 1", "has a depth frame within 20.0 ms",
        "the closest pair is 50.0 ms apart"}},
      {"paper-fixed-camera",
       {"--extra-press"},
       {"/footpedals/coag: 28 touch presses, but the plan has 27 touches",
        "(1) pressed t = ", "-> PSM1 dot 0", "(28) pressed",
        "-> not in the plan"}},
      {"paper-fixed-camera",
       {"--empty-press", "3"},
       {"touch press 4 (PSM1 dot 3, pressed t = ",
        "has no PSM1 pose message "
        "stamped inside it"}},
      {"ecm-mounted",
       {"--no-view-presses"},
       {"/footpedals/camera: no view-pedal press, and the camera is carried by "
        "ECM"}},
      {"paper-fixed-camera",
       {"--unindexed"},
       {"the bag is unindexed", "rosbag reindex"}},
      {"paper-fixed-camera",
       {"--truncate", "0.7"},
       {"cannot read the bag (truncated"}},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path bag = dir.path() / ("bad" + std::to_string(n) + ".bag");
    const fs::path out = dir.path() / ("out" + std::to_string(n++));
    const RunResult w = WriteBag(Dataset(c.dataset), bag, c.knobs, dir.path());
    ASSERT_EQ(w.code, 0) << c.knobs[0] << ": " << w.err;
    const RunResult r = Import(bag, out, dir.path());
    EXPECT_EQ(r.code, 3) << c.knobs[0] << ": " << r.err;
    EXPECT_NE(r.err.find("import-session: error: " + bag.string() + ": "),
              std::string::npos)
        << r.err;
    for (const auto& e : c.expect)
      EXPECT_NE(r.err.find(e), std::string::npos)
          << c.knobs[0] << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.knobs[0];
    // Nothing beside it either (no temporaries left).
    for (const auto& entry : fs::directory_iterator(dir.path()))
      EXPECT_EQ(entry.path().filename().string().find(".out"),
                std::string::npos)
          << entry.path();
  }
}

TEST(RosBagTool, UsageErrors) {
  TempDir dir;
  const RunResult no_plan = RunTool("import-session",
                                    {"--format", "rosbag", "--input", "x.bag",
                                     "--output", (dir.path() / "o").string()},
                                    dir.path());
  EXPECT_EQ(no_plan.code, 2);
  EXPECT_NE(no_plan.err.find("--format rosbag needs --plan PLAN.yaml"),
            std::string::npos)
      << no_plan.err;
  WriteText(dir.path() / "plan.yaml", "format: touchcal-plan/1\narms: []\n");
  const RunResult bad_plan =
      RunTool("import-session",
              {"--format", "rosbag", "--input", (dir.path() / "x.bag").string(),
               "--plan", (dir.path() / "plan.yaml").string(), "--output",
               (dir.path() / "o").string()},
              dir.path());
  EXPECT_EQ(bad_plan.code, 3);
  EXPECT_NE(bad_plan.err.find("plan.yaml: board"), std::string::npos)
      << bad_plan.err;
  WriteText(dir.path() / "x.bag", "not a bag");
  WriteText(
      dir.path() / "x.plan.yaml",
      PlanToYaml(PlanForSession(LoadSession(Dataset("paper-fixed-camera")))));
  const RunResult not_bag =
      Import(dir.path() / "x.bag", dir.path() / "o", dir.path());
  EXPECT_EQ(not_bag.code, 3);
  EXPECT_NE(not_bag.err.find("x.bag: cannot read the bag"), std::string::npos)
      << not_bag.err;
  EXPECT_FALSE(fs::exists(dir.path() / "o"));
}

}  // namespace
}  // namespace touchcal
