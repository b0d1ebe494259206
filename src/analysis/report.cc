// uncertainty-report (include/touchcal/report.h): the analysis (weak
// directions, advice, bounds, verdicts). The HTML page is written in
// report_html.cc, its SVG plots in report_svg.cc, the PNG overlay in
// overlay.cc.
#include "touchcal/report.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "src/analysis/report_html.h"
#include "src/analysis/report_internal.h"
#include "src/core/text_util.h"
#include "touchcal/compare.h"
#include "touchcal/errors.h"
#include "touchcal/input_checks.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/summary.h"

namespace touchcal {

namespace report_internal {

std::string Esc(const std::string& s) { return text::XmlEscape(s); }

std::string Fix(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string Arrow(const std::string& parent, const std::string& child) {
  return parent + " \u2190 " + child;
}

// "parent<-child" as displayed.
std::string Display(const std::string& name) {
  const size_t k = name.find("<-");
  return k == std::string::npos ? name
                                : Arrow(name.substr(0, k), name.substr(k + 2));
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

Bounds PartBounds(const Matrix6d& C, bool rotation, uint32_t seed) {
  Bounds b;
  const int o = rotation ? 3 : 0;
  b.rms = std::sqrt(C.block<3, 3>(o, o).trace());
  std::vector<double> n;
  for (const auto& d : CovarianceDraws(C, kDraws, seed))
    n.push_back(d.segment<3>(o).norm());
  b.q95 = Quantile(n, 0.95);
  return b;
}

Bounds TransferBounds(const Rigid3& T_ab, const Matrix6d& C,
                      const Rigid3& T_b_board,
                      const std::vector<Eigen::Vector3d>& ws, uint32_t seed) {
  Bounds b;
  b.rms = PredictedTransferRms(T_ab, C, T_b_board, ws);
  std::vector<Eigen::Vector3d> pb;
  for (const auto& x : ws) pb.push_back(T_b_board * x);
  std::vector<double> e;
  e.reserve(pb.size() * 500);
  for (const auto& d : CovarianceDraws(C, 500, seed)) {
    const Rigid3 T = Perturb(T_ab, d);
    for (const auto& p : pb) e.push_back((T * p - T_ab * p).norm());
  }
  b.q95 = Quantile(e, 0.95);
  return b;
}

const Camera* CameraOf(const Observations& obs, int camera) {
  if (camera == 0) return obs.camera ? &*obs.camera : nullptr;
  if (camera < 0 || static_cast<size_t>(camera) > obs.more_cameras.size())
    return nullptr;
  return &obs.more_cameras[static_cast<size_t>(camera - 1)].camera;
}

std::string PixelWhere(const Observations& obs, int camera, bool right_eye,
                       size_t view) {
  std::string s;
  if (camera != 0) {
    const Camera* c = CameraOf(obs, camera);
    s = (c ? c->name : "camera " + std::to_string(camera)) + " ";
  }
  return s + "view " + std::to_string(view) + (right_eye ? " right" : "");
}

std::string CameraEyeTitle(const Camera& camera, bool right_eye) {
  return camera.name +
         (camera.right ? (right_eye ? " (right)" : " (left)") : "");
}

}  // namespace report_internal

using namespace report_internal;

namespace {

constexpr double kMm = kMetresToMm;
constexpr double kDeg = kRadToDeg;

// Names a direction of a transform's parent frame in words.
std::string AxisName(Eigen::Vector3d v, const std::string& parent) {
  v.normalize();
  const int k = [&] {
    int i;
    v.cwiseAbs().maxCoeff(&i);
    return i;
  }();
  static const char* kXyz[] = {"x", "y", "z"};
  char vec[96];
  std::snprintf(vec, sizeof(vec), "[%.2f %.2f %.2f]", v.x(), v.y(), v.z());
  if (parent == "board") {
    if (std::abs(v.z()) > 0.9) return "the board normal (z)";
    if (std::abs(v.z()) < 0.3) {
      if (std::abs(v[k]) > 0.9)
        return std::string("the board ") + kXyz[k] + " axis (in the plane)";
      return std::string("an in-plane board axis ") + vec;
    }
    return std::string("the board direction ") + vec;
  }
  if (std::abs(v[k]) > 0.9) return "the " + parent + " " + kXyz[k] + " axis";
  return "the " + parent + " direction " + vec;
}

}  // namespace

// ---- Weak directions
// ---------------------------------------------------------

std::optional<Rigid3> FrameFromBoard(const Observations& obs,
                                     const Calibration& cal,
                                     const std::string& frame) {
  if (frame == "board") return Rigid3::Identity();
  if (frame == "camera") {
    for (const auto& v : obs.views)
      if (auto pose = Rig::Of(obs).CameraPose(cal, v)) return pose->inverse();
    return std::nullopt;
  }
  if (const auto* eye = cal.Find(frame, "camera"); eye && frame != "board") {
    if (cal.Find("board", frame) == nullptr) {
      const auto T_camera_board = FrameFromBoard(obs, cal, "camera");
      if (!T_camera_board) return std::nullopt;
      return eye->T_parent_child * *T_camera_board;
    }
  }
  try {
    return RelativeTransform(cal, frame, "board");
  } catch (const CalibrationError&) {
    return std::nullopt;
  }
}

std::vector<WeakDirection> WeakDirections(const TransformEstimate& t,
                                          const Eigen::Vector3d& centre,
                                          double lever_arm) {
  std::vector<WeakDirection> out;
  if (!t.covariance) return out;
  // [u, r] = A [dt, r] with u = dt - [centre - t_hat]x r, then the rotation
  // scaled by the lever arm.
  Matrix6d A = Matrix6d::Identity();
  A.topRightCorner<3, 3>() = -Skew(centre - t.T_parent_child.t);
  Vector6d s;
  s << 1, 1, 1, lever_arm, lever_arm, lever_arm;
  const Matrix6d M = s.asDiagonal() * A;
  const Matrix6d S = M * *t.covariance * M.transpose();
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(0.5 * (S + S.transpose()));
  for (int k = 5; k >= 0; --k) {
    WeakDirection w;
    w.transform = t.parent + "<-" + t.child;
    w.direction = eig.eigenvectors().col(k).normalized();
    const double lambda = std::max(0.0, eig.eigenvalues()[k]);
    w.sigma = std::sqrt(lambda);
    w.information = lambda > 0 ? 1.0 / lambda : INFINITY;
    w.rotation_share = w.direction.tail<3>().squaredNorm();
    const std::string rot =
        "rotation about " + AxisName(w.direction.tail<3>(), t.parent);
    const std::string tra =
        "translation along " + AxisName(w.direction.head<3>(), t.parent);
    if (w.rotation_share > 0.8 && t.parent == "board" &&
        std::abs(w.direction.tail<3>().normalized().z()) < 0.3)
      w.name = "tilt: " + rot;
    else if (w.rotation_share > 0.8)
      w.name = rot;
    else if (w.rotation_share < 0.2)
      w.name = tra;
    else
      w.name = rot + " coupled with " + tra;
    out.push_back(w);
  }
  return out;
}

double WorkspaceSigma(const Observations& obs, const Calibration& cal,
                      const TransformEstimate& t) {
  if (!t.covariance) return std::nan("");
  const auto T_child_board = FrameFromBoard(obs, cal, t.child);
  if (!T_child_board) return std::nan("");
  return PredictedTransferRms(t.T_parent_child, *t.covariance, *T_child_board,
                              WorkspacePoints());
}

// ---- Advice
// ------------------------------------------------------------------

namespace {

struct SigmaSet {
  std::vector<std::pair<std::string, double>> sigma;  // transform, m
  std::pair<std::string, double> Largest() const {
    std::pair<std::string, double> best{"", -1};
    for (const auto& s : sigma)
      if (std::isfinite(s.second) && s.second > best.second) best = s;
    return best;
  }
  double Of(const std::string& name) const {
    for (const auto& s : sigma)
      if (s.first == name) return s.second;
    return std::nan("");
  }
};

SigmaSet EvaluateSigmas(const Observations& obs, const Calibration& cal,
                        const RefineOptions& options) {
  SigmaSet set;
  // A candidate the solver cannot use (degenerate, non-finite) is no advice.
  Calibration c;
  try {
    c = Refine(obs, cal, options);
  } catch (const CalibrationError&) {
    return set;
  }
  // A solve that fell back to the seed carries the seed's covariance: not
  // an evaluation of these observations.
  if (options.max_iterations > 0 && c.status != SolveStatus::kConverged)
    return set;
  for (const auto& t : c.transforms)
    set.sigma.push_back({t.parent + "<-" + t.child, WorkspaceSigma(obs, c, t)});
  return set;
}

// Detected points of a view replaced by their predictions at T_board_camera
// (zero residuals: the robust loss then leaves the hypothetical view alone).
bool PredictView(const Observations& obs, const Calibration& cal,
                 const Rigid3& T_board_camera, ViewObservations* v) {
  const Camera& camera = *obs.camera;
  const Rigid3 T_camera_board = T_board_camera.inverse();
  auto project = [&](const Eigen::Vector3d& x, Eigen::Vector2d* u) {
    const Eigen::Vector3d p = T_camera_board * x;
    if (p.z() <= 1e-3) return false;
    *u = ProjectPoints({p}, camera.color)[0];
    return u->x() >= 0 && u->y() >= 0 && u->x() < camera.color.width &&
           u->y() < camera.color.height;
  };
  if (obs.board.target.IsMarker()) {
    const auto c = MarkerCornersInBoard(obs.board.marker.size);
    for (int k = 0; k < 4; ++k)
      if (!project(c[k], &v->corners_px[k])) return false;
  }
  for (auto& tp : v->target_points)
    if (!project(tp.p_board, &tp.px)) return false;
  for (auto& [i, u] : v->dots_px) {
    Eigen::Vector3d x = obs.board.dots[i].xyz;
    auto it = cal.dot_corrections.find(obs.board.dots[i].id);
    if (it != cal.dot_corrections.end()) x += it->second;
    if (!project(obs.board.SeenPoint(x), &u)) return false;
  }
  return true;
}

}  // namespace

RefineOptions AdviceModel(const Observations& obs, const Calibration& cal,
                          const RefineOptions& base, std::string* note) {
  RefineOptions ro = base;
  ro.compute_covariance = true;
  ro.estimate_noise = false;
  const bool link = Rig::Of(obs).HasArmLink();
  std::ostringstream os;
  if (!link) {
    ro.max_iterations = 0;
    os << "Refine with 0 iterations at this calibration";
  } else {
    ro.max_iterations = 100;
    // The calibration's own noise model (Calibration::noise), else the
    // defaults.
    const bool stated = cal.noise.has_value();
    ro = ResidualModel(obs, cal, ro);
    ro.max_iterations = 100;
    ro.compute_covariance = true;
    ro.estimate_noise = false;
    os << "Refine re-solved from this calibration, noise fixed at ";
    if (stated)
      os << "the calibration's "
         << (cal.noise->estimated ? "estimate" : "declared model") << ": ";
    else
      os << "the defaults (the file states no noise model): ";
    os << Fix(obs.camera->corner_sigma_px * ro.pixel_sigma_scale, 3)
       << " px, arm pose " << Fix(ro.arm_pose_sigma_t * 1e3, 3) << " mm, "
       << Fix(ro.arm_pose_sigma_r * 180 / M_PI, 4) << " deg";
  }
  if (note) *note = os.str();
  return ro;
}

std::vector<AdviceItem> AdviseObservations(const Observations& obs,
                                           const Calibration& cal,
                                           const AdviceOptions& options) {
  const RefineOptions ro = AdviceModel(obs, cal, options.refine, nullptr);
  const SigmaSet base = EvaluateSigmas(obs, cal, ro);
  const auto largest = base.Largest();
  std::vector<AdviceItem> items;
  if (largest.second <= 0) return items;  // no covariance (rank-deficient)

  auto evaluate = [&](const std::string& what, const Observations& o) {
    const SigmaSet s = EvaluateSigmas(o, cal, ro);
    const auto l = s.Largest();
    if (l.second <= 0) return;
    items.push_back({what, largest.first, largest.second, l.first, l.second,
                     s.Of(largest.first), base.sigma, s.sigma});
  };

  Observations o = obs;
  if (options.touches) {
    for (size_t a = 0; a < obs.arms.size(); ++a) {
      const auto& arm = obs.arms[a];
      const auto* est = cal.Find("board", arm.name);
      if (!est) continue;
      const Rigid3 T_arm_board = est->T_parent_child.inverse();
      std::set<int> touched;
      bool touched_top = false;
      for (const auto& t : arm.touches) {
        if (t.is_top)
          touched_top = true;
        else
          touched.insert(t.dot_index);
      }
      for (size_t k = 0; k < obs.board.dots.size(); ++k) {
        TouchObservation t;
        t.dot_index = static_cast<int>(k);
        Eigen::Vector3d x = obs.board.dots[k].xyz;
        auto it = cal.dot_corrections.find(obs.board.dots[k].id);
        if (it != cal.dot_corrections.end()) x += it->second;
        t.p_in_arm = T_arm_board * x;
        o.arms[a].touches.push_back(t);
        const std::string id = std::to_string(obs.board.dots[k].id);
        evaluate(touched.count(static_cast<int>(k))
                     ? "touch dot " + id + " again with " + arm.name
                     : "touch dot " + id + " with " + arm.name +
                           " (not touched yet)",
                 o);
        o.arms[a].touches.pop_back();
      }
      if (obs.board.top && obs.board.top->xyz) {
        TouchObservation t;
        t.is_top = true;
        t.p_in_arm = T_arm_board * *obs.board.top->xyz;
        o.arms[a].touches.push_back(t);
        evaluate(touched_top ? "touch the top point again with " + arm.name
                             : "touch the top point with " + arm.name,
                 o);
        o.arms[a].touches.pop_back();
      }
    }
  }
  const Rig rig = Rig::Of(obs);
  if (options.views &&
      (rig.mount == Mount::kFixedCamera || rig.mount == Mount::kCameraOnArm)) {
    // The recorded view with the most depth points as the template.
    const ViewObservations* best = nullptr;
    for (const auto& v : obs.views)
      if (v.marker_found && Rig::Of(obs).CameraPose(cal, v) &&
          (!best || v.depth_points.size() > best->depth_points.size()))
        best = &v;
    if (best) {
      const Rigid3 T_board_camera = *Rig::Of(obs).CameraPose(cal, *best);
      std::vector<std::pair<std::string, Rigid3>> poses;
      const std::string from = "view " + std::to_string(best->view_index);
      poses.push_back(
          {"record one more view (as " + from + ")", T_board_camera});
      const bool on_arm = rig.mount == Mount::kCameraOnArm;
      if (on_arm) {
        for (int axis = 0; axis < 2; ++axis)
          for (double deg : {15.0, -15.0}) {
            const Rigid3 R = Rigid3::FromRotationVector(
                Eigen::Vector3d::Unit(axis) * deg / kDeg,
                Eigen::Vector3d::Zero());
            char what[128];
            std::snprintf(what, sizeof(what),
                          "record one more view, tilted %+.0f deg about the "
                          "board %s axis from %s",
                          deg, axis == 0 ? "x" : "y", from.c_str());
            poses.push_back({what, R * T_board_camera});
          }
      }
      for (const auto& [what, T_new] : poses) {
        ViewObservations v = *best;
        v.view_index = obs.views.size();  // unique: keys the depth nuisance
        if (!PredictView(obs, cal, T_new, &v)) continue;
        // Depth: the same board points, seen from the new pose.
        const Rigid3 T_move = T_new.inverse() * T_board_camera;
        for (auto& p : v.depth_points) p = T_move * p;
        if (on_arm) {
          // The tip pose that puts the camera there: First^-1 T_new Last^-1.
          const auto first = rig.First(cal);
          const auto last = rig.Last(cal);
          if (!first || !last) continue;
          v.T_arm_tip = first->inverse() * T_new * last->inverse();
        }
        o.views.push_back(std::move(v));
        evaluate(what, o);
        o.views.pop_back();
      }
    }
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const AdviceItem& a, const AdviceItem& b) {
                     return a.after < b.after;
                   });
  if (options.count > 0 && static_cast<int>(items.size()) > options.count)
    items.resize(options.count);
  return items;
}

// ---- Depth pattern ---------------------------------------------------------

DepthPatternTest TestDepthPattern(const DepthResiduals& d, double radius_px,
                                  double z_limit) {
  DepthPatternTest t;
  t.view = d.view;
  t.camera = d.camera;
  t.radius_px = radius_px;
  t.z_limit = z_limit;
  std::vector<Eigen::Vector2d> px;
  std::vector<double> z;
  for (size_t i = 0; i < d.residual.size() && i < d.pixel.size(); ++i) {
    const double s = i < d.sigma.size() ? d.sigma[i] : 0;
    if (!d.pixel[i].allFinite() || !std::isfinite(d.residual[i]) || !(s > 0))
      continue;
    px.push_back(d.pixel[i]);
    z.push_back(d.residual[i] / s);
  }
  const size_t n = z.size();
  t.points = n;
  if (n < 10 || !(radius_px > 0)) {
    t.finding = "not tested (" + std::to_string(n) + " points)";
    return t;
  }
  double m = 0;
  for (double v : z) m += v;
  m /= n;
  double m2 = 0;
  for (double& v : z) {
    v -= m;
    m2 += v * v;
  }
  // Neighbours through a grid of radius-sized cells.
  std::map<std::pair<long, long>, std::vector<size_t>> grid;
  auto cell = [&](const Eigen::Vector2d& p) {
    return std::make_pair(static_cast<long>(std::floor(p.x() / radius_px)),
                          static_cast<long>(std::floor(p.y() / radius_px)));
  };
  for (size_t i = 0; i < n; ++i) grid[cell(px[i])].push_back(i);
  const double r2 = radius_px * radius_px;
  std::vector<double> degree(n, 0);
  double pairs = 0, cross = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto c = cell(px[i]);
    for (long dy = -1; dy <= 1; ++dy)
      for (long dx = -1; dx <= 1; ++dx) {
        auto it = grid.find({c.first + dx, c.second + dy});
        if (it == grid.end()) continue;
        for (size_t j : it->second) {
          if (j <= i || (px[i] - px[j]).squaredNorm() > r2) continue;
          pairs += 1;
          degree[i] += 1;
          degree[j] += 1;
          cross += z[i] * z[j];
        }
      }
  }
  t.neighbour_pairs = pairs;
  if (pairs == 0 || !(m2 > 0)) {
    t.finding =
        "not tested (no two points within " + Fix(radius_px, 1) + " px)";
    return t;
  }
  const double N = static_cast<double>(n);
  const double W = 2 * pairs;  // w_ij = w_ji = 1 per pair
  t.morans_i = N / W * (2 * cross) / m2;
  t.expected = -1.0 / (N - 1);
  const double S1 = 2 * W;  // 1/2 sum_ij (w_ij + w_ji)^2 = 1/2 sum_ij 4 w_ij
  double S2 = 0;
  for (double k : degree) S2 += 4 * k * k;
  const double var = (N * N * S1 - N * S2 + 3 * W * W) / ((N * N - 1) * W * W) -
                     t.expected * t.expected;
  t.z = var > 0 ? (t.morans_i - t.expected) / std::sqrt(var) : std::nan("");
  t.tested = std::isfinite(t.z);
  t.pass = t.tested && std::abs(t.z) <= z_limit;
  char buf[320];
  if (!t.tested) {
    t.finding = "not tested (no variance)";
  } else if (t.pass) {
    std::snprintf(buf, sizeof(buf),
                  "no spatial structure (Moran's I = %.3f, z = %.1f; %zu "
                  "points, neighbours within %.1f px)",
                  t.morans_i, t.z, n, radius_px);
    t.finding = buf;
  } else if (t.z > 0) {
    // The variance of a mean of n residuals correlated by I between each
    // point and its k neighbours (on average) is (1 + k I) / n of the
    // independent one's; the depth cap allows for inflation^2.
    const double k = W / N;
    t.design_effect = 1 + k * t.morans_i;
    const double allowed = d.inflation * d.inflation;
    t.accounted = t.design_effect <= allowed;
    if (t.accounted)
      std::snprintf(buf, sizeof(buf),
                    "spatially correlated (Moran's I = %.2f, z = %.0f; %zu "
                    "points, neighbours within %.1f px): expected; accounted "
                    "for by the depth model's cap, which weighs the view as "
                    "%.0f independent points (the correlation within %.1f px "
                    "leaves about %.0f)",
                    t.morans_i, t.z, n, radius_px, N / allowed, radius_px,
                    N / t.design_effect);
    else
      std::snprintf(buf, sizeof(buf),
                    "spatially correlated (Moran's I = %.2f, z = %.0f; %zu "
                    "points, neighbours within %.1f px): waves or "
                    "quantisation beyond what the noise model includes (about "
                    "%.0f independent points, the model counts %.0f)",
                    t.morans_i, t.z, n, radius_px, N / t.design_effect,
                    N / allowed);
    t.finding = buf;
  } else {
    std::snprintf(buf, sizeof(buf),
                  "anti-correlated between neighbours (Moran's I = %.2f, z = "
                  "%.0f; %zu points, neighbours within %.1f px): a pattern "
                  "the noise model does not include",
                  t.morans_i, t.z, n, radius_px);
    t.finding = buf;
  }
  return t;
}

// ---- Verdicts --------------------------------------------------------------

namespace {

std::string GroupVerdict(const ResidualGroup& g,
                         const std::string& sigma_text) {
  char buf[512];
  const double f = g.variance_factor;
  if (f < 0.5) {
    std::snprintf(buf, sizeof(buf),
                  "%s residuals are smaller than the declared noise%s "
                  "(chi\u00b2/dof %.2f): the predicted sigmas are conservative "
                  "for what this sensor constrains.",
                  g.name.c_str(), sigma_text.c_str(), f);
  } else if (f > 2.0) {
    std::snprintf(buf, sizeof(buf),
                  "%s residuals are larger than the declared noise%s "
                  "(chi\u00b2/dof %.2f): the predicted sigmas are optimistic "
                  "by about %.1fx unless outliers explain it.",
                  g.name.c_str(), sigma_text.c_str(), f, std::sqrt(f));
  } else {
    std::snprintf(
        buf, sizeof(buf),
        "%s residuals match the declared noise%s (chi\u00b2/dof %.2f).",
        g.name.c_str(), sigma_text.c_str(), f);
  }
  std::string s = buf;
  s[0] = static_cast<char>(std::toupper(s[0]));
  return s;
}

// The depth group: its size (chi2/dof) and its spatial structure. "Match the
// declared noise" only when both hold in every tested view.
std::string DepthVerdict(const ResidualGroup& g,
                         const std::vector<DepthPatternTest>& tests) {
  std::vector<const DepthPatternTest*> tested, failed, accounted;
  for (const auto& t : tests) {
    if (!t.tested) continue;
    tested.push_back(&t);
    if (t.accounted)
      accounted.push_back(&t);
    else if (!t.pass)
      failed.push_back(&t);
  }
  const double f = g.variance_factor;
  const bool size_ok = f >= 0.5 && f <= 2.0;
  if (tested.empty())
    return GroupVerdict(g, "") + " (spatial structure not tested)";
  char buf[640];
  if (failed.empty() && !accounted.empty()) {
    std::snprintf(buf, sizeof(buf),
                  "spatial correlation in %zu of %zu view%s within what the "
                  "depth model's cap of effective points accounts for",
                  accounted.size(), tested.size(),
                  tested.size() > 1 ? "s" : "");
    if (size_ok)
      return "Depth residuals match the declared noise (chi\u00b2/dof " +
             Fix(f, 2) + "; " + buf + ").";
    return GroupVerdict(g, "") + " Depth residuals show " + buf + ".";
  }
  if (failed.empty()) {
    double zmax = 0;
    for (const auto* t : tested) zmax = std::max(zmax, std::abs(t->z));
    std::snprintf(buf, sizeof(buf),
                  "no spatial structure in %zu view%s (Moran's I of the "
                  "whitened residuals, |z| <= %.1f, largest %.1f)",
                  tested.size(), tested.size() > 1 ? "s" : "",
                  tested[0]->z_limit, zmax);
    if (size_ok)
      return "Depth residuals match the declared noise (chi\u00b2/dof " +
             Fix(f, 2) + "; " + buf + ").";
    return GroupVerdict(g, "") + " Depth residuals show " + buf + ".";
  }
  const DepthPatternTest* worst = failed[0];
  for (const auto* t : failed)
    if (std::abs(t->z) > std::abs(worst->z)) worst = t;
  // The finding without its leading words: "(Moran's I = ...): ...".
  std::string detail = worst->finding;
  const size_t open = detail.find('(');
  if (open != std::string::npos) detail = detail.substr(open);
  std::snprintf(
      buf, sizeof(buf),
      "Depth residuals are %s in %zu of %zu views, most in view %zu %s.",
      worst->z > 0 ? "spatially correlated"
                   : "anti-correlated between neighbours",
      failed.size(), tested.size(), worst->view, detail.c_str());
  std::string out = buf;
  if (size_ok)
    return out + " Their size fits the declared noise (chi\u00b2/dof " +
           Fix(f, 2) +
           "), but not their independence: the depth covariance is optimistic.";
  return out + " Their size: chi\u00b2/dof " + Fix(f, 2) +
         (f < 0.5 ? " (smaller than declared)." : " (larger than declared).");
}

}  // namespace

UncertaintyReport BuildUncertaintyReport(const Session& session,
                                         const Observations& obs,
                                         const Calibration& cal,
                                         const ReportOptions& options) {
  CheckCalibrationGeometry(obs, cal,
                           options.calibration_label.empty()
                               ? "calibration"
                               : options.calibration_label);
  UncertaintyReport rep;
  ReportAnalysis analysis;
  const auto ws = WorkspacePoints();
  analysis.res = EvaluateResiduals(
      obs, cal, ResidualModel(obs, cal, options.advice.refine));
  const ResidualSet& res = analysis.res;
  bool& any_cov = analysis.any_cov;
  for (const auto& t : cal.transforms) any_cov |= t.covariance.has_value();
  // The board origin in a frame: the centre of the weak-direction analysis.
  auto centre_in = [&](const std::string& frame) {
    const auto T = FrameFromBoard(obs, cal, frame);
    return T ? T->t : Eigen::Vector3d::Zero();
  };

  // Tool pairs with a covariance (unordered, arms sorted, camera last).
  std::vector<ToolPair>& pairs = analysis.pairs;
  if (cal.reference == "board") {
    std::vector<std::string> tools = BoardTools(cal);
    std::stable_sort(tools.begin(), tools.end(),
                     [](const auto& x, const auto& y) {
                       const bool cx = x == "camera", cy = y == "camera";
                       return cx != cy ? cy : x < y;
                     });
    uint32_t seed = 7;
    for (size_t i = 0; i < tools.size(); ++i)
      for (size_t j = i + 1; j < tools.size(); ++j) {
        const auto C = CovarianceOf(cal, tools[i], tools[j]);
        if (!C) continue;
        ToolPair p{tools[i],
                   tools[j],
                   RelativeTransform(cal, tools[i], tools[j]),
                   RelativeTransform(cal, tools[j], "board"),
                   *C,
                   {}};
        p.transfer = TransferBounds(p.T_ab, p.C, p.T_b_board, ws, seed++);
        pairs.push_back(p);
      }
    std::stable_sort(pairs.begin(), pairs.end(),
                     [](const ToolPair& x, const ToolPair& y) {
                       return (x.b == "camera") < (y.b == "camera");
                     });
  }

  // Verdicts.
  auto& verdicts = rep.verdicts;
  if (!any_cov)
    verdicts.push_back(
        "This calibration (" + cal.method +
        ") has no covariance, so no uncertainty can be stated; run "
        "refine-calibration --method refined to get one. Residuals and "
        "outliers below still apply.");
  for (const auto& p : pairs) {
    char buf[512];
    if (p.b == "camera")
      std::snprintf(
          buf, sizeof(buf),
          "Points seen by the camera reach %s to %.2f mm (95%%: "
          "%.2f mm) within 50 mm of the board centre, 0-50 mm above it.",
          p.a.c_str(), p.transfer.rms * kMm, p.transfer.q95 * kMm);
    else
      std::snprintf(buf, sizeof(buf),
                    "%s\u2194%s points agree to %.2f mm (95%%: %.2f mm) within "
                    "50 mm of the board centre, 0-50 mm above it.",
                    p.a.c_str(), p.b.c_str(), p.transfer.rms * kMm,
                    p.transfer.q95 * kMm);
    verdicts.push_back(buf);
    ToleranceVerdict tv;
    tv.pair = p.a + "<->" + p.b;
    tv.what = p.b == "camera" ? "camera to arm" : "point transfer";
    tv.rms_m = p.transfer.rms;
    tv.bound_m = p.transfer.q95;
    tv.tolerance_m = options.tolerance_m;
    tv.pass = std::isfinite(tv.bound_m) && tv.bound_m <= tv.tolerance_m;
    rep.tolerance.push_back(tv);
  }
  // A camera on an arm: the hand-eye, for points seen in the first view.
  const Rig rig = Rig::Of(obs);
  if (rig.mount == Mount::kCameraOnArm) {
    const FramePair frames = rig.CameraFrames();
    const auto* eye = cal.Find(frames.parent, frames.child);
    const auto T_camera_board = FrameFromBoard(obs, cal, "camera");
    if (eye && eye->covariance && T_camera_board) {
      const Bounds b = TransferBounds(eye->T_parent_child, *eye->covariance,
                                      *T_camera_board, ws, 5);
      char buf[512];
      std::snprintf(buf, sizeof(buf),
                    "Points seen by the camera are placed in %s_tip's frame "
                    "to %.2f mm (95%%: %.2f mm) within 50 mm of the board "
                    "centre, 0-50 mm above it (hand-eye only, first view).",
                    rig.carrier.c_str(), b.rms * kMm, b.q95 * kMm);
      verdicts.push_back(buf);
      ToleranceVerdict tv;
      tv.pair = rig.CarrierTip() + "<->camera";
      tv.what = "hand-eye (first view)";
      tv.rms_m = b.rms;
      tv.bound_m = b.q95;
      tv.tolerance_m = options.tolerance_m;
      tv.pass = std::isfinite(tv.bound_m) && tv.bound_m <= tv.tolerance_m;
      rep.tolerance.push_back(tv);
    }
  }
  {
    const TransformEstimate* worst = nullptr;
    double worst_sigma = -1;
    for (const auto& t : cal.transforms) {
      const double s = WorkspaceSigma(obs, cal, t);
      if (std::isfinite(s) && s > worst_sigma) {
        worst_sigma = s;
        worst = &t;
      }
    }
    if (worst) {
      const Matrix6d& C = *worst->covariance;
      const auto weak = WeakDirections(*worst, centre_in(worst->parent));
      char buf[768];
      std::snprintf(buf, sizeof(buf),
                    "The least certain transform is %s: %.2f mm and %.3f deg "
                    "(1-sigma), %.2f mm for workspace points; its weakest "
                    "direction is %s. See \"What to record next\".",
                    Arrow(worst->parent, worst->child).c_str(),
                    std::sqrt(C.topLeftCorner<3, 3>().trace()) * kMm,
                    std::sqrt(C.bottomRightCorner<3, 3>().trace()) * kDeg,
                    worst_sigma * kMm,
                    weak.empty() ? "?" : weak[0].name.c_str());
      verdicts.push_back(buf);
    }
  }
  for (const auto& d : res.depth)
    rep.depth_patterns.push_back(TestDepthPattern(
        d, options.depth_pattern_radius_px, options.depth_pattern_z_limit));
  for (const auto& g : res.groups) {
    // Priors (board flatness, depth nuisance, depth scale) are not a sensor.
    if (g.name == "board" || g.name == "depth-nuisance" ||
        g.name == "depth-scale" || g.count == 0)
      continue;
    std::string sigma_text;
    if (g.name == "corner" || g.name == "dot")
      sigma_text = obs.camera
                       ? " of " + Fix(obs.camera->corner_sigma_px, 2) + " px"
                       : "";
    if (g.name == "depth")
      verdicts.push_back(DepthVerdict(g, rep.depth_patterns));
    else
      verdicts.push_back(GroupVerdict(g, sigma_text));
  }
  // The camera's depth scale and the refinement's named misfits (issue 16).
  if (cal.depth_scale) verdicts.push_back(FormatDepthScale(cal));
  for (const auto& w : cal.warnings)
    if (w.rfind("unmodelled misfit", 0) == 0) verdicts.push_back(w);
  // Outliers (recomputed; the file's list is shown as well).
  std::vector<Outlier>& outliers = analysis.outliers;
  for (const auto& t : res.touches)
    if (t.Whitened() > options.outlier_threshold_sigmas)
      outliers.push_back(
          {"touch",
           t.arm + (t.dot_id < 0 ? " top" : " dot " + std::to_string(t.dot_id)),
           t.Whitened(), t.error_in_arm.norm() * kMm, "mm"});
  for (const auto& p : res.pixels) {
    const double w = p.Error().norm() / p.sigma_px;
    if (w > options.outlier_threshold_sigmas)
      outliers.push_back({p.kind,
                          PixelWhere(obs, p.camera, p.right_eye, p.view) + " " +
                              p.kind + " " + std::to_string(p.index),
                          w, p.Error().norm(), "px"});
  }
  std::sort(
      outliers.begin(), outliers.end(),
      [](const Outlier& a, const Outlier& b) { return a.sigmas > b.sigmas; });
  if (outliers.empty()) {
    verdicts.push_back("No touch, corner or dot residual exceeds " +
                       Fix(options.outlier_threshold_sigmas, 0) + " sigma.");
  } else {
    std::string s = std::to_string(outliers.size()) + " outlier" +
                    (outliers.size() > 1 ? "s" : "") + " above " +
                    Fix(options.outlier_threshold_sigmas, 0) + " sigma: ";
    for (size_t k = 0; k < std::min<size_t>(3, outliers.size()); ++k)
      s += (k ? "; " : "") + outliers[k].group + " " + outliers[k].what + " (" +
           Fix(outliers[k].sigmas, 1) + " sigma, " + Fix(outliers[k].size, 2) +
           " " + outliers[k].unit + ")";
    s += outliers.size() > 3 ? "; ..." : "";
    s += ". Re-record them if they are mistakes.";
    verdicts.push_back(s);
  }

  // Advice.
  if (options.include_advice && any_cov) {
    AdviceModel(obs, cal, options.advice.refine, &rep.advice_model);
    rep.advice = AdviseObservations(obs, cal, options.advice);
  }

  // Weak directions: the two weakest of each transform.
  if (any_cov)
    for (const auto& t : cal.transforms) {
      const auto w = WeakDirections(t, centre_in(t.parent));
      if (w.size() < 6) continue;
      rep.weak_directions.push_back(w[0]);
      rep.weak_directions.push_back(w[1]);
    }

  // Pose-pair sessions: every sample's residual, and which one to drop or
  // re-take (the largest, re-solved without it).
  for (const auto& t : res.target_poses) {
    PoseSampleRow row;
    row.view = t.view;
    row.translation_mm = t.error_t.norm() * 1e3;
    row.rotation_deg = t.error_r.norm() * 180 / M_PI;
    row.sigmas = t.Whitened();
    row.flagged = row.sigmas > options.outlier_threshold_sigmas;
    rep.pose_samples.push_back(row);
  }
  if (rep.pose_samples.size() >= 4) {
    const auto worst =
        std::max_element(rep.pose_samples.begin(), rep.pose_samples.end(),
                         [](const PoseSampleRow& a, const PoseSampleRow& b) {
                           return a.sigmas < b.sigmas;
                         });
    const FramePair chain = Rig::Of(obs).CameraFrames();
    const auto* before = cal.Find(chain.parent, chain.child);
    if (before) {
      Observations without = obs;
      without.views.erase(
          std::remove_if(without.views.begin(), without.views.end(),
                         [&](const ViewObservations& v) {
                           return v.view_index == worst->view;
                         }),
          without.views.end());
      try {
        const Calibration again = CalibrateObservations(without);
        if (const auto* after = again.Find(chain.parent, chain.child)) {
          PoseSampleAdvice a;
          a.view = worst->view;
          a.sigmas = worst->sigmas;
          a.transform = chain.parent + "<-" + chain.child;
          a.shift_mm =
              (after->T_parent_child.t - before->T_parent_child.t).norm() * 1e3;
          a.shift_deg = after->T_parent_child.q.angularDistance(
                            before->T_parent_child.q) *
                        180 / M_PI;
          if (before->covariance)
            a.sigma_mm =
                std::sqrt(before->covariance->topLeftCorner<3, 3>().trace()) *
                1e3;
          rep.pose_advice = a;
        }
      } catch (const std::exception&) {
        // Without it the rest does not calibrate: the sample is needed.
      }
    }
  }

  // Overlays (not for pose-pair sessions: they have no images): every
  // camera and eye, in the chosen view (options.overlay_view) where that
  // camera saw the target there, else its first view with the target found
  // and a pose.
  if (obs.camera && !session.dir.empty() &&
      !session.board.target.IsExternal()) {
    for (int c = 0; c <= static_cast<int>(obs.more_cameras.size()); ++c) {
      const Observations slice =
          c == 0 ? Observations() : obs.CameraSlice(static_cast<size_t>(c - 1));
      const Observations& cam_obs = c == 0 ? obs : slice;
      const Camera& camera = *cam_obs.camera;
      const Rig rig = Rig::Of(cam_obs);
      for (const bool right : {false, true}) {
        if (right && !camera.right) continue;
        auto usable = [&](int v) {
          if (v < 0 || v >= static_cast<int>(cam_obs.views.size()) ||
              v >= static_cast<int>(session.views.size()))
            return false;
          const ViewObservations& view = cam_obs.views[v];
          const View& sv = session.views[v];
          const size_t k = static_cast<size_t>(c - 1);
          const std::string& image =
              c == 0 ? (right ? sv.right : sv.color)
                     : (k < sv.more.size()
                            ? (right ? sv.more[k].right : sv.more[k].color)
                            : std::string());
          return !image.empty() && view.marker_found &&
                 (!right || !view.right_points.empty()) &&
                 rig.CameraPose(cal, view).has_value();
        };
        // The first camera's left eye keeps the requested view as it is.
        int v = options.overlay_view;
        if (!(c == 0 && !right && v >= 0) && !usable(v)) {
          v = -1;
          for (int k = 0; k < static_cast<int>(cam_obs.views.size()); ++k)
            if (usable(k)) {
              v = k;
              break;
            }
        }
        if (v < 0) continue;
        ReportOverlay o;
        o.camera = c;
        o.right_eye = right;
        o.camera_name = camera.name;
        o.title = CameraEyeTitle(camera, right);
        o.file_suffix = c == 0 && !right
                            ? std::string()
                            : "-" + camera.name + (right ? "-right" : "");
        o.view = static_cast<size_t>(v);
        o.image = RenderOverlay(session, obs, cal, o.view, c, right);
        if (c == 0 && !right) {
          rep.overlay = o.image;
          analysis.overlay_view = v;
        }
        rep.overlays.push_back(o);
      }
    }
  }

  WriteReportHtml(session, obs, cal, options, analysis, &rep);
  return rep;
}

}  // namespace touchcal
