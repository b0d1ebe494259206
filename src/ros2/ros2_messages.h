// The decoded ROS 2 messages (src/ros2/cdr.h) <-> touchcal's types: poses,
// pedal states, colour and depth images, intrinsics. The same rules as the
// ROS 1 conversions (src/ros/ros_messages.h), on plain decoded fields so
// that they need no ROS headers. Private to touchcal_rosbag2.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "src/ros2/cdr.h"
#include "touchcal/acquisition.h"
#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {
namespace ros2 {

// 32FC1 depth (metres) is stored at this many metres per unit.
constexpr double kFloatDepthScale = 1e-4;

// Throw InputError(source, field=topic, ...) for a malformed message.
Rigid3 PoseOf(const PoseStamped& m, const std::string& source,
              const std::string& topic);
Rigid3 PoseOf(const TransformStamped& m, const std::string& source,
              const std::string& topic);
// rgb8 / bgr8 -> CV_8UC3 BGR, mono8 -> CV_8UC1.
cv::Mat ColorImageOf(const Image& m, const std::string& source,
                     const std::string& topic);
// 16UC1 (mm, *scale = 0.001) or 32FC1 (m, to kFloatDepthScale units; NaN,
// inf, <= 0 and too far become 0, the too far counted in *invalid).
cv::Mat DepthImageOf(const Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid);
// The checks of ColorImageOf and DepthImageOf (and the latter's *scale and
// *invalid) without the pixels, for a frame that may not become a view.
void CheckColorImage(const Image& m, const std::string& source,
                     const std::string& topic);
void CheckDepthImage(const Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid);
// k, d (plumb_bob 5 or rational_polynomial 8 with k4..k6 = 0), size.
ColorIntrinsics IntrinsicsOf(const CameraInfo& m, const std::string& source,
                             const std::string& topic);
// r and p of a camera_info (for a stereo pair's extrinsics).
EyeRectification RectificationOf(const CameraInfo& m);
// buttons[0]: 1 pressed, 0 released, anything else no change.
enum class PedalState { kPressed, kReleased, kOther };
PedalState PedalOf(const Joy& m);

// The writer's side.
PoseStamped PoseMsg(const Rigid3& T);
TransformStamped TransformMsg(const Rigid3& T);
// CV_8UC3 BGR -> rgb8 (or bgr8), CV_8UC1 -> mono8.
Image ColorMsg(const cv::Mat& image, const std::string& encoding);
Image DepthMsg16(const cv::Mat& depth_mm);
CameraInfo CameraInfoMsg(const ColorIntrinsics& c);
// A stereo eye's camera_info: k and d of c, r and p of e (StereoEyesOf,
// src/io/bag_streams.h).
CameraInfo StereoCameraInfoMsg(const ColorIntrinsics& c,
                               const EyeRectification& e);
Joy JoyMsg(bool pressed);

}  // namespace ros2
}  // namespace touchcal
