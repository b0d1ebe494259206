// Issue 14, the Monte-Carlo study of the dVRK stereo endoscope on the ECM
// (endoscope-ecm: 5 mm baseline, no depth, the right eye through
// T_left_right refined under its declared prior): over 200 fixed seeds the
// refined hand-eye T_ECM_tip_camera and the camera<->PSM point transfer
// attain the Cramér-Rao bound of the joint problem (efficiency >= 0.9)
// with errors well below those of the classic baselines mono and
// stereo-triangulation on the same sessions, and the covariances of the new
// transforms are honest (NEES of ECM_tip<-camera and camera<-camera_right
// in [4.5, 7.5], 6 ideal).
// docs/performance.md, "Stereo endoscope on the ECM (issue 14)", has the
// table. Slow (200 refinements and 200 bounds: 36 s of CPU, 2 threads): in
// TOUCHCAL_SLOW_TESTS.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "touchcal/study.h"

namespace touchcal {
namespace {

TEST(EndoscopeStudy, RefinedAttainsTheBoundWithHonestCovariances) {
  StudyOptions options;
  options.seeds = 200;
  options.first_seed = 1;
  options.methods = {"mono", "stereo-triangulation", "refined"};
  options.threads = 2;
  const StudyResult r = RunStudy(BuiltinScenario("endoscope-ecm"), options);
  std::cout << FormatStudy({r}, "table");
  EXPECT_EQ(r.crlb_unavailable, 0);
  EXPECT_EQ(r.refined_not_converged, 0);
  for (const std::string metric :
       {"hand-eye translation", "hand-eye rotation", "camera<->PSM1 transfer",
        "camera<->PSM2 transfer"}) {
    const MethodMetricResult* row = r.Find("refined", metric);
    ASSERT_TRUE(row) << metric;
    EXPECT_EQ(row->failures, 0) << metric;
    EXPECT_TRUE(std::isfinite(row->crlb)) << metric;
    EXPECT_GE(row->efficiency, 0.9) << metric;
    // The classic baselines on the same sessions: over 200 seeds mono is
    // 1.7-4.3x refined's RMS and stereo-triangulation 2.8-16x
    // (docs/performance.md); both must stay clearly worse.
    for (const std::string baseline : {"mono", "stereo-triangulation"}) {
      const MethodMetricResult* b = r.Find(baseline, metric);
      ASSERT_TRUE(b) << baseline << " " << metric;
      EXPECT_EQ(b->failures, 0) << baseline << " " << metric;
      EXPECT_GT(b->ratio_to_refined, 1.3) << baseline << " " << metric;
    }
  }
  for (const std::string transform :
       {"ECM_tip<-camera", "camera<-camera_right"}) {
    ASSERT_TRUE(r.refined_nees.count(transform)) << transform;
    const double nees = r.refined_nees.at(transform);
    EXPECT_GE(nees, 4.5) << transform;
    EXPECT_LE(nees, 7.5) << transform;
  }
}

}  // namespace
}  // namespace touchcal
