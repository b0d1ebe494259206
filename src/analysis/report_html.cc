// uncertainty-report's HTML page (src/analysis/report_html.h): one
// self-contained file, inline CSS and SVG (report_svg.cc), the overlay as a
// data: URI.
#include "src/analysis/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <sstream>

#include "src/analysis/report_internal.h"
#include "src/core/text_util.h"
#include "touchcal/metrics.h"
#include "touchcal/png_io.h"
#include "touchcal/rig.h"
#include "touchcal/version.h"

namespace touchcal {
namespace report_internal {

namespace {

constexpr double kMm = kMetresToMm;
constexpr double kDeg = kRadToDeg;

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
.passfail{border:2px solid;padding:4px 14px;margin:8px 0}.passfail.pass{border-color:#276a27;background:#f0f8f0}
.passfail.fail{border-color:#a33;background:#fbf0f0}.decision{font-size:17px}tr.pass td:last-child{color:#276a27}tr.fail td:last-child{color:#a33}
td.wrap{white-space:normal;max-width:560px}.cap{font-size:12px;color:#555;max-width:820px}td{white-space:nowrap}.small{font-size:12px;color:#555}
)";

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string Pct(double before, double after) {
  if (!(before > 0)) return "";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%+.0f%%", 100.0 * (after - before) / before);
  return buf;
}

}  // namespace

void WriteReportHtml(const Session& session, const Observations& obs,
                     const Calibration& cal, const ReportOptions& options,
                     const ReportAnalysis& analysis, UncertaintyReport* rep) {
  const ResidualSet& res = analysis.res;
  const bool any_cov = analysis.any_cov;
  const std::vector<ToolPair>& pairs = analysis.pairs;
  const std::vector<Outlier>& outliers = analysis.outliers;
  const std::vector<std::string>& verdicts = rep->verdicts;
  std::ostringstream h;
  const std::string title =
      options.title.empty()
          ? "touchcal uncertainty report: " +
                (session.name.empty() ? std::string("session") : session.name)
          : options.title;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<title>" << Esc(title) << "</title>\n<style>" << kCss << "</style>\n"
    << "</head>\n<body>\n<h1>" << Esc(title) << "</h1>\n";
  h << "<p class=\"small\">Calibration: " << Esc(options.calibration_label)
    << " &middot; method <b>" << Esc(cal.method) << "</b>"
    << (cal.status == SolveStatus::kNone
            ? std::string()
            : " (" + Esc(SolveStatusName(cal.status)) +
                  (cal.status_detail.empty() ? ""
                                             : ": " + Esc(cal.status_detail)) +
                  ")")
    << " &middot; " << obs.arms.size() << " arms, " << obs.views.size()
    << " views"
    << ", " << MountName(Rig::Of(obs).mount)
    << (Rig::Of(obs).HasArmLink() ? " (" + Esc(Rig::Of(obs).carrier) + ")"
                                  : std::string())
    << ". Units: mm and degrees; files are in metres. 1-sigma values are RMS "
       "errors predicted by the covariance; 95% bounds from "
    << kDraws << " draws of it.</p>\n";
  h << "<p class=\"small meta\">Date <b>"
    << Esc(options.date.empty() ? UtcNow() : options.date)
    << "</b> &middot; touchcal <b>" << Esc(VersionString())
    << "</b> &middot; session <b>"
    << Esc(session.dir.empty() ? std::string("(none)")
                               : std::filesystem::absolute(session.dir)
                                     .lexically_normal()
                                     .string())
    << "</b>";
  if (!options.session_fingerprint.empty())
    h << " &middot; session fingerprint <b>" << Esc(options.session_fingerprint)
      << "</b>";
  h << " &middot; method <b>" << Esc(cal.method) << "</b></p>\n";
  auto section = [&](const std::string& id, const std::string& heading) {
    rep->sections.push_back(id);
    h << "<h2 id=\"" << id << "\">" << Esc(heading) << "</h2>\n";
  };

  // The verdict box: can I use it at this tolerance?
  section("tolerance", "Can I use it? Tolerance " +
                           Fix(options.tolerance_m * kMm, 2) + " mm");
  {
    const auto& tv = rep->tolerance;
    size_t failed = 0;
    for (const auto& t : tv) failed += !t.pass;
    const bool pass = !tv.empty() && failed == 0;
    h << "<div class=\"passfail " << (pass ? "pass" : "fail")
      << "\">\n<p class=\"decision\">";
    if (tv.empty())
      h << "<b>NO DECISION</b>: this calibration has no covariance for any "
           "tool pair, so "
           "no bound can be compared with the tolerance.";
    else if (pass)
      h << "<b>PASS</b>: every pair's 95% point-transfer bound is within "
        << Fix(options.tolerance_m * kMm, 2) << " mm.";
    else
      h << "<b>FAIL</b>: " << failed << " of " << tv.size() << " pair"
        << (tv.size() > 1 ? "s" : "") << " exceed" << (failed == 1 ? "s" : "")
        << " " << Fix(options.tolerance_m * kMm, 2) << " mm.";
    h << "</p>\n";
    if (!tv.empty()) {
      h << "<table><tr><th class=\"l\">pair</th><th "
           "class=\"l\">what</th><th>RMS (mm)</th>"
           "<th class=\"l\">decision</th></tr>\n";
      for (const auto& t : tv) {
        const size_t k = t.pair.find("<->");
        const std::string shown =
            k == std::string::npos
                ? t.pair
                : t.pair.substr(0, k) + " \u2194 " + t.pair.substr(k + 3);
        h << "<tr class=\"" << (t.pass ? "pass" : "fail")
          << "\"><td class=\"l\">" << Esc(shown) << "</td><td class=\"l\">"
          << Esc(t.what) << "</td><td>" << Fix(t.rms_m * kMm, 2)
          << "</td><td class=\"l\">95% bound " << Fix(t.bound_m * kMm, 2)
          << " mm " << (t.pass ? "&le;" : "&gt;") << " "
          << Fix(t.tolerance_m * kMm, 2) << " mm: <b>"
          << (t.pass ? "PASS" : "FAIL") << "</b></td></tr>\n";
      }
      h << "</table>\n";
    }
    h << "<p class=\"cap\">95% bound: the 95% quantile of the error of a "
         "workspace point (within "
         "50 mm of the board centre, 0-50 mm above it) mapped between the "
         "pair's frames, over the "
         "points and 500 draws of the covariance (with the joint solve's "
         "cross-covariances). It "
         "trusts the declared noise: read the residual lines below before "
         "relying on it. "
         "--tolerance-mm sets the tolerance.</p>\n</div>\n";
  }

  section("verdict", "Verdict");
  h << "<div class=\"verdict\"><ul>\n";
  for (const auto& v : verdicts) h << "<li>" << Esc(v) << "</li>\n";
  h << "</ul></div>\n";

  // Transforms.
  section("transforms",
          "Transforms (T_parent_child) with 1-sigma and 95% bounds");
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
  h << "</table>\n<p class=\"cap\">1&sigma; |t| = sqrt(trace of the "
       "translation "
       "covariance), the RMS length of the translation error; 1&sigma; angle "
       "likewise for the rotation (covariance convention of geometry.h: "
       "parent frame, left perturbation). Workspace point 1&sigma;: RMS error "
       "of a point within 50 mm of the board centre, 0-50 mm above it, mapped "
       "from the child's frame into the parent's.</p>\n";

  section("relative", "Relative transforms between tools");
  if (pairs.empty()) {
    h << "<p>No relative transform with a covariance in this "
         "calibration.</p>\n";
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
      << "</td><td>" << Fix(g.chi2, 1) << "</td><td>"
      << Fix(g.variance_factor, 3) << "</td><td>" << file_vf << "</td></tr>\n";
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
    << (cal.variance_factor > 0 ? Fix(cal.variance_factor, 3) : "")
    << "</td></tr>\n";
  h << "</table>\n";
  // Pixels per camera and eye (the groups pool them).
  {
    struct Sums {
      size_t corners = 0, dots = 0;
      double corner2 = 0, dot2 = 0, white2 = 0, max_px = 0;
    };
    std::map<std::pair<int, bool>, Sums> by_eye;
    for (const auto& p : res.pixels) {
      Sums& s = by_eye[{p.camera, p.right_eye}];
      const double e2 = p.Error().squaredNorm();
      if (p.kind == "dot") {
        ++s.dots;
        s.dot2 += e2;
      } else {
        ++s.corners;
        s.corner2 += e2;
      }
      s.white2 += e2 / (p.sigma_px * p.sigma_px);
      s.max_px = std::max(s.max_px, std::sqrt(e2));
    }
    if (!by_eye.empty()) {
      h << "<h3>Pixels per camera and eye</h3>\n<table class=\"eyes\"><tr>"
           "<th class=\"l\">camera</th><th>corners</th><th>corner RMS "
           "(px)</th><th>dots</th><th>dot RMS (px)</th><th>largest "
           "(px)</th><th>mean square (sigma\u00b2)</th></tr>\n";
      auto rms = [](double sum2, size_t n) {
        return n ? Fix(std::sqrt(sum2 / (2.0 * n)), 3) : std::string();
      };
      for (const auto& [key, s] : by_eye) {
        const Camera* camera = CameraOf(obs, key.first);
        const std::string name = camera ? CameraEyeTitle(*camera, key.second)
                                        : "camera " + std::to_string(key.first);
        h << "<tr><td class=\"l\">" << Esc(name) << "</td><td>" << s.corners
          << "</td><td>" << rms(s.corner2, s.corners) << "</td><td>" << s.dots
          << "</td><td>" << rms(s.dot2, s.dots) << "</td><td>"
          << Fix(s.max_px, 3) << "</td><td>"
          << Fix(s.white2 / (2.0 * (s.corners + s.dots)), 3) << "</td></tr>\n";
      }
      h << "</table>\n";
    }
  }
  h << "<p class=\"cap\">Recomputed from the session and the "
       "calibration: touches per component in the arm frame, corners and dots "
       "in pixels, depth as point-to-plane distance after the per-view "
       "offset/tilt fit; board and depth-nuisance are the priors, in sigmas. "
       "chi\u00b2/dof near 1 means the declared noise fits; the "
       "dof are shared in proportion to each group's count. Pixels per "
       "camera and eye: RMS per axis of the raw (distorted) image's "
       "reprojection minus detection, and the mean square of the residuals "
       "divided by their sigma per axis (near 1 when the declared pixel "
       "noise fits, before the dof correction).</p>\n";

  section("outliers", "Outliers");
  if (outliers.empty() && cal.outliers.empty()) {
    h << "<p class=\"ok\">None above "
      << Fix(options.outlier_threshold_sigmas, 0) << " sigma.</p>\n";
  } else {
    h << "<table><tr><th class=\"l\">group</th><th class=\"l\">what</th>"
         "<th>normalised (sigma)</th><th>size</th></tr>\n";
    const size_t limit =
        static_cast<size_t>(std::max(0, options.max_outliers_listed));
    const size_t shown = std::min(limit, outliers.size());
    for (size_t k = 0; k < shown; ++k) {
      const auto& o = outliers[k];
      h << "<tr><td class=\"l\">" << Esc(o.group) << "</td><td class=\"l\">"
        << Esc(o.what) << "</td><td>" << Fix(o.sigmas, 1) << "</td><td>"
        << Fix(o.size, 3) << " " << o.unit << "</td></tr>\n";
    }
    h << "</table>\n";
    if (outliers.size() > shown) {
      std::map<std::string, size_t> rest;
      for (size_t k = shown; k < outliers.size(); ++k)
        ++rest[outliers[k].group];
      h << "<p class=\"small more\">The worst " << shown << " of "
        << outliers.size() << " are listed; " << outliers.size() - shown
        << " more (";
      size_t i = 0;
      for (const auto& [g, n] : rest)
        h << (i++ ? ", " : "") << n << " " << Esc(g);
      h << ") between " << Fix(outliers.back().sigmas, 1) << " and "
        << Fix(outliers[shown].sigmas, 1) << " sigma.</p>\n";
    }
    if (!cal.outliers.empty()) {
      h << "<p class=\"small\">Listed in the calibration file: ";
      std::vector<size_t> order(cal.outliers.size());
      for (size_t k = 0; k < order.size(); ++k) order[k] = k;
      std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) {
        return cal.outliers[x].normalized_residual >
               cal.outliers[y].normalized_residual;
      });
      const size_t file_shown = std::min(limit, order.size());
      for (size_t k = 0; k < file_shown; ++k) {
        const auto& o = cal.outliers[order[k]];
        h << (k ? "; " : "") << Esc(o.group + " " + o.what) << " ("
          << Fix(o.normalized_residual, 1) << " sigma)";
      }
      if (order.size() > file_shown)
        h << "; and " << order.size() - file_shown << " more";
      h << ".</p>\n";
    }
  }

  if (!rep->pose_samples.empty()) {
    section("pose-samples",
            "Pose samples: each measured target pose against the calibration");
    if (const auto& a = rep->pose_advice) {
      const bool flagged = a->sigmas > options.outlier_threshold_sigmas;
      h << "<p class=\"" << (flagged ? "warn" : "ok") << "\">"
        << (flagged ? "Drop or re-take " : "The most influential sample is ")
        << "view " << a->view << " (" << Fix(a->sigmas, 1)
        << " sigma): without it " << Esc(a->transform) << " moves by "
        << Fix(a->shift_mm, 3) << " mm and " << Fix(a->shift_deg, 4)
        << " deg (its 1-sigma: " << Fix(a->sigma_mm, 3) << " mm)"
        << (flagged ? "." : "; no sample is above the outlier threshold.")
        << "</p>\n";
    }
    h << "<table><tr><th>view</th><th>translation (mm)</th><th>rotation "
         "(deg)</th>"
         "<th>normalised (sigma)</th><th class=\"l\">flag</th></tr>\n";
    for (const auto& row : rep->pose_samples)
      h << "<tr><td>" << row.view << "</td><td>" << Fix(row.translation_mm, 3)
        << "</td><td>" << Fix(row.rotation_deg, 4) << "</td><td>"
        << Fix(row.sigmas, 2) << "</td><td class=\"l\">"
        << (row.flagged ? "outlier" : "") << "</td></tr>\n";
    h << "</table>\n";
  }

  section("weak", "Weak directions");
  if (!any_cov) {
    h << "<p>Needs a covariance.</p>\n";
  } else {
    h << "<table><tr><th class=\"l\">transform</th><th class=\"l\">weakest "
         "direction</th><th>1&sigma; (mm)</th><th class=\"l\">second "
         "weakest</th><th>1&sigma; (mm)</th></tr>\n";
    const auto& w = rep->weak_directions;  // two per transform
    for (size_t k = 0; k + 1 < w.size(); k += 2)
      h << "<tr><td class=\"l\">" << Esc(Display(w[k].transform))
        << "</td><td class=\"l\">" << Esc(w[k].name) << "</td><td>"
        << Fix(w[k].sigma * kMm, 3) << "</td><td class=\"l\">"
        << Esc(w[k + 1].name) << "</td><td>" << Fix(w[k + 1].sigma * kMm, 3)
        << "</td></tr>\n";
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
  } else if (rep->advice.empty()) {
    h << "<p>Needs a covariance of the refinement at this calibration.</p>\n";
  } else {
    const auto& a0 = rep->advice[0];
    h << "<p>Largest workspace point 1&sigma; now: <b>"
      << Esc(Display(a0.largest_before)) << "</b> " << Fix(a0.before * kMm, 3)
      << " mm. Best candidates:</p>\n"
      << "<table><tr><th>#</th><th class=\"l\">record</th><th>"
      << Esc(Display(a0.largest_before))
      << " after (mm)</th><th>change</th><th class=\"l\">largest after</th>"
         "<th>(mm)</th></tr>\n";
    const size_t shown = std::min<size_t>(5, rep->advice.size());
    for (size_t k = 0; k < shown; ++k) {
      const auto& a = rep->advice[k];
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
      for (const auto& [n, v] : rep->advice[0].sigma_before)
        if (n == name) now = v;
      const AdviceItem* best = nullptr;
      double best_after = INFINITY;
      for (const auto& a : rep->advice)
        for (const auto& [n, v] : a.sigma_after)
          if (n == name && v < best_after) {
            best_after = v;
            best = &a;
          }
      if (!best || !std::isfinite(now)) continue;
      h << "<tr><td class=\"l\">" << Esc(Arrow(t.parent, t.child))
        << "</td><td>" << Fix(now * kMm, 3) << "</td><td class=\"l\">"
        << Esc(best->what) << "</td><td>" << Fix(best_after * kMm, 3)
        << "</td><td>" << Pct(now, best_after) << "</td></tr>\n";
    }
    h << "</table>\n<p class=\"cap\">Each candidate (" << rep->advice.size()
      << " evaluated: a touch of every dot and the top point by every "
         "calibrated arm, and one more view) is added to the observations as "
         "if measured exactly where the calibration predicts it (zero "
         "residual), and the covariance is recomputed with the refinement's "
         "model at this calibration ("
      << Esc(rep->advice_model)
      << "). Ranked by the "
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
  if (const Rig rig = Rig::Of(obs); rig.mount == Mount::kCameraOnArm) {
    const FramePair frames = rig.CameraFrames();
    const auto* eye = cal.Find(frames.parent, frames.child);
    const auto T_camera_board = FrameFromBoard(obs, cal, "camera");
    if (eye && eye->covariance && T_camera_board) {
      h << SvgTransferHeatMap(
          obs.board, Arrow(eye->parent, eye->child) + " (first view)",
          eye->T_parent_child, *eye->covariance, *T_camera_board);
      ++heatmaps;
    }
  }
  h << "</div>\n";
  if (heatmaps == 0) h << "<p>Needs a covariance.</p>\n";
  h << "<p class=\"cap\">Predicted 1&sigma; (RMS, mm) of a point at each "
       "board position, 0 mm and 50 mm above the board, mapped between the "
       "two frames, on board x / y axes; both maps of a figure share one "
       "colour scale (its bar), and the legend names what is drawn.</p>\n";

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
    if (!corner.empty())
      h << SvgHistogram("corner / target point (x and y)", corner);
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
      if (!mine.empty())
        h << SvgTouchVectors(obs.board, cal, arm.name, mine, max_xy);
    }
  }
  h << "</div>\n<p class=\"cap\">Board frame, seen from above. Arrow: the "
       "in-plane part of (where the calibration maps the touch) - (the "
       "dot), magnified as stated; the number: its height part in mm. "
       "The legend of each panel names what it shows.</p>\n";

  section("depth-maps", "Depth residuals per view");
  h << "<div class=\"plots\">\n";
  // Each view's depth with the intrinsics of the camera it is of; with
  // several cameras the title names the camera.
  for (const auto& d : res.depth)
    if (const Camera* camera = CameraOf(obs, d.camera))
      h << SvgDepthMap(*camera, d,
                       obs.more_cameras.empty() ? std::string() : camera->name);
  h << "</div>\n";
  if (res.depth.empty()) h << "<p>No depth points.</p>\n";
  if (!rep->depth_patterns.empty()) {
    h << "<h3>Spatial structure against the noise "
         "model</h3>\n<table><tr><th>view</th>"
         "<th>points</th><th>neighbour pairs</th><th>Moran's "
         "I</th><th>E[I]</th><th>z</th>"
         "<th class=\"l\">finding</th></tr>\n";
    for (const auto& t : rep->depth_patterns)
      h << "<tr class=\"" << (t.pass || t.accounted ? "pass" : "fail")
        << "\"><td>"
        << (t.camera == 0 ? std::to_string(t.view)
                          : Esc(PixelWhere(obs, t.camera, false, t.view)))
        << "</td><td>" << t.points << "</td><td>" << Fix(t.neighbour_pairs, 0)
        << "</td><td>" << Fix(t.morans_i, 3) << "</td><td>"
        << Fix(t.expected, 5) << "</td><td>" << Fix(t.z, 1)
        << "</td><td class=\"l wrap\">"
        << (t.pass        ? "<b>pass</b>: "
            : t.accounted ? "<b>expected</b>: "
            : t.tested    ? "<b>fail</b>: "
                          : "")
        << Esc(t.finding) << "</td></tr>\n";
    h << "</table>\n";
  }
  h << "<p class=\"cap\">Signed point-to-plane distance (mm) of the depth "
       "points, averaged over 5 px cells, in image coordinates, after the "
       "per-view offset and tilt fit (its values are in each caption). A "
       "pattern means depth errors the model does not capture. The table tests "
       "for one: Moran's I of the residuals divided by their declared sigma, "
       "over the pairs of points within "
    << Fix(options.depth_pattern_radius_px, 1)
    << " px of each other; independent residuals (the noise model) give I "
       "near E[I] = -1/(n-1) and |z| &le; "
    << Fix(options.depth_pattern_z_limit, 1) << ".</p>\n";

  // Overlays: the first camera's left eye, then every other camera and eye.
  section("overlay", "Reprojection overlay");
  if (obs.camera && !session.dir.empty()) {
    if (rep->overlays.empty())
      h << "<p>No view with the target found and a camera pose.</p>\n";
    const bool titled = rep->overlays.size() > 1;
    for (const ReportOverlay& o : rep->overlays) {
      const std::vector<uchar> png = EncodePng(o.image);
      if (titled)
        h << "<h3 class=\"overlay-title\">" << Esc(o.title) << "</h3>\n";
      h << "<p><img alt=\"overlay of view " << o.view
        << (titled ? " (" + Esc(o.title) + ")" : std::string()) << "\" width=\""
        << o.image.cols << "\" height=\"" << o.image.rows
        << "\" src=\"data:image/png;base64," << Base64(png) << "\"></p>\n"
        << "<p class=\"cap\">View " << o.view
        << (titled ? ", " + Esc(o.title) : std::string())
        << ". Green circles: detections; red "
           "crosses: the same points reprojected with the calibration; "
           "coloured squares: every arm's touches mapped board &larr; arm "
           "&larr; touch and projected, with their offset from the dot "
           "magnified 10x.</p>\n";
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
  rep->html = h.str();
}

}  // namespace report_internal
}  // namespace touchcal
