// The rendered sessions against their ground truth: OpenCV finds the marker
// corners where the truth projects them, in the spec's corner order, and the
// depth pixels follow the stereo noise model around the true board plane.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <tuple>

#include "src/sim/sim_internal.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

std::vector<cv::Point2d> TrueCorners(const Scenario& sc, const Rigid3& T) {
  const double s = sc.board.marker.size;
  // The spec's corner order: (-s/2, +s/2), (+s/2, +s/2), (+s/2, -s/2),
  // (-s/2, -s/2).
  const std::vector<cv::Point3d> board = {{-s / 2, s / 2, 0},
                                          {s / 2, s / 2, 0},
                                          {s / 2, -s / 2, 0},
                                          {-s / 2, -s / 2, 0}};
  const Eigen::Vector3d r = T.rotation_vector();
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << r.x(), r.y(), r.z());
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << T.t.x(), T.t.y(), T.t.z());
  std::vector<cv::Point2d> px;
  cv::projectPoints(board, rvec, tvec, sc.camera.color.CameraMatrix(),
                    sc.camera.color.DistortionCoeffs(), px);
  return px;
}

struct CornerStats {
  double max_error = 0;
  double mean_error = 0;
  double mean_inward = 0;  // signed offset towards the marker centre, px
  int count = 0;
};

// Detects the marker in every view with CORNER_REFINE_SUBPIX and compares the
// corners, index by index, with the true projections.
CornerStats DetectAndCompare(const Scenario& sc, const SimulatedSession& sim) {
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  CornerStats st;
  for (size_t v = 0; v < sim.color.size(); ++v) {
    cv::Mat grey;
    cv::cvtColor(sim.color[v], grey, cv::COLOR_BGR2GRAY);
    std::vector<int> ids;
    std::vector<std::vector<cv::Point2f>> corners;
    cv::aruco::detectMarkers(grey, dict, corners, ids, params);
    EXPECT_EQ(ids.size(), 1u) << "view " << v;
    if (ids.size() != 1) continue;
    EXPECT_EQ(ids[0], sc.board.marker.id);
    const auto truth = TrueCorners(sc, sim.truth.T_camera_board[v]);
    cv::Point2d centre(0, 0);
    for (const auto& p : truth) centre += p * 0.25;
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d d(corners[0][k].x - truth[k].x,
                          corners[0][k].y - truth[k].y);
      const double err = std::hypot(d.x, d.y);
      cv::Point2d inward = centre - truth[k];
      inward /= std::hypot(inward.x, inward.y);
      st.max_error = std::max(st.max_error, err);
      st.mean_error += err;
      st.mean_inward += d.dot(inward);
      ++st.count;
    }
  }
  if (st.count) {
    st.mean_error /= st.count;
    st.mean_inward /= st.count;
  }
  return st;
}

TEST(Render, MarkerCornersAtTheirTrueProjection) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.num_views = 3;
  std::mt19937 rng(11);
  const SimulatedSession sim = SimulateSession(sc, rng);
  ASSERT_EQ(sim.color.size(), 3u);
  const CornerStats st = DetectAndCompare(sc, sim);
  ASSERT_EQ(st.count, 12);
  std::printf(
      "[paper] corners vs truth: max %.3f px, mean %.3f px, inward bias "
      "%+.3f px\n",
      st.max_error, st.mean_error, st.mean_inward);
  // The requirement.
  EXPECT_LT(st.max_error, 0.5);
}

TEST(Render, MarkerEdgeAtItsTrueProjection) {
  // The renderer itself is unbiased: on a noise-free image the 50% level of
  // the marker's left and right outer edges lies on the projected edge line.
  // (So the inward offset of OpenCV's corners above is the detector's.)
  Scenario sc = BuiltinScenario("noise-free-fixed");
  sc.num_views = 1;
  std::mt19937 rng(5);
  const SimulatedSession sim = SimulateSession(sc, rng);
  cv::Mat grey;
  cv::cvtColor(sim.color[0], grey, cv::COLOR_BGR2GRAY);
  const auto c = TrueCorners(sc, sim.truth.T_camera_board[0]);
  double sum = 0, worst = 0;
  int n = 0;
  // Left edge: corner 0 -> 3 (ink to the right); right edge: 1 -> 2 (ink to
  // the left).
  for (const auto& [a, b, ink_side] : {std::tuple<int, int, int>{0, 3, +1},
                                       std::tuple<int, int, int>{1, 2, -1}}) {
    for (int r = static_cast<int>(c[a].y) + 12; r < c[b].y - 12; ++r) {
      const double f = (r - c[a].y) / (c[b].y - c[a].y);
      const double x_true = c[a].x + f * (c[b].x - c[a].x);
      auto at = [&](int x) {
        return static_cast<double>(grey.at<uint8_t>(r, x));
      };
      const int x0 = static_cast<int>(std::lround(x_true));
      const double paper = at(x0 - 6 * ink_side), ink = at(x0 + 4 * ink_side);
      const double mid = 0.5 * (paper + ink);
      // Sub-pixel crossing of the mid level by linear interpolation.
      double x_cross = NAN;
      for (int x = x0 - 3; x < x0 + 3; ++x) {
        const double i0 = at(x) - mid, i1 = at(x + 1) - mid;
        if (i0 == 0) x_cross = x;
        if (i0 * i1 < 0) x_cross = x + i0 / (i0 - i1);
        if (!std::isnan(x_cross)) break;
      }
      ASSERT_FALSE(std::isnan(x_cross)) << "row " << r;
      sum += x_cross - x_true;
      worst = std::max(worst, std::abs(x_cross - x_true));
      ++n;
    }
  }
  ASSERT_GT(n, 60);
  std::printf(
      "[noise-free] marker edge 50%% level vs truth: mean %+.4f px, "
      "max %.4f px over %d rows\n",
      sum / n, worst, n);
  // Tolerance: 8-bit quantisation and linear interpolation of a blurred step
  // are worth a few hundredths of a pixel.
  EXPECT_LT(std::abs(sum / n), 0.03);
  EXPECT_LT(worst, 0.1);
}

TEST(Render, ArmMountedViewsCorners) {
  Scenario sc = BuiltinScenario("ecm-mounted");
  sc.num_views = 4;
  std::mt19937 rng(12);
  const SimulatedSession sim = SimulateSession(sc, rng);
  const CornerStats st = DetectAndCompare(sc, sim);
  ASSERT_EQ(st.count, 16);
  std::printf(
      "[ecm] corners vs truth: max %.3f px, mean %.3f px, inward %+.3f px\n",
      st.max_error, st.mean_error, st.mean_inward);
  EXPECT_LT(st.max_error, 0.5);
}

TEST(Render, DistortedLensCorners) {
  Scenario sc = BuiltinScenario("hard");
  sc.num_views = 2;
  ASSERT_TRUE(sc.camera.color.HasDistortion());
  std::mt19937 rng(13);
  const SimulatedSession sim = SimulateSession(sc, rng);
  const CornerStats st = DetectAndCompare(sc, sim);
  ASSERT_EQ(st.count, 8);
  std::printf(
      "[hard, distorted] corners vs truth: max %.3f px, mean %.3f px, inward "
      "%+.3f px\n",
      st.max_error, st.mean_error, st.mean_inward);
  EXPECT_LT(st.max_error, 0.5);
}

TEST(Render, DistortionModelMatchesOpenCV) {
  // The renderer's own distortion and its Newton inverse against OpenCV.
  ColorIntrinsics K;
  K.distortion = {0.1, -0.2, 1e-3, -8e-4, 0.02};
  std::vector<cv::Point3d> pts;
  for (double x = -0.5; x <= 0.5; x += 0.1)
    for (double y = -0.4; y <= 0.4; y += 0.1) pts.emplace_back(x, y, 1.0);
  std::vector<cv::Point2d> px;
  cv::projectPoints(pts, cv::Mat::zeros(3, 1, CV_64F),
                    cv::Mat::zeros(3, 1, CV_64F), K.CameraMatrix(),
                    K.DistortionCoeffs(), px);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d p(pts[i].x, pts[i].y, 1.0);
    const Eigen::Vector2d mine = sim::ProjectToPixel(K, p);
    EXPECT_NEAR(mine.x(), px[i].x, 1e-9);
    EXPECT_NEAR(mine.y(), px[i].y, 1e-9);
    const Eigen::Vector2d back = sim::PixelToNormalized(K, px[i].x, px[i].y);
    EXPECT_NEAR(back.x(), p.x(), 1e-12);
    EXPECT_NEAR(back.y(), p.y(), 1e-12);
  }
}

struct DepthStats {
  double mean = 0;  // of (depth - expected) / sigma
  double stddev = 0;
  long count = 0;
  long zeros_in_band = 0;
  long band_pixels = 0;
  double invalid_fraction = 0;
};

// Normalised depth residuals of the valid pixels on the board (away from
// its rim): (depth * scale - z_true - field) / sqrt(sigma_z^2 + q^2 / 12).
// Quantisation adds q^2/12 exactly because z_true mod q is uniform over the
// tilted board (the rounding error is then independent of the noise).
DepthStats MeasureDepth(const Scenario& sc, const SimulatedSession& sim,
                        bool subtract_field) {
  const ColorIntrinsics& K = sc.camera.color;
  const DepthModel& dm = sc.camera.depth;
  DepthStats st;
  double sum = 0, sum2 = 0;
  long invalid = 0;
  // Rays of the pixel centres, independently of the renderer: OpenCV's
  // iterative undistortion.
  std::vector<cv::Point2d> pixels, rays;
  for (int r = 0; r < K.height; ++r)
    for (int c = 0; c < K.width; ++c) pixels.emplace_back(c, r);
  cv::undistortPoints(
      pixels, rays, K.CameraMatrix(), K.DistortionCoeffs(), cv::noArray(),
      cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50,
                       1e-14));
  for (size_t v = 0; v < sim.depth.size(); ++v) {
    const cv::Mat& depth = sim.depth[v];
    EXPECT_EQ(depth.type(), CV_16U);
    const Rigid3& T = sim.truth.T_camera_board[v];
    const Eigen::Vector3d n = T.rotation().col(2);
    const Rigid3 T_board_camera = T.inverse();
    for (int r = 0; r < depth.rows; ++r) {
      for (int c = 0; c < depth.cols; ++c) {
        const uint16_t d = depth.at<uint16_t>(r, c);
        if (c < sc.depth_border_px) {
          ++st.band_pixels;
          if (d == 0) ++st.zeros_in_band;
          continue;
        }
        if (d == 0) {
          ++invalid;
          continue;
        }
        const cv::Point2d& xy = rays[r * depth.cols + c];
        const Eigen::Vector3d ray(xy.x, xy.y, 1.0);
        const double z = n.dot(T.t) / n.dot(ray);
        const Eigen::Vector3d pb = T_board_camera * (z * ray);
        // Board only, 5 mm inside its rim.
        if (std::abs(pb.x()) > sc.board_half_size - 0.005 ||
            std::abs(pb.y()) > sc.board_half_size - 0.005)
          continue;
        double expected = z;
        if (subtract_field)
          expected += sim.truth.depth_fields[v].Evaluate(K, c, r, z * ray);
        const double sigma = std::sqrt(std::pow(dm.SigmaZ(z, K.fx), 2) +
                                       dm.scale * dm.scale / 12);
        const double e = (d * dm.scale - expected) / sigma;
        sum += e;
        sum2 += e * e;
        ++st.count;
      }
    }
    st.invalid_fraction =
        static_cast<double>(invalid) /
        (sim.depth.size() * depth.rows * (depth.cols - sc.depth_border_px));
  }
  st.mean = sum / st.count;
  st.stddev = std::sqrt(sum2 / st.count - st.mean * st.mean);
  return st;
}

TEST(Render, DepthFollowsStereoNoiseModel) {
  // 1 mm depth unit (quantisation larger than the 0.23 mm stereo noise).
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.num_views = 1;
  sc.correlated_depth = false;
  std::mt19937 rng(21);
  const SimulatedSession sim = SimulateSession(sc, rng);
  const DepthStats st = MeasureDepth(sc, sim, false);
  std::printf(
      "[paper, 1 mm unit] depth residual / sigma: mean %+.3f, std %.3f over "
      "%ld px; invalid %.3f\n",
      st.mean, st.stddev, st.count, st.invalid_fraction);
  ASSERT_GT(st.count, 30000);  // the board covers ~20% of the image
  EXPECT_LT(std::abs(st.mean), 0.1);
  EXPECT_GT(st.stddev, 0.8);
  EXPECT_LT(st.stddev, 1.25);
  // The invalid band on the left is empty.
  EXPECT_EQ(st.zeros_in_band, st.band_pixels);
  EXPECT_GT(st.band_pixels, 0);
  // Holes: at least the requested fraction (plus the rim), not far more.
  EXPECT_GE(st.invalid_fraction, sc.depth_hole_fraction * 0.9);
  EXPECT_LT(st.invalid_fraction, sc.depth_hole_fraction + 0.03);
}

TEST(Render, DepthFineUnitWithDistortion) {
  // 100 um unit: the stereo noise dominates; the lens is distorted.
  Scenario sc = BuiltinScenario("hard");
  sc.num_views = 1;
  sc.correlated_depth = false;
  std::mt19937 rng(22);
  const SimulatedSession sim = SimulateSession(sc, rng);
  const DepthStats st = MeasureDepth(sc, sim, false);
  std::printf(
      "[hard, 0.1 mm unit] depth residual / sigma: mean %+.3f, std %.3f\n",
      st.mean, st.stddev);
  EXPECT_LT(std::abs(st.mean), 0.1);
  EXPECT_GT(st.stddev, 0.8);
  EXPECT_LT(st.stddev, 1.25);
}

TEST(Render, CorrelatedFieldIsAddedToDepth) {
  Scenario sc = BuiltinScenario("hard");  // fine unit: the field is visible
  sc.num_views = 1;
  sc.correlated_depth = true;
  std::mt19937 rng(23);
  const SimulatedSession sim = SimulateSession(sc, rng);
  const SimDepthField& f = sim.truth.depth_fields[0];
  ASSERT_NE(f.offset, 0.0);
  // With the drawn field subtracted, the residuals are white again.
  const DepthStats with_field = MeasureDepth(sc, sim, true);
  EXPECT_LT(std::abs(with_field.mean), 0.1);
  EXPECT_GT(with_field.stddev, 0.8);
  EXPECT_LT(with_field.stddev, 1.25);
  // Without subtracting it, the mean residual is the field's mean (its
  // offset plus the small mean of tilt and waves over the board).
  const DepthStats raw = MeasureDepth(sc, sim, false);
  const double sigma =
      std::sqrt(std::pow(sc.camera.depth.SigmaZ(0.3, 615), 2) + 1e-8 / 12);
  std::printf("[hard] field offset %.3f mm = %.2f sigma; raw mean %.2f sigma\n",
              f.offset * 1e3, f.offset / sigma, raw.mean);
  // Tolerance: tilt (0.3 mm at the image edge, the board spans about a
  // quarter of it) and waves average to well under 0.2 mm over the board.
  EXPECT_NEAR(raw.mean * sigma, f.offset, 2e-4);
}

}  // namespace
}  // namespace touchcal
