// Many frames of one fixed camera pose must not claim more information
// than their repeated errors allow, and each camera of a joint problem
// keeps its own pixel sigma. The fixed D435 of
// d435-plus-endoscope (0.29 m from a small board, 25 degrees off its
// normal, 1 mm depth units above a stereo noise of 0.15 mm) sees the board
// from the same pose in its 10 views: the quantisation staircase and the
// field's waviness are the same in every frame. With each view capped at
// depth_effective_points independently, the 10 frames claimed 10 times one
// view's depth information: board<-camera's NEES was 17.9 (static field)
// and 14.7 (field drawn per frame) over 40 of these trials; with the cap
// shared by the frames of a pose (calibration_problem.cc) 5.8 and 4.6.
// Observation-level sessions (SimulateObservations) of the D435 as the one
// camera of the scenario: fast.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "src/sim/sim_internal.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

// Mean NEES of board<-camera over trials, the D435 of d435-plus-endoscope
// as the first camera with num_views frames.
double MeanCameraNees(bool static_field, int num_views, unsigned seed,
                      int trials) {
  Scenario sc = BuiltinScenario("d435-plus-endoscope");
  sc.depth_error.is_static = static_field;
  sc.num_views = num_views;
  sc = sim::ExtraCameraScenario(sc, sc.more_cameras.at(0));
  std::mt19937 rng(seed);
  double sum = 0;
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    const Observations obs = SimulateObservations(sc, rng, &truth);
    const Calibration cal = CalibrateObservations(obs);
    const TransformEstimate* est = cal.Find("board", "camera");
    const TransformEstimate* t = truth.truth.Find("board", "camera");
    EXPECT_TRUE(est && t && est->covariance);
    if (!est || !t || !est->covariance) return 0;
    sum += Nees(t->T_parent_child, est->T_parent_child, *est->covariance);
  }
  return sum / trials;
}

// 6 dof: the mean of 30 trials is 6 +- 0.63 (1 sigma).
TEST(FixedCameraFrames, TenFramesOfOnePoseStayHonest) {
  const double static_field = MeanCameraNees(true, 10, 1, 30);
  const double per_frame = MeanCameraNees(false, 10, 1, 30);
  std::printf(
      "board<-camera NEES, 10 frames: static field %.2f, per-frame "
      "field %.2f\n",
      static_field, per_frame);
  EXPECT_GT(static_field, 4.5);
  EXPECT_LT(static_field, 7.5);
  EXPECT_GT(per_frame, 4.0);
  EXPECT_LT(per_frame, 7.5);
}

// The joint problem of an endoscope on the ECM (camera 0, its detections
// 3 times better than declared, as the full renderer's 0.09 px against 0.3)
// and the fixed D435 (detections as declared): the pixel sigma estimated
// from the endoscope's residuals must not set the D435's. Pooled into one
// factor it made the D435's NEES 9.8 (20 trials; 5.9 per camera).
// Observation-level: the board without manufacturing error, so that the
// D435's separately drawn observations see the same board.
double MeanJointD435Nees(unsigned seed, int trials) {
  Scenario sc = BuiltinScenario("d435-plus-endoscope");
  sc.board_in_plane_error = 0;
  sc.board_flatness_error = 0;
  sc.fast_dot_centres = true;
  const Scenario d435 = sim::ExtraCameraScenario(sc, sc.more_cameras.at(0));
  sc.corner_noise_px = 0.1;
  sc.dot_noise_px = 0.1;
  std::mt19937 rng(seed);
  double sum = 0;
  for (int i = 0; i < trials; ++i) {
    SimTruth truth;
    Observations obs = SimulateObservations(sc, rng, &truth);
    const Observations more = SimulateObservations(d435, rng, nullptr);
    obs.more_cameras.push_back({*more.camera, more.views});
    const Calibration cal = CalibrateObservations(obs);
    const TransformEstimate* est = cal.Find("board", "d435");
    const TransformEstimate* t = truth.truth.Find("board", "d435");
    EXPECT_TRUE(est && t && est->covariance);
    if (!est || !t || !est->covariance) return 0;
    sum += Nees(t->T_parent_child, est->T_parent_child, *est->covariance);
  }
  return sum / trials;
}

TEST(FixedCameraFrames, EachCameraKeepsItsOwnPixelSigma) {
  const double nees = MeanJointD435Nees(7, 16);
  std::printf("board<-d435 NEES beside a sharper endoscope: %.2f\n", nees);
  EXPECT_GT(nees, 4.0);
  EXPECT_LT(nees, 8.0);
}

}  // namespace
}  // namespace touchcal
