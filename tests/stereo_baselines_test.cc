// The two classic baselines of issue 14 (include/touchcal/baselines.h):
// mono (dvrk_camera_registration: left-eye PnP, OpenCV Horaud hand-eye) and
// stereo-triangulation (both eyes triangulated, Kabsch per view, the closed
// form's chain), on fast-mode observations of the endoscope-ecm scenario.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "touchcal/baselines.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/refine.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

bool Has(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

// endoscope-ecm with every noise off, the dots' centres observed in both
// eyes, and the declared stereo calibration equal to the truth.
Scenario NoiseFreeEndoscope() {
  Scenario s = BuiltinScenario("endoscope-ecm");
  for (SimArm& arm : s.arms) {
    arm.touch_noise = 0;
    arm.sample_jitter = 0;
  }
  s.board_in_plane_error = 0;
  s.board_flatness_error = 0;
  s.corner_noise_px = 0;
  s.dot_noise_px = 0;
  s.fast_dot_centres = true;
  s.arm_pose_noise_t = 0;
  s.arm_pose_noise_r = 0;
  s.camera.right->covariance.reset();
  return s;
}

TEST(StereoBaselinesTest, MethodListsFollowTheCamera) {
  std::mt19937 rng(3);
  SimTruth truth;
  const Observations stereo =
      SimulateObservations(BuiltinScenario("endoscope-ecm"), rng, &truth);
  const auto on_endoscope = AvailableSeedMethods(stereo);
  EXPECT_TRUE(Has(on_endoscope, "mono"));
  EXPECT_TRUE(Has(on_endoscope, "stereo-triangulation"));
  EXPECT_TRUE(Has(on_endoscope, "opencv-horaud"));
  const Observations fixed =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  EXPECT_EQ(AvailableSeedMethods(fixed),
            (std::vector<std::string>{"closed-form", "kabsch", "mono"}));
  // mono uses a hand-eye only where an arm carries the camera.
  EXPECT_FALSE(IsHandEye(Method::kMono));
  EXPECT_TRUE(UsesViewsHandEye(Method::kMono));
  EXPECT_FALSE(UsesViewsHandEye(Method::kStereoTriangulation));
}

TEST(StereoBaselinesTest, TriangulationIsExactWithoutNoise) {
  const Scenario scenario = NoiseFreeEndoscope();
  std::mt19937 rng(7);
  SimTruth truth;
  const Observations obs = SimulateObservations(scenario, rng, &truth);
  ASSERT_TRUE(obs.camera && obs.camera->IsStereo());
  size_t checked = 0;
  for (const ViewObservations& view : obs.views) {
    if (!view.marker_found) continue;
    const std::vector<StereoPoint> points =
        TriangulateView(obs.board, *obs.camera, view);
    // 4 marker corners and 8 dots, all in both images at 60-120 mm.
    EXPECT_EQ(points.size(), 4u + obs.board.dots.size());
    const Rigid3& T_camera_board = truth.T_camera_board[view.view_index];
    for (const StereoPoint& p : points) {
      // 1e-9 m: the pixels are exact; undistortion (OpenCV, eps 1e-15)
      // and the least-squares DLT leave round-off amplified by the 5 mm
      // baseline (depth error = z^2 / (f b) per pixel ~ 1.3 mm / px).
      EXPECT_LT((p.in_camera - T_camera_board * p.in_board).norm(), 1e-9)
          << p.label << " of view " << view.view_index;
      ++checked;
    }
    std::vector<std::string> why;
    const auto T = StereoTriangulatedPose(obs.board, *obs.camera, view, &why);
    ASSERT_TRUE(T.has_value());
    EXPECT_LT(TranslationError(*T, T_camera_board.inverse()), 1e-9);
    EXPECT_LT(RotationError(*T, T_camera_board.inverse()), 1e-8);
  }
  EXPECT_GT(checked, 0u);
  // Both methods recover the truth on exact data (the Horaud hand-eye of
  // mono to OpenCV's linear-solver round-off).
  for (const char* method : {"mono", "stereo-triangulation"}) {
    SCOPED_TRACE(method);
    const Calibration cal = SolveSeedMethod(obs, method);
    EXPECT_EQ(cal.method, method);
    for (const TransformEstimate& t : truth.truth.transforms) {
      if (t.child == "camera_right") continue;  // not a seed's unknown
      const TransformEstimate* e = cal.Find(t.parent, t.child);
      ASSERT_NE(e, nullptr) << t.parent << " <- " << t.child;
      EXPECT_LT(TranslationError(e->T_parent_child, t.T_parent_child), 1e-6)
          << t.parent << " <- " << t.child;
      EXPECT_LT(RotationError(e->T_parent_child, t.T_parent_child), 1e-6)
          << t.parent << " <- " << t.child;
    }
  }
}

// The hand-eye errors (translation, m; rotation, rad) of a calibration.
struct HandEyeError {
  double t = 0, r = 0;
};
HandEyeError ErrorOf(const Calibration& cal, const Calibration& truth) {
  const TransformEstimate* e = cal.Find("ECM_tip", "camera");
  const TransformEstimate* x = truth.Find("ECM_tip", "camera");
  EXPECT_NE(e, nullptr);
  EXPECT_NE(x, nullptr);
  if (!e || !x) return {1, 1};
  return {TranslationError(e->T_parent_child, x->T_parent_child),
          RotationError(e->T_parent_child, x->T_parent_child)};
}

// endoscope-ecm as the study runs it: 0.3 px corners, 0.1 mm / 0.5 mrad of
// kinematic noise on the ECM tip, 10 views at 60-120 mm.
TEST(StereoBaselinesTest, BaselinesBoundedAndBeatenByTheRefinement) {
  const Scenario scenario = BuiltinScenario("endoscope-ecm");
  constexpr int kSeeds = 10;
  double mono_t = 0, stereo_t = 0, refined_t = 0;
  double mono_r = 0, stereo_r = 0, refined_r = 0;
  for (int seed = 0; seed < kSeeds; ++seed) {
    std::mt19937 rng(100 + seed);
    SimTruth truth;
    const Observations obs = SimulateObservations(scenario, rng, &truth);
    const HandEyeError mono =
        ErrorOf(SolveSeedMethod(obs, "mono"), truth.truth);
    const HandEyeError stereo =
        ErrorOf(SolveSeedMethod(obs, "stereo-triangulation"), truth.truth);
    const HandEyeError refined =
        ErrorOf(Refine(obs, SolveSeedMethod(obs, "closed-form")), truth.truth);
    // Plausibility bounds, per seed, about 3 sigma of the RMS this test
    // prints (mono 1.4 mm 0.6 deg, stereo-triangulation 3.8 mm 2.8 deg) and
    // far inside a broken method (a wrong frame is off by the 8 mm - 85 mm
    // of the chain, or tens of degrees). mono: a 10 mm marker's IPPE pose at
    // ~85 mm errs by ~0.1 mm in depth and ~1 deg in tilt per view; Horaud
    // averages 10 views. stereo-triangulation: 0.3 px of corner noise is
    // 0.5 mm of depth per corner at 85 mm with a 5 mm baseline (z^2 / (f b)
    // = 1.3 mm per px of disparity), degrees of tilt from 4 corners 10 mm
    // apart, and the chain through the ECM's touches (1 mm noise on dots
    // 15 mm from the centre) adds ~1.5 deg.
    EXPECT_LT(mono.t, 5e-3) << "seed " << seed;
    EXPECT_LT(mono.r, 3.0 * M_PI / 180) << "seed " << seed;
    EXPECT_LT(stereo.t, 12e-3) << "seed " << seed;
    EXPECT_LT(stereo.r, 10.0 * M_PI / 180) << "seed " << seed;
    mono_t += mono.t * mono.t;
    stereo_t += stereo.t * stereo.t;
    refined_t += refined.t * refined.t;
    mono_r += mono.r * mono.r;
    stereo_r += stereo.r * stereo.r;
    refined_r += refined.r * refined.r;
  }
  // The refinement (every eye, touch and pose in one problem) beats both.
  EXPECT_LT(refined_t, mono_t);
  EXPECT_LT(refined_t, stereo_t);
  EXPECT_LT(refined_r, mono_r);
  EXPECT_LT(refined_r, stereo_r);
  std::printf(
      "hand-eye RMS over %d seeds: mono %.3f mm %.3f deg, "
      "stereo-triangulation %.3f mm %.3f deg, refined %.3f mm %.3f deg\n",
      kSeeds, 1e3 * std::sqrt(mono_t / kSeeds),
      180 / M_PI * std::sqrt(mono_r / kSeeds),
      1e3 * std::sqrt(stereo_t / kSeeds),
      180 / M_PI * std::sqrt(stereo_r / kSeeds),
      1e3 * std::sqrt(refined_t / kSeeds),
      180 / M_PI * std::sqrt(refined_r / kSeeds));
}

TEST(StereoBaselinesTest, StereoTriangulationNeedsARightEye) {
  std::mt19937 rng(5);
  SimTruth truth;
  const Observations obs =
      SimulateObservations(BuiltinScenario("ecm-mounted"), rng, &truth);
  EXPECT_FALSE(Has(AvailableSeedMethods(obs), "stereo-triangulation"));
  for (const auto& call : {+[](const Observations& o) {
                             SolveSeedMethod(o, "stereo-triangulation");
                           },
                           +[](const Observations& o) {
                             SolveSeedMethod(o, Method::kStereoTriangulation);
                           }}) {
    try {
      call(obs);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("needs a stereo camera"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(StereoBaselinesTest, NoViewSeenByBothEyesIsACalibrationError) {
  std::mt19937 rng(9);
  SimTruth truth;
  Observations obs =
      SimulateObservations(BuiltinScenario("endoscope-ecm"), rng, &truth);
  for (ViewObservations& v : obs.views) v.right_points.resize(2);
  try {
    SolveSeedMethod(obs, "stereo-triangulation");
    ADD_FAILURE() << "no error";
  } catch (const CalibrationError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("stereo-triangulation: no usable view"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("2 target points or dots seen in both eyes"),
              std::string::npos)
        << what;
  }
  // One view with all four corners left: skipped views are warnings.
  Observations partial =
      SimulateObservations(BuiltinScenario("endoscope-ecm"), rng, &truth);
  partial.views[0].right_points.clear();
  const Calibration cal = SolveSeedMethod(partial, "stereo-triangulation");
  EXPECT_TRUE(std::any_of(
      cal.warnings.begin(), cal.warnings.end(), [](const std::string& w) {
        return w.find("view 0: 0 target points") != std::string::npos;
      }));
}

TEST(StereoBaselinesTest, MonoOnAFixedCamera) {
  std::mt19937 rng(11);
  SimTruth truth;
  const Observations obs =
      SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng, &truth);
  const Calibration cal = SolveSeedMethod(obs, "mono");
  EXPECT_EQ(cal.method, "mono");
  const TransformEstimate* e = cal.Find("board", "camera");
  const TransformEstimate* x = truth.truth.Find("board", "camera");
  ASSERT_NE(e, nullptr);
  ASSERT_NE(x, nullptr);
  // The average of 3 IPPE poses of a 30 mm marker at 0.3 m with 0.3 px
  // corners, no depth, f = 615 px: the marker spans 61 px, so its depth
  // sigma is z * 0.2 px / 61 px ~ 1 mm per view, and its tilt, seen only
  // through the foreshortening of 30 mm at 300 mm (6 px per rad), ~2-3 deg
  // per view. The camera centre in the board frame swings by that tilt
  // times 0.3 m, so bound the board origin in the camera frame (depth
  // error only): 5 mm; the rotation 5 deg.
  const Rigid3 T_camera_board = e->T_parent_child.inverse();
  const Rigid3 T_camera_board_true = x->T_parent_child.inverse();
  EXPECT_LT((T_camera_board.t - T_camera_board_true.t).norm(), 5e-3);
  EXPECT_LT(RotationError(e->T_parent_child, x->T_parent_child),
            5.0 * M_PI / 180);
  // Exactly the mean of the views' inverse PnP poses, the arms as the
  // closed form's.
  std::vector<Rigid3> poses;
  for (const ViewObservations& v : obs.views)
    if (v.marker_found) poses.push_back(v.T_camera_board_pnp.inverse());
  EXPECT_LT(TranslationError(e->T_parent_child, AverageTransforms(poses)),
            1e-12);
  const Calibration closed = SolveSeedMethod(obs, "closed-form");
  for (const char* arm : {"PSM1", "PSM2"}) {
    ASSERT_NE(cal.Find("board", arm), nullptr);
    EXPECT_LT(TranslationError(cal.Find("board", arm)->T_parent_child,
                               closed.Find("board", arm)->T_parent_child),
              1e-12);
  }
}

}  // namespace
}  // namespace touchcal
