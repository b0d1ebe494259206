#include "touchcal/target.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "tests/test_util.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/input_checks.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"

namespace touchcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// ---- A renderer independent of the detector -------------------------------
// A board bitmap (OpenCV's own drawing for ChArUco and ArUco grids, our own
// for the chessboard) is mapped into the image by the exact homography of a
// known pose: bitmap pixel -> board (matrix A, exact because every square
// and marker edge falls on a bitmap pixel edge) -> image (K [r1 r2 t]). The
// image is rendered at 4x4 samples per pixel and box-filtered (area
// integration), then blurred (sigma 0.7 px) and given Gaussian noise
// (sigma 2 grey levels). No lens distortion: the map stays a homography.

ColorIntrinsics TestCamera() {
  ColorIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = 615.0;
  K.fy = 612.0;
  K.cx = 318.5;
  K.cy = 243.0;
  return K;
}

// Pose of a board whose centre (board frame) is at p_centre_in_camera, seen
// from its printed side: board x along camera x, board y against camera y
// (z towards the camera), then tilted about the board's x and y axes and
// rolled about its z axis.
Rigid3 BoardPose(const Eigen::Vector3d& centre_in_board,
                 const Eigen::Vector3d& p_centre_in_camera, double tilt_x,
                 double tilt_y, double roll) {
  const Eigen::Matrix3d facing =
      Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d R =
      facing * Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
      Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ());
  return Rigid3(R, p_centre_in_camera - R * centre_in_board);
}

struct Bitmap {
  cv::Mat image;      // 8-bit, 0 = ink, 255 = paper
  Eigen::Matrix3d A;  // bitmap pixel (u, v, 1), centres at integers -> board
  Eigen::Vector3d centre_in_board;
};

cv::Mat Render(const Bitmap& bitmap, const Rigid3& T_camera_board,
               const ColorIntrinsics& K, std::mt19937& rng) {
  constexpr int ss = 4;
  const Eigen::Matrix3d R = T_camera_board.rotation();
  Eigen::Matrix3d P;
  P.col(0) = R.col(0);
  P.col(1) = R.col(1);
  P.col(2) = T_camera_board.t;
  Eigen::Matrix3d Km;
  Km << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
  // Sub-sample (X, Y) of pixel (x, y): X = ss x + (ss - 1) / 2.
  Eigen::Matrix3d S;
  S << ss, 0, 0.5 * (ss - 1), 0, ss, 0.5 * (ss - 1), 0, 0, 1;
  const Eigen::Matrix3d H = S * Km * P * bitmap.A;
  cv::Mat Hcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Hcv.at<double>(r, c) = H(r, c);
  cv::Mat src;
  bitmap.image.convertTo(src, CV_32F, 200.0 / 255.0,
                         25.0);  // ink 25, paper 225
  cv::Mat hi, img;
  cv::warpPerspective(src, hi, Hcv, cv::Size(K.width * ss, K.height * ss),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(140));
  cv::resize(hi, img, cv::Size(K.width, K.height), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  std::normal_distribution<float> noise(0.f, 2.f);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<float>(y, x) += noise(rng);
  cv::Mat out;
  img.convertTo(out, CV_8U);
  return out;
}

// Chessboard of (nx + 1) x (ny + 1) squares of K px, square (0, 0) (the one
// diagonally outside corner 0) dark, and a white margin of one square.
Bitmap ChessboardBitmap(int nx, int ny, double square) {
  constexpr int k = 100, m = 100;
  Bitmap b;
  b.image = cv::Mat((ny + 1) * k + 2 * m, (nx + 1) * k + 2 * m, CV_8U,
                    cv::Scalar(255));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      if ((i + j) % 2 == 0)
        b.image(cv::Rect(m + i * k, m + j * k, k, k)).setTo(0);
  // Corner (c, r) is at pixel edge (m + (c + 1) k, m + (r + 1) k), i.e. at
  // u = that - 0.5 in pixel-centre coordinates; board (c s, -r s).
  const double f = square / k;
  b.A << f, 0, (0.5 - m - k) * f, 0, -f, -(0.5 - m - k) * f, 0, 0, 1;
  b.centre_in_board =
      Eigen::Vector3d(0.5 * (nx - 1) * square, -0.5 * (ny - 1) * square, 0);
  return b;
}

// A board drawn by OpenCV in pixel units (1 unit = 1 px) with a margin;
// touchcal's frame has y up from the bottom of the drawn board.
Eigen::Matrix3d YUpBoardFromBitmap(double metres_per_px, int margin,
                                   double height) {
  // x = (u + 0.5 - margin) mpp, y = height - (v + 0.5 - margin) mpp.
  Eigen::Matrix3d A;
  A << metres_per_px, 0, (0.5 - margin) * metres_per_px, 0, -metres_per_px,
      height - (0.5 - margin) * metres_per_px, 0, 0, 1;
  return A;
}

// ChArUco: 100 px squares, markers 60 px (integer margins inside squares).
Bitmap CharucoBitmap(const Target& t) {
  constexpr int k = 100, m = 100;
  auto board = cv::aruco::CharucoBoard::create(
      t.nx, t.ny, float(k), float(k * t.marker / t.square),
      cv::aruco::getPredefinedDictionary(ArucoDictionaryId(t.dictionary)));
  for (size_t i = 0; i < board->ids.size(); ++i)
    board->ids[i] = t.first_id + int(i);
  Bitmap b;
  board->draw(cv::Size(t.nx * k + 2 * m, t.ny * k + 2 * m), b.image, m, 1);
  b.A = YUpBoardFromBitmap(t.square / k, m, t.ny * t.square);
  b.centre_in_board =
      Eigen::Vector3d(0.5 * t.nx * t.square, 0.5 * t.ny * t.square, 0);
  return b;
}

// ArUco grid: markers 80 px, separation 20 px.
Bitmap GridBitmap(const Target& t) {
  constexpr int mk = 80, sep = 20, m = 60;
  auto board = cv::aruco::GridBoard::create(
      t.nx, t.ny, float(mk), float(sep),
      cv::aruco::getPredefinedDictionary(ArucoDictionaryId(t.dictionary)),
      t.first_id);
  const int w = t.nx * mk + (t.nx - 1) * sep, h = t.ny * mk + (t.ny - 1) * sep;
  Bitmap b;
  board->draw(cv::Size(w + 2 * m, h + 2 * m), b.image, m, 1);
  const double f = t.marker / mk;
  b.A = YUpBoardFromBitmap(f, m, h * f);
  b.centre_in_board = Eigen::Vector3d(0.5 * w * f, 0.5 * h * f, 0);
  return b;
}

Bitmap MarkerBitmap(const Marker& marker) {
  constexpr int cell = 40, m = 120;
  const auto dict =
      cv::aruco::getPredefinedDictionary(ArucoDictionaryId(marker.dictionary));
  const int side = (dict->markerSize + 2) * cell;
  cv::Mat tag;
  cv::aruco::drawMarker(dict, marker.id, side, tag, 1);
  Bitmap b;
  b.image = cv::Mat(side + 2 * m, side + 2 * m, CV_8U, cv::Scalar(255));
  tag.copyTo(b.image(cv::Rect(m, m, side, side)));
  const double f = marker.size / side, h = 0.5 * marker.size;
  b.A << f, 0, (0.5 - m) * f - h, 0, -f, h - (0.5 - m) * f, 0, 0, 1;
  b.centre_in_board = Eigen::Vector3d::Zero();
  return b;
}

Board ChessboardBoard(int nx, int ny, double square) {
  Board b;
  b.target.type = "chessboard";
  b.target.nx = nx;
  b.target.ny = ny;
  b.target.square = square;
  return b;
}

Board CharucoBoard(int nx, int ny, double square, double marker,
                   const std::string& dict, int first_id) {
  Board b;
  b.target.type = "charuco";
  b.target.nx = nx;
  b.target.ny = ny;
  b.target.square = square;
  b.target.marker = marker;
  b.target.dictionary = dict;
  b.target.first_id = first_id;
  return b;
}

Board GridBoard(int nx, int ny, double marker, double separation,
                const std::string& dict, int first_id) {
  Board b;
  b.target.type = "aruco-grid";
  b.target.nx = nx;
  b.target.ny = ny;
  b.target.marker = marker;
  b.target.separation = separation;
  b.target.dictionary = dict;
  b.target.first_id = first_id;
  return b;
}

double PixelRms(const std::vector<TargetPoint>& points, const Rigid3& T,
                const ColorIntrinsics& K) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : points) p.push_back(T * q.p_board);
  const auto px = ProjectPoints(p, K);
  double sum = 0;
  for (size_t i = 0; i < px.size(); ++i)
    sum += (px[i] - points[i].px).squaredNorm();
  return std::sqrt(sum / std::max<size_t>(1, px.size()));
}

bool HasWarning(const TargetDetection& d, const std::string& part) {
  for (const auto& w : d.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

struct Accuracy {
  double rms_px = 0, max_t_mm = 0, max_r_deg = 0;
  int found = 0, points = 0, warnings = 0;
};

// Renders the board in several poses (fixed seed), detects it and compares
// pixels and pose with the truth.
Accuracy Measure(const Board& board, const Bitmap& bitmap, double distance,
                 const TargetDetectionOptions& options, unsigned seed,
                 int views = 6) {
  const ColorIntrinsics K = TestCamera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tilt(-35 * kDeg, 35 * kDeg);
  std::uniform_real_distribution<double> roll(-25 * kDeg, 25 * kDeg);
  std::uniform_real_distribution<double> shift(-0.03, 0.03);
  Accuracy a;
  double sum_sq = 0;
  for (int v = 0; v < views; ++v) {
    const Rigid3 T = BoardPose(
        bitmap.centre_in_board,
        Eigen::Vector3d(shift(rng), shift(rng), distance + shift(rng)),
        tilt(rng), tilt(rng), roll(rng));
    const cv::Mat img = Render(bitmap, T, K, rng);
    const TargetDetection d = DetectTarget(img, board, K, options);
    a.warnings += d.warnings.size();
    if (!d.found) continue;
    ++a.found;
    const double rms = PixelRms(d.points, T, K);
    sum_sq += rms * rms * d.points.size();
    a.points += d.points.size();
    const Rigid3 est = SolveTargetPose(d.points, K);
    a.max_t_mm = std::max(a.max_t_mm, 1e3 * TranslationError(est, T));
    a.max_r_deg = std::max(a.max_r_deg, RotationError(est, T) / kDeg);
  }
  a.rms_px = std::sqrt(sum_sq / std::max(1, a.points));
  return a;
}

void Print(const char* name, const Accuracy& a, int views) {
  std::printf(
      "%-34s found %d/%d, corner RMS %.3f px, pose max %.2f mm %.3f deg\n",
      name, a.found, views, a.rms_px, a.max_t_mm, a.max_r_deg);
}

// ---- Model points and frames -----------------------------------------------

TEST(TargetModel, ChessboardCornersFollowTheSessionFrame) {
  const auto pts = TargetModelPoints(ChessboardBoard(9, 6, 0.0236));
  ASSERT_EQ(pts.size(), 54u);
  EXPECT_EQ(pts[10].id, 10);  // column 1, row 1
  EXPECT_NEAR(pts[10].p_board.x(), 0.0236, 1e-12);
  EXPECT_NEAR(pts[10].p_board.y(), -0.0236, 1e-12);
  EXPECT_NEAR(pts[53].p_board.x(), 8 * 0.0236, 1e-12);
  EXPECT_NEAR(pts[53].p_board.y(), -5 * 0.0236, 1e-12);
}

TEST(TargetModel, MarkerIsItsFourCorners) {
  Board b;
  b.marker.size = 0.04;
  const auto pts = TargetModelPoints(b);
  const auto corners = MarkerCornersInBoard(0.04);
  ASSERT_EQ(pts.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(pts[k].id, k);
    EXPECT_EQ((pts[k].p_board - corners[k]).norm(), 0.0);
  }
}

// touchcal's ChArUco / grid points are OpenCV's with y measured up from the
// bottom of the drawn board; OpenCV 4.6 itself measures y down from the top.
TEST(TargetModel, CharucoAndGridAreOpenCvPointsWithYUp) {
  const Board charuco = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 3);
  auto cv_charuco = cv::aruco::CharucoBoard::create(
      5, 7, 0.03f, 0.018f,
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100));
  const auto pc = TargetModelPoints(charuco);
  ASSERT_EQ(pc.size(), cv_charuco->chessboardCorners.size());
  const bool y_down =
      cv_charuco->objPoints[0][0].y < cv_charuco->objPoints[0][3].y;
  std::printf("OpenCV %s: board y axis points %s the drawn board\n", CV_VERSION,
              y_down ? "down" : "up");
  for (const auto& p : pc) {
    const cv::Point3f q = cv_charuco->chessboardCorners[p.id];
    EXPECT_NEAR(p.p_board.x(), q.x, 1e-6);
    EXPECT_NEAR(p.p_board.y(), y_down ? 0.21 - q.y : q.y, 1e-6);
    EXPECT_EQ(p.p_board.z(), 0.0);
  }
  // Corner ids follow OpenCV; in touchcal's frame all are inside the board.
  for (const auto& p : pc) {
    EXPECT_GT(p.p_board.y(), 0.0);
    EXPECT_LT(p.p_board.y(), 0.21);
  }

  const Board grid = GridBoard(4, 3, 0.04, 0.01, "DICT_4X4_50", 5);
  auto cv_grid = cv::aruco::GridBoard::create(
      4, 3, 0.04f, 0.01f,
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), 5);
  const auto pg = TargetModelPoints(grid);
  ASSERT_EQ(pg.size(), 48u);
  EXPECT_EQ(pg.front().id, 5 * 4);
  EXPECT_EQ(pg.back().id, 16 * 4 + 3);
  for (const auto& p : pg) {
    const cv::Point3f q = cv_grid->objPoints[p.id / 4 - 5][p.id % 4];
    EXPECT_NEAR(p.p_board.x(), q.x, 1e-6);
    EXPECT_NEAR(p.p_board.y(), y_down ? 0.14 - q.y : q.y, 1e-6);
  }
  // Marker first_id (top-left as drawn): corner 0 at the board's top-left.
  EXPECT_NEAR(pg.front().p_board.x(), 0.0, 1e-7);
  EXPECT_NEAR(pg.front().p_board.y(), 0.14, 1e-7);
}

TEST(TargetModel, BadTargetsAreInputErrors) {
  Board b = ChessboardBoard(9, 6, 0.02);
  b.target.type = "circles";
  EXPECT_THROW(TargetModelPoints(b), InputError);
  Board c = CharucoBoard(5, 7, 0.03, 0.018, "DICT_NOPE", 0);
  EXPECT_THROW(TargetModelPoints(c), InputError);
  EXPECT_THROW(DetectMarkerIds(cv::Mat(10, 10, CV_8U), "DICT_NOPE"),
               InputError);
}

// The renderer is exact only if OpenCV's drawing puts squares and markers
// on whole pixels where we assume: check a few bitmap pixels.
TEST(TargetRender, OpenCvDrawingIsPixelExact) {
  const Board b = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 0);
  const Bitmap bm = CharucoBitmap(b.target);
  // Top-left square (columns 100..199, rows 100..199) is black in 4.6 (7
  // rows: also before 4.6); the next square is white with its marker's
  // black border from column 220.
  EXPECT_EQ(bm.image.at<uint8_t>(100, 100), 0);
  EXPECT_EQ(bm.image.at<uint8_t>(199, 199), 0);
  EXPECT_EQ(bm.image.at<uint8_t>(99, 150), 255);
  EXPECT_EQ(bm.image.at<uint8_t>(150, 219), 255);
  EXPECT_EQ(bm.image.at<uint8_t>(150, 220), 0);
  EXPECT_EQ(bm.image.at<uint8_t>(150, 279), 0);
  EXPECT_EQ(bm.image.at<uint8_t>(150, 280), 255);
  // A maps the square edge u = 199.5 to x = 1 square, v = 199.5 to y = 6.
  const Eigen::Vector3d p = bm.A * Eigen::Vector3d(199.5, 199.5, 1);
  EXPECT_NEAR(p.x(), 0.03, 1e-12);
  EXPECT_NEAR(p.y(), 0.18, 1e-12);

  const Board g = GridBoard(4, 3, 0.04, 0.01, "DICT_4X4_50", 0);
  const Bitmap gm = GridBitmap(g.target);
  EXPECT_EQ(gm.image.at<uint8_t>(59, 59), 255);
  EXPECT_EQ(gm.image.at<uint8_t>(60, 60), 0);  // marker 0's border
  EXPECT_EQ(gm.image.at<uint8_t>(60, 139), 0);
  EXPECT_EQ(gm.image.at<uint8_t>(60, 140), 255);  // separation
  EXPECT_EQ(gm.image.at<uint8_t>(60, 160), 0);    // marker 1
}

// OpenCV 4.6's own board pose has z into the board (y down); touchcal's has z
// out of it: T_camera_board46 = T_camera_board * F with
// F: (x, y, z) -> (x, H - y, -z).
TEST(TargetFrame, ZPointsTowardsTheCameraUnlikeOpenCv46) {
  const ColorIntrinsics K = TestCamera();
  std::mt19937 rng(7);
  const Board b = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 0);
  const Bitmap bm = CharucoBitmap(b.target);
  const Rigid3 T = BoardPose(bm.centre_in_board, {0.01, 0.0, 0.45}, 20 * kDeg,
                             -15 * kDeg, 10 * kDeg);
  const cv::Mat img = Render(bm, T, K, rng);
  const TargetDetection d = DetectTarget(img, b, K);
  ASSERT_TRUE(d.found);
  const Rigid3 ours = SolveTargetPose(d.points, K);
  // Board +z seen from the camera: towards it (negative camera z).
  EXPECT_LT(ours.rotation()(2, 2), -0.5);
  EXPECT_LT(TranslationError(ours, T), 2e-3);

  auto cvb = cv::aruco::CharucoBoard::create(
      5, 7, 0.03f, 0.018f,
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100));
  std::vector<cv::Point2f> px;
  std::vector<int> ids;
  for (const auto& p : d.points) {
    px.emplace_back(p.px.x(), p.px.y());
    ids.push_back(p.id);
  }
  cv::Vec3d rvec, tvec;
  ASSERT_TRUE(cv::aruco::estimatePoseCharucoBoard(
      px, ids, cvb, K.CameraMatrix(), K.DistortionCoeffs(), rvec, tvec));
  const Rigid3 T46 =
      Rigid3::FromRotationVector(Eigen::Vector3d(rvec[0], rvec[1], rvec[2]),
                                 Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
  if (cvb->objPoints[0][0].y < cvb->objPoints[0][3].y) {  // 4.6 layout
    EXPECT_GT(T46.rotation()(2, 2), 0.5);  // OpenCV 4.6: z into the board
    const Rigid3 F(Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()),
                   Eigen::Vector3d(0, 0.21, 0));
    EXPECT_LT(TranslationError(T46, ours * F), 1e-3);
    EXPECT_LT(RotationError(T46, ours * F), 0.2 * kDeg);
  } else {
    EXPECT_LT(TranslationError(T46, ours), 1e-3);
  }
}

// ---- Synthetic accuracy -----------------------------------------------------

// Bounds (all targets): corners from a sharp board under 0.7 px blur and 2
// grey levels of noise are good to ~0.1 px; 0.3 px RMS leaves margin for
// the blurred far side of a 35-degree tilt. Pose at ~0.45 m: 0.1 px over a
// board of ~250 px moves the depth by ~0.45 m * 0.1 / 250 * a few = ~1 mm;
// 3 mm and 0.5 deg bound the worst of six views.
TEST(TargetSynthetic, ChessboardBothDetectorsAreSubPixel) {
  const Board b = ChessboardBoard(9, 6, 0.025);
  const Bitmap bm = ChessboardBitmap(9, 6, 0.025);
  TargetDetectionOptions classic, sb;
  sb.chessboard_detector = "sb";
  const Accuracy ac = Measure(b, bm, 0.5, classic, 11);
  const Accuracy as = Measure(b, bm, 0.5, sb, 11);
  Print("chessboard 9x6 classic+cornerSubPix", ac, 6);
  Print("chessboard 9x6 findChessboardCornersSB", as, 6);
  for (const Accuracy& a : {ac, as}) {
    EXPECT_EQ(a.found, 6);
    EXPECT_EQ(a.warnings, 0);
    EXPECT_LT(a.rms_px, 0.3);
    EXPECT_LT(a.max_t_mm, 3.0);
    EXPECT_LT(a.max_r_deg, 0.5);
  }
}

// Observe() on a chessboard session: the view's points are in
// target_points, corners_px (the single marker's) stays unset (NaN), every
// reader goes through ImagePoints, and the input checks accept the view
// (they used to read corners_px, uninitialised for these targets, and
// refused the session: "a detected corner is not finite").
TEST(TargetObserve, ChessboardViewLeavesMarkerCornersUnset) {
  const Bitmap bm = ChessboardBitmap(9, 6, 0.025);
  Session session;
  session.board = ChessboardBoard(9, 6, 0.025);
  Camera camera;
  camera.color = TestCamera();
  session.camera = camera;
  TempDir dir;
  session.dir = dir.path();
  std::filesystem::create_directories(dir.path() / "color");
  std::mt19937 rng(21);
  for (int i = 0; i < 2; ++i) {
    const Rigid3 T =
        BoardPose(bm.centre_in_board, Eigen::Vector3d(0.01 * i, 0, 0.5),
                  (10 + 10 * i) * kDeg, -8 * kDeg, 5 * kDeg);
    View v;
    v.color = "color/00" + std::to_string(i) + ".png";
    ASSERT_TRUE(cv::imwrite((dir.path() / v.color).string(),
                            Render(bm, T, camera.color, rng)));
    session.views.push_back(v);
  }
  const Observations obs = Observe(session);
  ASSERT_EQ(obs.views.size(), 2u);
  for (const ViewObservations& v : obs.views) {
    ASSERT_TRUE(v.marker_found) << "view " << v.view_index;
    EXPECT_EQ(v.target_points.size(), 54u);
    for (const Eigen::Vector2d& c : v.corners_px)
      EXPECT_TRUE(c.array().isNaN().all()) << "view " << v.view_index;
    const std::vector<TargetPoint> points = ImagePoints(obs.board, v);
    ASSERT_EQ(points.size(), v.target_points.size());
    for (const TargetPoint& p : points) EXPECT_TRUE(p.px.allFinite());
  }
  // No arms: the checks stop at "nothing to calibrate" at the latest, never
  // at the corners.
  try {
    CheckObservations(obs, "closed-form");
  } catch (const CalibrationError& e) {
    EXPECT_EQ(std::string(e.what()).find("not finite"), std::string::npos)
        << e.what();
  }
  // A non-finite chessboard point is still caught.
  Observations bad = obs;
  bad.views[1].target_points[7].px.x() = std::nan("");
  try {
    CheckObservations(bad, "closed-form");
    ADD_FAILURE() << "no error";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("view 1: a detected corner is not "
                                         "finite"),
              std::string::npos)
        << e.what();
  }
}

TEST(TargetSynthetic, CharucoIsSubPixel) {
  const Board b = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 0);
  const Bitmap bm = CharucoBitmap(b.target);
  TargetDetectionOptions none, subpix;
  subpix.charuco_marker_refinement = "subpix";
  const Accuracy an = Measure(b, bm, 0.45, none, 21);
  const Accuracy as = Measure(b, bm, 0.45, subpix, 21);
  Print("charuco 5x7 markers unrefined", an, 6);
  Print("charuco 5x7 markers subpix", as, 6);
  for (const Accuracy& a : {an, as}) {
    EXPECT_EQ(a.found, 6);
    EXPECT_EQ(a.warnings, 0);
    EXPECT_GE(a.points, 6 * 20);  // most of the 24 corners in every view
    EXPECT_LT(a.rms_px, 0.3);
    EXPECT_LT(a.max_t_mm, 3.0);
    EXPECT_LT(a.max_r_deg, 0.5);
  }
}

// A board printed with other marker ids (first_id) is found only with them.
TEST(TargetSynthetic, CharucoFirstIdIsHonoured) {
  const Board b = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 40);
  const Bitmap bm = CharucoBitmap(b.target);
  const Accuracy a = Measure(b, bm, 0.45, {}, 23, 2);
  EXPECT_EQ(a.found, 2);
  EXPECT_LT(a.rms_px, 0.3);
  const ColorIntrinsics K = TestCamera();
  std::mt19937 rng(5);
  const cv::Mat img = Render(
      bm, BoardPose(bm.centre_in_board, {0, 0, 0.45}, 0.2, 0.1, 0.1), K, rng);
  const Board wrong = CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 0);
  EXPECT_FALSE(DetectTarget(img, wrong, K).found);
}

TEST(TargetSynthetic, GridIsSubPixel) {
  const Board b = GridBoard(4, 3, 0.04, 0.01, "DICT_4X4_50", 5);
  const Bitmap bm = GridBitmap(b.target);
  TargetDetectionOptions subpix, none, edges;
  subpix.grid_marker_refinement = "subpix";
  none.grid_marker_refinement = "none";
  edges.grid_marker_refinement = "edge-lines";  // the default
  const Accuracy as = Measure(b, bm, 0.5, subpix, 31);
  const Accuracy an = Measure(b, bm, 0.5, none, 31);
  const Accuracy ae = Measure(b, bm, 0.5, edges, 31);
  Print("aruco grid 4x3 subpix (0.6 cell window)", as, 6);
  Print("aruco grid 4x3 unrefined", an, 6);
  Print("aruco grid 4x3 subpix + edge lines", ae, 6);
  // Edge lines remove the inward bias of the sub-pixel corners.
  EXPECT_LT(ae.rms_px, as.rms_px);
  for (const Accuracy& a : {as, ae}) {
    EXPECT_EQ(a.found, 6);
    EXPECT_EQ(a.warnings, 0);
    EXPECT_EQ(a.points, 6 * 48);
    EXPECT_LT(a.rms_px, 0.3);
    EXPECT_LT(a.max_t_mm, 3.0);
    EXPECT_LT(a.max_r_deg, 0.5);
  }
}

TEST(TargetSynthetic, SingleMarkerAndAprilTag) {
  for (const std::string dict : {"DICT_4X4_50", "DICT_APRILTAG_36h11"}) {
    Board b;
    b.marker.dictionary = dict;
    b.marker.id = 3;
    b.marker.size = 0.05;
    const Bitmap bm = MarkerBitmap(b.marker);
    const Accuracy a = Measure(b, bm, 0.4, {}, 41, 4);
    Print(("single marker " + dict).c_str(), a, 4);
    EXPECT_EQ(a.found, 4);
    EXPECT_EQ(a.points, 16);
    EXPECT_LT(a.rms_px, 0.3);
    // Four corners of a 50 mm marker (~75 px): depth is less well fixed.
    EXPECT_LT(a.max_t_mm, 6.0);
    EXPECT_LT(a.max_r_deg, 3.0);
  }
  // DetectMarkerIds sees the AprilTag's id.
  const ColorIntrinsics K = TestCamera();
  Marker tag;
  tag.dictionary = "DICT_APRILTAG_36h11";
  tag.id = 17;
  tag.size = 0.05;
  std::mt19937 rng(3);
  const cv::Mat img = Render(
      MarkerBitmap(tag),
      BoardPose(Eigen::Vector3d::Zero(), {0, 0, 0.4}, 0.2, 0, 0), K, rng);
  EXPECT_EQ(DetectMarkerIds(img, "DICT_APRILTAG_36h11"), std::vector<int>{17});
}

// The half-turn ambiguity: whatever the board's roll in the image, the
// chessboard frame must be the one printed (dark square at corner 0).
TEST(TargetSynthetic, ChessboardFrameSurvivesAnyRoll) {
  const ColorIntrinsics K = TestCamera();
  const Board b = ChessboardBoard(9, 6, 0.025);
  const Bitmap bm = ChessboardBitmap(9, 6, 0.025);
  std::mt19937 rng(51);
  int opencv_flipped = 0;
  for (const std::string detector : {"classic", "sb"}) {
    TargetDetectionOptions options;
    options.chessboard_detector = detector;
    const int step = detector == "sb" ? 90 : 60;  // SB is the slower one
    for (int roll_deg = 0; roll_deg < 360; roll_deg += step) {
      const Rigid3 T = BoardPose(bm.centre_in_board, {0.0, 0.01, 0.5},
                                 15 * kDeg, -10 * kDeg, roll_deg * kDeg);
      const cv::Mat img = Render(bm, T, K, rng);
      const TargetDetection d = DetectTarget(img, b, K, options);
      ASSERT_TRUE(d.found) << detector << " roll " << roll_deg;
      EXPECT_FALSE(HasWarning(d, "half turn"));
      const Rigid3 est = SolveTargetPose(d.points, K);
      EXPECT_LT(TranslationError(est, T), 3e-3)
          << detector << " roll " << roll_deg;
      EXPECT_LT(RotationError(est, T), 0.5 * kDeg)
          << detector << " roll " << roll_deg;
      // How often OpenCV's raw order starts at the other end.
      std::vector<cv::Point2f> raw;
      const bool ok =
          detector == "sb"
              ? cv::findChessboardCornersSB(img, cv::Size(9, 6), raw)
              : cv::findChessboardCorners(img, cv::Size(9, 6), raw);
      if (ok &&
          cv::norm(raw.front() - cv::Point2f(d.points.front().px.x(),
                                             d.points.front().px.y())) > 20)
        ++opencv_flipped;
    }
  }
  std::printf(
      "OpenCV's own corner 0 was at another corner in %d of 10 "
      "views\n",
      opencv_flipped);
  // Otherwise this test would not exercise the fix.
  EXPECT_GT(opencv_flipped, 0);
}

TEST(TargetSynthetic, SymmetricChessboardWarns) {
  const ColorIntrinsics K = TestCamera();
  const Board b = ChessboardBoard(8, 6, 0.025);
  const Bitmap bm = ChessboardBitmap(8, 6, 0.025);
  std::mt19937 rng(61);
  const Rigid3 T = BoardPose(bm.centre_in_board, {0, 0, 0.5}, 0.2, -0.1, 0.1);
  const TargetDetection d = DetectTarget(Render(bm, T, K, rng), b, K);
  ASSERT_TRUE(d.found);
  EXPECT_TRUE(HasWarning(d, "half turn"));
}

TEST(TargetSynthetic, NotFoundAndDegenerateCases) {
  const ColorIntrinsics K = TestCamera();
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(200));
  for (const Board& b : {ChessboardBoard(9, 6, 0.025),
                         CharucoBoard(5, 7, 0.03, 0.018, "DICT_5X5_100", 0),
                         GridBoard(4, 3, 0.04, 0.01, "DICT_4X4_50", 0)}) {
    const TargetDetection d = DetectTarget(blank, b, K);
    EXPECT_FALSE(d.found);
    EXPECT_TRUE(d.points.empty());
    EXPECT_FALSE(d.warnings.empty());
  }
  EXPECT_FALSE(DetectTarget(cv::Mat(), ChessboardBoard(9, 6, 0.02), K).found);

  // Exact projections give the exact pose; one row of corners (collinear)
  // or three points do not fix a pose.
  std::vector<TargetPoint> pts = TargetModelPoints(ChessboardBoard(9, 6, 0.02));
  const Rigid3 T = BoardPose({0.08, -0.05, 0}, {0, 0, 0.5}, 0.2, 0.1, 0.3);
  for (auto& p : pts) p.px = ProjectPoints({T * p.p_board}, K)[0];
  const Rigid3 est = SolveTargetPose(pts, K);
  EXPECT_LT(TranslationError(est, T), 1e-9);
  EXPECT_LT(RotationError(est, T), 1e-9);
  std::vector<TargetPoint> row(pts.begin(), pts.begin() + 9);  // one row
  EXPECT_THROW(SolveTargetPose(row, K), CalibrationError);
  std::vector<TargetPoint> three = {pts[0], pts[1], pts[9]};
  EXPECT_THROW(SolveTargetPose(three, K), CalibrationError);
}

// ---- Real recordings (../shared/realdata) ----------------------------------

std::filesystem::path RealData() {
  return std::filesystem::path(TOUCHCAL_SOURCE_DIR) / ".." / "shared" /
         "realdata";
}

#define SKIP_WITHOUT_REALDATA()                          \
  if (!std::filesystem::is_directory(RealData()))        \
  GTEST_SKIP() << "no real recordings at " << RealData() \
               << " (the public data sets beside the project checkout)"

cv::Mat ReadGrey(const std::filesystem::path& p) {
  // Colour files are read as BGR and converted, as the session loader does.
  cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(img.empty()) << p;
  return img;
}

ColorIntrinsics Intrinsics(int w, int h, double fx, double fy, double cx,
                           double cy, std::array<double, 5> dist = {}) {
  ColorIntrinsics K;
  K.width = w;
  K.height = h;
  K.fx = fx;
  K.fy = fy;
  K.cx = cx;
  K.cy = cy;
  K.distortion = dist;
  return K;
}

double RelativeError(const Eigen::Vector3d& t, const Eigen::Vector3d& ref) {
  return (t - ref).norm() / ref.norm();
}

// MoveIt's ArUco board test: 4 x 3 markers as MoveIt configures it. The
// reference (0.01490, 0.01231, 0.58609) m is reproduced, but the board in
// the image has 3 markers per row and 4 rows (ids 0 1 2 on the top row):
// with [4, 3] the points do not fit the layout (reprojection RMS ~40 px,
// the "pose" is the board seen edge-on), and touchcal warns. The physical
// layout [3, 4] fits to < 1.5 px.
TEST(TargetRealData, MoveItArucoGrid) {
  SKIP_WITHOUT_REALDATA();
  const cv::Mat img = ReadGrey(RealData() / "moveit-target-images" /
                               "test_aruco_marker_detection.png");
  const ColorIntrinsics K =
      Intrinsics(640, 480, 618.6002197265625, 619.1103515625, 321.9837646484375,
                 241.1459197998047);
  const Eigen::Vector3d t_ref(0.0148984, 0.0123107, 0.58609);
  {
    const Board b = GridBoard(4, 3, 0.0256, 0.0066, "DICT_4X4_250", 0);
    const TargetDetection d = DetectTarget(img, b, K);
    ASSERT_TRUE(d.found);
    EXPECT_EQ(d.points.size(), 48u);
    const Rigid3 T = SolveTargetPose(d.points, K);
    const double err = RelativeError(T.t, t_ref);
    std::printf(
        "moveit aruco grid [4, 3]: t = (%.5f, %.5f, %.5f) m, %.3f %% "
        "from the reference, reprojection RMS %.1f px\n",
        T.t.x(), T.t.y(), T.t.z(), 100 * err, PixelRms(d.points, T, K));
    EXPECT_LE(err, 0.01);  // the acceptance: within 1 %
    EXPECT_TRUE(HasWarning(d, "do not fit the board's layout"));
    // MoveIt used OpenCV's unrefined corners: so does this.
    TargetDetectionOptions unrefined;
    unrefined.grid_marker_refinement = "none";
    const Rigid3 Tn =
        SolveTargetPose(DetectTarget(img, b, K, unrefined).points, K);
    std::printf(
        "moveit aruco grid [4, 3], unrefined corners: %.5f %% from "
        "the reference\n",
        100 * RelativeError(Tn.t, t_ref));
    EXPECT_LE(RelativeError(Tn.t, t_ref), 0.001);
  }
  {
    const Board b = GridBoard(3, 4, 0.0256, 0.0066, "DICT_4X4_250", 0);
    for (const std::string r : {"none", "subpix", "edge-lines"}) {
      TargetDetectionOptions o;
      o.grid_marker_refinement = r;
      const TargetDetection d = DetectTarget(img, b, K, o);
      const Rigid3 T = SolveTargetPose(d.points, K);
      std::printf(
          "moveit aruco grid [3, 4], %-10s: %zu points, RMS %.2f px, "
          "t = (%.5f, %.5f, %.5f)%s\n",
          r.c_str(), d.points.size(), PixelRms(d.points, T, K), T.t.x(),
          T.t.y(), T.t.z(), d.warnings.empty() ? "" : d.warnings[0].c_str());
    }
    const TargetDetection d = DetectTarget(img, b, K);
    ASSERT_TRUE(d.found);
    EXPECT_EQ(d.points.size(), 48u);
    EXPECT_FALSE(HasWarning(d, "layout"));
    const Rigid3 T = SolveTargetPose(d.points, K);
    const double rms = PixelRms(d.points, T, K);
    std::printf(
        "moveit aruco grid [3, 4] (as printed): t = (%.5f, %.5f, "
        "%.5f) m, reprojection RMS %.2f px, board normal in camera "
        "(%.3f, %.3f, %.3f)\n",
        T.t.x(), T.t.y(), T.t.z(), rms, T.rotation()(0, 2), T.rotation()(1, 2),
        T.rotation()(2, 2));
    EXPECT_LT(rms, 1.5);  // a real RealSense image: ~1 px corner noise
    EXPECT_LT(T.rotation()(2, 2), 0);  // printed side towards the camera
  }
}

TEST(TargetRealData, MoveItCharuco) {
  SKIP_WITHOUT_REALDATA();
  const cv::Mat img = ReadGrey(RealData() / "moveit-target-images" /
                               "test_charuco_board_detection.jpg");
  const ColorIntrinsics K = Intrinsics(
      640, 480, 590.6972346, 592.84676713, 322.33104773, 247.40030325,
      {0.15405498, -0.24916842, 0.00350791, -0.00110041, 0.0});
  // MoveIt: 5 x 7 squares, board side 0.1971 m over 7 squares, markers
  // 50/80 of a square.
  const double square = 0.1971 / 7;
  const Board b =
      CharucoBoard(5, 7, square, square * 50 / 80, "DICT_5X5_250", 0);
  const TargetDetection d = DetectTarget(img, b, K);
  ASSERT_TRUE(d.found);
  EXPECT_EQ(d.points.size(), 24u);
  EXPECT_FALSE(HasWarning(d, "layout"));
  const Rigid3 T = SolveTargetPose(d.points, K);
  const Eigen::Vector3d t_ref(0.09752, 0.102848, 0.325596);
  const double err = RelativeError(T.t, t_ref);
  std::printf(
      "moveit charuco: t = (%.5f, %.5f, %.5f) m, %.3f %% from the "
      "reference, reprojection RMS %.2f px\n",
      T.t.x(), T.t.y(), T.t.z(), 100 * err, PixelRms(d.points, T, K));
  EXPECT_LE(err, 0.01);  // the acceptance: within 1 %
  EXPECT_LT(T.rotation()(2, 2), 0);
}

std::vector<double> ReadVisPPose(const std::filesystem::path& p) {
  const YAML::Node n = YAML::LoadFile(p.string());
  std::vector<double> v;
  for (const auto& row : n["data"]) v.push_back(row[0].as<double>());
  return v;
}

// ViSP's eye-in-hand recording: a fixed chessboard seen from a camera on the
// flange. With the recorded flange poses and ViSP's published
// flange -> camera, every image must give the same base -> board transform;
// a flipped board frame would move the origin by the board's diagonal
// (~0.22 m).
TEST(TargetRealData, VispChessboardFrameIsConsistent) {
  SKIP_WITHOUT_REALDATA();
  const auto dir = RealData() / "visp-eye-in-hand";
  const ColorIntrinsics K =
      Intrinsics(640, 480, 607.5931396484375, 607.574951171875,
                 323.46282958984375, 243.25529479980469);
  const Board b = ChessboardBoard(9, 6, 0.0236);
  const Rigid3 T_flange_camera = Rigid3::FromRotationVector(
      {0.001784, 0.009174, 1.581782}, {0.05772, -0.03392, -0.04228});
  std::vector<Rigid3> T_base_board;
  for (int n = 1; n <= 8; ++n) {
    const cv::Mat img =
        ReadGrey(dir / ("franka_image-" + std::to_string(n) + ".png"));
    const TargetDetection d = DetectTarget(img, b, K);
    ASSERT_TRUE(d.found) << "image " << n;
    EXPECT_TRUE(d.warnings.empty()) << d.warnings.front();
    const Rigid3 T_camera_board = SolveTargetPose(d.points, K);
    const auto v =
        ReadVisPPose(dir / ("franka_pose_rPe_" + std::to_string(n) + ".yaml"));
    ASSERT_EQ(v.size(), 6u);
    const Rigid3 T_base_flange =
        Rigid3::FromRotationVector({v[3], v[4], v[5]}, {v[0], v[1], v[2]});
    T_base_board.push_back(T_base_flange * T_flange_camera * T_camera_board);
    std::printf("visp %d: RMS %.2f px, base->board t = (%.4f, %.4f, %.4f)\n", n,
                PixelRms(d.points, T_camera_board, K),
                T_base_board.back().t.x(), T_base_board.back().t.y(),
                T_base_board.back().t.z());
  }
  const Rigid3 mean = AverageTransforms(T_base_board);
  double max_t = 0, max_r = 0;
  for (const auto& T : T_base_board) {
    max_t = std::max(max_t, TranslationError(T, mean));
    max_r = std::max(max_r, RotationError(T, mean));
  }
  // ViSP's frame: same origin (OpenCV's corner 0), y and z reversed.
  const Rigid3 visp = Rigid3::FromRotationVector({2.22636, -2.21392, 0.02072},
                                                 {0.53649, 0.12395, 0.09156});
  const Rigid3 visp_in_ours =
      visp * Rigid3(Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()),
                    Eigen::Vector3d::Zero());
  std::printf(
      "visp base->board spread: max %.1f mm and %.2f deg from the "
      "mean; mean %.2f mm and %.3f deg from ViSP's base->chessboard\n",
      1e3 * max_t, max_r / kDeg, 1e3 * TranslationError(mean, visp),
      RotationError(mean, visp_in_ours) / kDeg);
  // ViSP's own estimate (same origin): a different corner 0 would be
  // ~0.2 m away.
  EXPECT_LT(TranslationError(mean, visp), 0.005);
  EXPECT_LT(RotationError(mean, visp_in_ours), 1 * kDeg);
  // ViSP reports 5.4 mm / 0.46 deg mean residuals for its own calibration
  // on these data (the chain also carries the robot's and the hand-eye
  // errors); a flip would give ~200 mm. 15 mm / 2 deg is a few times their
  // residuals.
  EXPECT_LT(max_t, 0.015);
  EXPECT_LT(max_r, 2 * kDeg);
}

TEST(TargetRealData, IndustrialCalibrationCharuco) {
  SKIP_WITHOUT_REALDATA();
  const auto dir = RealData() / "industrial-calibration-charuco";
  const YAML::Node cal = YAML::LoadFile((dir / "cal_data.yaml").string());
  const YAML::Node finder = cal["target_finder"];
  ASSERT_EQ(finder["type"].as<std::string>(), "CharucoGridTargetFinder");
  ASSERT_EQ(finder["dictionary"].as<int>(), 10);  // cv::aruco::DICT_6X6_250
  // rows x cols of squares: OpenCV's squaresX = cols, squaresY = rows.
  const Board b =
      CharucoBoard(finder["cols"].as<int>(), finder["rows"].as<int>(),
                   finder["chessboard_dim"].as<double>(),
                   finder["aruco_marker_dim"].as<double>(), "DICT_6X6_250", 0);
  const YAML::Node in = cal["intrinsics"];
  const ColorIntrinsics K =
      Intrinsics(1600, 1200, in["fx"].as<double>(), in["fy"].as<double>(),
                 in["cx"].as<double>(), in["cy"].as<double>());
  int found = 0;
  size_t min_points = 1000;
  double worst_rms = 0;
  for (const auto& item : cal["data"]) {
    const cv::Mat img = ReadGrey(dir / item["image"].as<std::string>());
    ASSERT_EQ(img.cols, 1600);
    const TargetDetection d = DetectTarget(img, b, K);
    EXPECT_TRUE(d.found) << item["image"].as<std::string>();
    if (!d.found) continue;
    ++found;
    EXPECT_FALSE(HasWarning(d, "layout"));
    min_points = std::min(min_points, d.points.size());
    const Rigid3 T = SolveTargetPose(d.points, K);
    worst_rms = std::max(worst_rms, PixelRms(d.points, T, K));
    EXPECT_LT(T.rotation()(2, 2), 0);
  }
  std::printf(
      "industrial charuco: %d/16 found, fewest corners %zu of 24, "
      "worst reprojection RMS %.2f px\n",
      found, min_points, worst_rms);
  EXPECT_EQ(found, 16);
  EXPECT_GE(min_points, 12u);  // half the board: enough for a good pose
  EXPECT_LT(worst_rms, 1.5);   // their acceptance for the whole calibration
}

}  // namespace
}  // namespace touchcal
