// A ROS 1 bag -> RecordedStreams (include/touchcal/ros_bag.h), through the
// rosbag library.
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>

#include <boost/make_shared.hpp>
#include <map>
#include <set>

#include "src/io/bag_streams.h"
#include "src/ros/ros_messages.h"
#include "touchcal/errors.h"
#include "touchcal/ros_bag.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

const BagMessageTypes& Ros1Types() {
  static const BagMessageTypes types{
      rosmsg::kPoseStamped, rosmsg::kTransformStamped,
      rosmsg::kJoy,         rosmsg::kImage,
      rosmsg::kCameraInfo,  "sensor_msgs/CompressedImage"};
  return types;
}

// m as a T: null when it was recorded as another type (another MD5 sum);
// its bytes checked (rosmsg::CheckSerialized) before they are deserialized,
// so that no length field is trusted.
template <typename T>
boost::shared_ptr<T> Decode(const rosbag::MessageInstance& m,
                            const std::string& source) {
  if (!m.isType<T>()) return nullptr;
  std::vector<uint8_t> bytes(m.size());
  ros::serialization::OStream out(bytes.data(),
                                  static_cast<uint32_t>(bytes.size()));
  m.write(out);
  rosmsg::CheckSerialized(ros::message_traits::datatype<T>(), bytes.data(),
                          bytes.size(), source, m.getTopic());
  auto msg = boost::make_shared<T>();
  ros::serialization::IStream in(bytes.data(),
                                 static_cast<uint32_t>(bytes.size()));
  ros::serialization::deserialize(in, *msg);
  return msg;
}

// The message of a rosbag library exception: a chunk that does not
// decompress (the lz4 and bz2 streams' errors: ROSLZ4_DATA_ERROR,
// ROSLZ4_MEMORY_ERROR, BZ_DATA_ERROR, ...) says so, anything else is
// otherwise.
std::string BagError(const std::string& what, const std::string& otherwise) {
  for (const char* codec : {"ROSLZ4_", "BZ_"})
    if (what.rfind(codec, 0) == 0)
      return std::string("a chunk of the bag cannot be decompressed (") +
             (codec[0] == 'R' ? "lz4" : "bz2") + " error " + what +
             "): the bag is damaged or was cut short while it was written, "
             "or the machine ran out of memory";
  return otherwise + what;
}

// f() with the rosbag library's exceptions as InputErrors naming source.
template <typename F>
auto Translated(const std::string& source, F f) -> decltype(f()) {
  try {
    return f();
  } catch (const rosbag::BagUnindexedException&) {
    throw InputError(source, "",
                     "the bag is unindexed (a recording that did not close, "
                     "e.g. FILE.bag.active); run `rosbag reindex` on it and "
                     "import the result");
  } catch (const rosbag::BagException& e) {
    throw InputError(source, "",
                     BagError(e.what(),
                              "cannot read the bag (truncated or not a ROS 1 "
                              "bag?): "));
  } catch (const ros::Exception& e) {
    throw InputError(
        source, "",
        BagError(e.what(), "cannot decode a message (truncated bag?): "));
  }
}

// An image message's frame: its stamp, and its pixels decoded from the bag
// only when the frame becomes a view (the message re-read through m, which
// is an index entry; bag keeps the file open).
StampedImage LazyFrame(double t, const std::shared_ptr<rosbag::Bag>& bag,
                       const rosbag::MessageInstance& m,
                       const std::string& source, bool depth) {
  StampedImage f;
  f.t = t;
  f.load = [bag, m, source, depth] {
    return Translated(source, [&] {
      auto msg = Decode<sensor_msgs::Image>(m, source);
      if (!depth) return rosmsg::ColorImageOf(*msg, source, m.getTopic());
      double scale = 0;
      int invalid = 0;
      return rosmsg::DepthImageOf(*msg, source, m.getTopic(), &scale, &invalid);
    });
  };
  return f;
}

// ReadBag, its exceptions not translated.
RecordedStreams ReadOpenBag(const fs::path& path, const Plan& plan) {
  const std::string source = path.string();
  RecordedStreams s;
  s.source = source;
  auto bag_ptr = std::make_shared<rosbag::Bag>();
  rosbag::Bag& bag = *bag_ptr;
  bag.open(path.string(), rosbag::bagmode::Read);

  // What the plan needs from the bag.
  const PlanTopics& t = plan.topics;
  const std::map<std::string, TopicUse> wanted =
      PlanTopicUses(plan, Ros1Types());

  rosbag::View all(bag);
  std::map<std::string, std::set<std::string>> in_bag;  // topic -> types
  for (const rosbag::ConnectionInfo* c : all.getConnections())
    in_bag[c->topic].insert(c->datatype);
  CheckBagTopics(plan, wanted, in_bag, source, Ros1Types());

  std::vector<std::string> topics;
  for (const auto& [topic, use] : wanted) topics.push_back(topic);
  rosbag::View view(bag, rosbag::TopicQuery(topics));
  const ros::Time begin = view.getBeginTime();
  s.start = 0;
  std::map<std::string, std::string> arm_of_topic;
  for (const auto& a : plan.arms) arm_of_topic[t.Arm(a.name)] = a.name;
  int invalid_depth = 0;
  bool depth_scale_set = false;
  StereoEyes eyes;
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    const std::string& type = m.getDataType();
    auto need = [&](const auto& msg) {
      if (!msg)
        throw InputError(source, topic,
                         "a " + type +
                             " message does not decode as its "
                             "recorded type (a different message definition?)");
    };
    auto rel = [&](const ros::Time& stamp) {
      return SecondsBetween(
          static_cast<int64_t>(rosmsg::StampOr(stamp, m.getTime()).toNSec()),
          static_cast<int64_t>(begin.toNSec()));
    };
    auto arm = arm_of_topic.find(topic);
    if (arm != arm_of_topic.end()) {
      StampedPose p;
      if (type == rosmsg::kPoseStamped) {
        auto msg = Decode<geometry_msgs::PoseStamped>(m, source);
        need(msg);
        p.t = rel(msg->header.stamp);
        p.T = rosmsg::PoseOf(msg->pose, source, topic);
      } else {
        auto msg = Decode<geometry_msgs::TransformStamped>(m, source);
        need(msg);
        p.t = rel(msg->header.stamp);
        p.T = rosmsg::PoseOf(msg->transform, source, topic);
      }
      s.arm_poses[arm->second].push_back(p);
    }
    if (topic == t.touch_pedal || topic == t.view_pedal) {
      auto msg = Decode<sensor_msgs::Joy>(m, source);
      need(msg);
      const auto state = rosmsg::PedalOf(*msg);
      if (state == rosmsg::PedalState::kOther) continue;
      PedalEvent e{rel(msg->header.stamp),
                   state == rosmsg::PedalState::kPressed};
      (topic == t.touch_pedal ? s.touch_pedal : s.view_pedal).push_back(e);
    }
    if (topic == t.color || (t.IsStereo() && topic == t.right)) {
      auto msg = Decode<sensor_msgs::Image>(m, source);
      need(msg);
      rosmsg::CheckColorImage(*msg, source, topic);
      (topic == t.color ? s.color : s.right)
          .push_back(
              LazyFrame(rel(msg->header.stamp), bag_ptr, m, source, false));
    }
    if (!t.depth.empty() && topic == t.depth) {
      auto msg = Decode<sensor_msgs::Image>(m, source);
      need(msg);
      double scale = 0;
      int invalid = 0;
      rosmsg::CheckDepthImage(*msg, source, topic, &scale, &invalid);
      if (depth_scale_set && scale != s.depth_scale)
        throw InputError(source, topic,
                         "the depth encoding changes within the bag (" +
                             msg->encoding + " after another)");
      s.depth_scale = scale;
      depth_scale_set = true;
      invalid_depth += invalid;
      s.depth.push_back(
          LazyFrame(rel(msg->header.stamp), bag_ptr, m, source, true));
    }
    const bool right_info = t.IsStereo() && topic == t.right_camera_info;
    if (topic == t.camera_info || right_info) {
      auto msg = Decode<sensor_msgs::CameraInfo>(m, source);
      need(msg);
      AddCameraInfo(plan, source, topic,
                    rosmsg::IntrinsicsOf(*msg, source, topic),
                    rosmsg::RectificationOf(*msg), &s, &eyes);
    }
  }
  FinishBagStreams(plan, eyes, invalid_depth, &s);
  return s;
}

}  // namespace

RecordedStreams ReadBag(const fs::path& path, const Plan& plan) {
  const std::string source = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError(
        source, "",
        fs::exists(path, ec) ? "is not a regular file" : "does not exist");
  return Translated(source, [&] { return ReadOpenBag(path, plan); });
}

AcquiredSession ImportBag(const fs::path& bag, const Plan& plan,
                          const AcquireOptions& options) {
  Plan p = plan;
  if (p.name.empty()) p.name = bag.stem().string();
  return AssembleSession(p, ReadBag(bag, p), options);
}

}  // namespace touchcal
