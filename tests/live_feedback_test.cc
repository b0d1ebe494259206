// Live feedback of record-session (include/touchcal/live_feedback.h), on a
// bundled dataset's frame and on exact and displaced touches.
#include "touchcal/live_feedback.h"

#include <gtest/gtest.h>

#include <cmath>

#include "touchcal/png_io.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

Session Dataset() {
  return LoadSession(std::string(TOUCHCAL_SOURCE_DIR) +
                     "/datasets/paper-fixed-camera");
}

TEST(LiveFeedbackTest, FrameFindsMarkerAndFlatPlane) {
  const Session s = Dataset();
  const cv::Mat colour = ReadPngFile(s.dir / s.views[0].color);
  const cv::Mat depth = ReadPngFile(s.dir / s.views[0].depth);
  const FrameFeedback fb = EvaluateFrame(s.board, *s.camera, colour, depth);
  ASSERT_TRUE(fb.marker_found) << fb.Line();
  ASSERT_TRUE(fb.plane_rms) << fb.Line();
  EXPECT_GT(fb.depth_points, 1000u);
  EXPECT_LT(*fb.plane_rms, 2e-3);
  EXPECT_GT(fb.inlier_fraction, 0.9);
  EXPECT_NE(fb.Line().find("plane RMS"), std::string::npos);
  // No depth: the marker, but no plane.
  const FrameFeedback no_depth =
      EvaluateFrame(s.board, *s.camera, colour, cv::Mat());
  EXPECT_TRUE(no_depth.marker_found);
  EXPECT_FALSE(no_depth.plane_rms);
  // A blank frame: no marker.
  const cv::Mat blank(colour.size(), colour.type(), cv::Scalar::all(255));
  EXPECT_FALSE(EvaluateFrame(s.board, *s.camera, blank, depth).marker_found);
}

TEST(LiveFeedbackTest, SpreadIsRmsAboutTheMean) {
  EXPECT_EQ(TouchSpread({Eigen::Vector3d(1, 2, 3)}), 0);
  EXPECT_NEAR(TouchSpread({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 2)}),
              1.0, 1e-15);
}

TEST(LiveFeedbackTest, ResidualFlagsADisplacedTouch) {
  const Session s = Dataset();
  const Rigid3 T_arm_board = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.3, -0.2, 1.1), Eigen::Vector3d(0.1, -0.05, -0.2));
  std::vector<FitTouch> touches;
  for (const Dot& d : s.board.dots) {
    FitTouch f;
    f.label = "dot " + std::to_string(d.id);
    f.p_arm = T_arm_board * d.xyz;
    f.in_model = true;
    f.p_board = d.xyz;
    touches.push_back(f);
  }
  FitTouch top;
  top.label = "top";
  top.p_arm = Eigen::Vector3d::Zero();
  touches.push_back(top);  // not in the model
  ArmFitFeedback r = FitArmTouches(touches);
  ASSERT_TRUE(r.fitted);
  EXPECT_LT(r.rms, 1e-12);
  EXPECT_TRUE(std::isnan(r.residuals.back()));
  // Two touches only: no fit.
  EXPECT_FALSE(FitArmTouches({touches[0], touches[1]}).fitted);
  // Dot 5 touched 5 mm off: over the threshold, the others below.
  const double limit = TouchFlagThreshold(s.board, 5e-4);
  EXPECT_NEAR(limit, 3.7629 * std::sqrt(5e-4 * 5e-4 + 1e-4 * 1e-4), 1e-9);
  touches[5].p_arm += Eigen::Vector3d(0.005, 0, 0);
  r = FitArmTouches(touches);
  EXPECT_GT(r.residuals[5], limit);
  for (size_t i = 0; i < 8; ++i)
    if (i != 5) EXPECT_LT(r.residuals[i], limit) << i;
}

}  // namespace
}  // namespace touchcal
