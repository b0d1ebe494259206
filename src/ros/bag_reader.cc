// A ROS 1 bag -> RecordedStreams (include/touchcal/ros_bag.h), through the
// rosbag library.
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>

#include <algorithm>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "src/ros/ros_messages.h"
#include "touchcal/errors.h"
#include "touchcal/ros_bag.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

struct TopicUse {
  std::string what;                // "PSM1 poses", "colour images", ...
  std::vector<std::string> types;  // accepted
};

std::string Join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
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
  RecordedStreams s;
  s.source = source;
  try {
    rosbag::Bag bag;
    bag.open(path.string(), rosbag::bagmode::Read);

    // What the plan needs from the bag.
    std::map<std::string, TopicUse> wanted;
    const PlanTopics& t = plan.topics;
    for (const auto& a : plan.arms)
      wanted[t.Arm(a.name)] = {
          a.name + " poses", {rosmsg::kPoseStamped, rosmsg::kTransformStamped}};
    wanted[t.touch_pedal] = {"the touch pedal", {rosmsg::kJoy}};
    wanted[t.view_pedal] = {"the view pedal", {rosmsg::kJoy}};
    wanted[t.color] = {"colour images", {rosmsg::kImage}};
    if (!t.depth.empty()) wanted[t.depth] = {"depth images", {rosmsg::kImage}};
    wanted[t.camera_info] = {"the colour camera_info", {rosmsg::kCameraInfo}};
    if (t.IsStereo()) {
      wanted[t.right] = {"the right eye's images", {rosmsg::kImage}};
      wanted[t.right_camera_info] = {"the right eye's camera_info",
                                     {rosmsg::kCameraInfo}};
    }

    rosbag::View all(bag);
    std::map<std::string, std::set<std::string>> in_bag;  // topic -> types
    for (const rosbag::ConnectionInfo* c : all.getConnections())
      in_bag[c->topic].insert(c->datatype);
    auto listing = [&] {
      std::ostringstream os;
      os << "the bag has " << in_bag.size() << " topics:";
      bool first = true;
      for (const auto& [topic, types] : in_bag)
        os << (std::exchange(first, false) ? " " : ", ") << topic << " ("
           << Join(std::vector<std::string>(types.begin(), types.end()), ", ")
           << ")";
      return os.str();
    };
    for (const auto& [topic, use] : wanted) {
      auto it = in_bag.find(topic);
      if (it == in_bag.end()) {
        // An arm that touches nothing and does not carry the camera may be
        // absent; the view pedal may be absent (fixed camera: --views).
        const PlanArm* arm = nullptr;
        for (const auto& a : plan.arms)
          if (t.Arm(a.name) == topic) arm = &a;
        if (topic == t.view_pedal) continue;
        if (arm && arm->dots.empty() && plan.camera.mount != arm->name)
          continue;
        throw InputError(source, topic,
                         "missing: the plan needs " + use.what + " (" +
                             Join(use.types, " or ") + ") on " + topic + "; " +
                             listing() +
                             ". Name the topic in the plan's topics block if "
                             "it was recorded under another name");
      }
      for (const auto& type : it->second)
        if (std::find(use.types.begin(), use.types.end(), type) ==
            use.types.end())
          throw InputError(source, topic,
                           "has messages of type " + type + "; " + use.what +
                               " must be " + Join(use.types, " or ") +
                               (type == "sensor_msgs/CompressedImage"
                                    ? " (record the raw image topic, not "
                                      "the compressed one)"
                                    : ""));
    }

    std::vector<std::string> topics;
    for (const auto& [topic, use] : wanted) topics.push_back(topic);
    rosbag::View view(bag, rosbag::TopicQuery(topics));
    const ros::Time begin = view.getBeginTime();
    s.start = 0;
    std::map<std::string, std::string> arm_of_topic;
    for (const auto& a : plan.arms) arm_of_topic[t.Arm(a.name)] = a.name;
    int invalid_depth = 0;
    bool depth_scale_set = false;
    std::optional<EyeRectification> left_eye, right_eye;
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      const std::string& type = m.getDataType();
      auto need = [&](const auto& msg) {
        if (!msg)
          throw InputError(
              source, topic,
              "a " + type +
                  " message does not decode as its "
                  "recorded type (a different message definition?)");
      };
      auto rel = [&](const ros::Time& stamp) {
        return (rosmsg::StampOr(stamp, m.getTime()) - begin).toSec();
      };
      auto arm = arm_of_topic.find(topic);
      if (arm != arm_of_topic.end()) {
        StampedPose p;
        if (type == rosmsg::kPoseStamped) {
          auto msg = m.instantiate<geometry_msgs::PoseStamped>();
          need(msg);
          p.t = rel(msg->header.stamp);
          p.T = rosmsg::PoseOf(msg->pose, source, topic);
        } else {
          auto msg = m.instantiate<geometry_msgs::TransformStamped>();
          need(msg);
          p.t = rel(msg->header.stamp);
          p.T = rosmsg::PoseOf(msg->transform, source, topic);
        }
        s.arm_poses[arm->second].push_back(p);
      }
      if (topic == t.touch_pedal || topic == t.view_pedal) {
        auto msg = m.instantiate<sensor_msgs::Joy>();
        need(msg);
        const auto state = rosmsg::PedalOf(*msg);
        if (state == rosmsg::PedalState::kOther) continue;
        PedalEvent e{rel(msg->header.stamp),
                     state == rosmsg::PedalState::kPressed};
        (topic == t.touch_pedal ? s.touch_pedal : s.view_pedal).push_back(e);
      }
      if (topic == t.color || (t.IsStereo() && topic == t.right)) {
        auto msg = m.instantiate<sensor_msgs::Image>();
        need(msg);
        (topic == t.color ? s.color : s.right)
            .push_back({rel(msg->header.stamp),
                        rosmsg::ColorImageOf(*msg, source, topic)});
      }
      if (!t.depth.empty() && topic == t.depth) {
        auto msg = m.instantiate<sensor_msgs::Image>();
        need(msg);
        double scale = 0;
        int invalid = 0;
        cv::Mat d = rosmsg::DepthImageOf(*msg, source, topic, &scale, &invalid);
        if (depth_scale_set && scale != s.depth_scale)
          throw InputError(source, topic,
                           "the depth encoding changes within the bag (" +
                               msg->encoding + " after another)");
        s.depth_scale = scale;
        depth_scale_set = true;
        invalid_depth += invalid;
        s.depth.push_back({rel(msg->header.stamp), d});
      }
      const bool right_info = t.IsStereo() && topic == t.right_camera_info;
      if (topic == t.camera_info || right_info) {
        auto msg = m.instantiate<sensor_msgs::CameraInfo>();
        need(msg);
        const ColorIntrinsics c = rosmsg::IntrinsicsOf(*msg, source, topic);
        std::optional<ColorIntrinsics>& slot =
            right_info ? s.right_intrinsics : s.intrinsics;
        if (slot && (slot->width != c.width || slot->height != c.height ||
                     slot->fx != c.fx || slot->fy != c.fy || slot->cx != c.cx ||
                     slot->cy != c.cy || slot->distortion != c.distortion))
          throw InputError(source, topic,
                           "the intrinsics change within the bag; record one "
                           "camera setting per session");
        slot = c;
        if (t.IsStereo())
          (right_info ? right_eye : left_eye) = rosmsg::RectificationOf(*msg);
      }
    }
    // The stereo extrinsics from the last camera_info of each eye (checked
    // constant above through K and D; R and P come with them).
    if (left_eye && right_eye)
      s.T_left_right = StereoFromProjection(*left_eye, *right_eye, source,
                                            t.camera_info, t.right_camera_info);
    if (invalid_depth > 0)
      s.notes.push_back(std::to_string(invalid_depth) +
                        " 32FC1 depth readings beyond 6.55 m stored as 0 (no "
                        "reading)");
    bag.close();
  } catch (const rosbag::BagUnindexedException&) {
    throw InputError(source, "",
                     "the bag is unindexed (a recording that did not close, "
                     "e.g. FILE.bag.active); run `rosbag reindex` on it and "
                     "import the result");
  } catch (const rosbag::BagException& e) {
    throw InputError(source, "",
                     std::string("cannot read the bag (truncated or not a ROS "
                                 "1 bag?): ") +
                         e.what());
  } catch (const ros::Exception& e) {
    throw InputError(
        source, "",
        std::string("cannot decode a message (truncated bag?): ") + e.what());
  }
  auto by_time = [](const auto& a, const auto& b) { return a.t < b.t; };
  for (auto& [arm, poses] : s.arm_poses)
    std::stable_sort(poses.begin(), poses.end(), by_time);
  std::stable_sort(s.touch_pedal.begin(), s.touch_pedal.end(), by_time);
  std::stable_sort(s.view_pedal.begin(), s.view_pedal.end(), by_time);
  std::stable_sort(s.color.begin(), s.color.end(), by_time);
  std::stable_sort(s.depth.begin(), s.depth.end(), by_time);
  std::stable_sort(s.right.begin(), s.right.end(), by_time);
  return s;
}

AcquiredSession ImportBag(const fs::path& bag, const Plan& plan,
                          const AcquireOptions& options) {
  Plan p = plan;
  if (p.name.empty()) p.name = bag.stem().string();
  return AssembleSession(p, ReadBag(bag, p), options);
}

}  // namespace touchcal
