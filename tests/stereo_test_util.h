// The small simulated stereo session of the stereo bag tests
// (ros_stereo_test, rosbag2_stereo_test, rosbag2_simulate_stereo_test), the
// check that a bag imported to the simulated session, and Shrink (the
// camera tests' smaller images).
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <tuple>
#include <utility>

#include "touchcal/acquisition.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {

// Scales a camera's intrinsics by f: the same field of view in fewer
// pixels (cx, cy scaled as they are).
inline void Shrink(ColorIntrinsics* K, double f) {
  K->width = static_cast<int>(K->width * f);
  K->height = static_cast<int>(K->height * f);
  K->fx *= f;
  K->fy *= f;
  K->cx *= f;
  K->cy *= f;
}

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

// An image file of a session as stored (grey stays grey).
inline cv::Mat Stored(const Session& s, const std::string& file) {
  return cv::imread((s.dir / file).string(), cv::IMREAD_UNCHANGED);
}

// The imported session is the simulated one: both eyes' intrinsics, the
// baseline, the images byte for byte, the carrier's poses, the touches.
inline void ExpectSimulatedSession(const Session& s,
                                   const SimulatedSession& sim) {
  ASSERT_TRUE(s.camera && s.camera->IsStereo());
  const Camera& c = *s.camera;
  const Camera& truth = *sim.session.camera;
  EXPECT_EQ(c.depth_source, DepthSource::kNone);
  EXPECT_EQ(c.mount, truth.mount);
  // Each eye's intrinsics exactly (camera_info holds them as doubles).
  for (const auto& [got, want] :
       {std::pair(c.color, truth.color),
        std::pair(c.right->color, truth.right->color)}) {
    EXPECT_EQ(
        std::tie(got.width, got.height, got.fx, got.fy, got.cx, got.cy),
        std::tie(want.width, want.height, want.fx, want.fy, want.cx, want.cy));
    EXPECT_EQ(got.distortion, want.distortion);
  }
  EXPECT_LT((c.right->T_left_right.t - truth.right->T_left_right.t).norm(),
            1e-9);
  EXPECT_LT(
      c.right->T_left_right.q.angularDistance(truth.right->T_left_right.q),
      1e-9);
  ASSERT_EQ(s.views.size(), sim.session.views.size());
  for (size_t v = 0; v < s.views.size(); ++v) {
    EXPECT_TRUE(s.views[v].depth.empty());
    EXPECT_EQ(cv::norm(Stored(s, s.views[v].color), sim.color[v], cv::NORM_INF),
              0);
    EXPECT_EQ(cv::norm(Stored(s, s.views[v].right), sim.right[v], cv::NORM_INF),
              0);
    ASSERT_TRUE(s.views[v].arm_pose);
    const Rigid3& T = *sim.session.views[v].arm_pose;
    EXPECT_LT((s.views[v].arm_pose->t - T.t).norm(), 1e-9);
    EXPECT_LT(s.views[v].arm_pose->q.angularDistance(T.q), 1e-9);
  }
  ASSERT_EQ(s.arms.size(), sim.session.arms.size());
  for (size_t a = 0; a < s.arms.size(); ++a) {
    ASSERT_EQ(s.arms[a].touches.size(), sim.session.arms[a].touches.size());
    for (size_t k = 0; k < s.arms[a].touches.size(); ++k) {
      const auto& got = s.arms[a].touches[k].samples;
      const auto& want = sim.session.arms[a].touches[k].samples;
      ASSERT_EQ(got.size(), want.size());
      for (size_t i = 0; i < got.size(); ++i)
        EXPECT_LT((got[i] - want[i]).norm(), 1e-12);
    }
  }
}

// sim's session with the stereo pair T (a rotation between the eyes, a
// baseline out of the x-y plane), written by write(session) and read back
// by read(): each eye's R carries T through the bag, to 1e-12.
inline void ExpectRotatedPairRoundTrips(
    const SimulatedSession& sim, const Rigid3& T,
    const std::function<void(const Session&)>& write,
    const std::function<RecordedStreams()>& read) {
  Session session = sim.session;
  session.camera->right->T_left_right = T;
  write(session);
  const RecordedStreams s = read();
  ASSERT_TRUE(s.T_left_right);
  EXPECT_LT((s.T_left_right->t - T.t).norm(), 1e-12);
  EXPECT_LT(s.T_left_right->q.angularDistance(T.q), 1e-12);
  ASSERT_EQ(s.right.size(), sim.right.size());
  ASSERT_TRUE(s.right_intrinsics);
  EXPECT_EQ(s.right_intrinsics->fx, session.camera->right->color.fx);
}

}  // namespace touchcal
