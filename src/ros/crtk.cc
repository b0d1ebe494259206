// CRTK Cartesian poses in either message type (src/ros/crtk.h).
#include "src/ros/crtk.h"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>

#include "src/ros/ros_messages.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace crtk {

const char* CpTypeName(CpType type) {
  return type == CpType::kPoseStamped ? rosmsg::kPoseStamped
                                      : rosmsg::kTransformStamped;
}

CpType ParseCpType(const std::string& text, const std::string& flag) {
  if (text == "PoseStamped" || text == rosmsg::kPoseStamped)
    return CpType::kPoseStamped;
  if (text == "TransformStamped" || text == rosmsg::kTransformStamped)
    return CpType::kTransformStamped;
  throw InputError(flag, "",
                   "'" + text + "' is not PoseStamped or TransformStamped");
}

StampedPose CpOf(const topic_tools::ShapeShifter& msg,
                 const ros::Time& receive_time, const std::string& source,
                 const std::string& topic, CpType* type) {
  StampedPose p;
  const std::string& name = msg.getDataType();
  if (name == rosmsg::kPoseStamped) {
    auto m = msg.instantiate<geometry_msgs::PoseStamped>();
    p.t = rosmsg::StampOr(m->header.stamp, receive_time).toSec();
    p.T = rosmsg::PoseOf(m->pose, source, topic);
    if (type) *type = CpType::kPoseStamped;
  } else if (name == rosmsg::kTransformStamped) {
    auto m = msg.instantiate<geometry_msgs::TransformStamped>();
    p.t = rosmsg::StampOr(m->header.stamp, receive_time).toSec();
    p.T = rosmsg::PoseOf(m->transform, source, topic);
    if (type) *type = CpType::kTransformStamped;
  } else {
    throw InputError(source, topic,
                     "has messages of type " + name + "; poses must be " +
                         rosmsg::kPoseStamped + " or " +
                         rosmsg::kTransformStamped);
  }
  return p;
}

CpPublisher::CpPublisher(ros::NodeHandle& nh, const std::string& topic,
                         CpType type, int queue)
    : type_(type), topic_(topic) {
  if (type == CpType::kPoseStamped)
    pub_ = nh.advertise<geometry_msgs::PoseStamped>(topic, queue);
  else
    pub_ = nh.advertise<geometry_msgs::TransformStamped>(topic, queue);
}

void CpPublisher::Publish(const Rigid3& T, const ros::Time& stamp,
                          const std::string& frame_id) const {
  if (type_ == CpType::kPoseStamped) {
    geometry_msgs::PoseStamped m;
    m.header.stamp = stamp;
    m.header.frame_id = frame_id;
    m.pose = rosmsg::PoseMsg(T);
    pub_.publish(m);
  } else {
    geometry_msgs::TransformStamped m;
    m.header.stamp = stamp;
    m.header.frame_id = frame_id;
    m.transform = rosmsg::TransformMsg(T);
    pub_.publish(m);
  }
}

void RequireMaster() {
  if (!ros::master::check())
    throw InputError(ros::master::getURI(), "ROS_MASTER_URI",
                     "no ROS master answers; start roscore (or set "
                     "ROS_MASTER_URI to the robot's master)");
}

}  // namespace crtk
}  // namespace touchcal
