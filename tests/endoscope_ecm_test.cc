// Issue 14: the dVRK stereo endoscope on the ECM, end to end, on the
// bundled dataset datasets/endoscope-ecm (scenario datasets/endoscope-ecm.yaml:
// the built-in endoscope-ecm, 5 mm baseline, 1280x1024 per eye, 60-120 mm
// from a 10 mm marker with dots on a 15 mm radius, focus blur, vignetting,
// ECM tip-pose noise, no depth; both eyes rendered from the same truth,
// stored as grey PNGs). bin/refine-calibration calibrates it; the refined
// hand-eye T_ECM_tip_camera and the stereo extrinsics must lie within their
// predicted uncertainty of the ground truth. (Rendering the scenario in full
// is exercised by d435_plus_endoscope_test.) In TOUCHCAL_SLOW_TESTS.
#include <gtest/gtest.h>

#include <iostream>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

TEST(EndoscopeEcm, RefineCalibrationIsWithinThePredictedSigmaOfTheTruth) {
  TempDir dir;
  const fs::path session_dir =
      fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / "endoscope-ecm";
  const Session session = LoadSession(session_dir);
  ASSERT_TRUE(session.cameras_list);
  ASSERT_TRUE(session.camera->right);
  EXPECT_EQ(session.camera->depth_source, DepthSource::kNone);

  const fs::path out = dir.path() / "cal.yaml";
  const RunResult r =
      RunTool("refine-calibration",
              {"--session", session_dir.string(), "--output", out.string()},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("not found in the right image"), std::string::npos)
      << r.err;
  const Calibration cal = LoadCalibration(out);
  const Calibration truth = LoadCalibration(session_dir / "ground_truth.yaml");

  const TransformEstimate* hand_eye = cal.Find("ECM_tip", "camera");
  const TransformEstimate* hand_eye_true = truth.Find("ECM_tip", "camera");
  ASSERT_NE(hand_eye, nullptr);
  ASSERT_NE(hand_eye_true, nullptr);
  ASSERT_TRUE(hand_eye->covariance);
  const TransformEstimate* right = cal.Find("camera", "camera_right");
  const TransformEstimate* right_true = truth.Find("camera", "camera_right");
  ASSERT_NE(right, nullptr);
  ASSERT_NE(right_true, nullptr);
  ASSERT_TRUE(right->covariance);
  // Both eyes' corners are in the problem.
  const ResidualGroup* corner = nullptr;
  for (const auto& g : cal.residuals)
    if (g.name == "corner") corner = &g;
  ASSERT_NE(corner, nullptr);
  EXPECT_EQ(corner->count, static_cast<int>(session.views.size()) * 16);

  // chi^2 with 6 dof: P(NEES > 22.46) = 0.001.
  EXPECT_LT(PrintedNees(*hand_eye, *hand_eye_true), 22.46);
  EXPECT_LT(PrintedNees(*right, *right_true), 22.46);
  const Vector6d e =
      BoxMinus(hand_eye_true->T_parent_child, hand_eye->T_parent_child);
  for (int k = 0; k < 6; ++k)
    EXPECT_LT(std::abs(e[k]), 4 * std::sqrt((*hand_eye->covariance)(k, k)))
        << "axis " << k;
}

}  // namespace
}  // namespace touchcal
