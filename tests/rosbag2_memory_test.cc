// The rosbag2 import's memory does not grow with the bag's length (issue
// 25, R7; docs/robustness.md, "Input limits"): an MCAP bag folder holding
// the simulator's bag and a second storage file of 2000 extra colour +
// depth frames (lz4 chunks of constant images) imports under the
// documented ceiling (tests/bag_memory_util.h), where holding every frame
// would take 768 MB.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "src/ros2/cdr.h"
#include "src/ros2/ros2_messages.h"
#include "src/ros2/storage.h"
#include "tests/bag_memory_util.h"
#include "tests/test_util.h"
#include "touchcal/plan.h"
#include "touchcal/rosbag2.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

TEST(Rosbag2Memory, TwoThousandExtraFramesImportUnderTheCeiling) {
  TempDir dir;
  const SimulatedSession sim = MemoryTestSession();
  const fs::path bag = dir.path() / "long";
  const fs::path plan_file = dir.path() / "long.plan.yaml";
  Rosbag2WriteOptions o;
  o.storage = "mcap";
  o.compression = "zstd";
  WriteRosbag2(sim.session, sim.color, sim.depth, bag, plan_file, o);
  const Plan plan = LoadPlan(plan_file);

  // The extra frames after the bag's last message, in a second file named
  // in metadata.yaml (stamps 0: the receive times are the stamps).
  const fs::path meta = bag / "metadata.yaml";
  YAML::Node root = YAML::LoadFile(meta.string());
  YAML::Node info = root["rosbag2_bagfile_information"];
  const int64_t end =
      info["starting_time"]["nanoseconds_since_epoch"].as<int64_t>() +
      info["duration"]["nanoseconds"].as<int64_t>();
  const std::vector<uint8_t> color = ros2::Encode(ros2::ColorMsg(
      cv::Mat(kExtraHeight, kExtraWidth, CV_8UC3, cv::Scalar(0, 0, 0)),
      "rgb8"));
  const std::vector<uint8_t> depth = ros2::Encode(ros2::DepthMsg16(
      cv::Mat(kExtraHeight, kExtraWidth, CV_16UC1, cv::Scalar(0))));
  auto extra = ros2::CreateMcap(bag / "extra.mcap", "lz4");
  for (int k = 0; k < kExtraFrames; ++k) {
    const int64_t t = end + 500000000 + int64_t{33000000} * k;
    extra->Write(plan.topics.color, ros2::kImage, t, color);
    extra->Write(plan.topics.depth, ros2::kImage, t + 4000000, depth);
  }
  extra->Close();
  info["relative_file_paths"].push_back("extra.mcap");
  WriteText(meta, YAML::Dump(root) + "\n");

  ExpectBoundedImport("rosbag2", bag, plan_file, sim, dir.path());
}

}  // namespace
}  // namespace touchcal
