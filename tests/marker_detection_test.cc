#include "touchcal/marker_detection.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "touchcal/errors.h"

namespace touchcal {
namespace {

// ---- A small, independent renderer ----------------------------------------
// Board: white paper (230) with black (20) ArUco markers, seen through the
// camera model (with distortion), integrated over each pixel with ss x ss
// samples, Gaussian blur, Gaussian noise. Only the markers' neighbourhood is
// ray-cast; the rest of the image is paper.

struct PrintedMarker {
  int id;
  Eigen::Vector2d centre;  // board frame, m
};

cv::Mat RenderMarkers(const ColorIntrinsics& K, const Rigid3& T_camera_board,
                      double size, const std::vector<PrintedMarker>& markers,
                      double blur_px, double noise, std::mt19937& rng) {
  constexpr int ss = 8;
  constexpr double kInk = 20, kPaper = 230;
  const auto dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Mat acc(K.height, K.width, CV_64F, cv::Scalar(kPaper));
  const Rigid3 T_board_camera = T_camera_board.inverse();
  for (const auto& m : markers) {
    cv::Mat cells;
    cv::aruco::drawMarker(dictionary, m.id, 6, cells, 1);  // 1 px per cell
    // Pixel box of the marker and a 6 px margin.
    std::vector<Eigen::Vector3d> corners;
    for (const auto& c : MarkerCornersInBoard(size))
      corners.push_back(T_camera_board *
                        (c + Eigen::Vector3d(m.centre.x(), m.centre.y(), 0)));
    const auto px = ProjectPoints(corners, K);
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (const auto& p : px) {
      x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
    }
    const int u0 = std::max(0, int(x0) - 6), v0 = std::max(0, int(y0) - 6);
    const int u1 = std::min(K.width - 1, int(x1) + 6);
    const int v1 = std::min(K.height - 1, int(y1) + 6);
    std::vector<cv::Point2d> samples;
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u)
        for (int a = 0; a < ss; ++a)
          for (int b = 0; b < ss; ++b)
            samples.emplace_back(u - 0.5 + (b + 0.5) / ss,
                                 v - 0.5 + (a + 0.5) / ss);
    std::vector<cv::Point2d> rays;
    cv::undistortPoints(
        samples, rays, K.CameraMatrix(), K.DistortionCoeffs(), cv::noArray(),
        cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50,
                         1e-14));
    const Eigen::Matrix3d R = T_board_camera.rotation();
    const Eigen::Vector3d o = T_board_camera.t;
    size_t k = 0;
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        double sum = 0;
        for (int s = 0; s < ss * ss; ++s, ++k) {
          const Eigen::Vector3d d =
              R * Eigen::Vector3d(rays[k].x, rays[k].y, 1);
          const double lambda = -o.z() / d.z();
          const double x = o.x() + lambda * d.x() - m.centre.x();
          const double y = o.y() + lambda * d.y() - m.centre.y();
          double value = kPaper;
          if (std::abs(x) < 0.5 * size && std::abs(y) < 0.5 * size) {
            const int col = std::min(5, int((x + 0.5 * size) / size * 6));
            const int row = std::min(5, int((0.5 * size - y) / size * 6));
            value = cells.at<uint8_t>(row, col) > 127 ? kPaper : kInk;
          }
          sum += value;
        }
        acc.at<double>(v, u) = sum / (ss * ss);
      }
  }
  if (blur_px > 0) cv::GaussianBlur(acc, acc, cv::Size(0, 0), blur_px);
  std::normal_distribution<double> n01(0, 1);
  cv::Mat img(K.height, K.width, CV_8U);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u)
      img.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(
          std::lround(acc.at<double>(v, u) + noise * n01(rng)));
  return img;
}

// A camera about distance from the board, tilted up to max_tilt, at a
// random roll, looking at a point near the marker.
Rigid3 RandomView(std::mt19937& rng, double distance, double max_tilt) {
  std::uniform_real_distribution<double> u01(0, 1);
  const double tilt = max_tilt * u01(rng), az = 2 * M_PI * u01(rng);
  const double roll = 2 * M_PI * u01(rng);
  const Eigen::Vector3d eye =
      distance * Eigen::Vector3d(std::sin(tilt) * std::cos(az),
                                 std::sin(tilt) * std::sin(az), std::cos(tilt));
  const Eigen::Vector3d target(0.01 * (u01(rng) - 0.5), 0.01 * (u01(rng) - 0.5),
                               0);
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  R = R * ExpSO3(Eigen::Vector3d(0, 0, roll));
  return Rigid3(R, eye).inverse();  // T_camera_board
}

struct CornerStats {
  double mean_error = 0;        // px
  double mean_outward = 0;      // signed, + = away from the marker centre, px
  double mean_depth_error = 0;  // PnP z minus truth, mm
  int n = 0;
};

void Accumulate(const MarkerCorners& est,
                const std::vector<Eigen::Vector2d>& truth, double marker_size,
                const ColorIntrinsics& K, const Rigid3& T_true,
                CornerStats* stats) {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& t : truth) centre += 0.25 * t;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d e = est[k] - truth[k];
    stats->mean_error += e.norm() / 4;
    stats->mean_outward += e.dot((truth[k] - centre).normalized()) / 4;
  }
  const Rigid3 T = SolveMarkerPose(est, marker_size, K);
  stats->mean_depth_error += 1e3 * (T.t.z() - T_true.t.z());
  stats->n += 1;
}

void Finish(CornerStats* s) {
  s->mean_error /= s->n;
  s->mean_outward /= s->n;
  s->mean_depth_error /= s->n;
}

Marker BoardMarker() { return Marker{"DICT_4X4_50", 0, 0.030}; }

std::vector<Eigen::Vector2d> TrueCorners(const Rigid3& T,
                                         const ColorIntrinsics& K,
                                         double size) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& c : MarkerCornersInBoard(size)) p.push_back(T * c);
  return ProjectPoints(p, K);
}

// Edge-line refinement vs OpenCV's CORNER_REFINE_SUBPIX over random views.
void CompareRefinements(const ColorIntrinsics& K, double blur, double noise,
                        double distance, int views, CornerStats* subpix,
                        CornerStats* edge) {
  std::mt19937 rng(1234);
  const Marker marker = BoardMarker();
  for (int i = 0; i < views; ++i) {
    const Rigid3 T = RandomView(rng, distance, 35 * M_PI / 180);
    const cv::Mat img =
        RenderMarkers(K, T, marker.size, {{0, {0, 0}}}, blur, noise, rng);
    const MarkerDetection det = DetectMarker(img, marker, K);
    ASSERT_TRUE(det.found) << "view " << i;
    ASSERT_TRUE(det.edge_refined) << "view " << i;
    const auto truth = TrueCorners(T, K, marker.size);
    Accumulate(det.corners_subpix_px, truth, marker.size, K, T, subpix);
    Accumulate(det.corners_px, truth, marker.size, K, T, edge);
  }
  Finish(subpix);
  Finish(edge);
}

TEST(MarkerDetectionTest, CornerOrderAndIdFilter) {
  const ColorIntrinsics K;
  std::mt19937 rng(3);
  // Marker 0 at the centre, marker 7 (a distractor) 45 mm to the side.
  const Rigid3 T = RandomView(rng, 0.3, 0.3);
  const cv::Mat img =
      RenderMarkers(K, T, 0.030, {{0, {0, 0}}, {7, {0.045, 0}}}, 0.8, 1.0, rng);
  const MarkerDetection det = DetectMarker(img, BoardMarker(), K);
  ASSERT_TRUE(det.found);
  EXPECT_EQ(det.candidates_with_id, 1);
  const auto truth = TrueCorners(T, K, 0.030);
  for (int k = 0; k < 4; ++k)  // corner k matches projected corner k
    EXPECT_LT((det.corners_px[k] - truth[k]).norm(), 0.5) << "corner " << k;

  Marker other = BoardMarker();
  other.id = 3;  // not in the image
  EXPECT_FALSE(DetectMarker(img, other, K).found);
  other.dictionary = "DICT_NOPE";
  EXPECT_THROW(DetectMarker(img, other, K), InputError);
}

TEST(MarkerDetectionTest, EdgeLinesRemoveTheSubpixelBias) {
  const ColorIntrinsics K;
  CornerStats subpix, edge;
  CompareRefinements(K, 1.0, 2.0, 0.30, 12, &subpix, &edge);
  std::printf(
      "blur 1.0 px, noise 2, 30 cm, 12 views:\n"
      "  subpix: mean |err| %.3f px, outward bias %+.3f px, depth %+.2f mm\n"
      "  edge  : mean |err| %.3f px, outward bias %+.3f px, depth %+.2f mm\n",
      subpix.mean_error, subpix.mean_outward, subpix.mean_depth_error,
      edge.mean_error, edge.mean_outward, edge.mean_depth_error);
  // The renderer integrates ss = 8 samples per pixel axis: its own edge
  // positions are good to ~0.02 px, so 0.05 px bounds a working fit.
  EXPECT_LT(std::abs(edge.mean_outward), 0.05);
  EXPECT_LT(edge.mean_error, 0.1);
  EXPECT_LT(edge.mean_error, subpix.mean_error);
  // 0.05 px on a 60 px marker side is ~0.25 mm of depth at 30 cm.
  EXPECT_LT(std::abs(edge.mean_depth_error), 0.3);
}

TEST(MarkerDetectionTest, EdgeLinesWithLensDistortion) {
  ColorIntrinsics K;
  K.distortion = {0.12, -0.25, 0.001, -0.0015, 0.1};
  CornerStats subpix, edge;
  CompareRefinements(K, 0.8, 2.0, 0.30, 8, &subpix, &edge);
  std::printf(
      "distorted, blur 0.8 px, noise 2, 30 cm, 8 views:\n"
      "  subpix: mean |err| %.3f px, outward bias %+.3f px, depth %+.2f mm\n"
      "  edge  : mean |err| %.3f px, outward bias %+.3f px, depth %+.2f mm\n",
      subpix.mean_error, subpix.mean_outward, subpix.mean_depth_error,
      edge.mean_error, edge.mean_outward, edge.mean_depth_error);
  EXPECT_LT(std::abs(edge.mean_outward), 0.05);
  EXPECT_LT(edge.mean_error, 0.1);
}

TEST(MarkerDetectionTest, PoseFromExactCorners) {
  ColorIntrinsics K;
  K.distortion = {0.1, -0.2, 0.001, 0.0005, 0.0};
  std::mt19937 rng(5);
  for (int i = 0; i < 5; ++i) {
    const Rigid3 T = RandomView(rng, 0.3, 0.6);
    const auto px = TrueCorners(T, K, 0.03);
    MarkerCorners c;
    for (int k = 0; k < 4; ++k) c[k] = px[k];
    const Rigid3 est = SolveMarkerPose(c, 0.03, K);
    // IPPE is analytic: exact corners give the pose to round-off.
    EXPECT_LT(TranslationError(est, T), 1e-9);
    EXPECT_LT(RotationError(est, T), 1e-7);
  }
}

TEST(MarkerDetectionTest, UndistortInvertsProjection) {
  ColorIntrinsics K;
  K.distortion = {0.12, -0.25, 0.001, -0.0015, 0.1};
  std::vector<Eigen::Vector3d> p = {{0.1, -0.05, 0.3}, {-0.12, 0.09, 0.35}};
  const auto px = ProjectPoints(p, K);
  const auto n = UndistortToNormalized(px, K);
  for (size_t i = 0; i < p.size(); ++i)
    EXPECT_LT((n[i] - p[i].head<2>() / p[i].z()).norm(), 1e-12);
}

TEST(MarkerDetectionTest, EdgeLinesSurviveAPartlyOccludedEdge) {
  // A 3 px wide grey smudge on the paper against the middle of edge 0 (it
  // must not cut the black border, or ArUco loses the marker): the edge fit
  // drops those pixels (robust refit) instead of bending the line.
  const ColorIntrinsics K;
  std::mt19937 rng(77);
  const Rigid3 T = RandomView(rng, 0.3, 0.4);
  cv::Mat img = RenderMarkers(K, T, 0.030, {{0, {0, 0}}}, 1.0, 2.0, rng);
  const auto truth = TrueCorners(T, K, 0.030);
  const Eigen::Vector2d mid = 0.5 * (truth[0] + truth[1]);
  const Eigen::Vector2d along = (truth[1] - truth[0]).normalized();
  const Eigen::Vector2d across(-along.y(), along.x());
  // Outward normal of edge 0: away from the marker centre.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& c : truth) centre += 0.25 * c;
  const Eigen::Vector2d out =
      across.dot(mid - centre) > 0 ? across : Eigen::Vector2d(-across);
  const Eigen::Vector2d a = mid + 0.1 * (truth[1] - truth[0]) + 1.5 * out;
  const Eigen::Vector2d b = mid + 0.1 * (truth[1] - truth[0]) + 10 * out;
  cv::line(img, cv::Point(std::lround(a.x()), std::lround(a.y())),
           cv::Point(std::lround(b.x()), std::lround(b.y())), cv::Scalar(150),
           3);
  const MarkerDetection det = DetectMarker(img, BoardMarker(), K);
  ASSERT_TRUE(det.found);
  ASSERT_TRUE(det.edge_refined);
  double err = 0;
  for (int k = 0; k < 4; ++k) err += (det.corners_px[k] - truth[k]).norm() / 4;
  // Unoccluded views reach ~0.02 px; the occlusion costs ~10 % of one edge.
  EXPECT_LT(err, 0.06);
}

TEST(DotDetectionTest, CentroidOfBlurredDotWithLineThroughIt) {
  // A 7 px wide dark dot at a sub-pixel centre, a 1.2 px printed line
  // through it (as on the board's printed circle), blur 1 px, noise 2.
  const Eigen::Vector2d centre(20.37, 19.81);
  const Eigen::Vector2d line_dir = Eigen::Vector2d(1, 0.3).normalized();
  constexpr int ss = 8;
  cv::Mat acc(40, 40, CV_64F);
  for (int v = 0; v < 40; ++v)
    for (int u = 0; u < 40; ++u) {
      double sum = 0;
      for (int a = 0; a < ss; ++a)
        for (int b = 0; b < ss; ++b) {
          const Eigen::Vector2d p(u - 0.5 + (b + 0.5) / ss,
                                  v - 0.5 + (a + 0.5) / ss);
          const Eigen::Vector2d d = p - centre;
          const double across =
              std::abs(d.x() * line_dir.y() - d.y() * line_dir.x());
          sum += (d.norm() <= 3.5 || across <= 0.6) ? 20 : 230;
        }
      acc.at<double>(v, u) = sum / (ss * ss);
    }
  cv::GaussianBlur(acc, acc, cv::Size(0, 0), 1.0);
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0, 2);
  cv::Mat img(40, 40, CV_8U);
  for (int v = 0; v < 40; ++v)
    for (int u = 0; u < 40; ++u)
      img.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(
          std::lround(acc.at<double>(v, u) + noise(rng)));
  // Predictions 2 px off in different directions; one far off (no dot).
  const auto found = DetectDotCentres(
      img,
      {centre + Eigen::Vector2d(2, 0), centre + Eigen::Vector2d(-1.2, 1.5),
       Eigen::Vector2d(5, 34)},
      {8.0, 8.0, 3.0});
  ASSERT_EQ(found.size(), 2u);
  for (const auto& [index, px] : found) {
    EXPECT_LT(index, 2);
    // Noise 2 on ~40 dark px moves the centroid by ~0.01 px; 0.05 px
    // leaves room for the renderer's 1/8 px sampling.
    EXPECT_LT((px - centre).norm(), 0.05) << index;
  }
}

}  // namespace
}  // namespace touchcal
