// The dVRK's CRTK arm topics in ROS 1 (docs/recording.md, "Autonomous
// touching"): a Cartesian pose (measured_cp, setpoint_cp, move_cp) is a
// geometry_msgs/PoseStamped or a geometry_msgs/TransformStamped, whichever
// the arm's release publishes (both exist across dVRK 2.x releases), so it
// is read through topic_tools::ShapeShifter and written in the type it was
// read in. Private to touchcal_ros.
#pragma once

#include <ros/ros.h>
#include <topic_tools/shape_shifter.h>

#include <string>

#include "touchcal/acquisition.h"
#include "touchcal/geometry.h"

namespace touchcal {
namespace crtk {

enum class CpType { kPoseStamped, kTransformStamped };
const char* CpTypeName(CpType type);  // "geometry_msgs/PoseStamped", ...
// "PoseStamped" / "TransformStamped" (either spelling with "geometry_msgs/");
// anything else is an InputError naming the flag.
CpType ParseCpType(const std::string& text, const std::string& flag);

// A pose message of either type: its stamp (receive_time when zero) and
// pose; *type (when given) is set to the message's type. Another type or a
// malformed pose is an InputError(source, topic, ...).
StampedPose CpOf(const topic_tools::ShapeShifter& msg,
                 const ros::Time& receive_time, const std::string& source,
                 const std::string& topic, CpType* type = nullptr);

// Throws InputError(master URI, "ROS_MASTER_URI", ...) when no ROS master
// answers: every node checks this before it subscribes.
void RequireMaster();

// A publisher of poses in one of the two types.
class CpPublisher {
 public:
  CpPublisher() = default;
  CpPublisher(ros::NodeHandle& nh, const std::string& topic, CpType type,
              int queue = 10);
  void Publish(const Rigid3& T, const ros::Time& stamp,
               const std::string& frame_id = "") const;
  CpType type() const { return type_; }
  const std::string& topic() const { return topic_; }
  uint32_t Subscribers() const { return pub_.getNumSubscribers(); }

 private:
  ros::Publisher pub_;
  CpType type_ = CpType::kPoseStamped;
  std::string topic_;
};

}  // namespace crtk
}  // namespace touchcal
