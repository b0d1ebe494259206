// Hostile ROS 1 bags (issue 25, docs/robustness.md): length fields that
// claim more bytes than the message has, a message of another type
// recorded under a type, and stamps out of ros::Duration's 32-bit range.
// The bags are written here with raw message bytes; each import runs in a
// child process with a bounded address space (RunBounded), so that a
// length trusted again fails the test instead of allocating gigabytes.
#include <gtest/gtest.h>
#include <rosbag/bag.h>

#include <cstring>

#include "src/ros/ros_messages.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/ros_bag.h"
#include "touchcal/session.h"

namespace touchcal {

using Bytes = std::vector<uint8_t>;

// A message written as given bytes under a given type and MD5 sum.
struct RawMessage {
  std::string type, md5, definition;
  Bytes data;
};

}  // namespace touchcal

namespace ros {
namespace message_traits {
template <>
struct MD5Sum<touchcal::RawMessage> {
  static const char* value(const touchcal::RawMessage& m) {
    return m.md5.c_str();
  }
  static const char* value() { return "*"; }
};
template <>
struct DataType<touchcal::RawMessage> {
  static const char* value(const touchcal::RawMessage& m) {
    return m.type.c_str();
  }
  static const char* value() { return "*"; }
};
template <>
struct Definition<touchcal::RawMessage> {
  static const char* value(const touchcal::RawMessage& m) {
    return m.definition.c_str();
  }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<touchcal::RawMessage> {
  template <typename Stream>
  static void write(Stream& s, const touchcal::RawMessage& m) {
    if (!m.data.empty())
      std::memcpy(s.advance(static_cast<uint32_t>(m.data.size())),
                  m.data.data(), m.data.size());
  }
  static uint32_t serializedLength(const touchcal::RawMessage& m) {
    return static_cast<uint32_t>(m.data.size());
  }
};
}  // namespace serialization
}  // namespace ros

namespace touchcal {
namespace {

namespace fs = std::filesystem;

constexpr size_t kMiB = size_t{1} << 20;

template <typename M>
RawMessage Raw(const M& m) {
  RawMessage r;
  r.type = ros::message_traits::datatype<M>();
  r.md5 = ros::message_traits::md5sum<M>();
  r.definition = ros::message_traits::definition<M>();
  r.data.resize(ros::serialization::serializationLength(m));
  ros::serialization::OStream s(r.data.data(),
                                static_cast<uint32_t>(r.data.size()));
  ros::serialization::serialize(s, m);
  return r;
}

void Put32(Bytes* b, size_t at, uint32_t expect, uint32_t v) {
  uint32_t old;
  ASSERT_LE(at + 4, b->size());
  std::memcpy(&old, b->data() + at, 4);
  ASSERT_EQ(old, expect) << "the field is not at byte " << at;
  std::memcpy(b->data() + at, &v, 4);
}

Plan TestPlan() {
  return PlanForSession(LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" /
                                    "paper-fixed-camera"));
}

// One valid message on every topic the plan reads, recorded at 1 s, except
// on topic, which gets m.
void WriteBag(const fs::path& file, const Plan& plan, const std::string& topic,
              const RawMessage& m) {
  const Session s = LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" /
                                "paper-fixed-camera");
  const cv::Mat grey(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat depth(4, 4, CV_16UC1, cv::Scalar(500));
  std::map<std::string, RawMessage> msgs;
  geometry_msgs::PoseStamped pose;
  pose.pose.orientation.w = 1;
  for (const auto& a : plan.arms) msgs[plan.topics.Arm(a.name)] = Raw(pose);
  msgs[plan.topics.touch_pedal] = Raw(rosmsg::JoyMsg(true));
  msgs[plan.topics.color] = Raw(rosmsg::ColorMsg(grey, "rgb8"));
  msgs[plan.topics.depth] = Raw(rosmsg::DepthMsg16(depth));
  msgs[plan.topics.camera_info] = Raw(rosmsg::CameraInfoMsg(s.camera->color));
  msgs[topic] = m;
  rosbag::Bag bag(file.string(), rosbag::bagmode::Write);
  for (const auto& [t, raw] : msgs) bag.write(t, ros::Time(1), raw);
  bag.close();
}

// 0 when reading the bag throws an InputError with every one of expect.
int Refused(const fs::path& bag, const Plan& plan,
            const std::vector<std::string>& expect) {
  return ThrowsWith<InputError>([&] { ReadBag(bag, plan); }, expect);
}

TEST(RosBagHardening, LengthFieldsAreCheckedBeforeAllocating) {
  TempDir dir;
  const Plan plan = TestPlan();
  const Session session = LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) /
                                      "datasets" / "paper-fixed-camera");
  struct Case {
    std::string topic;
    RawMessage m;
    std::string expect;
  };
  std::vector<Case> cases;
  // Header: seq 4, stamp 8, frame_id 4 + 0 bytes = 16 bytes.
  for (uint32_t n : {0x10000001u, 0x20000001u}) {
    // CameraInfo: height, width (8), distortion_model "plumb_bob" (13),
    // then D's count (5).
    RawMessage info = Raw(rosmsg::CameraInfoMsg(session.camera->color));
    Put32(&info.data, 16 + 8 + 13, 5, n);
    cases.push_back({plan.topics.camera_info, info,
                     "a sensor_msgs/CameraInfo message does not decode: D is "
                     "an array of " +
                         std::to_string(n) + " elements of 8 bytes"});
  }
  RawMessage axes = Raw(rosmsg::JoyMsg(true));
  Put32(&axes.data, 16, 0, 0x20000001u);
  cases.push_back({plan.topics.touch_pedal, axes,
                   "a sensor_msgs/Joy message does not decode: axes is an "
                   "array of 536870913 elements of 4 bytes"});
  RawMessage buttons = Raw(rosmsg::JoyMsg(true));
  Put32(&buttons.data, 20, 1, 0x40000001u);
  cases.push_back({plan.topics.touch_pedal, buttons,
                   "a sensor_msgs/Joy message does not decode: buttons is an "
                   "array of 1073741825 elements"});
  // Image: height, width (8), encoding "rgb8" (8), is_bigendian (1), step
  // (4), then data's count (4 x 4 x 3).
  RawMessage image =
      Raw(rosmsg::ColorMsg(cv::Mat(4, 4, CV_8UC3, cv::Scalar(0)), "rgb8"));
  Put32(&image.data, 16 + 8 + 8 + 1 + 4, 48, 0xFFFFFFF0u);
  cases.push_back({plan.topics.color, image,
                   "a sensor_msgs/Image message does not decode: data is an "
                   "array of 4294967280 elements of 1 bytes"});
  // A PoseStamped recorded as a Joy: axes' count is the low half of x.
  geometry_msgs::PoseStamped pose;
  pose.pose.position.x = 0.1;
  RawMessage as_joy = Raw(pose);
  const RawMessage joy = Raw(rosmsg::JoyMsg(true));
  as_joy.type = joy.type;
  as_joy.md5 = joy.md5;
  as_joy.definition = joy.definition;
  cases.push_back({plan.topics.touch_pedal, as_joy,
                   "a sensor_msgs/Joy message does not decode: axes is an "
                   "array of"});
  // A message with bytes left over after its last field.
  RawMessage longer = Raw(rosmsg::JoyMsg(true));
  longer.data.resize(longer.data.size() + 3);
  cases.push_back({plan.topics.touch_pedal, longer,
                   "its last field ends at byte 28 of 31"});
  int n = 0;
  for (const Case& c : cases) {
    const fs::path bag = dir.path() / ("bad" + std::to_string(n++) + ".bag");
    WriteBag(bag, plan, c.topic, c.m);
    const int code = RunBounded(
        [&] {
          return Refused(bag, plan,
                         {bag.string() + ": " + c.topic + ": ", c.expect});
        },
        256 * kMiB, 30);
    EXPECT_EQ(code, 0) << c.expect;
  }
}

TEST(RosBagHardening, StampsFarFromTheStartAreTimes) {
  // A press stamped 0xFFFFFFFF s, in a bag recorded at 1 s: 4294967294 s
  // after the start (past ros::Duration's 32-bit range).
  TempDir dir;
  const Plan plan = TestPlan();
  sensor_msgs::Joy press = rosmsg::JoyMsg(true);
  press.header.stamp = ros::Time(0xFFFFFFFFu, 0);
  const fs::path bag = dir.path() / "late.bag";
  WriteBag(bag, plan, plan.topics.touch_pedal, Raw(press));
  const RecordedStreams s = ReadBag(bag, plan);
  ASSERT_EQ(s.touch_pedal.size(), 1u);
  EXPECT_EQ(s.touch_pedal[0].t, 4294967294.0);
  EXPECT_TRUE(s.touch_pedal[0].pressed);
  // The import goes on to the plan's checks: a refusal naming the bag.
  try {
    ImportBag(bag, plan);
    ADD_FAILURE() << "imported";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), bag.string());
  }
}

}  // namespace
}  // namespace touchcal
