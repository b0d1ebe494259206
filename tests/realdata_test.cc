// The whole flow on real recordings of other projects, read in place from
// ../shared/realdata (never copied into the project): import, detect,
// closed form, joint refinement with covariance, against the published
// results (see ../shared/realdata/README.md; none of them is ground truth).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "tests/test_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/importers.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/report.h"
#include "touchcal/residuals.h"
#include "touchcal/summary.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

fs::path RealData() {
  return fs::path(TOUCHCAL_SOURCE_DIR) / ".." / "shared" / "realdata";
}

#define REQUIRE_REALDATA(folder)                                          \
  if (!fs::is_directory(RealData() / folder))                             \
  GTEST_SKIP() << "real data not found at " << (RealData() / folder) << \
      "; it lives in ../shared/realdata beside the checkout"

constexpr double kRadToDeg = 180.0 / M_PI;

Session Import(const std::string& format, const std::string& folder,
               const std::string& mount, const TempDir& dir) {
  ImportOptions options;
  options.format = format;
  options.input = RealData() / folder;
  options.mount = mount;
  return ImportSession(options, dir.path() / "session", false);
}

// The per-view camera <- board pose that the calibration predicts.
Rigid3 PredictedCameraBoard(const Calibration& c, const std::string& arm,
                            const Rigid3& T_arm_tip, bool target_on_arm) {
  if (target_on_arm) {
    const Rigid3 T_arm_camera = c.Find(arm, "camera")->T_parent_child;
    const Rigid3 T_tip_board = c.Find(arm + "_tip", "board")->T_parent_child;
    return T_arm_camera.inverse() * T_arm_tip * T_tip_board;
  }
  const Rigid3 T_board_arm = c.Find("board", arm)->T_parent_child;
  const Rigid3 T_tip_camera = c.Find(arm + "_tip", "camera")->T_parent_child;
  return (T_board_arm * T_arm_tip * T_tip_camera).inverse();
}

double Sigma1(const TransformEstimate& t, int first) {
  const Matrix6d& C = *t.covariance;
  return std::sqrt(C(first, first) + C(first + 1, first + 1) +
                   C(first + 2, first + 2));
}

// ViSP's eye-in-hand tutorial data: a D435 on a Franka flange, 8 views of a
// fixed 9 x 6 chessboard. ViSP's published flange -> camera (Tsai +
// refinement).
TEST(RealData, VispEyeInHandMatchesVispsResult) {
  REQUIRE_REALDATA("visp-eye-in-hand");
  TempDir dir;
  const Session session =
      Import("visp", "visp-eye-in-hand", "camera-on-arm", dir);
  ASSERT_EQ(session.views.size(), 8u);
  const Observations obs = Observe(session);
  EXPECT_EQ(obs.NumViewsWithMarker(), 8);
  const Calibration result = CalibrateObservations(obs);
  std::printf("%s\n", FormatSummary(result).c_str());
  ASSERT_EQ(result.status, SolveStatus::kConverged);

  const TransformEstimate* X = result.Find("arm_tip", "camera");
  ASSERT_NE(X, nullptr);
  const Rigid3 visp = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.001784, 0.009174, 1.581782),
      Eigen::Vector3d(0.05772, -0.03392, -0.04228));
  for (const std::string& method : AvailableSeedMethods(obs)) {
    const Calibration seed = SolveSeedMethod(obs, method);
    const TransformEstimate* Y = seed.Find("arm_tip", "camera");
    if (!Y) continue;
    double rms = -1;
    for (const auto& g : seed.residuals)
      if (g.name == "corners") rms = g.rms;
    std::printf("  %-18s differs from ViSP by %6.2f mm, %6.3f deg; corner RMS %.2f px\n",
                method.c_str(), 1e3 * TranslationError(Y->T_parent_child, visp),
                kRadToDeg * RotationError(Y->T_parent_child, visp), rms);
  }
  const double dt_mm = 1e3 * TranslationError(X->T_parent_child, visp);
  const double dr_deg = kRadToDeg * RotationError(X->T_parent_child, visp);
  ASSERT_TRUE(X->covariance.has_value());
  std::printf(
      "ViSP flange->camera: refined differs by %.2f mm and %.3f deg; "
      "1-sigma %.2f mm, %.3f deg\n",
      dt_mm, dr_deg, 1e3 * Sigma1(*X, 0), kRadToDeg * Sigma1(*X, 3));
  // The acceptance: within 5 mm and 1 deg of ViSP's result.
  EXPECT_LT(dt_mm, 5.0);
  EXPECT_LT(dr_deg, 1.0);
  // Residuals are reported for the corners.
  bool has_corners = false;
  for (const auto& g : result.residuals)
    if (g.name == "corner") {
      has_corners = true;
      std::printf("corner residual RMS %.3f px (chi2/dof %.2f)\n", g.rms,
                  g.variance_factor);
    }
  EXPECT_TRUE(has_corners);
}

// industrial_calibration's ChArUco data: an ABB robot holding a 5 x 7
// ChArUco board in front of a fixed camera, 16 views. Their acceptance test:
// converged, RMS reprojection below 1.5 px, and the calibrated chain within
// 6 mm and 1.5 deg of the per-image PnP pose on average.
TEST(RealData, IndustrialCalibrationCharucoTargetOnArm) {
  REQUIRE_REALDATA("industrial-calibration-charuco");
  TempDir dir;
  const Session session = Import(
      "industrial-calibration", "industrial-calibration-charuco", "", dir);
  ASSERT_EQ(session.views.size(), 16u);
  ASSERT_TRUE(session.TargetOnArm());
  const Observations obs = Observe(session);
  EXPECT_GE(obs.NumViewsWithMarker(), 14);
  const Calibration result = CalibrateObservations(obs);
  std::printf("%s\n", FormatSummary(result).c_str());
  ASSERT_EQ(result.status, SolveStatus::kConverged);
  ASSERT_NE(result.Find("arm", "camera"), nullptr);
  ASSERT_NE(result.Find("arm_tip", "board"), nullptr);
  EXPECT_TRUE(result.Find("arm", "camera")->covariance.has_value());

  double rms_px = -1;
  for (const auto& g : result.residuals)
    if (g.name == "corner") rms_px = g.rms;
  std::printf("corner residual RMS %.3f px\n", rms_px);
  EXPECT_GE(rms_px, 0);
  EXPECT_LT(rms_px, 1.5);  // the model's residuals (arm-pose errors estimated)

  double sum_mm = 0, sum_deg = 0, chain_sq = 0;
  int n = 0, chain_n = 0;
  for (const auto& v : obs.views) {
    if (!v.marker_found) continue;
    const Rigid3 chain =
        PredictedCameraBoard(result, "arm", *v.T_arm_tip, true);
    sum_mm += 1e3 * TranslationError(chain, v.T_camera_board_pnp);
    sum_deg += kRadToDeg * RotationError(chain, v.T_camera_board_pnp);
    ++n;
    double sq = 0;
    for (const auto& p : v.target_points) {
      const auto px = ProjectPoints({chain * p.p_board}, session.camera->color)[0];
      sq += (px - p.px).squaredNorm();
      chain_sq += (px - p.px).squaredNorm();
      chain_n += 2;
    }
    std::printf("view %2zu: %2zu points, chain vs PnP %.2f mm %.3f deg, recorded-chain RMS %.2f px\n",
                v.view_index, v.target_points.size(),
                1e3 * TranslationError(chain, v.T_camera_board_pnp),
                kRadToDeg * RotationError(chain, v.T_camera_board_pnp),
                std::sqrt(sq / (2 * v.target_points.size())));
  }
  std::printf("chain vs per-image PnP: mean %.2f mm, %.3f deg over %d views; "
              "reprojection RMS through the recorded poses %.2f px\n",
              sum_mm / n, sum_deg / n, n, std::sqrt(chain_sq / chain_n));
  EXPECT_LT(sum_mm / n, 6.0);
  EXPECT_LT(sum_deg / n, 1.5);
  // industrial_calibration's own figure, sqrt(final cost / residuals) with
  // cost = sum r^2 / 2 over the pixel residuals through the recorded poses,
  // is the per-coordinate RMS / sqrt(2). touchcal's refined chain does not
  // minimise it (it models the arm-pose errors the residuals show);
  // refined with the recorded poses taken as exact, as industrial_calibration
  // does, it must meet their 1.5 px.
  std::printf("their cost metric at touchcal's refined chain: %.2f px\n",
              std::sqrt(chain_sq / chain_n) / std::sqrt(2.0));
  PipelineOptions exact_poses;
  exact_poses.refine.arm_pose_sigma_t = 0;
  exact_poses.refine.arm_pose_sigma_r = 0;
  const Calibration exact = CalibrateObservations(obs, exact_poses);
  ASSERT_EQ(exact.status, SolveStatus::kConverged);
  double exact_sq = 0, exact_mm = 0, exact_deg = 0;
  int exact_n = 0;
  for (const auto& v : obs.views) {
    if (!v.marker_found) continue;
    const Rigid3 chain = PredictedCameraBoard(exact, "arm", *v.T_arm_tip, true);
    exact_mm += 1e3 * TranslationError(chain, v.T_camera_board_pnp) / n;
    exact_deg += kRadToDeg * RotationError(chain, v.T_camera_board_pnp) / n;
    for (const auto& p : v.target_points) {
      const auto px = ProjectPoints({chain * p.p_board}, session.camera->color)[0];
      exact_sq += (px - p.px).squaredNorm();
      exact_n += 2;
    }
  }
  const double their_metric = std::sqrt(exact_sq / exact_n) / std::sqrt(2.0);
  std::printf("recorded poses exact: chain vs PnP %.2f mm, %.3f deg; per-coordinate "
              "RMS %.2f px; their cost metric %.2f px\n",
              exact_mm, exact_deg, std::sqrt(exact_sq / exact_n), their_metric);
  EXPECT_LT(their_metric, 1.5);
  EXPECT_LT(exact_mm, 6.0);
  EXPECT_LT(exact_deg, 1.5);
}

// The one residual model on real data: the residuals that compare and the
// report compute from the calibration file are the refinement's own (the
// file's noise model and per-view arm-pose errors included), so that the
// report does not condemn a good calibration (before: corner chi2/dof
// 226.48 and 409 "outliers" against 1.065 in the file).
TEST(RealData, VispReportStatesTheRefinementsResiduals) {
  REQUIRE_REALDATA("visp-eye-in-hand");
  TempDir dir;
  const Session session = Import("visp", "visp-eye-in-hand", "camera-on-arm", dir);
  const Observations obs = Observe(session);
  const Calibration refined = CalibrateSession(session);
  ASSERT_EQ(refined.status, SolveStatus::kConverged);
  ASSERT_TRUE(refined.noise && refined.noise->estimated);
  // Through the file, as the tools read it.
  const Calibration cal = CalibrationFromYaml(CalibrationToYaml(refined));
  const ResidualSet set = EvaluateResiduals(obs, cal);
  for (const ResidualGroup& g : refined.residuals) {
    const ResidualGroup* mine = set.Group(g.name);
    ASSERT_NE(mine, nullptr) << g.name;
    EXPECT_EQ(mine->count, g.count) << g.name;
    EXPECT_NEAR(mine->rms, g.rms, 1e-4 * std::max(1.0, g.rms)) << g.name;
    EXPECT_NEAR(mine->variance_factor, g.variance_factor, 1e-3) << g.name;
  }
  const ResidualGroup* corner = set.Group("corner");
  ASSERT_NE(corner, nullptr);
  double file_corner = 0;
  for (const ResidualGroup& g : refined.residuals)
    if (g.name == "corner") file_corner = g.variance_factor;
  std::printf("visp corner chi2/dof %.3f (file %.3f), rms %.3f px, outliers %zu\n",
              corner->variance_factor, file_corner, corner->rms, set.outliers.size());
  EXPECT_GT(corner->variance_factor, 0.5);
  EXPECT_LT(corner->variance_factor, 2.0);
  EXPECT_EQ(set.outliers.size(), refined.outliers.size());
  EXPECT_LT(set.outliers.size(), 5u);
  // The page says the same.
  ReportOptions options;
  options.include_advice = false;
  const UncertaintyReport report = BuildUncertaintyReport(session, obs, cal, options);
  EXPECT_EQ(report.html.find("optimistic by"), std::string::npos);
  // The outliers it lists are the refinement's own (not hundreds through
  // the recorded poses).
  if (!refined.outliers.empty())
    EXPECT_NE(report.html.find(std::to_string(refined.outliers.size()) + " outliers above 4 sigma"),
              std::string::npos);
}

// A wrong --mount is not hidden behind "converged": eye-in-hand data
// imported as target-on-arm need arm-pose errors of tens of mm to fit
// (before: "converged, chi2/dof 1.05" with the only hint "arm pose 1-sigma
// 79.6 mm, 19 deg").
TEST(RealData, WrongMountIsNamedInAWarning) {
  REQUIRE_REALDATA("visp-eye-in-hand");
  TempDir dir;
  const Session wrong = Import("visp", "visp-eye-in-hand", "target-on-arm", dir);
  const Calibration result = CalibrateSession(wrong);
  bool named = false;
  for (const auto& w : result.warnings)
    named |= w.find("implausible chain") != std::string::npos &&
             w.find("wrong mount") != std::string::npos &&
             w.find("camera-on-arm") != std::string::npos;
  EXPECT_TRUE(named) << FormatSummary(result);
  TempDir right_dir;
  const Session right = Import("visp", "visp-eye-in-hand", "camera-on-arm", right_dir);
  for (const auto& w : CalibrateSession(right).warnings)
    EXPECT_EQ(w.find("implausible chain"), std::string::npos) << w;
}

}  // namespace
}  // namespace touchcal
