// Stereo bags (issue 14, the dVRK endoscope; docs/recording.md "Stereo
// endoscope"): a left/right pair with one camera_info per eye imports as a
// cameras: session with the right eye and no depth, T_left_right from the
// right camera_info's P (and the R of both eyes); the dVRK video pipeline's
// topic names are the --stereo defaults and every one can be overridden; a
// missing right eye, mismatched sizes or a zero baseline are refused by
// name.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <opencv2/imgcodecs.hpp>

#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/ros_bag.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// One simulated stereo bag for every test (simulating and writing it is the
// slow part).
struct StereoBag {
  TempDir dir;
  SimulatedSession sim = SmallStereo();
  fs::path bag = dir.path() / "stereo.bag";
  fs::path plan = dir.path() / "stereo.plan.yaml";
  StereoBag() {
    WriteStereoSessionBag(sim.session, sim.color, sim.right, bag, plan);
  }
};

const StereoBag& Shared() {
  static const StereoBag* bag = new StereoBag();
  return *bag;
}

// A copy of a bag with topics renamed (to "" = dropped).
void CopyBag(const fs::path& from, const fs::path& to,
             const std::map<std::string, std::string>& rename) {
  rosbag::Bag in(from.string(), rosbag::bagmode::Read);
  rosbag::Bag out(to.string(), rosbag::bagmode::Write);
  for (const rosbag::MessageInstance& m : rosbag::View(in)) {
    auto it = rename.find(m.getTopic());
    const std::string topic = it == rename.end() ? m.getTopic() : it->second;
    if (!topic.empty()) out.write(topic, m.getTime(), m);
  }
  out.close();
  in.close();
}

RunResult Import(const fs::path& bag, const fs::path& plan, const fs::path& out,
                 const fs::path& scratch, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"--format",   "rosbag",     "--input",
                                   bag.string(), "--plan",     plan.string(),
                                   "--output",   out.string(), "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunTool("import-session", args, scratch);
}

// The plan without the stereo topics (what a user's plan for a RealSense
// recording says): --stereo must supply the dVRK names.
fs::path MonoPlan(const StereoBag& b) {
  Plan p = LoadPlan(b.plan);
  p.topics = PlanTopics{};
  const fs::path file = b.dir.path() / "mono.plan.yaml";
  WriteText(file, PlanToYaml(p));
  return file;
}

TEST(RosStereo, DvrkDefaultsImportAStereoSession) {
  const StereoBag& b = Shared();
  TempDir scratch;
  const Plan plan = LoadPlan(b.plan);
  EXPECT_EQ(plan.topics.color, "/jhu_daVinci/left/image_raw");
  EXPECT_EQ(plan.topics.right_camera_info, "/jhu_daVinci/right/camera_info");
  EXPECT_TRUE(plan.topics.depth.empty());

  const fs::path out = scratch.path() / "imported";
  const RunResult r =
      Import(b.bag, MonoPlan(b), out, scratch.path(), {"--stereo"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Session s = LoadSession(out);
  ASSERT_TRUE(s.camera && s.camera->IsStereo());
  const Camera& c = *s.camera;
  const StereoPartner& truth = *b.sim.session.camera->right;
  EXPECT_EQ(c.depth_source, DepthSource::kNone);
  EXPECT_EQ(c.mount, "ECM");
  // Baseline from P_right[0][3] = -fx' B and P_right[1][3] = -fy' By.
  EXPECT_NEAR((c.right->T_left_right.t - truth.T_left_right.t).norm(), 0,
              1e-12);
  EXPECT_NEAR(c.right->Baseline(), std::hypot(0.005, 1e-4), 1e-12);
  EXPECT_LT(
      c.right->T_left_right.q.angularDistance(Eigen::Quaterniond::Identity()),
      1e-12);
  EXPECT_EQ(c.right->color.fx, truth.color.fx);
  EXPECT_EQ(c.right->color.cx, truth.color.cx);
  EXPECT_EQ(c.right->color.distortion, truth.color.distortion);
  EXPECT_EQ(c.color.fx, b.sim.session.camera->color.fx);
  ASSERT_EQ(s.views.size(), 3u);
  for (size_t v = 0; v < s.views.size(); ++v) {
    EXPECT_EQ(s.views[v].right, "right/00" + std::to_string(v) + ".png");
    EXPECT_TRUE(s.views[v].depth.empty());
    EXPECT_TRUE(fs::is_regular_file(out / s.views[v].right));
    EXPECT_EQ(cv::norm(cv::imread((out / s.views[v].color).string(),
                                  cv::IMREAD_UNCHANGED),
                       b.sim.color[v], cv::NORM_INF),
              0);
    EXPECT_EQ(cv::norm(cv::imread((out / s.views[v].right).string(),
                                  cv::IMREAD_UNCHANGED),
                       b.sim.right[v], cv::NORM_INF),
              0);
    ASSERT_TRUE(s.views[v].arm_pose);
    EXPECT_LT(
        (s.views[v].arm_pose->t - b.sim.session.views[v].arm_pose->t).norm(),
        1e-9);
  }
  // The stereo camera needs the cameras: list form.
  EXPECT_NE(ReadText(out / "session.yaml").find("cameras:"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "depth"));
}

TEST(RosStereo, EveryTopicCanBeOverridden) {
  const StereoBag& b = Shared();
  TempDir scratch;
  const fs::path renamed = scratch.path() / "renamed.bag";
  CopyBag(b.bag, renamed,
          {{"/jhu_daVinci/left/image_raw", "/scope/l/image"},
           {"/jhu_daVinci/left/camera_info", "/scope/l/info"},
           {"/jhu_daVinci/right/image_raw", "/scope/r/image"},
           {"/jhu_daVinci/right/camera_info", "/scope/r/info"}});
  const fs::path out = scratch.path() / "imported";
  const RunResult r =
      Import(renamed, MonoPlan(b), out, scratch.path(),
             {"--stereo", "--color_topic", "/scope/l/image",
              "--camera_info_topic", "/scope/l/info", "--right_topic",
              "/scope/r/image", "--right_camera_info_topic", "/scope/r/info"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Session s = LoadSession(out);
  ASSERT_TRUE(s.camera && s.camera->IsStereo());
  EXPECT_NEAR(s.camera->right->T_left_right.t.x(), 0.005, 1e-12);

  // Without --stereo, both right topics over a RealSense plan: stereo too,
  // and the plan's depth topic is dropped (a stereo pair records none).
  const fs::path out2 = scratch.path() / "imported2";
  Plan p = LoadPlan(b.plan);
  p.topics = PlanTopics{};
  p.topics.color = "/scope/l/image";
  p.topics.camera_info = "/scope/l/info";
  WriteText(scratch.path() / "p2.plan.yaml", PlanToYaml(p));
  const RunResult r2 =
      Import(renamed, scratch.path() / "p2.plan.yaml", out2, scratch.path(),
             {"--right_topic", "/scope/r/image", "--right_camera_info_topic",
              "/scope/r/info"});
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_TRUE(LoadSession(out2).camera->IsStereo());

  // A plan naming a depth topic beside the right eye is refused.
  std::string text = ReadText(b.plan);
  text.replace(text.find("  camera_info:"), 0, "  depth: /camera/depth\n");
  try {
    PlanFromYaml(text, "p3.plan.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("p3.plan.yaml: topics.depth: a stereo "
                                         "pair (topics.right) has no depth "
                                         "topic"),
              std::string::npos)
        << e.what();
  }

  // Only one of the two right topics: a usage error.
  const RunResult half =
      Import(renamed, MonoPlan(b), scratch.path() / "imported4", scratch.path(),
             {"--right_topic", "/scope/r/image"});
  EXPECT_EQ(half.code, 2);
  EXPECT_NE(half.err.find("a stereo pair needs both"), std::string::npos)
      << half.err;
  EXPECT_FALSE(fs::exists(scratch.path() / "imported4"));
}

TEST(RosStereo, MissingRightEyeIsRefusedByName) {
  const StereoBag& b = Shared();
  TempDir scratch;
  for (const std::string topic :
       {"/jhu_daVinci/right/camera_info", "/jhu_daVinci/right/image_raw"}) {
    const fs::path dropped = scratch.path() / "dropped.bag";
    CopyBag(b.bag, dropped, {{topic, ""}});
    const fs::path out = scratch.path() / "out";
    const RunResult r =
        Import(dropped, MonoPlan(b), out, scratch.path(), {"--stereo"});
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find(topic + ": missing: the plan needs the right eye's"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  // A right eye recorded at another size than its camera_info says.
  Plan plan = LoadPlan(b.plan);
  RecordedStreams streams = ReadBag(b.bag, plan);
  ASSERT_EQ(streams.right.size(), 3u);
  ASSERT_TRUE(streams.T_left_right);
  streams.right[1].image = cv::Mat(128, 160, CV_8UC3, cv::Scalar(0));
  try {
    AssembleSession(plan, streams);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/jhu_daVinci/right/image_raw: the "
                                         "right frame at"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("is 160x128, "
                                         "/jhu_daVinci/right/camera_info says "
                                         "320x256"),
              std::string::npos)
        << e.what();
  }
  // A right frame too far from every left one: the views cannot pair.
  streams = ReadBag(b.bag, plan);
  for (auto& f : streams.right) f.t += 0.030;
  try {
    AssembleSession(plan, streams);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "no colour frame at or after it has a right frame within "
                  "20.0 ms"),
              std::string::npos)
        << e.what();
  }
}

// An unrectified pair (a rotation between the eyes, a baseline out of the
// x-y plane): the ROS 1 writer's R of each eye carries it through the bag.
TEST(RosStereo, RotatedPairRoundTripsThroughR) {
  const StereoBag& b = Shared();
  TempDir scratch;
  const fs::path bag = scratch.path() / "rotated.bag";
  ExpectRotatedPairRoundTrips(
      b.sim,
      Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(
                 -0.003, Eigen::Vector3d(1, 0.4, -0.2).normalized())),
             Eigen::Vector3d(0.0048, -2.0e-4, 1.0e-4)),
      [&](const Session& s) {
        WriteStereoSessionBag(s, b.sim.color, b.sim.right, bag,
                              scratch.path() / "rotated.plan.yaml");
      },
      [&] { return ReadBag(bag, LoadPlan(b.plan)); });
}

// StereoFromProjection, without a bag: the ROS convention, R of both eyes,
// and the refusals.
TEST(StereoFromProjection, BaselineRotationAndErrors) {
  EyeRectification l, r;
  l.P = {800, 0, 320, 0, 0, 800, 240, 0, 0, 0, 1, 0};
  r.P = {790, 0, 300, -790 * 0.0052, 0, 790, 240, 0, 0, 0, 1, 0};
  Rigid3 T = StereoFromProjection(l, r, "bag", "/l/info", "/r/info");
  EXPECT_NEAR((T.t - Eigen::Vector3d(0.0052, 0, 0)).norm(), 0, 1e-15);
  EXPECT_LT(T.q.angularDistance(Eigen::Quaterniond::Identity()), 1e-15);

  // Unrectified eyes: T_left_right = (R_l^T R_r, R_l^T [B, 0, 0]).
  const Eigen::Matrix3d Rl =
      Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0.1).normalized())
          .toRotationMatrix();
  const Eigen::Matrix3d Rr =
      Eigen::AngleAxisd(-0.015, Eigen::Vector3d(0.1, 1, -0.2).normalized())
          .toRotationMatrix();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      l.R[3 * i + j] = Rl(i, j);
      r.R[3 * i + j] = Rr(i, j);
    }
  T = StereoFromProjection(l, r, "bag", "/l/info", "/r/info");
  // Check against the geometry: a point seen by both rectified cameras.
  // p_left = T p_right must hold for p_right = R_r^T (p_rect_l - [B,0,0]).
  const Eigen::Vector3d p_rect_left(0.01, -0.02, 0.09);
  const Eigen::Vector3d p_left = Rl.transpose() * p_rect_left;
  const Eigen::Vector3d p_right =
      Rr.transpose() * (p_rect_left - Eigen::Vector3d(0.0052, 0, 0));
  EXPECT_NEAR((T * p_right - p_left).norm(), 0, 1e-15);

  auto expect_error = [&](const EyeRectification& a, const EyeRectification& b,
                          const std::string& what) {
    try {
      StereoFromProjection(a, b, "bag", "/l/info", "/r/info");
      ADD_FAILURE() << "no error: " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos)
          << e.what();
    }
  };
  EyeRectification zero = r;
  zero.P[3] = 0;
  expect_error(l, zero,
               "/r/info.P: the right camera_info P has a zero baseline");
  expect_error(r, l, "/l/info.P: the left camera_info P has a translation");
  EyeRectification skew = r;
  skew.R[0] = 2;
  expect_error(l, skew, "/r/info.R: camera_info R is not a rotation");
}

}  // namespace
}  // namespace touchcal
