// ROS 1 bags (docs/recording.md): reading a recording into streams, and
// writing a simulated session as a bag with its plan. Built only when ROS 1
// is found (the touchcal_ros library); the core library does not link ROS.
// No ROS header here.
#pragma once

#include <filesystem>
#include <string>

#include "touchcal/acquisition.h"
#include "touchcal/plan.h"
#include "touchcal/simulator.h"

namespace touchcal {

// Reads the plan's topics from a bag. Arm poses dispatch on the type
// recorded in the bag (PoseStamped or TransformStamped). Times are relative
// to the bag's start (streams.start = 0). Throws InputError naming the bag:
// a missing topic (listing the bag's topics and types), a wrong message
// type, an unsupported encoding, a truncated or unindexed bag.
RecordedStreams ReadBag(const std::filesystem::path& bag, const Plan& plan);

// ReadBag + AssembleSession; the session is named after the plan, or the
// bag's file stem when the plan has no name.
AcquiredSession ImportBag(const std::filesystem::path& bag, const Plan& plan,
                          const AcquireOptions& options = {});

struct BagWriteOptions {
  // Arm message types: "pose" (PoseStamped), "transform"
  // (TransformStamped) or "mixed" (arm i: PoseStamped when i is even).
  std::string pose_type = "mixed";
  std::string color_encoding = "rgb8";  // or bgr8
};

// Writes a simulated session as a ROS 1 bag in the documented topics (one
// touch-pedal press per touch with one pose message per reading, a
// view-pedal press per view, the carrier's pose at each colour stamp), and
// its plan beside it (plan_file). Atomic: both files appear at the end.
void WriteSessionBag(const Session& session, const std::vector<cv::Mat>& color,
                     const std::vector<cv::Mat>& depth,
                     const std::filesystem::path& bag,
                     const std::filesystem::path& plan_file,
                     const BagWriteOptions& options = {});

// The same for a session whose camera is a stereo pair (Camera::right, no
// depth): right holds each view's right-eye image, written on the plan's
// right topic at the left frame's stamp + right_dt, with a camera_info per
// eye (the ROS stereo convention: R of each eye and P_right[0][3] = -fx' B,
// StereoEyesOf in src/io/bag_streams.h; R = I for a rectified pair); the
// plan gets the dVRK video pipeline's topics (PlanTopics::UseDvrkStereo).
void WriteStereoSessionBag(const Session& session,
                           const std::vector<cv::Mat>& color,
                           const std::vector<cv::Mat>& right,
                           const std::filesystem::path& bag,
                           const std::filesystem::path& plan_file,
                           const BagWriteOptions& options = {},
                           double right_dt = 0.002);

}  // namespace touchcal
