// What the ROS 1 and the ROS 2 bag readers and writers share
// (src/ros/bag_reader.cc, bag_writer.cc, src/ros2/rosbag2_reader.cc,
// rosbag2_writer.cc): the topics a plan needs and the checks of a bag's
// topics against them, the camera_info handling of one camera or a stereo
// pair, the end of reading (stereo extrinsics, time order), and the checks
// of a session before it is written as a bag. No ROS here: the message type
// names come from the caller. Private to the touchcal libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "touchcal/acquisition.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

// The message type names of one ROS version.
struct BagMessageTypes {
  std::string pose_stamped, transform_stamped, joy, image, camera_info;
  std::string compressed_image;  // refused with a hint
};

struct TopicUse {
  std::string what;                // "PSM1 poses", "colour images", ...
  std::vector<std::string> types;  // accepted
};

// The topics the plan reads (depth only when the plan names one, the right
// eye's image and camera_info for a stereo plan).
std::map<std::string, TopicUse> PlanTopicUses(const Plan& plan,
                                              const BagMessageTypes& types);

// Checks the bag's topics (topic -> the types recorded on it) against
// wanted: InputError naming source and the topic for a missing one (listing
// the bag's topics; an arm that touches nothing and does not carry the
// camera, and the view pedal, may be absent) or a wrong type.
void CheckBagTopics(const Plan& plan,
                    const std::map<std::string, TopicUse>& wanted,
                    const std::map<std::string, std::set<std::string>>& in_bag,
                    const std::string& source, const BagMessageTypes& types);

// Seconds from begin to t (both ns), as ros::Duration::toSec of their
// difference would be, for any two values (no overflow, no 32-bit range:
// a stamp far from the bag's start is a time like any other).
double SecondsBetween(int64_t t, int64_t begin);

// Each eye's rectification (R, P) from its camera_info, for a stereo pair.
struct StereoEyes {
  std::optional<EyeRectification> left, right;
};

// One camera_info message of topic (the plan's camera_info or, for a stereo
// plan, right_camera_info): its intrinsics into streams (the left or right
// slot; InputError naming source and topic when they change within the
// bag) and, for a stereo plan, its R and P into eyes (InputError naming
// source and topic when they change: the extrinsics would change).
void AddCameraInfo(const Plan& plan, const std::string& source,
                   const std::string& topic, const ColorIntrinsics& c,
                   const EyeRectification& eye, RecordedStreams* streams,
                   StereoEyes* eyes);

// The end of reading: T_left_right of a stereo pair from the camera_info
// of each eye (StereoFromProjection, errors naming
// streams->source and the camera_info topics), the note on 32FC1 depth
// readings stored as no reading, every stream in time order.
void FinishBagStreams(const Plan& plan, const StereoEyes& eyes,
                      int invalid_depth, RecordedStreams* streams);

// The checks of both bag writers before anything is written:
// std::invalid_argument for a pose type other than pose, transform or mixed
// and for a wrong number of images (writer names the function);
// InputError naming the session for no camera, a depth scale other than
// 0.001 (16UC1 in mm), a stereo camera written as a single one or the
// other way round (naming other_writer, the function to use). frames is
// the depth images of a single camera or the right images of a stereo pair.
void CheckBagSession(const Session& session, bool stereo,
                     const std::string& pose_type, size_t colors, size_t frames,
                     const std::string& writer,
                     const std::string& other_writer);

// The camera_infos' R and P of a stereo pair (the inverse of
// StereoFromProjection): R_left the smallest rotation that takes the
// baseline t of T_left_right into the rectified x-y plane ([B, By, 0] =
// R_left t; R_left = I when t_z = 0), R_right = R_left R_left_right, and
// P = [K | p3] with each eye's K and p3 = (-fx B, -fy By, 0) for the right
// eye, 0 for the left.
StereoEyes StereoEyesOf(const Camera& camera);

// One touch of the bag writers' timeline (docs/recording.md, section 4:
// hold COAG about 1 s): the press, the release kTouchPressSeconds later (or
// later, for so many readings that 10 ms steps do not fit), and the stamps
// of the touch's readings, evenly spread between them.
constexpr double kTouchPressSeconds = 1.0;
struct TouchPressTimes {
  double press = 0, release = 0;
  std::vector<double> readings;
};
TouchPressTimes TouchPressAt(double press, size_t readings);

// The touches of both writers' timelines, from t = 0.5 s: each touch a
// touch-pedal press (TouchPressAt) with its readings' poses, then 0.5 s
// of every arm's hover pose (its first touch, 2 cm up) at 50 Hz, outside
// every press. W has Pose(arm_index, t, T) and Pedal(topic, t, pressed).
// Returns the time after the last touch.
template <typename W>
double WriteTouchTimeline(W& w, const Session& session, const Plan& plan) {
  std::vector<Rigid3> hover(plan.arms.size());
  for (size_t a = 0; a < session.arms.size(); ++a)
    if (!session.arms[a].touches.empty())
      hover[a].t =
          session.arms[a].touches[0].Mean() + Eigen::Vector3d(0, 0, 0.02);
  auto hover_until = [&](double from, double to) {
    for (double h = std::ceil(from / 0.02) * 0.02; h < to; h += 0.02)
      for (size_t a = 0; a < plan.arms.size(); ++a) w.Pose(a, h, hover[a]);
  };
  double t = 0.5;
  for (size_t a = 0; a < session.arms.size(); ++a) {
    for (const Touch& touch : session.arms[a].touches) {
      const TouchPressTimes p = TouchPressAt(t, touch.samples.size());
      w.Pedal(plan.topics.touch_pedal, p.press, true);
      for (size_t k = 0; k < touch.samples.size(); ++k)
        w.Pose(a, p.readings[k],
               Rigid3(Eigen::Quaterniond::Identity(), touch.samples[k]));
      w.Pedal(plan.topics.touch_pedal, p.release, false);
      t = p.release + 0.5;
      hover_until(p.release + 0.001, t - 0.001);
    }
  }
  return t;
}

}  // namespace touchcal
