// Image formation of the simulator: colour by inverse mapping of supersampled
// pixel rays onto the board plane, depth by the stereo noise model plus the
// correlated error field.
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "src/sim/sim_internal.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace sim {

Rigid3 LookAtBoard(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                   double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x0 = Eigen::Vector3d::UnitX() - z.x() * z;
  if (x0.norm() < 1e-6) x0 = Eigen::Vector3d::UnitY() - z.y() * z;
  x0.normalize();
  const Eigen::Vector3d y0 = z.cross(x0);
  const Eigen::Vector3d x = std::cos(roll) * x0 + std::sin(roll) * y0;
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return Rigid3(R, eye);
}

Eigen::Vector2d Distort(const std::array<double, 5>& k,
                        const Eigen::Vector2d& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  return {x * radial + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x),
          y * radial + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y};
}

Eigen::Vector2d Undistort(const std::array<double, 5>& k,
                          const Eigen::Vector2d& xy_distorted) {
  Eigen::Vector2d xy = xy_distorted;
  for (int it = 0; it < 20; ++it) {
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    // d radial / d r2
    const double dradial = k[0] + r2 * (2 * k[1] + 3 * r2 * k[4]);
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2 * x * x * dradial + 2 * k[2] * y + 6 * k[3] * x;
    J(0, 1) = 2 * x * y * dradial + 2 * k[2] * x + 2 * k[3] * y;
    J(1, 0) = 2 * x * y * dradial + 2 * k[2] * x + 2 * k[3] * y;
    J(1, 1) = radial + 2 * y * y * dradial + 6 * k[2] * y + 2 * k[3] * x;
    const Eigen::Vector2d step =
        J.partialPivLu().solve(Distort(k, xy) - xy_distorted);
    xy -= step;
    if (step.squaredNorm() < 1e-32) break;
  }
  return xy;
}

Eigen::Vector2d PixelToNormalized(const ColorIntrinsics& K, double u,
                                  double v) {
  const Eigen::Vector2d xd((u - K.cx) / K.fx, (v - K.cy) / K.fy);
  if (!K.HasDistortion()) return xd;
  return Undistort(K.distortion, xd);
}

Eigen::Vector2d ProjectToPixel(const ColorIntrinsics& K,
                               const Eigen::Vector3d& p_in_camera) {
  Eigen::Vector2d xy = p_in_camera.head<2>() / p_in_camera.z();
  if (K.HasDistortion()) xy = Distort(K.distortion, xy);
  return {K.fx * xy.x() + K.cx, K.fy * xy.y() + K.cy};
}

cv::Mat NormalizedSampleGrid(const ColorIntrinsics& K, int ss,
                             const Eigen::Vector2d& shift) {
  cv::Mat grid(K.height * ss, K.width * ss, CV_32FC2);
  for (int r = 0; r < grid.rows; ++r) {
    const double v = (r + 0.5) / ss - 0.5 + shift.y();
    cv::Vec2f* row = grid.ptr<cv::Vec2f>(r);
    for (int c = 0; c < grid.cols; ++c) {
      const double u = (c + 0.5) / ss - 0.5 + shift.x();
      const Eigen::Vector2d xy = PixelToNormalized(K, u, v);
      row[c] =
          cv::Vec2f(static_cast<float>(xy.x()), static_cast<float>(xy.y()));
    }
  }
  return grid;
}

cv::Mat MarkerCells(const Marker& marker, const std::string& source) {
  const cv::Ptr<cv::aruco::Dictionary> dict =
      ArucoDictionary(marker.dictionary, source, "board.marker.dictionary");
  if (marker.id < 0 || marker.id >= dict->bytesList.rows) {
    throw InputError(source, "board.marker.id",
                     "marker id " + std::to_string(marker.id) + " is not in " +
                         marker.dictionary + " (0.." +
                         std::to_string(dict->bytesList.rows - 1) + ")");
  }
  cv::Mat cells;
  // One pixel per cell: the bitmap plus the one-cell black border.
  cv::aruco::drawMarker(dict, marker.id, dict->markerSize + 2, cells, 1);
  return cells;
}

SimDepthField DrawDepthField(const SimDepthError& error, bool enabled,
                             std::mt19937& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, 2 * M_PI);
  SimDepthField f;
  f.wave_length = error.wave_length;
  // Draw even when disabled so that switching the field off does not change
  // any other draw of the session.
  const double offset = error.offset_sigma * n01(rng);
  const double tx = error.tilt_sigma * n01(rng);
  const double ty = error.tilt_sigma * n01(rng);
  std::vector<Eigen::Vector2d> dirs;
  std::vector<double> phases;
  for (int k = 0; k < 2; ++k) {
    const double a = angle(rng);
    dirs.emplace_back(std::cos(a), std::sin(a));
    phases.push_back(angle(rng));
  }
  if (!enabled) return f;
  f.offset = offset;
  f.tilt = Eigen::Vector2d(tx, ty);
  f.wave_amplitude = error.wave_amplitude;
  f.wave_directions = dirs;
  f.wave_phases = phases;
  return f;
}

namespace {

// Reflectances (0..1) of the printed board.
constexpr double kPaper = 0.88;
constexpr double kInk = 0.07;

struct BoardTexture {
  const Scenario& sc;
  const cv::Mat& cells;
  std::vector<Eigen::Vector2d> dots;
  double dot_r2;

  // Reflectance seen along the ray o + l d (board frame) that meets the
  // surface at l = surface_l: on a divot board a ray into a divot's mouth
  // goes on to the cone's wall, dark (the divots are blackened so that the
  // camera finds them, docs/session-format.md) and shaded by the wall's
  // slant to the ray; every other ray sees the printed surface.
  double Seen(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
              double surface_l) const {
    const double x = o.x() + surface_l * d.x(), y = o.y() + surface_l * d.y();
    if (!sc.board.divot) return At(x, y);
    const double mouth = sc.board.divot->MouthRadius();
    for (const Eigen::Vector2d& c : dots) {
      if ((Eigen::Vector2d(x, y) - c).squaredNorm() < mouth * mouth)
        return Wall(o, d, surface_l, c);
    }
    return At(x, y);
  }

  // The cone of the divot whose mouth is centred at c (apex depth_m below
  // it), where the ray, inside the cone below the surface, meets its wall.
  double Wall(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
              double surface_l, const Eigen::Vector2d& c) const {
    const double half = 0.5 * sc.board.divot->cone_angle_deg * M_PI / 180.0;
    const double k = std::pow(std::tan(half), 2);
    const Eigen::Vector3d q =
        o - Eigen::Vector3d(c.x(), c.y(), -sc.board.divot->depth_m);
    // f(l) = |q_xy + l d_xy|^2 - k (q_z + l d_z)^2 is negative inside the
    // cone; the wall is its first root after the surface.
    const double a = d.head<2>().squaredNorm() - k * d.z() * d.z();
    const double b = 2 * (q.head<2>().dot(d.head<2>()) - k * q.z() * d.z());
    const double cc = q.head<2>().squaredNorm() - k * q.z() * q.z();
    const double root = std::sqrt(std::max(0.0, b * b - 4 * a * cc));
    double l = surface_l;
    for (const double r : {(-b - root) / (2 * a), (-b + root) / (2 * a)})
      if (std::isfinite(r) && r > surface_l && (l == surface_l || r < l)) l = r;
    const Eigen::Vector3d p = q + l * d;  // from the apex
    const double r = p.head<2>().norm();
    const Eigen::Vector2d u =
        r > 1e-12 ? Eigen::Vector2d(p.head<2>() / r) : Eigen::Vector2d::UnitX();
    const Eigen::Vector3d normal(-std::cos(half) * u.x(),
                                 -std::cos(half) * u.y(), std::sin(half));
    return kInk * (0.6 + 0.4 * std::abs(normal.dot(d.normalized())));
  }

  // Paper or ink at board point (x, y) (inside the board square).
  double At(double x, double y) const {
    const double s = sc.board.marker.size;
    if (std::abs(x) <= 0.5 * s && std::abs(y) <= 0.5 * s) {
      // Cell (row, col) of the bitmap: row 0 is the marker's top edge, at
      // board y = +s/2, column 0 at board x = -s/2 (OpenCV corner order).
      const int n = cells.rows;
      const int col = std::min(n - 1, static_cast<int>((x + 0.5 * s) / s * n));
      const int row = std::min(n - 1, static_cast<int>((0.5 * s - y) / s * n));
      return cells.at<uint8_t>(row, col) > 127 ? kPaper : kInk;
    }
    for (const Eigen::Vector2d& d : dots) {
      const double dx = x - d.x(), dy = y - d.y();
      if (!sc.board.divot && dx * dx + dy * dy <= dot_r2) return kInk;
    }
    if (sc.printed_circle_radius > 0) {
      const double r = std::sqrt(x * x + y * y);
      if (std::abs(r - sc.printed_circle_radius) <= 0.5 * sc.printed_line_width)
        return kInk;
    }
    return kPaper;
  }
};

// A grey-brown table with a smooth grain, BGR reflectances.
cv::Vec3d TableAt(double x, double y) {
  const double grain = 1 + 0.10 * std::sin(95 * x + 3 * std::sin(40 * y)) +
                       0.05 * std::sin(310 * (x + 0.4 * y));
  return cv::Vec3d(0.30, 0.37, 0.45) * grain;
}

}  // namespace

cv::Mat RenderColor(const Scenario& sc, const cv::Mat& marker_cells,
                    const std::vector<Eigen::Vector3d>& true_dots,
                    const Rigid3& T_camera_board, const cv::Mat& sample_grid,
                    std::mt19937& rng) {
  const ColorIntrinsics& K = sc.camera.color;
  const int ss = std::max(1, sc.supersample);
  BoardTexture tex{sc, marker_cells, {}, std::pow(0.5 * sc.dot_diameter, 2)};
  for (const Eigen::Vector3d& d : true_dots) tex.dots.push_back(d.head<2>());

  const Rigid3 T_board_camera = T_camera_board.inverse();
  const Eigen::Matrix3d R = T_board_camera.rotation();
  const Eigen::Vector3d o = T_board_camera.t;
  const double half = sc.board_half_size;

  // Box filter over each pixel's ss x ss samples (pixel area integration).
  cv::Mat acc(K.height, K.width, CV_64FC3, cv::Scalar::all(0));
  for (int r = 0; r < sample_grid.rows; ++r) {
    const cv::Vec2f* g = sample_grid.ptr<cv::Vec2f>(r);
    cv::Vec3d* out = acc.ptr<cv::Vec3d>(r / ss);
    for (int c = 0; c < sample_grid.cols; ++c) {
      const double xn = g[c][0], yn = g[c][1];
      const Eigen::Vector3d d = R * Eigen::Vector3d(xn, yn, 1.0);
      cv::Vec3d bgr = TableAt(0, 0);
      if (d.z() < 0) {
        const double lambda = -o.z() / d.z();
        const double x = o.x() + lambda * d.x(), y = o.y() + lambda * d.y();
        if (lambda > 0 && std::abs(x) <= half && std::abs(y) <= half) {
          const double a = tex.Seen(o, d, lambda);
          bgr = cv::Vec3d(a, a, a);
        } else {
          const double lt = (-sc.table_offset - o.z()) / d.z();
          if (lt > 0) bgr = TableAt(o.x() + lt * d.x(), o.y() + lt * d.y());
        }
      }
      // Mild lens vignetting so that the image is not perfectly flat.
      bgr *= 1.0 - 0.2 * (xn * xn + yn * yn);
      out[c / ss] += bgr;
    }
  }
  acc *= 255.0 / (ss * ss);
  if (sc.blur_sigma_px > 0) {
    cv::GaussianBlur(acc, acc, cv::Size(0, 0), sc.blur_sigma_px,
                     sc.blur_sigma_px, cv::BORDER_REPLICATE);
  }
  std::normal_distribution<double> noise(0.0, 1.0);
  if (sc.grey_images) {
    cv::Mat grey(K.height, K.width, CV_8U);
    for (int r = 0; r < K.height; ++r) {
      const cv::Vec3d* a = acc.ptr<cv::Vec3d>(r);
      uint8_t* out = grey.ptr<uint8_t>(r);
      for (int c = 0; c < K.width; ++c) {
        const double value =
            (a[c][0] + a[c][1] + a[c][2]) / 3 + sc.image_noise * noise(rng);
        out[c] = cv::saturate_cast<uint8_t>(std::lround(value));
      }
    }
    return grey;
  }
  cv::Mat img(K.height, K.width, CV_8UC3);
  for (int r = 0; r < K.height; ++r) {
    const cv::Vec3d* a = acc.ptr<cv::Vec3d>(r);
    cv::Vec3b* out = img.ptr<cv::Vec3b>(r);
    for (int c = 0; c < K.width; ++c) {
      for (int ch = 0; ch < 3; ++ch) {
        const double value = a[c][ch] + sc.image_noise * noise(rng);
        out[c][ch] = cv::saturate_cast<uint8_t>(std::lround(value));
      }
    }
  }
  return img;
}

cv::Mat RenderDepth(const Scenario& sc, const Rigid3& T_camera_board,
                    const SimDepthField& field, const cv::Mat& pixel_grid,
                    std::mt19937& rng) {
  const ColorIntrinsics& K = sc.camera.color;
  const DepthModel& dm = sc.camera.depth;
  const int W = K.width, H = K.height;
  // Board plane in the camera frame: n . p = n . t (n = board +z).
  const Eigen::Vector3d n = T_camera_board.rotation().col(2);
  const Eigen::Vector3d t = T_camera_board.t;
  const double n_dot_t = n.dot(t);
  const double table_n_dot_t = n.dot(t - sc.table_offset * n);
  const Rigid3 T_board_camera = T_camera_board.inverse();

  // 0 = no surface, 1 = board, 2 = table.
  cv::Mat label(H, W, CV_8U, cv::Scalar(0));
  cv::Mat depth(H, W, CV_16U, cv::Scalar(0));
  std::normal_distribution<double> n01(0.0, 1.0);
  const double max_units = 65535.0;
  for (int v = 0; v < H; ++v) {
    const cv::Vec2f* g = pixel_grid.ptr<cv::Vec2f>(v);
    for (int u = 0; u < W; ++u) {
      const double gaussian = n01(rng);  // one draw per pixel, always
      const Eigen::Vector3d ray(g[u][0], g[u][1], 1.0);
      const double denom = n.dot(ray);
      if (denom >= 0) continue;  // ray parallel to or away from the planes
      double z = n_dot_t / denom;
      uint8_t which = 1;
      const Eigen::Vector3d p_board = T_board_camera * (z * ray);
      if (z <= 0 || std::abs(p_board.x()) > sc.board_half_size ||
          std::abs(p_board.y()) > sc.board_half_size) {
        z = table_n_dot_t / denom;
        which = 2;
      }
      if (z <= 0) continue;
      const Eigen::Vector3d p = z * ray;
      const double sigma = sc.depth_noise_factor * dm.SigmaZ(z, K.fx);
      // Scale error on the true range (the same factor on z along the
      // ray), then noise and the correlated field of the depth pixel.
      const double measured = (1.0 + sc.depth_scale_bias) * z +
                              sigma * gaussian + field.Evaluate(K, u, v, p);
      const double units = std::round(measured / dm.scale);
      if (units < 1 || units > max_units) continue;
      depth.at<uint16_t>(v, u) = static_cast<uint16_t>(units);
      label.at<uint8_t>(v, u) = which;
    }
  }

  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // A D435 loses many readings at depth discontinuities (the board rim).
  if (sc.depth_edge_holes) {
    cv::Mat keep = depth.clone();
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const uint8_t l = label.at<uint8_t>(v, u);
        const bool edge = (u > 0 && label.at<uint8_t>(v, u - 1) != l) ||
                          (u + 1 < W && label.at<uint8_t>(v, u + 1) != l) ||
                          (v > 0 && label.at<uint8_t>(v - 1, u) != l) ||
                          (v + 1 < H && label.at<uint8_t>(v + 1, u) != l);
        if (edge && u01(rng) < 0.7) keep.at<uint16_t>(v, u) = 0;
      }
    }
    depth = keep;
  }

  // Random hole clusters (ellipses) until the requested fraction of the
  // image area is covered.
  const long target = std::lround(sc.depth_hole_fraction * W * H);
  long holes = 0;
  cv::Mat hole(H, W, CV_8U, cv::Scalar(0));
  std::uniform_real_distribution<double> radius(1.5, 7.0);
  std::uniform_real_distribution<double> angle(0.0, M_PI);
  while (holes < target) {
    const double cu = u01(rng) * W, cv_ = u01(rng) * H;
    const double a = radius(rng), b = radius(rng), th = angle(rng);
    const double ct = std::cos(th), st = std::sin(th);
    const int ext = static_cast<int>(std::ceil(std::max(a, b)));
    for (int v = std::max(0, static_cast<int>(cv_) - ext);
         v <= std::min(H - 1, static_cast<int>(cv_) + ext); ++v) {
      for (int u = std::max(0, static_cast<int>(cu) - ext);
           u <= std::min(W - 1, static_cast<int>(cu) + ext); ++u) {
        const double du = u + 0.5 - cu, dv = v + 0.5 - cv_;
        const double e1 = (ct * du + st * dv) / a;
        const double e2 = (-st * du + ct * dv) / b;
        if (e1 * e1 + e2 * e2 > 1 || hole.at<uint8_t>(v, u)) continue;
        hole.at<uint8_t>(v, u) = 1;
        depth.at<uint16_t>(v, u) = 0;
        ++holes;
      }
    }
  }

  // The D435's invalid band on the left (the left imager's blind columns).
  const int band = std::min(W, std::max(0, sc.depth_border_px));
  if (band > 0) depth.colRange(0, band).setTo(0);
  return depth;
}

Board CircleBoard(int num_dots, double radius, double marker_size) {
  Board b;
  b.marker.dictionary = "DICT_4X4_50";
  b.marker.id = 0;
  b.marker.size = marker_size;
  for (int i = 0; i < num_dots; ++i) {
    const double a = 2 * M_PI * i / num_dots;
    Dot d;
    d.id = i;
    d.xyz = Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), 0.0);
    // Round to the micrometre like a printed drawing's coordinates.
    // (+ 0.0 turns a rounded -0 into 0.)
    for (int k = 0; k < 2; ++k)
      d.xyz[k] = std::round(d.xyz[k] * 1e6) / 1e6 + 0.0;
    b.dots.push_back(d);
  }
  TopPoint top;
  top.xyz = Eigen::Vector3d(0, 0, 0.05);
  b.top = top;
  return b;
}

}  // namespace sim

double SimDepthField::Evaluate(const ColorIntrinsics& K, double u, double v,
                               const Eigen::Vector3d& p_in_camera) const {
  double e = offset + tilt.x() * (u - K.cx) / (0.5 * K.width) +
             tilt.y() * (v - K.cy) / (0.5 * K.height);
  for (size_t k = 0; k < wave_directions.size(); ++k) {
    e += wave_amplitude *
         std::sin(2 * M_PI * wave_directions[k].dot(p_in_camera.head<2>()) /
                      wave_length +
                  wave_phases[k]);
  }
  return e;
}

}  // namespace touchcal
