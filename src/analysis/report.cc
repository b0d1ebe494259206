// uncertainty-report (include/touchcal/report.h): the analysis (weak
// directions, advice, bounds, verdicts) and the HTML page. The SVG plots
// are in report_svg.cc, the PNG overlay in overlay.cc.
#include "touchcal/report.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "src/analysis/report_internal.h"
#include "touchcal/compare.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/png_io.h"

namespace touchcal {

namespace report_internal {

std::string Esc(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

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

}  // namespace report_internal

using namespace report_internal;

namespace {

constexpr double kMm = 1e3;
constexpr double kDeg = 180.0 / M_PI;
constexpr int kDraws = 2000;  // draws for the 95% bounds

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

struct Bounds {
  double rms = std::nan("");
  double q95 = std::nan("");
};

// sqrt(E|d|^2) and the 95% quantile of |d| for d = translation or rotation
// part of delta ~ N(0, C).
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

// Point-transfer RMS over the workspace and the 95% quantile of the
// per-point error, pooled over points and draws.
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

std::string Pct(double before, double after) {
  if (!(before > 0)) return "";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%+.0f%%", 100.0 * (after - before) / before);
  return buf;
}

}  // namespace

// ---- Weak directions ---------------------------------------------------------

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

// ---- Advice ------------------------------------------------------------------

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
  const Calibration c = Refine(obs, cal, options);
  // A solve that fell back to the seed carries the seed's covariance: not
  // an evaluation of these observations.
  if (options.max_iterations > 0 && c.status != SolveStatus::kConverged) return set;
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
    if (!project(x, &u)) return false;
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
      os << "the calibration's " << (cal.noise->estimated ? "estimate" : "declared model")
         << ": ";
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
      poses.push_back({"record one more view (as " + from + ")", T_board_camera});
      const bool on_arm = rig.mount == Mount::kCameraOnArm;
      if (on_arm) {
        for (int axis = 0; axis < 2; ++axis)
          for (double deg : {15.0, -15.0}) {
            const Rigid3 R = Rigid3::FromRotationVector(
                Eigen::Vector3d::Unit(axis) * deg / kDeg, Eigen::Vector3d::Zero());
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

// ---- The page ----------------------------------------------------------------

namespace {

std::string Base64(const std::vector<uchar>& data) {
  static const char* kTable =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  for (size_t i = 0; i < data.size(); i += 3) {
    uint32_t v = data[i] << 16;
    if (i + 1 < data.size()) v |= data[i + 1] << 8;
    if (i + 2 < data.size()) v |= data[i + 2];
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < data.size() ? kTable[(v >> 6) & 63] : '=';
    out += i + 2 < data.size() ? kTable[v & 63] : '=';
  }
  return out;
}

const char kCss[] = R"(
body{font-family:"DejaVu Sans",Arial,sans-serif;margin:24px;color:#222;max-width:1240px;font-size:14px}
h1{font-size:22px;margin-bottom:4px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}
h3{font-size:15px;margin:14px 0 4px 0}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f0f0}td.l,th.l{text-align:left}
.verdict{background:#f4f8ff;border-left:4px solid #3a6fd8;padding:8px 14px}
.verdict li{margin:3px 0}.warn{color:#a33}.ok{color:#276a27}
.plots{display:flex;flex-wrap:wrap;gap:14px}.plot{border:1px solid #ddd;padding:6px;background:#fff}
.cap{font-size:12px;color:#555;max-width:820px}td{white-space:nowrap}.small{font-size:12px;color:#555}
)";

std::string GroupVerdict(const ResidualGroup& g, const std::string& sigma_text) {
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
    std::snprintf(buf, sizeof(buf),
                  "%s residuals match the declared noise%s (chi\u00b2/dof %.2f).",
                  g.name.c_str(), sigma_text.c_str(), f);
  }
  std::string s = buf;
  s[0] = static_cast<char>(std::toupper(s[0]));
  return s;
}

}  // namespace

UncertaintyReport BuildUncertaintyReport(const Session& session,
                                         const Observations& obs,
                                         const Calibration& cal,
                                         const ReportOptions& options) {
  UncertaintyReport rep;
  const auto ws = WorkspacePoints();
  const ResidualSet res =
      EvaluateResiduals(obs, cal, ResidualModel(obs, cal, options.advice.refine));
  bool any_cov = false;
  for (const auto& t : cal.transforms) any_cov |= t.covariance.has_value();
  // The board origin in a frame: the centre of the weak-direction analysis.
  auto centre_in = [&](const std::string& frame) {
    const auto T = FrameFromBoard(obs, cal, frame);
    return T ? T->t : Eigen::Vector3d::Zero();
  };

  // Tool pairs with a covariance (unordered, arms sorted, camera last).
  struct PairInfo {
    std::string a, b;
    Rigid3 T_ab, T_b_board;
    Matrix6d C;
    Bounds transfer;
  };
  std::vector<PairInfo> pairs;
  if (cal.reference == "board") {
    std::vector<std::string> tools = BoardTools(cal);
    std::stable_sort(tools.begin(), tools.end(), [](const auto& x, const auto& y) {
      const bool cx = x == "camera", cy = y == "camera";
      return cx != cy ? cy : x < y;
    });
    uint32_t seed = 7;
    for (size_t i = 0; i < tools.size(); ++i)
      for (size_t j = i + 1; j < tools.size(); ++j) {
        const auto C = CovarianceOf(cal, tools[i], tools[j]);
        if (!C) continue;
        PairInfo p{tools[i], tools[j], RelativeTransform(cal, tools[i], tools[j]),
                   RelativeTransform(cal, tools[j], "board"), *C, {}};
        p.transfer = TransferBounds(p.T_ab, p.C, p.T_b_board, ws, seed++);
        pairs.push_back(p);
      }
    std::stable_sort(pairs.begin(), pairs.end(),
                     [](const PairInfo& x, const PairInfo& y) {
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
      std::snprintf(buf, sizeof(buf),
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
                    worst_sigma * kMm, weak.empty() ? "?" : weak[0].name.c_str());
      verdicts.push_back(buf);
    }
  }
  for (const auto& g : res.groups) {
    if (g.name == "board" || g.name == "depth-nuisance" || g.count == 0) continue;
    std::string sigma_text;
    if (g.name == "corner" || g.name == "dot")
      sigma_text = obs.camera ? " of " + Fix(obs.camera->corner_sigma_px, 2) + " px" : "";
    verdicts.push_back(GroupVerdict(g, sigma_text));
  }
  // Outliers (recomputed; the file's list is shown as well).
  struct Outlier {
    std::string group, what;
    double sigmas, size;
    std::string unit;
  };
  std::vector<Outlier> outliers;
  for (const auto& t : res.touches)
    if (t.Whitened() > options.outlier_threshold_sigmas)
      outliers.push_back({"touch",
                          t.arm + (t.dot_id < 0 ? " top" : " dot " + std::to_string(t.dot_id)),
                          t.Whitened(), t.error_in_arm.norm() * kMm, "mm"});
  for (const auto& p : res.pixels) {
    const double w = p.Error().norm() / p.sigma_px;
    if (w > options.outlier_threshold_sigmas)
      outliers.push_back({p.kind,
                          "view " + std::to_string(p.view) + " " + p.kind + " " +
                              std::to_string(p.index),
                          w, p.Error().norm(), "px"});
  }
  std::sort(outliers.begin(), outliers.end(),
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

  // ---- HTML.
  std::ostringstream h;
  const std::string title =
      options.title.empty()
          ? "touchcal uncertainty report: " + (session.name.empty() ? std::string("session") : session.name)
          : options.title;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<title>" << Esc(title) << "</title>\n<style>" << kCss << "</style>\n"
    << "</head>\n<body>\n<h1>" << Esc(title) << "</h1>\n";
  h << "<p class=\"small\">Calibration: " << Esc(options.calibration_label)
    << " &middot; method <b>" << Esc(cal.method) << "</b>"
    << (cal.status == SolveStatus::kNone ? "" : " (" + Esc(SolveStatusName(cal.status)) + (cal.status_detail.empty() ? "" : ": " + Esc(cal.status_detail)) + ")")
    << " &middot; " << obs.arms.size() << " arms, " << obs.views.size()
    << " views" << (obs.camera ? ", camera " + Esc(obs.camera->mount == "fixed" ? std::string("fixed") : "on " + obs.camera->mount) : "")
    << ". Units: mm and degrees; files are in metres. 1-sigma values are RMS "
       "errors predicted by the covariance; 95% bounds from "
    << kDraws << " draws of it.</p>\n";
  auto section = [&](const std::string& id, const std::string& heading) {
    rep.sections.push_back(id);
    h << "<h2 id=\"" << id << "\">" << Esc(heading) << "</h2>\n";
  };

  section("verdict", "Verdict");
  h << "<div class=\"verdict\"><ul>\n";
  for (const auto& v : verdicts) h << "<li>" << Esc(v) << "</li>\n";
  h << "</ul></div>\n";

  // Transforms.
  section("transforms", "Transforms (T_parent_child) with 1-sigma and 95% bounds");
  h << "<table><tr><th class=\"l\">transform</th><th>t x, y, z (mm)</th>"
       "<th>rotation (deg)</th><th>1&sigma; |t| (mm)</th><th>95% |t| (mm)</th>"
       "<th>1&sigma; x, y, z (mm)</th><th>1&sigma; angle (deg)</th>"
       "<th>95% angle (deg)</th><th>1&sigma; about x, y, z (deg)</th>"
       "<th>workspace point 1&sigma; (mm)</th></tr>\n";
  uint32_t seed = 100;
  for (const auto& t : cal.transforms) {
    const Eigen::Vector3d r = t.T_parent_child.rotation_vector();
    h << "<tr><td class=\"l\">" << Esc(Arrow(t.parent, t.child)) << "</td><td>"
      << Fix(t.T_parent_child.t.x() * kMm, 2) << ", "
      << Fix(t.T_parent_child.t.y() * kMm, 2) << ", "
      << Fix(t.T_parent_child.t.z() * kMm, 2) << "</td><td>"
      << Fix(r.norm() * kDeg, 2) << "</td>";
    if (t.covariance) {
      const Matrix6d& C = *t.covariance;
      const Bounds bt = PartBounds(C, false, seed++);
      const Bounds br = PartBounds(C, true, seed++);
      h << "<td>" << Fix(bt.rms * kMm, 3) << "</td><td>" << Fix(bt.q95 * kMm, 3)
        << "</td><td>" << Fix(std::sqrt(C(0, 0)) * kMm, 3) << ", "
        << Fix(std::sqrt(C(1, 1)) * kMm, 3) << ", "
        << Fix(std::sqrt(C(2, 2)) * kMm, 3) << "</td><td>"
        << Fix(br.rms * kDeg, 4) << "</td><td>" << Fix(br.q95 * kDeg, 4)
        << "</td><td>" << Fix(std::sqrt(C(3, 3)) * kDeg, 4) << ", "
        << Fix(std::sqrt(C(4, 4)) * kDeg, 4) << ", "
        << Fix(std::sqrt(C(5, 5)) * kDeg, 4) << "</td><td>"
        << Fix(WorkspaceSigma(obs, cal, t) * kMm, 3) << "</td>";
    } else {
      h << "<td colspan=\"7\" class=\"l\">no covariance</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n<p class=\"cap\">1&sigma; |t| = sqrt(trace of the translation "
       "covariance), the RMS length of the translation error; 1&sigma; angle "
       "likewise for the rotation (covariance convention of geometry.h: "
       "parent frame, left perturbation). Workspace point 1&sigma;: RMS error "
       "of a point within 50 mm of the board centre, 0-50 mm above it, mapped "
       "from the child's frame into the parent's.</p>\n";

  section("relative", "Relative transforms between tools");
  if (pairs.empty()) {
    h << "<p>No relative transform with a covariance in this calibration.</p>\n";
  } else {
    h << "<table><tr><th class=\"l\">pair</th><th>1&sigma; |t| (mm)</th>"
         "<th>95% |t| (mm)</th><th>1&sigma; angle (deg)</th><th>95% angle "
         "(deg)</th><th>point transfer 1&sigma; (mm)</th><th>95% point "
         "(mm)</th></tr>\n";
    for (const auto& p : pairs) {
      const Bounds bt = PartBounds(p.C, false, seed++);
      const Bounds br = PartBounds(p.C, true, seed++);
      h << "<tr><td class=\"l\">" << Esc(Arrow(p.a, p.b)) << "</td><td>"
        << Fix(bt.rms * kMm, 3) << "</td><td>" << Fix(bt.q95 * kMm, 3)
        << "</td><td>" << Fix(br.rms * kDeg, 4) << "</td><td>"
        << Fix(br.q95 * kDeg, 4) << "</td><td>" << Fix(p.transfer.rms * kMm, 3)
        << "</td><td>" << Fix(p.transfer.q95 * kMm, 3) << "</td></tr>\n";
    }
    h << "</table>\n<p class=\"cap\">Point transfer: a workspace point "
         "expressed in the second tool's frame and mapped into the first's; "
         "the 95% column is the 95% quantile of the per-point error over the "
         "workspace and 500 draws of the relative covariance (which includes "
         "the cross-covariances of the joint solve).</p>\n";
  }

  section("residuals", "Residuals and chi\u00b2/dof per group");
  h << "<table><tr><th class=\"l\">group</th><th>n (scalars)</th><th>RMS</th>"
       "<th class=\"l\">unit</th><th>chi\u00b2</th><th>chi\u00b2/dof</th>"
       "<th>chi\u00b2/dof in the file</th></tr>\n";
  for (const auto& g : res.groups) {
    std::string file_vf = "";
    for (const auto& fg : cal.residuals)
      if (fg.name == g.name) file_vf = Fix(fg.variance_factor, 3);
    h << "<tr><td class=\"l\">" << Esc(g.name) << "</td><td>" << g.count
      << "</td><td>" << Fix(g.rms, 4) << "</td><td class=\"l\">" << Esc(g.unit)
      << "</td><td>" << Fix(g.chi2, 1) << "</td><td>" << Fix(g.variance_factor, 3)
      << "</td><td>" << file_vf << "</td></tr>\n";
  }
  // Groups only the refinement has (e.g. its per-view arm-pose errors).
  for (const auto& fg : cal.residuals) {
    if (res.Group(fg.name)) continue;
    h << "<tr><td class=\"l\">" << Esc(fg.name) << " (file only)</td><td>"
      << fg.count << "</td><td>" << Fix(fg.rms, 4) << "</td><td class=\"l\">"
      << Esc(fg.unit) << "</td><td>" << Fix(fg.chi2, 1) << "</td><td></td><td>"
      << Fix(fg.variance_factor, 3) << "</td></tr>\n";
  }
  h << "<tr><td class=\"l\">all</td><td></td><td></td><td></td><td></td><td>"
    << Fix(res.variance_factor, 3) << "</td><td>"
    << (cal.variance_factor > 0 ? Fix(cal.variance_factor, 3) : "") << "</td></tr>\n";
  h << "</table>\n<p class=\"cap\">Recomputed from the session and the "
       "calibration: touches per component in the arm frame, corners and dots "
       "in pixels, depth as point-to-plane distance after the per-view "
       "offset/tilt fit; board and depth-nuisance are the priors, in sigmas. "
       "chi\u00b2/dof near 1 means the declared noise fits; the "
       "dof are shared in proportion to each group's count.</p>\n";

  section("outliers", "Outliers");
  if (outliers.empty() && cal.outliers.empty()) {
    h << "<p class=\"ok\">None above " << Fix(options.outlier_threshold_sigmas, 0)
      << " sigma.</p>\n";
  } else {
    h << "<table><tr><th class=\"l\">group</th><th class=\"l\">what</th>"
         "<th>normalised (sigma)</th><th>size</th></tr>\n";
    for (const auto& o : outliers)
      h << "<tr><td class=\"l\">" << Esc(o.group) << "</td><td class=\"l\">"
        << Esc(o.what) << "</td><td>" << Fix(o.sigmas, 1) << "</td><td>"
        << Fix(o.size, 3) << " " << o.unit << "</td></tr>\n";
    h << "</table>\n";
    if (!cal.outliers.empty()) {
      h << "<p class=\"small\">Listed in the calibration file: ";
      for (size_t k = 0; k < cal.outliers.size(); ++k)
        h << (k ? "; " : "") << Esc(cal.outliers[k].group + " " + cal.outliers[k].what)
          << " (" << Fix(cal.outliers[k].normalized_residual, 1) << " sigma)";
      h << ".</p>\n";
    }
  }

  section("weak", "Weak directions");
  if (!any_cov) {
    h << "<p>Needs a covariance.</p>\n";
  } else {
    h << "<table><tr><th class=\"l\">transform</th><th class=\"l\">weakest "
         "direction</th><th>1&sigma; (mm)</th><th class=\"l\">second "
         "weakest</th><th>1&sigma; (mm)</th></tr>\n";
    for (const auto& t : cal.transforms) {
      const auto w = WeakDirections(t, centre_in(t.parent));
      if (w.size() < 6) continue;
      rep.weak_directions.push_back(w[0]);
      rep.weak_directions.push_back(w[1]);
      h << "<tr><td class=\"l\">" << Esc(Arrow(t.parent, t.child))
        << "</td><td class=\"l\">" << Esc(w[0].name) << "</td><td>"
        << Fix(w[0].sigma * kMm, 3) << "</td><td class=\"l\">" << Esc(w[1].name)
        << "</td><td>" << Fix(w[1].sigma * kMm, 3) << "</td></tr>\n";
    }
    h << "</table>\n<p class=\"cap\">Eigenvectors of each transform's "
         "covariance expressed as motion of the workspace: translation of the "
         "board centre and rotation about it, the rotation scaled by a 50 mm "
         "lever arm so that both are mm of point motion. The largest "
         "eigenvalues are the smallest eigenvalues of the information. "
         "Directions are named in the parent's frame.</p>\n";
  }

  section("advice", "What to record next");
  if (!options.include_advice) {
    h << "<p>Not computed (--advice=false).</p>\n";
  } else if (rep.advice.empty()) {
    h << "<p>Needs a covariance of the refinement at this calibration.</p>\n";
  } else {
    const auto& a0 = rep.advice[0];
    h << "<p>Largest workspace point 1&sigma; now: <b>" << Esc(Display(a0.largest_before))
      << "</b> " << Fix(a0.before * kMm, 3) << " mm. Best candidates:</p>\n"
      << "<table><tr><th>#</th><th class=\"l\">record</th><th>"
      << Esc(Display(a0.largest_before))
      << " after (mm)</th><th>change</th><th class=\"l\">largest after</th>"
         "<th>(mm)</th></tr>\n";
    const size_t shown = std::min<size_t>(5, rep.advice.size());
    for (size_t k = 0; k < shown; ++k) {
      const auto& a = rep.advice[k];
      h << "<tr><td>" << k + 1 << "</td><td class=\"l\">" << Esc(a.what)
        << "</td><td>" << Fix(a.target_after * kMm, 3) << "</td><td>"
        << Pct(a.before, a.target_after) << "</td><td class=\"l\">"
        << Esc(Display(a.largest_after)) << "</td><td>" << Fix(a.after * kMm, 3)
        << "</td></tr>\n";
    }
    h << "</table>\n";
    // The best candidate for every transform (the largest is above).
    h << "<h3>Best single addition per transform</h3>\n<table><tr><th "
         "class=\"l\">transform</th><th>1&sigma; now (mm)</th><th "
         "class=\"l\">record</th><th>after (mm)</th><th>change</th></tr>\n";
    for (const auto& t : cal.transforms) {
      const std::string name = t.parent + "<-" + t.child;
      double now = std::nan("");
      for (const auto& [n, v] : rep.advice[0].sigma_before)
        if (n == name) now = v;
      const AdviceItem* best = nullptr;
      double best_after = INFINITY;
      for (const auto& a : rep.advice)
        for (const auto& [n, v] : a.sigma_after)
          if (n == name && v < best_after) {
            best_after = v;
            best = &a;
          }
      if (!best || !std::isfinite(now)) continue;
      h << "<tr><td class=\"l\">" << Esc(Arrow(t.parent, t.child)) << "</td><td>"
        << Fix(now * kMm, 3) << "</td><td class=\"l\">" << Esc(best->what)
        << "</td><td>" << Fix(best_after * kMm, 3) << "</td><td>"
        << Pct(now, best_after) << "</td></tr>\n";
    }
    h << "</table>\n<p class=\"cap\">Each candidate (" << rep.advice.size()
      << " evaluated: a touch of every dot and the top point by every "
         "calibrated arm, and one more view) is added to the observations as "
         "if measured exactly where the calibration predicts it (zero "
         "residual), and the covariance is recomputed with the refinement's "
         "model at this calibration ("
      << Esc(rep.advice_model) << "). Ranked by the "
         "largest workspace point 1&sigma; over all transforms after adding "
         "it. A repeat touch counts as an independent contact (new kinematic "
         "error); a repeated view of a fixed camera only averages pixel and "
         "depth noise.</p>\n";
  }

  // Plots.
  section("heatmap", "Point-transfer uncertainty over the board workspace");
  h << "<div class=\"plots\">\n";
  int heatmaps = 0;
  for (const auto& p : pairs) {
    h << SvgTransferHeatMap(obs.board, p.a + " \u2194 " + p.b, p.T_ab, p.C,
                            p.T_b_board);
    ++heatmaps;
  }
  if (obs.camera && !obs.camera->IsFixed()) {
    const auto* eye = cal.Find(obs.camera->mount + "_tip", "camera");
    const auto T_camera_board = FrameFromBoard(obs, cal, "camera");
    if (eye && eye->covariance && T_camera_board) {
      h << SvgTransferHeatMap(obs.board,
                              Arrow(eye->parent, eye->child) + " (first view)",
                              eye->T_parent_child, *eye->covariance,
                              *T_camera_board);
      ++heatmaps;
    }
  }
  h << "</div>\n";
  if (heatmaps == 0) h << "<p>Needs a covariance.</p>\n";
  h << "<p class=\"cap\">Predicted 1&sigma; (RMS, mm) of a point at each "
       "board position, 0 mm and 50 mm above the board, mapped between the "
       "two frames. Circle: the 50 mm workspace; dots: the reference dots.</p>\n";

  section("histograms", "Residual histograms against the expected normal");
  h << "<div class=\"plots\">\n";
  {
    std::vector<double> touch, corner, dot, depth;
    for (const auto& t : res.touches)
      for (int k = 0; k < 3; ++k) touch.push_back(t.error_in_arm[k] / t.sigma);
    for (const auto& p : res.pixels)
      for (int k = 0; k < 2; ++k)
        (p.kind == "dot" ? dot : corner).push_back(p.Error()[k] / p.sigma_px);
    for (const auto& d : res.depth)
      for (size_t i = 0; i < d.residual.size(); ++i)
        depth.push_back(d.residual[i] / d.sigma[i]);
    if (!touch.empty()) h << SvgHistogram("touch (per axis)", touch);
    if (!corner.empty()) h << SvgHistogram("corner / target point (x and y)", corner);
    if (!dot.empty()) h << SvgHistogram("dot centre (x and y)", dot);
    if (!depth.empty()) h << SvgHistogram("depth (per point)", depth);
  }
  h << "</div>\n<p class=\"cap\">Residuals divided by their declared sigma; "
       "the curve is the standard normal scaled to the count. Narrower than "
       "the curve: the declared noise is pessimistic; wider or with tails: "
       "optimistic or outliers.</p>\n";

  section("touch-vectors", "Touch residuals per dot and arm");
  h << "<div class=\"plots\">\n";
  {
    double max_xy = 0;
    for (const auto& t : res.touches)
      max_xy = std::max(max_xy, t.error_in_board.head<2>().norm());
    for (const auto& arm : obs.arms) {
      std::vector<TouchResidual> mine;
      for (const auto& t : res.touches)
        if (t.arm == arm.name) mine.push_back(t);
      if (!mine.empty()) h << SvgTouchVectors(obs.board, cal, arm.name, mine, max_xy);
    }
  }
  h << "</div>\n<p class=\"cap\">Board frame, seen from above. Arrow: the "
       "in-plane part of (where the calibration maps the touch) - (the "
       "dot), magnified as stated; the number: its height part in mm. "
       "Triangle: the top point.</p>\n";

  section("depth-maps", "Depth residuals per view");
  h << "<div class=\"plots\">\n";
  if (obs.camera)
    for (const auto& d : res.depth) h << SvgDepthMap(*obs.camera, d);
  h << "</div>\n";
  if (res.depth.empty()) h << "<p>No depth points.</p>\n";
  h << "<p class=\"cap\">Signed point-to-plane distance (mm) of the depth "
       "points, averaged over 10 px cells, in image coordinates, after the "
       "per-view offset and tilt fit (its values are in each caption). A "
       "pattern means depth errors the model does not capture.</p>\n";

  // Overlay.
  section("overlay", "Reprojection overlay");
  if (obs.camera && !session.dir.empty()) {
    int v = options.overlay_view;
    if (v < 0)
      for (size_t k = 0; k < obs.views.size(); ++k)
        if (obs.views[k].marker_found && Rig::Of(obs).CameraPose(cal, obs.views[k])) {
          v = static_cast<int>(k);
          break;
        }
    if (v >= 0) {
      rep.overlay = RenderOverlay(session, obs, cal, static_cast<size_t>(v));
      const std::vector<uchar> png = EncodePng(rep.overlay);
      h << "<p><img alt=\"overlay of view " << v << "\" width=\""
        << rep.overlay.cols << "\" height=\"" << rep.overlay.rows
        << "\" src=\"data:image/png;base64," << Base64(png) << "\"></p>\n"
        << "<p class=\"cap\">View " << v << ". Green circles: detections; red "
           "crosses: the same points reprojected with the calibration; "
           "coloured squares: every arm's touches mapped board &larr; arm "
           "&larr; touch and projected, with their offset from the dot "
           "magnified 10x.</p>\n";
    } else {
      h << "<p>No view with the target found and a camera pose.</p>\n";
    }
  } else {
    h << "<p>No camera images.</p>\n";
  }

  section("notes", "How to read this report");
  h << "<ul class=\"small\">"
       "<li>1&sigma; is the RMS error the covariance predicts (not a "
       "per-axis value unless stated); the 95% bounds are quantiles of the "
       "error length under the same Gaussian.</li>"
       "<li>The covariance is only as good as the declared noise: check "
       "chi\u00b2/dof per group and the histograms first.</li>"
       "<li>compare-calibrations reproduces the paper's checks and the "
       "leave-one-dot-out cross-validation, observed against predicted.</li>"
       "</ul>\n";
  h << "</body>\n</html>\n";
  rep.html = h.str();
  return rep;
}

}  // namespace touchcal
