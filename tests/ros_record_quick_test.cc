// record-session against a real ROS master, a short case of issue 25: the
// times it prints are from the recording's start, whatever clock each
// topic's stamps come from (here the arm's poses stamped now, the camera's
// messages with a bag's old stamps, as when `rosbag play` feeds the camera
// while the arm is live; it printed `view 1 of 3 at t = -98198501.641 s`).
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Joy.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <thread>

#include "src/ros/ros_messages.h"
#include "tests/ros_test_util.h"
#include "tests/test_util.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

class RecordQuickTest : public RosMasterTest {
 protected:
  static void SetUpTestSuite() {
    RosMasterTest::SetUpTestSuite();
    if (!master_up_) return;
    StartTestNode("touchcal_record_quick_test");
  }
  static void TearDownTestSuite() {
    ros::shutdown();
    RosMasterTest::TearDownTestSuite();
  }
};

// The number after "view 1 of 3 at t = " in log, or NaN.
double ViewTime(const std::string& log) {
  const std::string key = "view 1 of 3 at t = ";
  const size_t at = log.find(key);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(log.c_str() + at + key.size(), nullptr);
}

TEST_F(RecordQuickTest, PrintsTimesFromTheRecordingsStart) {
  TempDir dir;
  const Session s = LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" /
                                "paper-fixed-camera");
  const Plan plan = PlanForSession(s);
  const fs::path plan_file = dir.path() / "plan.yaml";
  WriteText(plan_file, PlanToYaml(plan));
  const fs::path log = dir.path() / "record.log";
  const pid_t rec = Spawn(
      {(fs::path(TOUCHCAL_BINARY_DIR) / "bin" / "record-session").string(),
       "--plan", plan_file.string(), "--output", (dir.path() / "out").string()},
      log);
  ASSERT_TRUE(WaitUntil(
      [&] {
        return ReadText(log).find("waiting for messages") != std::string::npos;
      },
      20))
      << ReadText(log);

  ros::NodeHandle nh;
  const PlanTopics& t = plan.topics;
  ros::Publisher arm =
      nh.advertise<geometry_msgs::PoseStamped>(t.Arm(plan.arms[0].name), 10);
  ros::Publisher view = nh.advertise<sensor_msgs::Joy>(t.view_pedal, 10);
  ros::Publisher color = nh.advertise<sensor_msgs::Image>(t.color, 10);
  ros::Publisher depth = nh.advertise<sensor_msgs::Image>(t.depth, 10);
  ros::Publisher info =
      nh.advertise<sensor_msgs::CameraInfo>(t.camera_info, 10);
  ASSERT_TRUE(WaitUntil(
      [&] {
        for (const ros::Publisher* p : {&arm, &view, &color, &depth, &info})
          if (p->getNumSubscribers() == 0) return false;
        return true;
      },
      20));

  // The arm first, stamped now: on main it set the start of the times.
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = ros::Time::now();
  pose.pose.orientation.w = 1;
  arm.publish(pose);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // The camera with a bag's stamps (2023), two frame pairs after a press.
  const ros::Time old(1700000000, 0);
  auto at = [&](double s) { return old + ros::Duration(s); };
  sensor_msgs::CameraInfo ci = rosmsg::CameraInfoMsg(s.camera->color);
  ci.header.stamp = at(0.0);
  info.publish(ci);
  for (bool pressed : {true, false}) {
    sensor_msgs::Joy j = rosmsg::JoyMsg(pressed);
    j.header.stamp = at(pressed ? 0.1 : 0.2);
    view.publish(j);
  }
  for (double tc : {0.133, 0.166, 0.2, 0.233}) {
    sensor_msgs::Image c = rosmsg::ColorMsg(LoadColorImage(s, 0), "rgb8");
    sensor_msgs::Image d = rosmsg::DepthMsg16(LoadDepthImage(s, 0));
    c.header.stamp = at(tc);
    d.header.stamp = at(tc + 0.004);
    color.publish(c);
    depth.publish(d);
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
  }
  EXPECT_TRUE(
      WaitUntil([&] { return !std::isnan(ViewTime(ReadText(log))); }, 10))
      << ReadText(log);
  const double tv = ViewTime(ReadText(log));
  EXPECT_GE(tv, 0.0) << ReadText(log);
  EXPECT_LE(tv, 30.0) << ReadText(log);
  ::kill(rec, SIGINT);
  EXPECT_EQ(WaitFor(rec, 10), 128 + SIGINT) << ReadText(log);
}

}  // namespace
}  // namespace touchcal
