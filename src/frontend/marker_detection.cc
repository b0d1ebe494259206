#include "touchcal/marker_detection.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

const cv::TermCriteria kUndistortCriteria(cv::TermCriteria::COUNT |
                                              cv::TermCriteria::EPS,
                                          100, 1e-15);

// Ideal (undistorted) pixel coordinates <-> pixels. Lines are straight only
// in ideal coordinates, so the edge fit lives there.
std::vector<Eigen::Vector2d> ToIdealPixels(
    const std::vector<Eigen::Vector2d>& pixels, const ColorIntrinsics& K) {
  if (!K.HasDistortion()) return pixels;
  std::vector<Eigen::Vector2d> n = UndistortToNormalized(pixels, K);
  for (auto& p : n)
    p = Eigen::Vector2d(K.fx * p.x() + K.cx, K.fy * p.y() + K.cy);
  return n;
}

std::vector<Eigen::Vector2d> FromIdealPixels(
    const std::vector<Eigen::Vector2d>& ideal, const ColorIntrinsics& K) {
  if (!K.HasDistortion()) return ideal;
  std::vector<Eigen::Vector3d> rays;
  for (const auto& p : ideal)
    rays.emplace_back((p.x() - K.cx) / K.fx, (p.y() - K.cy) / K.fy, 1.0);
  return ProjectPoints(rays, K);
}

double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double NormalPdf(double z) {
  return std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI);
}

struct EdgePixel {
  double d;  // signed distance to the current line, + outside, ideal px
  double t;  // position along the edge / edge length, in [-0.5, 0.5]
  double intensity;
};

struct EdgeFit {
  bool ok = false;
  // Refined line: point + direction (ideal px).
  Eigen::Vector2d point, direction;
};

// Blurred-step model of the intensity across an edge, with a line that may
// shift and turn and a contrast that may vary linearly along the edge:
//   I(d, t) = a0 + a1 t + (b0 + b1 t) Phi((d - e0 - e1 t) / sigma)
// Phi is the normal CDF (a Gaussian-blurred step). Any symmetric point
// spread function puts the 50 % level on the true edge, so e0 + e1 t is an
// unbiased estimate of the edge even where the blur is not Gaussian.
// Levenberg-Marquardt over p = [a0 a1 b0 b1 e0 e1 sigma].
bool FitStepModel(const std::vector<EdgePixel>& pixels, double max_shift,
                  Eigen::Matrix<double, 7, 1>* params) {
  using Vec7 = Eigen::Matrix<double, 7, 1>;
  using Mat7 = Eigen::Matrix<double, 7, 7>;
  std::vector<EdgePixel> px = pixels;
  double in_sum = 0, out_sum = 0;
  int in_n = 0, out_n = 0;
  for (const auto& p : px) {
    if (p.d < -1.0) in_sum += p.intensity, ++in_n;
    if (p.d > 1.0) out_sum += p.intensity, ++out_n;
  }
  if (in_n < 5 || out_n < 5) return false;
  Vec7 x;
  x << in_sum / in_n, 0, out_sum / out_n - in_sum / in_n, 0, 0, 0, 1.0;

  auto residual = [](const Vec7& p, const EdgePixel& e) {
    const double z = (e.d - p(4) - p(5) * e.t) / p(6);
    return e.intensity -
           (p(0) + p(1) * e.t + (p(2) + p(3) * e.t) * NormalCdf(z));
  };
  auto cost_of = [&](const Vec7& p) {
    double c = 0;
    for (const auto& e : px) c += std::pow(residual(p, e), 2);
    return c;
  };
  double cost = 0;
  auto levenberg_marquardt = [&]() {
    cost = cost_of(x);
    double lambda = 1e-3;
    for (int it = 0; it < 50; ++it) {
      Mat7 JtJ = Mat7::Zero();
      Vec7 Jtr = Vec7::Zero();
      for (const auto& e : px) {
        const double z = (e.d - x(4) - x(5) * e.t) / x(6);
        const double Phi = NormalCdf(z), phi = NormalPdf(z);
        const double b = x(2) + x(3) * e.t;
        Vec7 J;
        J << 1, e.t, Phi, e.t * Phi, -b * phi / x(6), -b * phi * e.t / x(6),
            -b * phi * z / x(6);
        JtJ += J * J.transpose();
        Jtr += J * residual(x, e);
      }
      bool improved = false, converged = false;
      for (int tries = 0; tries < 10 && !improved; ++tries) {
        Mat7 A = JtJ;
        A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-9);
        Vec7 next = x + A.ldlt().solve(Jtr);
        next(6) = std::max(next(6), 0.05);
        const double next_cost = cost_of(next);
        if (next_cost < cost) {
          converged = (cost - next_cost) < 1e-12 * std::max(cost, 1e-300);
          x = next;
          cost = next_cost;
          lambda = std::max(lambda * 0.3, 1e-9);
          improved = true;
        } else {
          lambda *= 10;
        }
      }
      if (!improved || converged) break;
    }
  };
  levenberg_marquardt();
  // Pixels that do not follow the edge (a tool or a highlight over it) are
  // dropped once: residuals beyond 5 robust sigmas (MAD), then refit.
  std::vector<double> abs_r;
  for (const auto& e : px) abs_r.push_back(std::abs(residual(x, e)));
  std::vector<double> sorted = abs_r;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2,
                   sorted.end());
  const double limit = std::max(5.0 * 1.4826 * sorted[sorted.size() / 2], 8.0);
  std::vector<EdgePixel> kept;
  for (size_t i = 0; i < px.size(); ++i)
    if (abs_r[i] <= limit) kept.push_back(px[i]);
  if (kept.size() < px.size()) {
    if (kept.size() < 20) return false;
    px.swap(kept);
    levenberg_marquardt();
  }
  // Plausibility: dark inside, clearly brighter outside, a blur that fits
  // in the window, and a line that stayed near the start.
  const double rms = std::sqrt(cost / px.size());
  if (!(x(2) > 10.0 && x(2) > 4.0 * rms)) return false;
  if (!(x(6) > 0.1 && x(6) < max_shift * 2.0)) return false;
  if (std::abs(x(4)) > max_shift || std::abs(x(5)) > max_shift) return false;
  *params = x;
  return true;
}

// One edge from corner a to corner b (ideal px); outward is the unit normal
// pointing away from the marker. Pixels in a band of half-widths w_in / w_out
// around the line, away from the corners, are fitted twice (the second time
// with the band re-centred on the first fit).
EdgeFit FitEdge(const cv::Mat& grey, const std::vector<Eigen::Vector2d>& ideal,
                const std::vector<cv::Point>& pixel_of, Eigen::Vector2d a,
                Eigen::Vector2d b, const Eigen::Vector2d& centre, double w_in,
                double w_out, double corner_gap) {
  EdgeFit fit;
  for (int pass = 0; pass < 2; ++pass) {
    const double length = (b - a).norm();
    if (length < 2 * corner_gap + 4) return fit;
    const Eigen::Vector2d dir = (b - a) / length;
    Eigen::Vector2d normal(-dir.y(), dir.x());
    if (normal.dot(0.5 * (a + b) - centre) < 0) normal = -normal;
    const Eigen::Vector2d mid = 0.5 * (a + b);
    std::vector<EdgePixel> band;
    for (size_t i = 0; i < ideal.size(); ++i) {
      const Eigen::Vector2d r = ideal[i] - mid;
      const double d = r.dot(normal), u = r.dot(dir);
      if (d < -w_in || d > w_out) continue;
      if (std::abs(u) > 0.5 * length - corner_gap) continue;
      band.push_back(
          {d, u / length, static_cast<double>(grey.at<uint8_t>(pixel_of[i]))});
    }
    if (band.size() < 20) return fit;
    Eigen::Matrix<double, 7, 1> p;
    if (!FitStepModel(band, std::max(w_in, w_out), &p)) return fit;
    // Edge at t: mid + dir * t * length + normal * (e0 + e1 t).
    const Eigen::Vector2d pa =
        mid - 0.5 * length * dir + normal * (p(4) - 0.5 * p(5));
    const Eigen::Vector2d pb =
        mid + 0.5 * length * dir + normal * (p(4) + 0.5 * p(5));
    a = pa;
    b = pb;
    fit.ok = true;
    fit.point = pa;
    fit.direction = (pb - pa).normalized();
  }
  return fit;
}

bool IntersectLines(const EdgeFit& l1, const EdgeFit& l2, Eigen::Vector2d* x) {
  // l1.point + s l1.direction = l2.point + u l2.direction.
  Eigen::Matrix2d A;
  A.col(0) = l1.direction;
  A.col(1) = -l2.direction;
  if (std::abs(A.determinant()) < 1e-6) return false;
  const Eigen::Vector2d su = A.inverse() * (l2.point - l1.point);
  *x = l1.point + su(0) * l1.direction;
  return true;
}

}  // namespace

std::array<Eigen::Vector3d, 4> MarkerCornersInBoard(double size) {
  const double h = 0.5 * size;
  return {Eigen::Vector3d(-h, h, 0), Eigen::Vector3d(h, h, 0),
          Eigen::Vector3d(h, -h, 0), Eigen::Vector3d(-h, -h, 0)};
}

std::vector<Eigen::Vector2d> ProjectPoints(
    const std::vector<Eigen::Vector3d>& p_in_camera,
    const ColorIntrinsics& intrinsics) {
  std::vector<Eigen::Vector2d> out;
  if (p_in_camera.empty()) return out;
  std::vector<cv::Point3d> obj;
  for (const auto& p : p_in_camera) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                    intrinsics.CameraMatrix(), intrinsics.DistortionCoeffs(),
                    img);
  for (const auto& q : img) out.emplace_back(q.x, q.y);
  return out;
}

std::vector<Eigen::Vector2d> UndistortToNormalized(
    const std::vector<Eigen::Vector2d>& pixels,
    const ColorIntrinsics& intrinsics) {
  std::vector<Eigen::Vector2d> out;
  if (pixels.empty()) return out;
  if (!intrinsics.HasDistortion()) {
    for (const auto& p : pixels)
      out.emplace_back((p.x() - intrinsics.cx) / intrinsics.fx,
                       (p.y() - intrinsics.cy) / intrinsics.fy);
    return out;
  }
  std::vector<cv::Point2d> src, dst;
  for (const auto& p : pixels) src.emplace_back(p.x(), p.y());
  cv::undistortPoints(src, dst, intrinsics.CameraMatrix(),
                      intrinsics.DistortionCoeffs(), cv::noArray(),
                      cv::noArray(), kUndistortCriteria);
  for (const auto& q : dst) out.emplace_back(q.x, q.y);
  return out;
}

bool RefineCornersByEdgeLines(const cv::Mat& grey,
                              const ColorIntrinsics& intrinsics,
                              int cells_across, MarkerCorners* corners) {
  if (grey.empty() || grey.type() != CV_8UC1 || cells_across < 3) return false;
  const std::vector<Eigen::Vector2d> start(corners->begin(), corners->end());
  const std::vector<Eigen::Vector2d> ideal_corners =
      ToIdealPixels(start, intrinsics);

  double min_side = 1e300;
  for (int k = 0; k < 4; ++k)
    min_side = std::min(min_side,
                        (ideal_corners[(k + 1) % 4] - ideal_corners[k]).norm());
  // Stay inside the black border cell on the inside (the code bits start one
  // cell in) and near the edge outside (the white quiet zone).
  const double cell = min_side / cells_across;
  const double w_in = std::clamp(0.6 * cell, 2.0, 8.0);
  const double w_out = std::clamp(0.8 * cell, 2.0, 8.0);
  const double corner_gap = std::max(w_in, w_out) + 3.0 + 0.05 * min_side;

  // Pixels of the marker's bounding box, grown by the band width.
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& c : start) {
    x0 = std::min(x0, c.x()), y0 = std::min(y0, c.y());
    x1 = std::max(x1, c.x()), y1 = std::max(y1, c.y());
  }
  const double grow = std::max(w_in, w_out) + 3.0;
  const int ix0 = std::max(0, static_cast<int>(std::floor(x0 - grow)));
  const int iy0 = std::max(0, static_cast<int>(std::floor(y0 - grow)));
  const int ix1 =
      std::min(grey.cols - 1, static_cast<int>(std::ceil(x1 + grow)));
  const int iy1 =
      std::min(grey.rows - 1, static_cast<int>(std::ceil(y1 + grow)));
  if (ix1 <= ix0 || iy1 <= iy0) return false;
  std::vector<cv::Point> pixel_of;
  std::vector<Eigen::Vector2d> pix;
  for (int y = iy0; y <= iy1; ++y)
    for (int x = ix0; x <= ix1; ++x) {
      pixel_of.emplace_back(x, y);
      pix.emplace_back(x, y);  // OpenCV: pixel centres at integer coordinates
    }
  const std::vector<Eigen::Vector2d> ideal = ToIdealPixels(pix, intrinsics);

  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& c : ideal_corners) centre += 0.25 * c;
  std::array<EdgeFit, 4> edges;
  for (int k = 0; k < 4; ++k) {
    edges[k] =
        FitEdge(grey, ideal, pixel_of, ideal_corners[k],
                ideal_corners[(k + 1) % 4], centre, w_in, w_out, corner_gap);
    if (!edges[k].ok) return false;
  }
  // Corner k is where edge k-1 (from corner k-1) meets edge k.
  std::vector<Eigen::Vector2d> refined_ideal(4);
  for (int k = 0; k < 4; ++k)
    if (!IntersectLines(edges[(k + 3) % 4], edges[k], &refined_ideal[k]))
      return false;
  const std::vector<Eigen::Vector2d> refined =
      FromIdealPixels(refined_ideal, intrinsics);
  // The refinement corrects sub-pixel biases; a large move means a bad fit.
  for (int k = 0; k < 4; ++k)
    if ((refined[k] - start[k]).norm() > std::max(2.0, 0.5 * cell))
      return false;
  for (int k = 0; k < 4; ++k) (*corners)[k] = refined[k];
  return true;
}

MarkerDetection DetectMarker(const cv::Mat& grey, const Marker& marker,
                             const ColorIntrinsics& intrinsics,
                             const MarkerDetectionOptions& options) {
  MarkerDetection result;
  const cv::Ptr<cv::aruco::Dictionary> dictionary = ArucoDictionary(
      marker.dictionary, "session.yaml", "board.marker.dictionary");
  cv::Ptr<cv::aruco::DetectorParameters> params =
      cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  params->cornerRefinementMaxIterations = 100;
  params->cornerRefinementMinAccuracy = 1e-3;
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> found;
  cv::Mat input = grey;
  if (grey.channels() != 1) cv::cvtColor(grey, input, cv::COLOR_BGR2GRAY);
  cv::aruco::detectMarkers(input, dictionary, found, ids, params);

  double best_area = -1;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] != marker.id) continue;
    ++result.candidates_with_id;
    const double area = std::abs(cv::contourArea(found[i]));
    if (area <= best_area) continue;
    best_area = area;
    for (int k = 0; k < 4; ++k)
      result.corners_subpix_px[k] =
          Eigen::Vector2d(found[i][k].x, found[i][k].y);
  }
  if (result.candidates_with_id == 0) return result;
  result.found = true;
  if (result.candidates_with_id > 1) {
    result.warnings.push_back(std::to_string(result.candidates_with_id) +
                              " markers with id " + std::to_string(marker.id) +
                              " found; the largest is used");
  }
  result.corners_px = result.corners_subpix_px;
  if (options.edge_line_refinement) {
    MarkerCorners refined = result.corners_subpix_px;
    const int cells = dictionary->markerSize + 2;
    if (RefineCornersByEdgeLines(input, intrinsics, cells, &refined)) {
      result.corners_px = refined;
      result.edge_refined = true;
    } else {
      result.warnings.push_back(
          "edge-line corner refinement failed; OpenCV sub-pixel corners used");
    }
  }
  return result;
}

std::vector<std::pair<int, Eigen::Vector2d>> DetectDotCentres(
    const cv::Mat& grey, const std::vector<Eigen::Vector2d>& predicted_px,
    const std::vector<double>& search_radius_px) {
  std::vector<std::pair<int, Eigen::Vector2d>> found;
  if (grey.empty() || grey.type() != CV_8UC1) return found;
  for (size_t i = 0; i < predicted_px.size(); ++i) {
    const double r = std::max(3.0, search_radius_px[i]);
    constexpr double kTaper = 1.5;  // px, half-width of the window's edge
    const int reach = static_cast<int>(std::ceil(r + kTaper)) + 1;
    Eigen::Vector2d c = predicted_px[i];
    bool ok = false;
    for (int it = 0; it < 30; ++it) {
      const int cx = static_cast<int>(std::lround(c.x()));
      const int cy = static_cast<int>(std::lround(c.y()));
      if (cx - reach < 0 || cy - reach < 0 || cx + reach >= grey.cols ||
          cy + reach >= grey.rows)
        break;  // too close to the image border
      std::vector<double> values;
      for (int y = cy - reach; y <= cy + reach; ++y)
        for (int x = cx - reach; x <= cx + reach; ++x)
          if (std::hypot(x - c.x(), y - c.y()) <= r)
            values.push_back(grey.at<uint8_t>(y, x));
      if (values.size() < 9) break;
      std::sort(values.begin(), values.end());
      const double ink = values.front();
      const double paper =
          values[static_cast<size_t>(0.9 * (values.size() - 1))];
      if (paper - ink < 30) break;  // no dark dot here
      // Darkness in [0, 1] with a small dead zone against noise on paper,
      // times a window that falls linearly to 0 over +/- kTaper around r.
      double sw = 0;
      Eigen::Vector2d m = Eigen::Vector2d::Zero();
      for (int y = cy - reach; y <= cy + reach; ++y)
        for (int x = cx - reach; x <= cx + reach; ++x) {
          const double d = std::hypot(x - c.x(), y - c.y());
          const double window =
              std::clamp((r + kTaper - d) / (2 * kTaper), 0.0, 1.0);
          if (window <= 0) continue;
          double dark = (paper - grey.at<uint8_t>(y, x)) / (paper - ink);
          dark = std::clamp((dark - 0.1) / 0.9, 0.0, 1.0);
          sw += window * dark;
          m += window * dark * Eigen::Vector2d(x, y);
        }
      if (sw < 2.0) break;  // less than ~2 px of ink
      const Eigen::Vector2d next = m / sw;
      const double step = (next - c).norm();
      c = next;
      if ((c - predicted_px[i]).norm() > r) break;
      if (step < 1e-4) {
        ok = true;
        break;
      }
    }
    if (ok) found.emplace_back(static_cast<int>(i), c);
  }
  return found;
}

Rigid3 SolveMarkerPose(const MarkerCorners& corners_px, double marker_size,
                       const ColorIntrinsics& intrinsics) {
  const auto corners_in_board = MarkerCornersInBoard(marker_size);
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (int k = 0; k < 4; ++k) {
    obj.emplace_back(corners_in_board[k].x(), corners_in_board[k].y(), 0.0);
    img.emplace_back(corners_px[k].x(), corners_px[k].y());
  }
  cv::Mat rvec, tvec;
  bool ok = false;
  try {
    ok = cv::solvePnP(obj, img, intrinsics.CameraMatrix(),
                      intrinsics.DistortionCoeffs(), rvec, tvec, false,
                      cv::SOLVEPNP_IPPE_SQUARE);
  } catch (const cv::Exception& e) {
    throw CalibrationError(std::string("marker pose: solvePnP failed: ") +
                           e.what());
  }
  if (!ok) throw CalibrationError("marker pose: solvePnP found no solution");
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1),
                          rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1),
                          tvec.at<double>(2));
  return Rigid3::FromRotationVector(r, t);
}

}  // namespace touchcal
