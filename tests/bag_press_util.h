// The bag writers' touch presses (WriteSessionBag, WriteRosbag2): each
// lasts about 1 s, as docs/recording.md asks of an operator, and holds
// exactly the session's readings (ros_bag_press_test, rosbag2_test).
#pragma once

#include <gtest/gtest.h>

#include "touchcal/acquisition.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

inline void ExpectOneSecondPresses(const RecordedStreams& streams,
                                   const Plan& plan, const Session& session) {
  const std::vector<PedalPress> presses =
      PedalPresses(streams.touch_pedal, streams, plan.topics.touch_pedal);
  size_t k = 0;
  for (const Arm& arm : session.arms)
    for (const Touch& touch : arm.touches) {
      ASSERT_LT(k, presses.size());
      const PedalPress& p = presses[k++];
      EXPECT_GE(p.release - p.press, 0.999) << arm.name << " touch " << k;
      EXPECT_LE(p.release - p.press, 1.5) << arm.name << " touch " << k;
      EXPECT_EQ(ReadingsInside(streams.arm_poses.at(arm.name), p),
                touch.samples)
          << arm.name << " touch " << k;
    }
  EXPECT_EQ(k, presses.size());
}

}  // namespace touchcal
