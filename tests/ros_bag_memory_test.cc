// The import's memory does not grow with the bag's length (issue 25, R7;
// docs/robustness.md, "Input limits"): a bag with 2000 colour + depth frames
// beyond its views imports in a child process (import-session) whose peak
// resident memory (getrusage, RUSAGE_CHILDREN) stays under the documented
// ceiling, where holding every frame would take 768 MB. And a chunk that does
// not decompress is reported as such, naming the bag.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <fstream>

#include "src/ros/ros_messages.h"
#include "tests/bag_memory_util.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/ros_bag.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

struct LongBag {
  SimulatedSession sim;
  fs::path bag, plan;
};

// The simulator's bag of paper-fixed-camera (3 views, 640x480), then
// extra colour + depth frame pairs after its last message, lz4-compressed
// (constant images: the bag stays small, the frames do not).
LongBag WriteLongBag(const fs::path& dir, int extra) {
  LongBag b;
  b.sim = MemoryTestSession();
  b.bag = dir / "long.bag";
  b.plan = dir / "long.plan.yaml";
  WriteSessionBag(b.sim.session, b.sim.color, b.sim.depth, b.bag, b.plan);
  const Plan plan = LoadPlan(b.plan);
  ros::Time end;
  {
    rosbag::Bag in(b.bag.string(), rosbag::bagmode::Read);
    end = rosbag::View(in).getEndTime();
  }
  sensor_msgs::Image color = rosmsg::ColorMsg(
      cv::Mat(kExtraHeight, kExtraWidth, CV_8UC3, cv::Scalar(0, 0, 0)), "rgb8");
  sensor_msgs::Image depth = rosmsg::DepthMsg16(
      cv::Mat(kExtraHeight, kExtraWidth, CV_16UC1, cv::Scalar(0)));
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

TEST(RosBagMemory, TwoThousandExtraFramesImportUnderTheCeiling) {
  TempDir dir;
  const LongBag b = WriteLongBag(dir.path(), kExtraFrames);
  ExpectBoundedImport("rosbag", b.bag, b.plan, b.sim, dir.path());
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
