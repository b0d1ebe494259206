// Stereo ROS 2 bags (issue 14, the dVRK endoscope on dVRK 2.4 / ROS 2;
// docs/recording.md "Stereo endoscope"): a left/right pair with one
// sensor_msgs/msg/CameraInfo per eye, written as .db3 and .mcap, imports as
// the cameras: session the ROS 1 bag of the same session gives (the right
// eye, no depth, T_left_right from the camera_infos' p and r); a rotated
// pair round-trips through r; a missing right eye, a right image of another
// size than its camera_info and a zero baseline are refused naming the bag
// and the topic; simulate-session writes a stereo scenario as a bag.
#include <gtest/gtest.h>

#include "src/ros2/storage.h"
#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/rosbag2.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"
#ifdef TOUCHCAL_HAVE_ROS
#include "touchcal/ros_bag.h"
#endif

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// One simulated stereo session for every test (simulating it is the slow
// part), written as a .db3 and an .mcap (zstd chunks).
struct StereoBags {
  TempDir dir;
  SimulatedSession sim = SmallStereo();
  fs::path db3 = dir.path() / "stereo.db3";
  fs::path mcap = dir.path() / "stereo.mcap";
  fs::path plan = dir.path() / "stereo.plan.yaml";
  StereoBags() {
    WriteStereoRosbag2(sim.session, sim.color, sim.right, db3, plan);
    Rosbag2WriteOptions o;
    o.compression = "zstd";
    o.pose_type = "transform";
    WriteStereoRosbag2(sim.session, sim.color, sim.right, mcap,
                       dir.path() / "mcap.plan.yaml", o);
  }
};

const StereoBags& Shared() {
  static const StereoBags* bags = new StereoBags();
  return *bags;
}

// A copy of a .db3 bag with topics renamed (to "" = dropped).
void CopyDb3(const fs::path& from, const fs::path& to,
             const std::map<std::string, std::string>& rename) {
  auto in = ros2::OpenDb3(from);
  auto out = ros2::CreateDb3(to);
  std::set<std::string> all;
  for (const ros2::StorageTopic& t : in->Topics()) all.insert(t.name);
  in->Visit(all, [&](const ros2::StorageTopic& t, int64_t ns,
                     const uint8_t* data, size_t size) {
    auto it = rename.find(t.name);
    const std::string topic = it == rename.end() ? t.name : it->second;
    if (!topic.empty())
      out->Write(topic, t.type, ns, std::vector<uint8_t>(data, data + size));
  });
  out->Close();
}

// The plan without the stereo topics: --stereo must supply the dVRK names.
fs::path MonoPlan(const fs::path& dir) {
  Plan p = LoadPlan(Shared().plan);
  p.topics = PlanTopics{};
  const fs::path file = dir / "mono.plan.yaml";
  WriteText(file, PlanToYaml(p));
  return file;
}

RunResult Import(const fs::path& bag, const fs::path& plan, const fs::path& out,
                 const fs::path& scratch, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"--format",   "rosbag2",    "--input",
                                   bag.string(), "--plan",     plan.string(),
                                   "--output",   out.string(), "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunTool("import-session", args, scratch);
}

TEST(Rosbag2Stereo, Db3AndMcapImportTheStereoSession) {
  const StereoBags& b = Shared();
  TempDir scratch;
  const Plan plan = LoadPlan(b.plan);
  EXPECT_EQ(plan.topics.color, "/jhu_daVinci/left/image_raw");
  EXPECT_EQ(plan.topics.right, "/jhu_daVinci/right/image_raw");
  EXPECT_EQ(plan.topics.right_camera_info, "/jhu_daVinci/right/camera_info");
  EXPECT_TRUE(plan.topics.depth.empty());
  for (const fs::path& bag : {b.db3, b.mcap}) {
    SCOPED_TRACE(bag.string());
    const fs::path out = scratch.path() / ("in-" + bag.extension().string());
    const RunResult r = Import(bag, MonoPlan(scratch.path()), out,
                               scratch.path(), {"--stereo"});
    ASSERT_EQ(r.code, 0) << r.err;
    const Session s = LoadSession(out);
    ExpectSimulatedSession(s, b.sim);
    EXPECT_NE(ReadText(out / "session.yaml").find("cameras:"),
              std::string::npos);
    EXPECT_FALSE(fs::exists(out / "depth"));
  }
}

TEST(Rosbag2Stereo, TopicFlagsOverrideTheDvrkNames) {
  const StereoBags& b = Shared();
  TempDir scratch;
  const fs::path renamed = scratch.path() / "renamed.db3";
  CopyDb3(
      b.db3, renamed,
      {{"/jhu_daVinci/left/image_raw", "/rig/left/camera/image_raw"},
       {"/jhu_daVinci/left/camera_info", "/rig/left/camera/camera_info"},
       {"/jhu_daVinci/right/image_raw", "/rig/right/camera/image_raw"},
       {"/jhu_daVinci/right/camera_info", "/rig/right/camera/camera_info"}});
  const fs::path out = scratch.path() / "in";
  const RunResult r =
      Import(renamed, MonoPlan(scratch.path()), out, scratch.path(),
             {"--color_topic", "/rig/left/camera/image_raw",
              "--camera_info_topic", "/rig/left/camera/camera_info",
              "--right_topic", "/rig/right/camera/image_raw",
              "--right_camera_info_topic", "/rig/right/camera/camera_info"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectSimulatedSession(LoadSession(out), b.sim);
}

#ifdef TOUCHCAL_HAVE_ROS
// The ROS 1 bag and the ROS 2 bags of one session import to one session.
TEST(Rosbag2Stereo, SameSessionAsTheRos1Import) {
  const StereoBags& b = Shared();
  TempDir scratch;
  const fs::path bag1 = scratch.path() / "stereo.bag";
  WriteStereoSessionBag(b.sim.session, b.sim.color, b.sim.right, bag1,
                        scratch.path() / "ros1.plan.yaml");
  const Plan plan = LoadPlan(b.plan);
  EXPECT_EQ(PlanToYaml(LoadPlan(scratch.path() / "ros1.plan.yaml")),
            PlanToYaml(plan));
  const AcquiredSession one = ImportBag(bag1, plan);
  for (const fs::path& bag : {b.db3, b.mcap}) {
    SCOPED_TRACE(bag.string());
    const AcquiredSession two = ImportRosbag2(bag, plan);
    EXPECT_EQ(SessionToYaml(two.session), SessionToYaml(one.session));
    ASSERT_EQ(two.color.size(), one.color.size());
    ASSERT_EQ(two.right.size(), one.right.size());
    for (size_t v = 0; v < one.color.size(); ++v) {
      EXPECT_EQ(cv::norm(two.color[v], one.color[v], cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(two.right[v], one.right[v], cv::NORM_INF), 0);
    }
    EXPECT_TRUE(two.depth.empty());
  }
}
#endif

// An unrectified pair (a rotation between the eyes, a baseline out of the
// x-y plane): the writer's r of each eye carries it, the reader recovers it.
TEST(Rosbag2Stereo, RotatedPairRoundTripsThroughR) {
  const StereoBags& b = Shared();
  TempDir scratch;
  const fs::path bag = scratch.path() / "rotated.mcap";
  ExpectRotatedPairRoundTrips(
      b.sim,
      Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(
                 0.004, Eigen::Vector3d(0.3, -1, 0.2).normalized())),
             Eigen::Vector3d(0.0050, 1.0e-4, -5.0e-5)),
      [&](const Session& s) {
        WriteStereoRosbag2(s, b.sim.color, b.sim.right, bag,
                           scratch.path() / "rotated.plan.yaml");
      },
      [&] { return ReadRosbag2(bag, LoadPlan(b.plan)); });
}

// Importing bag is an InputError naming the bag, field and saying what.
void ExpectRefused(const fs::path& bag, const Plan& plan,
                   const std::string& field, const std::string& what) {
  try {
    ImportRosbag2(bag, plan);
    ADD_FAILURE() << "no error: " << what;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), bag.string()) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Rosbag2Stereo, RefusalsNameTheBagAndTheTopic) {
  const StereoBags& b = Shared();
  TempDir scratch;
  const Plan plan = LoadPlan(b.plan);
  // A missing right eye: its images or its camera_info.
  for (const std::string topic :
       {"/jhu_daVinci/right/camera_info", "/jhu_daVinci/right/image_raw"}) {
    const fs::path dropped = scratch.path() / "dropped.db3";
    CopyDb3(b.db3, dropped, {{topic, ""}});
    ExpectRefused(dropped, plan, topic,
                  "missing: the plan needs the right eye's");
    fs::remove(dropped);
  }
  // The tool: exit 3, nothing written.
  {
    const fs::path dropped = scratch.path() / "noright.db3";
    CopyDb3(b.db3, dropped, {{"/jhu_daVinci/right/image_raw", ""}});
    const fs::path out = scratch.path() / "out";
    const RunResult r = Import(dropped, MonoPlan(scratch.path()), out,
                               scratch.path(), {"--stereo"});
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find(dropped.string() + ": /jhu_daVinci/right/image_raw: "
                                            "missing"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  // A right image at another size than the right camera_info says.
  {
    std::vector<cv::Mat> right = b.sim.right;
    right[1] = cv::Mat(128, 160, CV_8UC3, cv::Scalar(0));
    const fs::path bag = scratch.path() / "size.db3";
    WriteStereoRosbag2(b.sim.session, b.sim.color, right, bag,
                       scratch.path() / "size.plan.yaml");
    ExpectRefused(bag, plan, "/jhu_daVinci/right/image_raw",
                  "is 160x128, /jhu_daVinci/right/camera_info says 320x256");
  }
  // A zero baseline (P_right[0][3] = 0): no stereo calibration.
  {
    Session session = b.sim.session;
    session.camera->right->T_left_right = Rigid3();
    const fs::path bag = scratch.path() / "zero.mcap";
    WriteStereoRosbag2(session, b.sim.color, b.sim.right, bag,
                       scratch.path() / "zero.plan.yaml");
    ExpectRefused(bag, plan, "/jhu_daVinci/right/camera_info.P",
                  "the right camera_info P has a zero baseline");
  }
  // The writers refuse the wrong kind of camera by name.
  Session mono = b.sim.session;
  mono.camera->right.reset();
  EXPECT_THROW(WriteStereoRosbag2(mono, b.sim.color, b.sim.right,
                                  scratch.path() / "x.db3",
                                  scratch.path() / "x.plan.yaml"),
               InputError);
  EXPECT_THROW(
      WriteRosbag2(b.sim.session, b.sim.color, b.sim.right,
                   scratch.path() / "y.db3", scratch.path() / "y.plan.yaml"),
      InputError);
  EXPECT_FALSE(fs::exists(scratch.path() / "x.db3"));
  EXPECT_FALSE(fs::exists(scratch.path() / "y.db3"));
}

}  // namespace
}  // namespace touchcal
