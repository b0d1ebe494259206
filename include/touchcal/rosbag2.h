// ROS 2 bags (rosbag2, docs/recording.md): dVRK 2.4 on ROS 2. Debian 12 has
// no ROS 2 libraries, so the files are read directly: the SQLite 3 storage
// (.db3) through libsqlite3, MCAP (.mcap) through libzstd / liblz4, and the
// messages through a small CDR decoder (src/ros2/). Built into
// touchcal_rosbag2 when those libraries are found. No ROS, SQLite or zstd
// header here.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "touchcal/acquisition.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

// Reads the plan's topics from a rosbag2 bag: the bag folder (its
// metadata.yaml names the storage files; without one, the folder's single
// .db3 or .mcap file) or a .db3 / .mcap file. The same rules as ReadBag
// (include/touchcal/ros_bag.h) with the ROS 2 type names
// (geometry_msgs/msg/PoseStamped or TransformStamped, sensor_msgs/msg/Joy,
// Image, CameraInfo; a stereo plan's right eye and its camera_info as
// ReadBag reads them, src/io/bag_streams.h): arm poses dispatch on the
// recorded type; times are
// the header stamps (the bag's receive time when a stamp is zero) relative
// to the bag's first message (streams.start = 0). Throws InputError naming
// the file: a missing topic (listing the bag's topics and types), a wrong
// message type, a message that does not decode (naming the topic and the
// field), an unsupported encoding, a truncated file, an unknown chunk
// compression.
RecordedStreams ReadRosbag2(const std::filesystem::path& bag, const Plan& plan);

// ReadRosbag2 + AssembleSession; the session is named after the plan, or
// the bag's name when the plan has none.
AcquiredSession ImportRosbag2(const std::filesystem::path& bag,
                              const Plan& plan,
                              const AcquireOptions& options = {});

struct Rosbag2WriteOptions {
  std::string storage = "sqlite3";  // or "mcap"
  std::string compression;          // mcap chunks: "", "zstd" or "lz4"
  // Arm message types: "pose", "transform" or "mixed" (arm i PoseStamped
  // when i is even), as BagWriteOptions.
  std::string pose_type = "mixed";
  std::string color_encoding = "rgb8";  // or bgr8
};

// Writes a session as a rosbag2 bag, in the topics and on the timeline of
// WriteSessionBag (src/ros/bag_writer.cc), with its plan (plan_file). bag
// is FILE.db3 or FILE.mcap (a single storage file, options.storage from the
// extension) or a folder (metadata.yaml and <name>_0.db3 / .mcap). Atomic:
// the bag and the plan appear at the end.
void WriteRosbag2(const Session& session, const std::vector<cv::Mat>& color,
                  const std::vector<cv::Mat>& depth,
                  const std::filesystem::path& bag,
                  const std::filesystem::path& plan_file,
                  const Rosbag2WriteOptions& options = {});

// The same for a stereo pair (Camera::right, no depth), as
// WriteStereoSessionBag (include/touchcal/ros_bag.h): right holds each
// view's right-eye image on the plan's right topic at the left frame's
// stamp + right_dt, one camera_info per eye (sensor_msgs/msg/CameraInfo, r
// and p from StereoEyesOf: the ROS stereo convention), the plan with the
// dVRK video pipeline's topics (PlanTopics::UseDvrkStereo).
void WriteStereoRosbag2(const Session& session,
                        const std::vector<cv::Mat>& color,
                        const std::vector<cv::Mat>& right,
                        const std::filesystem::path& bag,
                        const std::filesystem::path& plan_file,
                        const Rosbag2WriteOptions& options = {},
                        double right_dt = 0.002);

}  // namespace touchcal
