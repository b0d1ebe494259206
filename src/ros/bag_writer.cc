// A session -> a ROS 1 bag and its plan (include/touchcal/ros_bag.h), in
// the topics and conventions of docs/recording.md.
//
// Timeline (header stamps = record times, from 1700000000 s): camera_info
// first; then each touch in plan order: a touch-pedal press held 1 s (as
// docs/recording.md asks of an operator; TouchPressAt), one pose message
// per reading evenly spread inside it; between touches every arm publishes its
// hover pose (its first touch, 2 cm up its z) at 50 Hz, which lies outside
// every press. Then each view: a view-pedal press, the colour frame 33 ms later
// with its depth 4 ms after it, and an arm-carried camera's pose at the colour
// stamp exactly (and 10 ms either side), so that the importer's interpolation
// gives the recorded pose.
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "src/io/bag_streams.h"
#include "src/ros/ros_messages.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/ros_bag.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

class Writer {
 public:
  Writer(rosbag::Bag* bag, const Plan& plan, const BagWriteOptions& options)
      : bag_(bag), plan_(plan), options_(options) {}

  void Pose(size_t arm_index, double t, const Rigid3& T) {
    const std::string& name = plan_.arms[arm_index].name;
    const std::string topic = plan_.topics.Arm(name);
    const ros::Time stamp = Stamp(t);
    const bool transform =
        options_.pose_type == "transform" ||
        (options_.pose_type == "mixed" && arm_index % 2 == 1);
    if (transform) {
      geometry_msgs::TransformStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = name + "_base";
      m.child_frame_id = name;
      m.transform = rosmsg::TransformMsg(T);
      bag_->write(topic, stamp, m);
    } else {
      geometry_msgs::PoseStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = name + "_base";
      m.pose = rosmsg::PoseMsg(T);
      bag_->write(topic, stamp, m);
    }
  }

  void Pedal(const std::string& topic, double t, bool pressed) {
    sensor_msgs::Joy m = rosmsg::JoyMsg(pressed);
    m.header.stamp = Stamp(t);
    bag_->write(topic, m.header.stamp, m);
  }

  void Image(const std::string& topic, double t, sensor_msgs::Image m) {
    m.header.stamp = Stamp(t);
    m.header.frame_id = "camera_color_optical_frame";
    bag_->write(topic, m.header.stamp, m);
  }

  void Info(double t, const ColorIntrinsics& c) {
    Info(plan_.topics.camera_info, t, rosmsg::CameraInfoMsg(c));
  }
  void Info(const std::string& topic, double t, sensor_msgs::CameraInfo m) {
    m.header.stamp = Stamp(t);
    m.header.frame_id = "camera_color_optical_frame";
    bag_->write(topic, m.header.stamp, m);
  }

 private:
  static ros::Time Stamp(double t) {
    // Whole nanoseconds from an integer base: exact and monotonic.
    const int64_t ns = static_cast<int64_t>(std::llround(t * 1e9));
    ros::Time base(1700000000, 0);
    return base + ros::Duration(static_cast<int32_t>(ns / 1000000000),
                                static_cast<int32_t>(ns % 1000000000));
  }

  rosbag::Bag* bag_;
  const Plan& plan_;
  const BagWriteOptions& options_;
};

}  // namespace

namespace {

// Both writers: depth for a measured-depth camera, right for a stereo pair.
void WriteBag(const Session& session, const std::vector<cv::Mat>& color,
              const std::vector<cv::Mat>& depth,
              const std::vector<cv::Mat>& right, double right_dt,
              const fs::path& bag_path, const fs::path& plan_file,
              const BagWriteOptions& options) {
  // Checked by the callers (CheckBagSession).
  const bool stereo = session.camera->IsStereo();
  const Plan plan = PlanForSession(session);
  const std::string carrier =
      session.camera->IsFixed() ? std::string() : session.camera->mount;

  const fs::path tmp_bag =
      bag_path.parent_path() / ("." + bag_path.filename().string() + ".tmp");
  std::error_code ec;
  try {
    rosbag::Bag bag;
    bag.open(tmp_bag.string(), rosbag::bagmode::Write);
    Writer w(&bag, plan, options);
    double t = 0;
    auto infos = [&](double at) {
      if (!stereo) return w.Info(at, session.camera->color);
      const StereoEyes eyes = StereoEyesOf(*session.camera);
      w.Info(plan.topics.camera_info, at,
             rosmsg::StereoCameraInfoMsg(session.camera->color, *eyes.left));
      w.Info(plan.topics.right_camera_info, at + right_dt,
             rosmsg::StereoCameraInfoMsg(session.camera->right->color,
                                         *eyes.right));
    };
    infos(t);
    t = WriteTouchTimeline(w, session, plan);
    for (size_t v = 0; v < session.views.size(); ++v) {
      const double press = t;
      w.Pedal(plan.topics.view_pedal, press, true);
      w.Pedal(plan.topics.view_pedal, press + 0.1, false);
      const double tc = press + 0.033;
      if (!carrier.empty()) {
        size_t a = 0;
        while (a < plan.arms.size() && plan.arms[a].name != carrier) ++a;
        const Rigid3& T = *session.views[v].arm_pose;
        w.Pose(a, tc - 0.010, T);
        w.Pose(a, tc, T);
        w.Pose(a, tc + 0.010, T);
      }
      w.Image(plan.topics.color, tc,
              rosmsg::ColorMsg(color[v], options.color_encoding));
      if (stereo)
        w.Image(plan.topics.right, tc + right_dt,
                rosmsg::ColorMsg(right[v], options.color_encoding));
      else
        w.Image(plan.topics.depth, tc + 0.004, rosmsg::DepthMsg16(depth[v]));
      infos(tc);
      t = press + 0.5;
    }
    bag.close();
    WriteFileAtomic(plan_file, PlanToYaml(plan), true);
    fs::rename(tmp_bag, bag_path, ec);
    if (ec)
      throw OutputError("cannot rename " + tmp_bag.string() + " to " +
                        bag_path.string() + ": " + ec.message());
  } catch (const rosbag::BagException& e) {
    fs::remove(tmp_bag, ec);
    throw OutputError("cannot write " + bag_path.string() + ": " + e.what());
  } catch (...) {
    fs::remove(tmp_bag, ec);
    throw;
  }
}

}  // namespace

void WriteSessionBag(const Session& session, const std::vector<cv::Mat>& color,
                     const std::vector<cv::Mat>& depth,
                     const fs::path& bag_path, const fs::path& plan_file,
                     const BagWriteOptions& options) {
  CheckBagSession(session, false, options.pose_type, color.size(), depth.size(),
                  "WriteSessionBag", "WriteStereoSessionBag");
  WriteBag(session, color, depth, {}, 0, bag_path, plan_file, options);
}

void WriteStereoSessionBag(const Session& session,
                           const std::vector<cv::Mat>& color,
                           const std::vector<cv::Mat>& right,
                           const fs::path& bag_path, const fs::path& plan_file,
                           const BagWriteOptions& options, double right_dt) {
  CheckBagSession(session, true, options.pose_type, color.size(), right.size(),
                  "WriteStereoSessionBag", "WriteSessionBag");
  WriteBag(session, color, {}, right, right_dt, bag_path, plan_file, options);
}

}  // namespace touchcal
