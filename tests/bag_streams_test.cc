// What the ROS 1 and ROS 2 bag readers share (src/io/bag_streams.h): the
// relative time of a stamp for any int64 nanoseconds, and stereo
// rectifications that must stay constant through a recording (issue 25).
#include "src/io/bag_streams.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include "touchcal/errors.h"

namespace touchcal {
namespace {

TEST(BagStreams, SecondsBetweenAnyTwoStamps) {
  EXPECT_EQ(SecondsBetween(1'500'000'000, 0), 1.5);
  EXPECT_EQ(SecondsBetween(0, 1'500'000'000), -1.5);
  EXPECT_EQ(
      SecondsBetween(1'700'000'000'250'000'000, 1'700'000'000'000'000'000),
      0.25);
  // A stamp at 0xFFFFFFFF s (ROS 1's last second) from a bag starting at 1 s:
  // out of ros::Duration's 32-bit range, a time like any other here.
  EXPECT_EQ(SecondsBetween(int64_t{0xFFFFFFFF} * 1'000'000'000, 1'000'000'000),
            4294967294.0);
  // The extremes of int64 (a .db3 timestamp of INT64_MIN): no overflow.
  const int64_t lo = std::numeric_limits<int64_t>::min();
  const int64_t hi = std::numeric_limits<int64_t>::max();
  EXPECT_DOUBLE_EQ(SecondsBetween(hi, lo), 18446744073.709551615);
  EXPECT_DOUBLE_EQ(SecondsBetween(lo, hi), -18446744073.709551615);
}

Plan StereoPlan() {
  Plan p;
  p.topics.right = "/right/image_raw";
  p.topics.right_camera_info = "/right/camera_info";
  return p;
}

EyeRectification Eye(double p03) {
  EyeRectification e;
  e.P = {500, 0, 320, p03, 0, 500, 240, 0, 0, 0, 1, 0};
  return e;
}

TEST(BagStreams, StereoRectificationMustNotChange) {
  const Plan plan = StereoPlan();
  const ColorIntrinsics c;
  for (const std::string& topic :
       {plan.topics.camera_info, plan.topics.right_camera_info}) {
    for (int change = 0; change < 2; ++change) {
      RecordedStreams s;
      StereoEyes eyes;
      const EyeRectification first = Eye(-2.5);  // 5 mm
      AddCameraInfo(plan, "b.bag", topic, c, first, &s, &eyes);
      AddCameraInfo(plan, "b.bag", topic, c, first, &s, &eyes);  // the same
      EyeRectification later = change == 0 ? Eye(-25) : first;   // 50 mm
      if (change == 1) later.R = {0, -1, 0, 1, 0, 0, 0, 0, 1};   // a new R
      try {
        AddCameraInfo(plan, "b.bag", topic, c, later, &s, &eyes);
        ADD_FAILURE() << topic << " accepted a new " << (change ? "R" : "P");
      } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "b.bag");
        EXPECT_EQ(e.field(), topic);
        EXPECT_NE(std::string(e.what()).find(
                      std::string("the stereo rectification (camera_info ") +
                      (change ? "R" : "P") + ") changes within the recording"),
                  std::string::npos)
            << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace touchcal
