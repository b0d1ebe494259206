// Several cameras in one joint problem (issue 14), at the observation
// level: a further camera enters through Observations::more_cameras with
// its own pose block (and depth nuisance and scale), sharing the arms, the
// board and the views' arm-pose errors. A camera that sees exactly what the
// first camera sees must come out as the first camera's twin, and a camera
// that sees nothing must leave the others' result as it was.
#include <gtest/gtest.h>

#include <random>

#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/refine.h"
#include "touchcal/rig.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

Observations Simulated(const std::string& scenario, unsigned seed) {
  std::mt19937 rng(seed);
  SimTruth truth;
  return SimulateObservations(BuiltinScenario(scenario), rng, &truth);
}

const ResidualGroup* Group(const Calibration& cal, const std::string& name) {
  for (const auto& g : cal.residuals)
    if (g.name == name) return &g;
  return nullptr;
}

double MaxDiff(const Rigid3& a, const Rigid3& b) {
  return std::max((a.t - b.t).cwiseAbs().maxCoeff(),
                  (a.q.coeffs() - b.q.coeffs()).cwiseAbs().maxCoeff());
}

// The first camera again, under another name, with the same observations.
Observations WithTwin(const Observations& obs) {
  Observations two = obs;
  Camera twin = *obs.camera;
  twin.name = "twin";
  two.more_cameras.push_back({twin, obs.views});
  return two;
}

TEST(MultiCamera, ATwinCameraComesOutAsTheFirstCamerasTwin) {
  for (const std::string scenario : {"paper-fixed-camera", "ecm-mounted"}) {
    SCOPED_TRACE(scenario);
    const Observations obs = Simulated(scenario, 21);
    const Observations two = WithTwin(obs);
    const Rig rig = Rig::Of(obs);
    const FramePair first = rig.CameraFrames();
    const FramePair twin{first.parent, "twin"};

    const Calibration seed = SolveSeedMethod(two, "closed-form");
    ASSERT_NE(seed.Find(twin.parent, twin.child), nullptr);
    EXPECT_LT(MaxDiff(seed.Find(first.parent, first.child)->T_parent_child,
                      seed.Find(twin.parent, twin.child)->T_parent_child),
              1e-12);

    const Calibration one = Refine(obs, SolveSeedMethod(obs, "closed-form"));
    const Calibration cal = Refine(two, seed);
    ASSERT_EQ(cal.status, SolveStatus::kConverged) << cal.status_detail;
    const TransformEstimate* a = cal.Find(first.parent, first.child);
    const TransformEstimate* b = cal.Find(twin.parent, twin.child);
    ASSERT_NE(a, nullptr);
    ASSERT_NE(b, nullptr);
    ASSERT_TRUE(a->covariance && b->covariance);
    // The problem is symmetric in the two cameras.
    EXPECT_LT(MaxDiff(a->T_parent_child, b->T_parent_child), 1e-8);
    EXPECT_LT(((*a->covariance) - (*b->covariance)).cwiseAbs().maxCoeff(),
              1e-6 * a->covariance->cwiseAbs().maxCoeff());
    // Every pixel and depth point counted twice; the twin's depth scale is
    // its own parameter, equal to the first camera's.
    for (const std::string g : {"corner", "depth"}) {
      ASSERT_NE(Group(one, g), nullptr) << g;
      ASSERT_NE(Group(cal, g), nullptr) << g;
      EXPECT_EQ(Group(cal, g)->count, 2 * Group(one, g)->count) << g;
    }
    ASSERT_TRUE(cal.depth_scale);
    ASSERT_EQ(cal.camera_depth_scales.count("twin"), 1u);
    EXPECT_NEAR(cal.camera_depth_scales.at("twin").value,
                cal.depth_scale->value, 1e-8);
    EXPECT_GT(cal.camera_depth_scales.at("twin").sigma, 0);
    // The arms are shared: a fixed camera's pixels say nothing about
    // where an arm is on the board (its covariance stays what the touches
    // give), but an arm that carries the camera (the ECM) is better
    // determined with twice the (identical) pixels.
    const std::string arm = rig.mount == Mount::kFixedCamera ? "PSM1" : "ECM";
    const TransformEstimate* arm_one = one.Find("board", arm);
    const TransformEstimate* arm_two = cal.Find("board", arm);
    ASSERT_TRUE(arm_one && arm_two && arm_one->covariance &&
                arm_two->covariance);
    if (rig.mount == Mount::kFixedCamera)
      EXPECT_NEAR(arm_two->covariance->trace(), arm_one->covariance->trace(),
                  1e-6 * arm_one->covariance->trace());
    else
      EXPECT_LT(arm_two->covariance->trace(),
                0.9 * arm_one->covariance->trace());
    // The twin is related to the arms through the joint covariance (fixed
    // cameras are board-parented tools).
    if (rig.mount == Mount::kFixedCamera) {
      bool related = false;
      for (const auto& rel : cal.relative_transforms)
        related = related || (rel.parent == "twin" && rel.child == "PSM1");
      EXPECT_TRUE(related);
    }
  }
}

TEST(MultiCamera, ACameraThatSeesNothingChangesNothing) {
  const Observations obs = Simulated("paper-fixed-camera", 22);
  Observations two = WithTwin(obs);
  for (ViewObservations& v : two.more_cameras[0].views) v.marker_found = false;
  const Calibration seed = SolveSeedMethod(two, "closed-form");
  EXPECT_EQ(seed.Find("board", "twin"), nullptr);
  bool warned = false;
  for (const std::string& w : seed.warnings)
    warned = warned || w.find("camera twin: not calibrated") == 0;
  EXPECT_TRUE(warned);
  const Calibration one = Refine(obs, SolveSeedMethod(obs, "closed-form"));
  const Calibration cal = Refine(two, seed);
  EXPECT_EQ(cal.Find("board", "twin"), nullptr);
  for (const auto& t : one.transforms) {
    const TransformEstimate* same = cal.Find(t.parent, t.child);
    ASSERT_NE(same, nullptr) << t.parent << " <- " << t.child;
    EXPECT_LT(MaxDiff(t.T_parent_child, same->T_parent_child), 1e-9);
  }
}

TEST(MultiCamera, SliceNamesTheFurtherCamerasFrames) {
  const Observations two = WithTwin(Simulated("paper-fixed-camera", 23));
  const Observations slice = two.CameraSlice(0);
  const Rig rig = Rig::Of(slice);
  EXPECT_EQ(rig.CameraFrames().child, "twin");
  EXPECT_EQ(rig.RightEyeFrames().child, "twin_right");
  EXPECT_EQ(Rig::Of(two).CameraFrames().child, "camera");
}

}  // namespace
}  // namespace touchcal
