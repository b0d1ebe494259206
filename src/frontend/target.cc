#include "touchcal/target.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"

namespace touchcal {
namespace {

// ---- Board definitions ------------------------------------------------------
//
// touchcal's frame of a ChArUco or ArUco grid board is OpenCV's classic board
// frame (OpenCV 3.x to 4.5): origin at the bottom-left corner of the board as
// cv::aruco draws it (marker first_id in the top row), x to the right, y up,
// z out of the printed side (towards a camera that sees the board).
// OpenCV 4.6 moved the origin to the top-left corner with y pointing down, so
// its z points into the board. The points are taken from OpenCV's own board
// objects and, when they are in the 4.6 layout, mapped by
//   (x, y, 0) -> (x, H - y, 0),   H = board height (rightBottomBorder.y).
// The ids stay OpenCV's, so they match the ids its detectors return.

std::string Str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

cv::Ptr<cv::aruco::Dictionary> NamedDictionary(const std::string& name,
                                               const std::string& file,
                                               const std::string& field) {
  return ArucoDictionary(name, file, field);
}

void CheckTarget(const Target& t) {
  const std::string field = "board.target";
  auto positive = [&](double v, const char* key) {
    if (!(v > 0) || !std::isfinite(v))
      throw InputError("session.yaml", field + "." + key,
                       "is " + Str(v) + "; expected a positive length in m");
  };
  const int min_count = t.type == "aruco-grid" ? 1 : 2;
  if (t.nx < min_count || t.ny < min_count) {
    throw InputError("session.yaml", field,
                     "counts [" + std::to_string(t.nx) + ", " +
                         std::to_string(t.ny) + "] must each be at least " +
                         std::to_string(min_count));
  }
  if (t.type == "chessboard") {
    positive(t.square, "square");
  } else if (t.type == "charuco") {
    positive(t.square, "square");
    positive(t.marker, "marker");
    if (!(t.marker < t.square))
      throw InputError("session.yaml", field + ".marker",
                       "must be smaller than the square");
  } else if (t.type == "aruco-grid") {
    positive(t.marker, "marker");
    if (!(t.separation >= 0))
      throw InputError("session.yaml", field + ".separation",
                       "is " + Str(t.separation) + "; expected >= 0 m");
  }
  if (t.first_id < 0)
    throw InputError("session.yaml", field + ".first_id", "must be >= 0");
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const Target& t) {
  auto board = cv::aruco::CharucoBoard::create(
      t.nx, t.ny, static_cast<float>(t.square), static_cast<float>(t.marker),
      NamedDictionary(t.dictionary, "session.yaml", "board.target.dictionary"));
  // OpenCV 4.6 numbers the markers from 0; a board printed with other ids
  // only needs its id list shifted (nearestMarkerIdx indexes this list).
  for (size_t i = 0; i < board->ids.size(); ++i)
    board->ids[i] = t.first_id + static_cast<int>(i);
  return board;
}

cv::Ptr<cv::aruco::GridBoard> MakeGridBoard(const Target& t) {
  return cv::aruco::GridBoard::create(
      t.nx, t.ny, static_cast<float>(t.marker),
      static_cast<float>(t.separation),
      NamedDictionary(t.dictionary, "session.yaml", "board.target.dictionary"),
      t.first_id);
}

// True when OpenCV's board points have y pointing down the drawn board (4.6):
// a marker's corner 0 (top-left as drawn) then has a smaller y than its
// corner 3 (bottom-left).
bool OpenCvBoardIsYDown(const cv::aruco::Board& board) {
  return board.objPoints.at(0)[0].y < board.objPoints.at(0)[3].y;
}

Eigen::Vector3d FromOpenCvBoard(const cv::Point3f& p, bool y_down,
                                double height) {
  return Eigen::Vector3d(p.x, y_down ? height - p.y : p.y, 0.0);
}

// Model points keyed by id, for the board types built from OpenCV objects.
std::map<int, Eigen::Vector3d> CharucoModel(
    const cv::aruco::CharucoBoard& board) {
  const bool y_down = OpenCvBoardIsYDown(board);
  const double height = board.rightBottomBorder.y;
  std::map<int, Eigen::Vector3d> model;
  for (size_t i = 0; i < board.chessboardCorners.size(); ++i)
    model[static_cast<int>(i)] =
        FromOpenCvBoard(board.chessboardCorners[i], y_down, height);
  return model;
}

std::map<int, Eigen::Vector3d> GridModel(const cv::aruco::GridBoard& board) {
  const bool y_down = OpenCvBoardIsYDown(board);
  const double height = board.rightBottomBorder.y;
  std::map<int, Eigen::Vector3d> model;
  for (size_t m = 0; m < board.ids.size(); ++m)
    for (int k = 0; k < 4; ++k)
      model[board.ids[m] * 4 + k] =
          FromOpenCvBoard(board.objPoints[m][k], y_down, height);
  return model;
}

// ---- Checks shared by every target --------------------------------------

// Points too few or (nearly) on one line do not fix a planar pose.
std::string DegeneracyProblem(const std::vector<TargetPoint>& points) {
  if (points.size() < 4)
    return std::to_string(points.size()) +
           " target points; at least 4 are needed";
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p.p_board.head<2>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d d = p.p_board.head<2>() - mean;
    cov += d * d.transpose();
  }
  const Eigen::Vector2d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues();
  // Spread across the line below 1e-4 of the spread along it: a pose from
  // these points would be undetermined about the line.
  if (!(ev(0) > 1e-8 * ev(1)) || !(ev(1) > 0))
    return "the " + std::to_string(points.size()) +
           " target points lie on one line";
  return "";
}

// RMS distance (ideal pixels) of the points from the best homography
// board -> undistorted image. A planar board seen by a pinhole camera is
// exactly a homography, so a large value means points that do not fit the
// board's layout (wrong counts, swapped nx/ny, wrong first_id, a stray
// marker).
double HomographyRms(const std::vector<TargetPoint>& points,
                     const ColorIntrinsics& K) {
  std::vector<Eigen::Vector2d> px;
  for (const auto& p : points) px.push_back(p.px);
  const std::vector<Eigen::Vector2d> n = UndistortToNormalized(px, K);
  std::vector<cv::Point2d> src, dst;
  for (size_t i = 0; i < points.size(); ++i) {
    src.emplace_back(points[i].p_board.x(), points[i].p_board.y());
    dst.emplace_back(K.fx * n[i].x() + K.cx, K.fy * n[i].y() + K.cy);
  }
  const cv::Mat H = cv::findHomography(src, dst, 0);
  if (H.empty()) return std::numeric_limits<double>::infinity();
  std::vector<cv::Point2d> mapped;
  cv::perspectiveTransform(src, mapped, H);
  double sum = 0;
  for (size_t i = 0; i < src.size(); ++i)
    sum += std::pow(cv::norm(mapped[i] - dst[i]), 2);
  return std::sqrt(sum / static_cast<double>(src.size()));
}

// ---- Chessboard ---------------------------------------------------------

double Bilinear(const cv::Mat& grey, double x, double y) {
  x = std::clamp(x, 0.0, grey.cols - 1.001);
  y = std::clamp(y, 0.0, grey.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  auto at = [&](int yy, int xx) {
    return static_cast<double>(grey.at<uint8_t>(yy, xx));
  };
  return (1 - ay) * ((1 - ax) * at(y0, x0) + ax * at(y0, x0 + 1)) +
         ay * ((1 - ax) * at(y0 + 1, x0) + ax * at(y0 + 1, x0 + 1));
}

// Chessboard corner order, row-major (corner k = column k % nx, row k / nx).
// Two fixes make the board frame the same in every image:
// 1. Handedness: the board is seen from its printed side, so going along a
//    row and then down the rows must turn clockwise in the (y-down) image,
//    as OpenCV's classic detector orders them. Otherwise every row is
//    reversed.
// 2. The half turn: the order rotated by 180 degrees, corner (c, r) ->
//    (nx-1-c, ny-1-r), is an equally valid chessboard order. Square (i, j)
//    (i = 0..nx columns, j = 0..ny rows of squares, square (0, 0)
//    diagonally outside corner 0) has colour (i + j) mod 2 relative to
//    square (0, 0); the half turn maps it to (nx - i, ny - j), whose parity
//    differs by nx + ny. With nx + ny odd the two orders are told apart by
//    the colour of square (0, 0): touchcal puts corner 0 next to a dark
//    square. The colour is measured over all inner squares (even i + j vs
//    odd), not only at the board's rim, which may be cut off or have no
//    border. With nx + ny even the board looks the same after a half turn;
//    corner 0 is then put nearest to the image's top-left corner and a
//    warning says that the frame may flip between views.
void NormaliseChessboardOrder(const cv::Mat& grey, const ColorIntrinsics& K,
                              int nx, int ny,
                              std::vector<Eigen::Vector2d>* corners,
                              std::vector<std::string>* warnings) {
  auto idx = [nx](int c, int r) { return r * nx + c; };
  const std::vector<Eigen::Vector2d> n = UndistortToNormalized(*corners, K);
  const std::array<Eigen::Vector2d, 4> quad = {n[idx(0, 0)], n[idx(nx - 1, 0)],
                                               n[idx(nx - 1, ny - 1)],
                                               n[idx(0, ny - 1)]};
  double area = 0;  // shoelace, y down: > 0 for a clockwise-turning order
  for (int k = 0; k < 4; ++k) {
    const auto& a = quad[k];
    const auto& b = quad[(k + 1) % 4];
    area += a.x() * b.y() - b.x() * a.y();
  }
  if (area < 0) {
    for (int r = 0; r < ny; ++r)
      std::reverse(corners->begin() + idx(0, r),
                   corners->begin() + idx(0, r) + nx);
  }

  if ((nx + ny) % 2 == 0) {
    if (corners->back().sum() < corners->front().sum())
      std::reverse(corners->begin(), corners->end());
    warnings->push_back(
        "chessboard with " + std::to_string(nx) + " x " + std::to_string(ny) +
        " inner corners looks the same after a half turn (nx + ny even): "
        "its frame may flip by 180 degrees between views; use one even and "
        "one odd count, e.g. 9 x 6");
    return;
  }
  double sum[2] = {0, 0};
  int count[2] = {0, 0};
  for (int j = 1; j < ny; ++j)
    for (int i = 1; i < nx; ++i) {
      const Eigen::Vector2d q[4] = {
          (*corners)[idx(i - 1, j - 1)], (*corners)[idx(i, j - 1)],
          (*corners)[idx(i, j)], (*corners)[idx(i - 1, j)]};
      const Eigen::Vector2d centre = 0.25 * (q[0] + q[1] + q[2] + q[3]);
      // Centre and four points half way to the corners: inside the square.
      double v = Bilinear(grey, centre.x(), centre.y());
      for (const auto& c : q) {
        const Eigen::Vector2d s = centre + 0.5 * (c - centre);
        v += Bilinear(grey, s.x(), s.y());
      }
      sum[(i + j) % 2] += v / 5;
      ++count[(i + j) % 2];
    }
  const double even = sum[0] / count[0], odd = sum[1] / count[1];
  if (std::abs(even - odd) < 10) {  // grey levels: no usable contrast
    warnings->push_back(
        "chessboard square colours could not be told apart (contrast " +
        Str(std::abs(even - odd)) +
        " grey levels); its frame may be rotated by 180 degrees");
    return;
  }
  // Even squares share square (0, 0)'s colour: it must be the dark one.
  if (even > odd) std::reverse(corners->begin(), corners->end());
}

int SubpixHalfWindow(const std::vector<Eigen::Vector2d>& corners, int nx,
                     int ny, int requested) {
  if (requested > 0) return requested;
  double spacing = 1e300;
  for (int r = 0; r < ny; ++r)
    for (int c = 0; c < nx; ++c) {
      const auto& p = corners[r * nx + c];
      if (c + 1 < nx)
        spacing = std::min(spacing, (corners[r * nx + c + 1] - p).norm());
      if (r + 1 < ny)
        spacing = std::min(spacing, (corners[(r + 1) * nx + c] - p).norm());
    }
  // The window must stay inside the four squares around the corner
  // (neighbouring corners would pull the fit); 0.4 of the spacing leaves a
  // margin for perspective.
  return std::clamp(static_cast<int>(0.4 * spacing), 2, 15);
}

bool FindChessboard(const cv::Mat& grey, int nx, int ny, bool sector_based,
                    const TargetDetectionOptions& options,
                    std::vector<Eigen::Vector2d>* corners) {
  std::vector<cv::Point2f> found;
  const cv::Size size(nx, ny);
  bool ok = false;
  try {
    if (sector_based) {
      ok = cv::findChessboardCornersSB(grey, size, found,
                                       cv::CALIB_CB_NORMALIZE_IMAGE |
                                           cv::CALIB_CB_EXHAUSTIVE |
                                           cv::CALIB_CB_ACCURACY);
    } else {
      ok = cv::findChessboardCorners(
          grey, size, found,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    }
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || found.size() != static_cast<size_t>(nx * ny)) return false;
  corners->clear();
  for (const auto& p : found) corners->emplace_back(p.x, p.y);
  if (!sector_based || options.subpix_window > 0) {
    const int w = SubpixHalfWindow(*corners, nx, ny, options.subpix_window);
    cv::cornerSubPix(
        grey, found, cv::Size(w, w), cv::Size(-1, -1),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100,
                         1e-4));
    corners->clear();
    for (const auto& p : found) corners->emplace_back(p.x, p.y);
  }
  return true;
}

TargetDetection DetectChessboard(const cv::Mat& grey, const Target& t,
                                 const ColorIntrinsics& K,
                                 const TargetDetectionOptions& options) {
  TargetDetection result;
  std::vector<Eigen::Vector2d> corners;
  const bool sb_first = options.chessboard_detector == "sb";
  if (!FindChessboard(grey, t.nx, t.ny, sb_first, options, &corners) &&
      !FindChessboard(grey, t.nx, t.ny, !sb_first, options, &corners)) {
    result.warnings.push_back(
        "chessboard with " + std::to_string(t.nx) + " x " +
        std::to_string(t.ny) +
        " inner corners not found (cv::findChessboardCorners and "
        "cv::findChessboardCornersSB)");
    return result;
  }
  NormaliseChessboardOrder(grey, K, t.nx, t.ny, &corners, &result.warnings);
  for (int k = 0; k < t.nx * t.ny; ++k) {
    TargetPoint p;
    p.id = k;
    p.p_board =
        Eigen::Vector3d((k % t.nx) * t.square, -(k / t.nx) * t.square, 0.0);
    p.px = corners[k];
    result.points.push_back(p);
  }
  return result;
}

// ---- ArUco-based boards ---------------------------------------------------

// Keeps the markers whose id belongs to the board, each id once (two
// detections of one id cannot both be the board's marker: both are dropped).
void KeepBoardMarkers(const std::vector<int>& board_ids,
                      std::vector<std::vector<cv::Point2f>>* corners,
                      std::vector<int>* ids,
                      std::vector<std::string>* warnings) {
  const std::set<int> on_board(board_ids.begin(), board_ids.end());
  std::map<int, int> seen;
  for (int id : *ids) ++seen[id];
  std::vector<std::vector<cv::Point2f>> kept_corners;
  std::vector<int> kept_ids;
  for (size_t i = 0; i < ids->size(); ++i) {
    const int id = (*ids)[i];
    if (!on_board.count(id)) continue;
    if (seen[id] > 1) continue;
    kept_corners.push_back((*corners)[i]);
    kept_ids.push_back(id);
  }
  for (const auto& [id, n] : seen)
    if (n > 1 && on_board.count(id))
      warnings->push_back("marker id " + std::to_string(id) + " seen " +
                          std::to_string(n) + " times; ignored");
  corners->swap(kept_corners);
  ids->swap(kept_ids);
}

// OpenCV refines every marker corner with one window
// (cornerRefinementWinSize 5: 11 x 11 px), which on small markers (cells of
// ~4 px) reaches into the code bits and pulls the corner by pixels. Here the
// half-window is 0.6 of the marker's cell, 2 to 10 px.
void RefineMarkerCornersSubpix(const cv::Mat& grey, int cells,
                               std::vector<std::vector<cv::Point2f>>* markers) {
  for (auto& m : *markers) {
    double side = 1e300;
    for (int k = 0; k < 4; ++k)
      side = std::min(side, cv::norm(m[k] - m[(k + 1) % 4]));
    const int w = std::clamp(static_cast<int>(0.6 * side / cells), 2, 10);
    std::vector<cv::Point2f> c = m;
    cv::cornerSubPix(
        grey, c, cv::Size(w, w), cv::Size(-1, -1),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100,
                         1e-4));
    for (int k = 0; k < 4; ++k)
      if (cv::norm(c[k] - m[k]) < w) m[k] = c[k];
  }
}

void DetectBoardMarkers(const cv::Mat& grey,
                        const cv::Ptr<cv::aruco::Board>& board,
                        const ColorIntrinsics& K, const std::string& refinement,
                        std::vector<std::vector<cv::Point2f>>* corners,
                        std::vector<int>* ids,
                        std::vector<std::string>* warnings) {
  // Detection without refinement; the corners are refined below with a
  // window fitted to each marker.
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  std::vector<std::vector<cv::Point2f>> rejected;
  cv::aruco::detectMarkers(grey, board->dictionary, *corners, *ids, params,
                           rejected);
  KeepBoardMarkers(board->ids, corners, ids, warnings);
  if (ids->empty()) return;
  // Markers missed by the detector are searched where the board's layout
  // (from the markers found) puts them.
  cv::aruco::refineDetectedMarkers(grey, board, *corners, *ids, rejected,
                                   K.CameraMatrix(), K.DistortionCoeffs(), 10.f,
                                   3.f, true, cv::noArray(), params);
  KeepBoardMarkers(board->ids, corners, ids, warnings);
  if (refinement != "none")
    RefineMarkerCornersSubpix(grey, board->dictionary->markerSize + 2, corners);
}

// OpenCV's ChArUco interpolation (4.6 and before) refines each corner with
// cv::cornerSubPix shifted by half a pixel (pixel-corner coordinates) and
// shifts it back: its corners are biased by (+0.5, +0.5) px in OpenCV's own
// pixel-centre convention. cornerSubPix converges to the saddle point
// whatever the start, so a second pass without the shift removes the bias.
// The window must stay clear of the markers inside the neighbouring white
// squares: its half-size is 0.75 of the corner's distance to the nearest
// marker corner along an axis (that distance / sqrt 2).
void RefineCharucoCorners(const cv::Mat& grey,
                          const std::vector<std::vector<cv::Point2f>>& markers,
                          std::vector<cv::Point2f>* corners) {
  for (auto& c : *corners) {
    double nearest = 1e300;
    for (const auto& m : markers)
      for (const auto& q : m) nearest = std::min(nearest, cv::norm(q - c));
    const int w =
        std::clamp(static_cast<int>(0.75 * nearest / std::sqrt(2.0)), 2, 15);
    std::vector<cv::Point2f> one = {c};
    cv::cornerSubPix(
        grey, one, cv::Size(w, w), cv::Size(-1, -1),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100,
                         1e-4));
    // A corner that ran away (no saddle in the window) keeps OpenCV's value.
    if (cv::norm(one[0] - c) < 0.5 * w) c = one[0];
  }
}

TargetDetection DetectCharuco(const cv::Mat& grey, const Target& t,
                              const ColorIntrinsics& K,
                              const TargetDetectionOptions& options) {
  TargetDetection result;
  const auto board = MakeCharucoBoard(t);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  DetectBoardMarkers(grey, board, K, options.charuco_marker_refinement,
                     &corners, &ids, &result.warnings);
  if (ids.empty()) {
    result.warnings.push_back("no marker of the ChArUco board (" +
                              t.dictionary + " ids " +
                              std::to_string(t.first_id) + " and up) found");
    return result;
  }
  std::vector<cv::Point2f> charuco_corners;
  std::vector<int> charuco_ids;
  try {
    // With the camera model the corners are predicted from a pose fitted to
    // the markers (works under distortion), then refined by cornerSubPix.
    cv::aruco::interpolateCornersCharuco(
        corners, ids, grey, board, charuco_corners, charuco_ids,
        K.CameraMatrix(), K.DistortionCoeffs());
  } catch (const cv::Exception& e) {
    result.warnings.push_back(
        std::string("ChArUco corner interpolation failed: ") + e.what());
    return result;
  }
  RefineCharucoCorners(grey, corners, &charuco_corners);
  const auto model = CharucoModel(*board);
  for (size_t i = 0; i < charuco_ids.size(); ++i) {
    TargetPoint p;
    p.id = charuco_ids[i];
    p.p_board = model.at(p.id);
    p.px = Eigen::Vector2d(charuco_corners[i].x, charuco_corners[i].y);
    result.points.push_back(p);
  }
  return result;
}

TargetDetection DetectGrid(const cv::Mat& grey, const Target& t,
                           const ColorIntrinsics& K,
                           const TargetDetectionOptions& options) {
  TargetDetection result;
  const auto board = MakeGridBoard(t);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  const bool edge_lines = options.grid_marker_refinement == "edge-lines";
  DetectBoardMarkers(grey, board, K,
                     edge_lines ? "subpix" : options.grid_marker_refinement,
                     &corners, &ids, &result.warnings);
  if (ids.empty()) {
    result.warnings.push_back("no marker of the ArUco grid (" + t.dictionary +
                              " ids " + std::to_string(t.first_id) + " to " +
                              std::to_string(t.first_id + t.nx * t.ny - 1) +
                              ") found");
    return result;
  }
  const auto model = GridModel(*board);
  const int cells = board->dictionary->markerSize + 2;
  int edge_failures = 0;
  for (size_t m = 0; m < ids.size(); ++m) {
    MarkerCorners c;
    for (int k = 0; k < 4; ++k)
      c[k] = Eigen::Vector2d(corners[m][k].x, corners[m][k].y);
    if (edge_lines && !RefineCornersByEdgeLines(grey, K, cells, &c))
      ++edge_failures;
    for (int k = 0; k < 4; ++k) {
      TargetPoint p;
      p.id = ids[m] * 4 + k;
      p.p_board = model.at(p.id);
      p.px = c[k];
      result.points.push_back(p);
    }
  }
  if (edge_failures > 0)
    result.warnings.push_back(
        "edge-line refinement failed on " + std::to_string(edge_failures) +
        " of " + std::to_string(ids.size()) +
        " markers; their OpenCV sub-pixel corners are used");
  std::sort(
      result.points.begin(), result.points.end(),
      [](const TargetPoint& a, const TargetPoint& b) { return a.id < b.id; });
  return result;
}

TargetDetection DetectSingleMarker(const cv::Mat& grey, const Board& board,
                                   const ColorIntrinsics& K) {
  TargetDetection result;
  const MarkerDetection m = DetectMarker(grey, board.marker, K);
  result.warnings = m.warnings;
  if (!m.found) {
    result.warnings.push_back("marker " + board.marker.dictionary + " id " +
                              std::to_string(board.marker.id) + " not found");
    return result;
  }
  const auto model = MarkerCornersInBoard(board.marker.size);
  for (int k = 0; k < 4; ++k) {
    TargetPoint p;
    p.id = k;
    p.p_board = model[k];
    p.px = m.corners_px[k];
    result.points.push_back(p);
  }
  return result;
}

}  // namespace

std::vector<TargetPoint> TargetModelPoints(const Board& board) {
  const Target& t = board.target;
  std::vector<TargetPoint> points;
  auto add = [&](int id, const Eigen::Vector3d& p) {
    TargetPoint q;
    q.id = id;
    q.p_board = p;
    points.push_back(q);
  };
  if (t.IsMarker()) {
    const auto corners = MarkerCornersInBoard(board.marker.size);
    for (int k = 0; k < 4; ++k) add(k, corners[k]);
    return points;
  }
  CheckTarget(t);
  if (t.type == "chessboard") {
    for (int k = 0; k < t.nx * t.ny; ++k)
      add(k, Eigen::Vector3d((k % t.nx) * t.square, -(k / t.nx) * t.square, 0));
  } else if (t.type == "charuco") {
    for (const auto& [id, p] : CharucoModel(*MakeCharucoBoard(t))) add(id, p);
  } else if (t.type == "aruco-grid") {
    for (const auto& [id, p] : GridModel(*MakeGridBoard(t))) add(id, p);
  } else {
    throw InputError("session.yaml", "board.target.type",
                     "'" + t.type +
                         "' is not a target type; expected marker, "
                         "chessboard, charuco or aruco-grid");
  }
  return points;
}

TargetDetection DetectTarget(const cv::Mat& image, const Board& board,
                             const ColorIntrinsics& intrinsics,
                             const TargetDetectionOptions& options) {
  TargetDetection result;
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3)) {
    result.warnings.push_back(
        "target detection needs an 8-bit grey or colour image");
    return result;
  }
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  const Target& t = board.target;
  if (t.IsMarker()) {
    result = DetectSingleMarker(grey, board, intrinsics);
  } else {
    CheckTarget(t);
    if (t.type == "chessboard") {
      result = DetectChessboard(grey, t, intrinsics, options);
    } else if (t.type == "charuco") {
      result = DetectCharuco(grey, t, intrinsics, options);
    } else if (t.type == "aruco-grid") {
      result = DetectGrid(grey, t, intrinsics, options);
    } else {
      throw InputError("session.yaml", "board.target.type",
                       "'" + t.type +
                           "' is not a target type; expected marker, "
                           "chessboard, charuco or aruco-grid");
    }
  }
  if (result.points.empty()) return result;
  const std::string problem = DegeneracyProblem(result.points);
  if (!problem.empty()) {
    result.warnings.push_back("target not usable: " + problem);
    result.points.clear();
    return result;
  }
  result.found = true;
  if (!t.IsMarker()) {
    const double rms = HomographyRms(result.points, intrinsics);
    if (!(rms <= options.max_layout_rms_px)) {
      result.warnings.push_back(
          "the detected points do not fit the board's layout (homography "
          "RMS " +
          Str(rms) +
          " px): check the counts (nx vs ny), sizes, dictionary and first_id "
          "of board.target");
    }
  }
  return result;
}

Rigid3 SolveTargetPose(const std::vector<TargetPoint>& points,
                       const ColorIntrinsics& intrinsics) {
  const std::string problem = DegeneracyProblem(points);
  if (!problem.empty()) throw CalibrationError("target pose: " + problem);
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  bool planar_z0 = true;
  for (const auto& p : points) {
    obj.emplace_back(p.p_board.x(), p.p_board.y(), p.p_board.z());
    img.emplace_back(p.px.x(), p.px.y());
    planar_z0 = planar_z0 && std::abs(p.p_board.z()) < 1e-12;
  }
  const cv::Mat K = intrinsics.CameraMatrix();
  const cv::Mat D = intrinsics.DistortionCoeffs();
  cv::Mat rvec, tvec;
  try {
    // IPPE: the closed-form planar solution (both of its candidates are
    // scored by reprojection); LM then minimises the reprojection error.
    const bool ok =
        cv::solvePnP(obj, img, K, D, rvec, tvec, false,
                     planar_z0 ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP);
    if (!ok) throw CalibrationError("target pose: solvePnP found no solution");
    cv::solvePnPRefineLM(
        obj, img, K, D, rvec, tvec,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100,
                         1e-12));
  } catch (const cv::Exception& e) {
    throw CalibrationError(std::string("target pose: solvePnP failed: ") +
                           e.what());
  }
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1),
                          rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1),
                          tvec.at<double>(2));
  if (!r.allFinite() || !t.allFinite())
    throw CalibrationError("target pose: solvePnP returned a non-finite pose");
  return Rigid3::FromRotationVector(r, t);
}

std::vector<int> DetectMarkerIds(const cv::Mat& image,
                                 const std::string& dictionary) {
  const auto dict = NamedDictionary(dictionary, "dictionary", "");
  if (image.empty() || image.depth() != CV_8U) return {};
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  cv::aruco::detectMarkers(grey, dict, corners, ids,
                           cv::aruco::DetectorParameters::create());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

}  // namespace touchcal
