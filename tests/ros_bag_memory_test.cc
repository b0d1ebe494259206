// The import's memory does not grow with the bag's length (issue 25, R7;
// docs/robustness.md, "Memory"): a bag with 2000 colour + depth frames
// beyond its views imports in a child process (import-session) whose peak
// resident memory (getrusage, RUSAGE_CHILDREN) stays under the documented
// ceiling, where holding every frame would take 3 GB. And a chunk that does
// not decompress is reported as such, naming the bag.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sys/resource.h>

#include <fstream>
#include <random>

#include "src/ros/ros_messages.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/ros_bag.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// docs/robustness.md, "Memory": the import holds the views' images (each
// decoded, and PNG-encoded when written) plus at most this much.
constexpr double kCeilingMB = 150;

struct LongBag {
  SimulatedSession sim;
  fs::path bag, plan;
};

// The simulator's bag of paper-fixed-camera (3 views, 640x480), then
// extra colour + depth frame pairs after its last message, lz4-compressed
// (constant images: the bag stays small, the frames do not).
LongBag WriteLongBag(const fs::path& dir, int extra) {
  LongBag b;
  std::mt19937 rng(7);
  b.sim = SimulateSession(BuiltinScenario("paper-fixed-camera"), rng);
  b.bag = dir / "long.bag";
  b.plan = dir / "long.plan.yaml";
  WriteSessionBag(b.sim.session, b.sim.color, b.sim.depth, b.bag, b.plan);
  const Plan plan = LoadPlan(b.plan);
  ros::Time end;
  {
    rosbag::Bag in(b.bag.string(), rosbag::bagmode::Read);
    end = rosbag::View(in).getEndTime();
  }
  const ColorIntrinsics& c = b.sim.session.camera->color;
  sensor_msgs::Image color = rosmsg::ColorMsg(
      cv::Mat(c.height, c.width, CV_8UC3, cv::Scalar(0, 0, 0)), "rgb8");
  sensor_msgs::Image depth =
      rosmsg::DepthMsg16(cv::Mat(c.height, c.width, CV_16UC1, cv::Scalar(0)));
  rosbag::Bag out(b.bag.string(), rosbag::bagmode::Append);
  out.setCompression(rosbag::compression::LZ4);
  for (int k = 0; k < extra; ++k) {
    const ros::Time t = end + ros::Duration(0.5 + 0.033 * k);
    color.header.stamp = t;
    depth.header.stamp = t + ros::Duration(0.004);
    out.write(plan.topics.color, t, color);
    out.write(plan.topics.depth, depth.header.stamp, depth);
  }
  out.close();
  return b;
}

// Peak resident memory of the children waited for so far, MB.
double ChildrenPeakMB() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in kB
}

TEST(RosBagMemory, TwoThousandExtraFramesImportUnderTheCeiling) {
  TempDir dir;
  constexpr int kExtra = 2000;
  const LongBag b = WriteLongBag(dir.path(), kExtra);
  const ColorIntrinsics& c = b.sim.session.camera->color;
  const double frame_mb = c.width * c.height * (3 + 2) / 1048576.0;
  const double views_mb = frame_mb * b.sim.session.views.size();
  const double ceiling_mb = 2 * views_mb + kCeilingMB;
  // Holding every frame would take over 4 times the ceiling.
  ASSERT_GT(frame_mb * kExtra, 4 * ceiling_mb);
  ASSERT_LT(ChildrenPeakMB(), ceiling_mb);  // no child so far over it

  // The old import held every frame (3 GB here): the child's address space
  // is bounded (soft limit, restored) so that it fails instead of taking
  // the machine's memory.
  rlimit before{};
  getrlimit(RLIMIT_AS, &before);
  rlimit bounded = before;
  bounded.rlim_cur = std::min<rlim_t>(before.rlim_cur, rlim_t{4} << 30);
  setrlimit(RLIMIT_AS, &bounded);
  const fs::path out = dir.path() / "imported";
  const RunResult r =
      RunTool("import-session",
              {"--format", "rosbag", "--input", b.bag.string(), "--plan",
               b.plan.string(), "--output", out.string()},
              dir.path());
  setrlimit(RLIMIT_AS, &before);
  const double peak_mb = ChildrenPeakMB();
  std::printf("import of %d extra frames: peak RSS %.0f MB (ceiling %.0f MB)\n",
              kExtra, peak_mb, ceiling_mb);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(peak_mb, ceiling_mb);

  // The session of the bag's views, as the simulator writes it: the same
  // YAML (but the name) and the same pixels.
  WriteSimulatedSession(b.sim, dir.path() / "direct", false);
  Session direct = LoadSession(dir.path() / "direct");
  Session imported = LoadSession(out);
  ASSERT_EQ(imported.views.size(), direct.views.size());
  for (size_t v = 0; v < imported.views.size(); ++v) {
    EXPECT_EQ(cv::norm(LoadColorImage(imported, v), LoadColorImage(direct, v),
                       cv::NORM_INF),
              0)
        << v;
    EXPECT_EQ(cv::norm(LoadDepthImage(imported, v), LoadDepthImage(direct, v),
                       cv::NORM_INF),
              0)
        << v;
  }
  imported.name = direct.name = "";
  EXPECT_EQ(SessionToYaml(imported), SessionToYaml(direct));
}

// Every lz4 chunk of the extra frames damaged in the middle of its
// compressed bytes: the import says a chunk cannot be decompressed and
// names the bag (not "truncated bag?").
TEST(RosBagMemory, ADamagedLz4ChunkIsNamed) {
  TempDir dir;
  const LongBag b = WriteLongBag(dir.path(), 4);
  std::string bytes = ReadText(b.bag);
  size_t damaged = 0;
  const std::string magic = "\x04\x22\x4d\x18";  // an lz4 frame
  for (size_t at = bytes.find(magic); at != std::string::npos;
       at = bytes.find(magic, at + 1)) {
    for (size_t k = 7; k < 40 && at + k < bytes.size(); ++k)
      bytes[at + k] = static_cast<char>(0xA5);
    ++damaged;
  }
  ASSERT_GT(damaged, 0u);
  {
    std::ofstream f(b.bag, std::ios::binary | std::ios::trunc);
    f << bytes;
  }
  try {
    ImportBag(b.bag, LoadPlan(b.plan));
    ADD_FAILURE() << "imported";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), b.bag.string());
    const std::string what = e.what();
    EXPECT_NE(what.find("a chunk of the bag cannot be decompressed (lz4"),
              std::string::npos)
        << what;
    EXPECT_EQ(what.find("truncated"), std::string::npos) << what;
    std::printf("%s\n", what.c_str());
  }
}

}  // namespace
}  // namespace touchcal
