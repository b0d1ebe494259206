// The small simulated stereo session of the stereo bag tests
// (ros_stereo_test, rosbag2_stereo_test).
#pragma once

#include <random>

#include "touchcal/simulator.h"

namespace touchcal {

// The endoscope-ecm scenario at 320x256 (a quarter of its eyes' size), three
// views, a rectified pair (no rotation between the eyes: what a bag's R = I
// says) 5 mm apart with a 0.1 mm vertical offset.
inline SimulatedSession SmallStereo() {
  Scenario s = BuiltinScenario("endoscope-ecm");
  auto quarter = [](ColorIntrinsics* c) {
    c->width = 320;
    c->height = 256;
    c->fx /= 4;
    c->fy /= 4;
    c->cx = (c->cx + 0.5) / 4 - 0.5;
    c->cy = (c->cy + 0.5) / 4 - 0.5;
  };
  quarter(&s.camera.color);
  quarter(&s.camera.right->color);
  s.camera.right->T_left_right =
      Rigid3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.005, 1e-4, 0));
  s.camera.right->covariance.reset();
  s.num_views = 3;
  s.supersample = 1;
  std::mt19937 rng(14);
  return SimulateSession(s, rng);
}

}  // namespace touchcal
