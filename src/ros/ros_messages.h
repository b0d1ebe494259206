// Conversions between the ROS 1 messages of a recording and touchcal's
// types (docs/recording.md): one place for the bag reader, the bag writer
// and the live recorder. Private to the ROS library (touchcal_ros).
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Joy.h>

#include <opencv2/core.hpp>
#include <string>

#include "touchcal/acquisition.h"
#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {
namespace rosmsg {

constexpr const char* kPoseStamped = "geometry_msgs/PoseStamped";
constexpr const char* kTransformStamped = "geometry_msgs/TransformStamped";
constexpr const char* kImage = "sensor_msgs/Image";
constexpr const char* kCameraInfo = "sensor_msgs/CameraInfo";
constexpr const char* kJoy = "sensor_msgs/Joy";

// 32FC1 depth (metres) is stored at this many metres per unit.
constexpr double kFloatDepthScale = 1e-4;

// The message's stamp, or fallback (the bag's record time) when it is zero.
ros::Time StampOr(const ros::Time& stamp, const ros::Time& fallback);

// Checks the serialized bytes of a message of type (one of the five types
// above) before it is deserialized: every length field (strings, D, axes,
// buttons, image data) against the bytes left, and that the message ends
// where its last field does. InputError(source, field=topic) naming the
// type and the field, so that a hostile length is refused before anything
// is allocated for it.
void CheckSerialized(const std::string& type, const uint8_t* data, size_t size,
                     const std::string& source, const std::string& topic);

// Throws InputError(source, field=topic, ...) for a malformed message.
Rigid3 PoseOf(const geometry_msgs::Pose& p, const std::string& source,
              const std::string& topic);
Rigid3 PoseOf(const geometry_msgs::Transform& p, const std::string& source,
              const std::string& topic);

// rgb8 / bgr8 -> CV_8UC3 BGR, mono8 -> CV_8UC1; anything else is an
// InputError naming the encoding and the accepted ones.
cv::Mat ColorImageOf(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic);
// 16UC1 (mm, *scale = 0.001) or 32FC1 (m, converted to kFloatDepthScale
// units; NaN, inf, <= 0 and too far become 0 and are counted in *invalid).
cv::Mat DepthImageOf(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid);
// The checks of ColorImageOf and DepthImageOf (and the latter's *scale and
// *invalid) without the pixels, for a frame that may not become a view.
void CheckColorImage(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic);
void CheckDepthImage(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid);
// K, D (plumb_bob 5 or rational_polynomial 8 with k4..k6 = 0), size.
ColorIntrinsics IntrinsicsOf(const sensor_msgs::CameraInfo& m,
                             const std::string& source,
                             const std::string& topic);
// R and P of a camera_info (for a stereo pair's extrinsics).
EyeRectification RectificationOf(const sensor_msgs::CameraInfo& m);
// buttons[0]: 1 pressed, 0 released; other values (-1 none, 2 the dVRK's
// quick tap) are not a change of state.
enum class PedalState { kPressed, kReleased, kOther };
PedalState PedalOf(const sensor_msgs::Joy& m);

// The writer's side.
geometry_msgs::Pose PoseMsg(const Rigid3& T);
geometry_msgs::Transform TransformMsg(const Rigid3& T);
// CV_8UC3 BGR -> rgb8 (or bgr8), CV_8UC1 -> mono8.
sensor_msgs::Image ColorMsg(const cv::Mat& image, const std::string& encoding);
sensor_msgs::Image DepthMsg16(const cv::Mat& depth_mm);
sensor_msgs::CameraInfo CameraInfoMsg(const ColorIntrinsics& c);
// A stereo eye's camera_info: K and D of c, R and P of e
// (StereoEyesOf, src/io/bag_streams.h).
sensor_msgs::CameraInfo StereoCameraInfoMsg(const ColorIntrinsics& c,
                                            const EyeRectification& e);
sensor_msgs::Joy JoyMsg(bool pressed);

}  // namespace rosmsg
}  // namespace touchcal
