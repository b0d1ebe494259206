// The inline SVG plots of uncertainty-report (src/analysis/report_internal.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "src/analysis/report_internal.h"
#include "src/core/text_util.h"

namespace touchcal {
namespace report_internal {

namespace {

constexpr double kMm = kMetresToMm;

class Svg {
 public:
  Svg(int width, int height) : width_(width), height_(height) {}

  void Rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& stroke = "none") {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.2f\" height=\"%.2f\" "
                  "fill=\"%s\" stroke=\"%s\"/>",
                  x, y, w, h, fill.c_str(), stroke.c_str());
    os_ << buf;
  }
  void Line(double x1, double y1, double x2, double y2,
            const std::string& stroke, double width = 1) {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" "
                  "stroke=\"%s\" stroke-width=\"%.2f\"/>",
                  x1, y1, x2, y2, stroke.c_str(), width);
    os_ << buf;
  }
  void Circle(double cx, double cy, double r, const std::string& fill,
              const std::string& stroke = "none", double width = 1) {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"%s\" "
                  "stroke=\"%s\" stroke-width=\"%.2f\"/>",
                  cx, cy, r, fill.c_str(), stroke.c_str(), width);
    os_ << buf;
  }
  void Text(double x, double y, const std::string& text, double size = 11,
            const std::string& anchor = "start",
            const std::string& fill = "#222") {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "<text x=\"%.1f\" y=\"%.1f\" font-size=\"%.1f\" "
                  "text-anchor=\"%s\" fill=\"%s\">",
                  x, y, size, anchor.c_str(), fill.c_str());
    os_ << buf << Esc(text) << "</text>";
  }
  // Text rotated by -90 degrees about (x, y): a vertical axis title.
  void VerticalText(double x, double y, const std::string& text,
                    double size = 11) {
    char buf[200];
    std::snprintf(buf, sizeof(buf),
                  "<text x=\"%.1f\" y=\"%.1f\" font-size=\"%.1f\" "
                  "text-anchor=\"middle\" fill=\"#222\" "
                  "transform=\"rotate(-90 %.1f %.1f)\">",
                  x, y, size, x, y);
    os_ << buf << Esc(text) << "</text>";
  }
  void Polyline(const std::vector<std::pair<double, double>>& p,
                const std::string& stroke, double width = 1.5) {
    os_ << "<polyline fill=\"none\" stroke=\"" << stroke << "\" stroke-width=\""
        << width << "\" points=\"";
    char buf[64];
    for (const auto& [x, y] : p) {
      std::snprintf(buf, sizeof(buf), "%.1f,%.1f ", x, y);
      os_ << buf;
    }
    os_ << "\"/>";
  }
  void Polygon(const std::vector<std::pair<double, double>>& p,
               const std::string& fill) {
    os_ << "<polygon fill=\"" << fill << "\" points=\"";
    char buf[64];
    for (const auto& [x, y] : p) {
      std::snprintf(buf, sizeof(buf), "%.1f,%.1f ", x, y);
      os_ << buf;
    }
    os_ << "\"/>";
  }
  std::string str(const std::string& css_class = "plot") const {
    std::ostringstream out;
    out << "<svg class=\"" << css_class << "\" width=\"" << width_
        << "\" height=\"" << height_ << "\" viewBox=\"0 0 " << width_ << " "
        << height_ << "\" role=\"img\" shape-rendering=\"" << shape_ << "\">"
        << os_.str() << "</svg>\n";
    return out.str();
  }

 private:
  int width_, height_;
  std::ostringstream os_;

 public:
  // "crispEdges" for the cell maps (no seams between cells).
  std::string shape_ = "auto";
};

std::string Hex(double r, double g, double b) {
  char buf[16];
  auto c = [](double v) {
    return static_cast<int>(std::lround(std::clamp(v, 0.0, 1.0) * 255));
  };
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", c(r), c(g), c(b));
  return buf;
}

// Viridis-like sequential map, t in [0, 1].
std::string Sequential(double t) {
  static const double kStops[5][3] = {{0.267, 0.005, 0.329},
                                      {0.230, 0.322, 0.546},
                                      {0.128, 0.567, 0.551},
                                      {0.369, 0.789, 0.383},
                                      {0.993, 0.906, 0.144}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * 4;
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  return Hex(kStops[k][0] + f * (kStops[k + 1][0] - kStops[k][0]),
             kStops[k][1] + f * (kStops[k + 1][1] - kStops[k][1]),
             kStops[k][2] + f * (kStops[k + 1][2] - kStops[k][2]));
}

// Blue - white - red, t in [-1, 1].
std::string Diverging(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, -1.0, 1.0);
  const double w[3] = {0.97, 0.97, 0.97};
  const double lo[3] = {0.13, 0.40, 0.67}, hi[3] = {0.70, 0.09, 0.17};
  const double* e = t < 0 ? lo : hi;
  const double f = std::abs(t);
  return Hex(w[0] + f * (e[0] - w[0]), w[1] + f * (e[1] - w[1]),
             w[2] + f * (e[2] - w[2]));
}

// Horizontal colour bar with end labels.
void ColourBar(Svg& svg, double x, double y, double w, bool diverging,
               const std::string& lo, const std::string& hi,
               const std::string& unit) {
  const int n = 40;
  for (int k = 0; k < n; ++k) {
    const double t = (k + 0.5) / n;
    svg.Rect(x + w * k / n, y, w / n + 0.3, 10,
             diverging ? Diverging(2 * t - 1) : Sequential(t));
  }
  svg.Rect(x, y, w, 10, "none", "#888");
  svg.Text(x, y + 22, lo, 10, "start");
  svg.Text(x + w, y + 22, hi, 10, "end");
  svg.Text(x + w / 2, y + 22, unit, 10, "middle");
}

// A round tick step giving about `count` ticks over span.
double NiceStep(double span, int count) {
  const double raw = span / std::max(1, count);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

// Ticks and labels of a horizontal axis at y (values lo..hi mapped to
// x0..x1) and of a vertical axis at x (lo..hi mapped to y0..y1, which may
// run either way), with their titles.
void XAxis(Svg& svg, double x0, double x1, double y, double lo, double hi,
           double step, const std::string& title) {
  svg.Line(x0, y, x1, y, "#444");
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9;
       v += step) {
    const double x = x0 + (v - lo) / (hi - lo) * (x1 - x0);
    svg.Line(x, y, x, y + 4, "#444");
    svg.Text(x, y + 14, Fix(std::abs(v) < 1e-9 ? 0.0 : v, step < 1 ? 1 : 0), 9,
             "middle");
  }
  svg.Text((x0 + x1) / 2, y + 26, title, 10, "middle");
}
void YAxis(Svg& svg, double x, double y0, double y1, double lo, double hi,
           double step, const std::string& title) {
  svg.Line(x, y0, x, y1, "#444");
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9;
       v += step) {
    const double y = y0 + (v - lo) / (hi - lo) * (y1 - y0);
    svg.Line(x - 4, y, x, y, "#444");
    svg.Text(x - 6, y + 3, Fix(std::abs(v) < 1e-9 ? 0.0 : v, step < 1 ? 1 : 0),
             9, "end");
  }
  svg.VerticalText(x - 38, (y0 + y1) / 2, title, 10);
}

}  // namespace

std::string SvgTransferHeatMap(const Board& board, const std::string& title,
                               const Rigid3& T_ab, const Matrix6d& C,
                               const Rigid3& T_b_board) {
  const double extent = 0.060;  // board half-width shown, m
  const double cell = 0.005;
  const int n = static_cast<int>(std::lround(2 * extent / cell));
  const double size = 200, margin = 14;
  const double heights[2] = {0.0, 0.050};
  std::vector<double> sigma[2];
  double lo = 1e300, hi = 0;
  for (int k = 0; k < 2; ++k)
    for (int iy = 0; iy < n; ++iy)
      for (int ix = 0; ix < n; ++ix) {
        const Eigen::Vector3d x(-extent + (ix + 0.5) * cell,
                                extent - (iy + 0.5) * cell, heights[k]);
        const auto J = TransformPointJacobian(T_ab, T_b_board * x);
        const double s =
            std::sqrt(std::max(0.0, (J * C * J.transpose()).trace()));
        sigma[k].push_back(s);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
  if (!(hi > lo)) hi = lo + 1e-9;
  // Two maps side by side, each with board x / y axes in mm; one colour
  // scale (lo..hi over both maps) and its bar below.
  const double ml = 46, gap = 16, oy = 42;
  const double W = margin + 2 * (ml + size) + gap;
  Svg svg(static_cast<int>(W), static_cast<int>(oy + size + 112));
  svg.shape_ = "crispEdges";
  svg.Text(margin, 16, title + ": point 1-sigma", 13);
  const double px = size / (2 * extent);
  const double tick = 0.025;  // m
  for (int k = 0; k < 2; ++k) {
    const double ox = margin + ml + k * (size + ml + gap);
    svg.Text(ox + size / 2, oy - 6,
             Fix(heights[k] * kMm, 0) + " mm above the board", 11, "middle");
    for (int iy = 0; iy < n; ++iy)
      for (int ix = 0; ix < n; ++ix)
        svg.Rect(ox + ix * cell * px, oy + iy * cell * px, cell * px + 0.3,
                 cell * px + 0.3,
                 Sequential((sigma[k][iy * n + ix] - lo) / (hi - lo)));
    auto to_svg = [&](double x, double y) {
      return std::make_pair(ox + (x + extent) * px, oy + (extent - y) * px);
    };
    const auto c = to_svg(0, 0);
    svg.Circle(c.first, c.second, 0.050 * px, "none", "#fff", 1.2);
    const double h = board.marker.size / 2;
    if (board.target.IsMarker()) {
      const auto m = to_svg(-h, h);
      svg.Rect(m.first, m.second, 2 * h * px, 2 * h * px, "none", "#fff");
    }
    for (const auto& d : board.dots) {
      const auto p = to_svg(d.xyz.x(), d.xyz.y());
      svg.Circle(p.first, p.second, 2.5, "#fff", "#000", 0.8);
    }
    XAxis(svg, ox, ox + size, oy + size, -extent * kMm, extent * kMm,
          tick * kMm, "board x (mm)");
    // y up: +extent at the top.
    YAxis(svg, ox, oy + size, oy, -extent * kMm, extent * kMm, tick * kMm,
          "board y (mm)");
  }
  const double by = oy + size + 40;
  ColourBar(svg, margin + ml, by, W - 2 * margin - ml, false, Fix(lo * kMm, 3),
            Fix(hi * kMm, 3), "point 1-sigma (mm), one scale for both maps");
  // Legend: only what is drawn.
  double lx = margin + ml;
  const double ly = by + 40;
  svg.Circle(lx + 6, ly - 4, 6, "#555");
  svg.Circle(lx + 6, ly - 4, 4.5, "none", "#fff", 1.2);
  svg.Text(lx + 16, ly, "50 mm workspace", 10);
  lx += 120;
  if (!board.dots.empty()) {
    svg.Rect(lx, ly - 10, 12, 12, "#555");
    svg.Circle(lx + 6, ly - 4, 2.5, "#fff", "#000", 0.8);
    svg.Text(lx + 16, ly, "reference dots", 10);
    lx += 110;
  }
  if (board.target.IsMarker()) {
    svg.Rect(lx, ly - 10, 12, 12, "#555");
    svg.Rect(lx + 2, ly - 8, 8, 8, "none", "#fff");
    svg.Text(lx + 16, ly, "marker", 10);
  }
  return svg.str("plot heatmap");
}

std::string SvgHistogram(const std::string& title,
                         const std::vector<double>& w) {
  const double lo = -5, hi = 5, bin = 0.25;
  const int nb = static_cast<int>(std::lround((hi - lo) / bin));
  std::vector<int> count(nb, 0);
  int below = 0, above = 0;
  double s2 = 0;
  for (double v : w) {
    s2 += v * v;
    if (v < lo) {
      ++below;
    } else if (v >= hi) {
      ++above;
    } else {
      ++count[std::min(nb - 1, static_cast<int>((v - lo) / bin))];
    }
  }
  const double n = static_cast<double>(w.size());
  const double peak_normal = n * bin / std::sqrt(2 * M_PI);
  const double top =
      std::max(peak_normal, static_cast<double>(*std::max_element(
                                count.begin(), count.end()))) *
      1.08;
  const double W = 330, H = 226, ml = 50, mt = 24, pw = W - ml - 10,
               ph = H - mt - 66;
  Svg svg(static_cast<int>(W), static_cast<int>(H));
  svg.Text(ml, 15, title, 13);
  auto X = [&](double v) { return ml + (v - lo) / (hi - lo) * pw; };
  auto Y = [&](double c) { return mt + ph - c / top * ph; };
  for (int k = 0; k < nb; ++k)
    if (count[k] > 0)
      svg.Rect(X(lo + k * bin) + 0.5, Y(count[k]), pw / nb - 1,
               mt + ph - Y(count[k]), "#8fb3e0", "#5a82b8");
  std::vector<std::pair<double, double>> curve;
  for (int k = 0; k <= 200; ++k) {
    const double v = lo + (hi - lo) * k / 200;
    curve.push_back({X(v), Y(peak_normal * std::exp(-0.5 * v * v))});
  }
  svg.Polyline(curve, "#c0392b", 1.6);
  XAxis(svg, ml, ml + pw, mt + ph, lo, hi, 2,
        "residual / declared sigma (dimensionless)");
  const double step = std::max(1.0, std::round(NiceStep(top, 4)));
  YAxis(svg, ml, mt + ph, mt, 0, top, step, "count per 0.25-sigma bin");
  char buf[160];
  std::snprintf(
      buf, sizeof(buf), "n = %zu, RMS %.2f sigma%s", w.size(),
      n > 0 ? std::sqrt(s2 / n) : 0.0,
      below + above > 0
          ? (", " + std::to_string(below + above) + " beyond 5 sigma").c_str()
          : "");
  svg.Text(ml, H - 6, buf, 10);
  // Legend (bars and curve are always drawn), stacked at the right where
  // the bars are low.
  const double lx = ml + pw - 78;
  svg.Rect(lx, mt + 2, 10, 8, "#8fb3e0", "#5a82b8");
  svg.Text(lx + 14, mt + 10, "residuals", 10);
  svg.Line(lx, mt + 20, lx + 10, mt + 20, "#c0392b", 1.6);
  svg.Text(lx + 14, mt + 24, "normal(0, 1)", 10, "start", "#c0392b");
  return svg.str("plot histogram");
}

std::string SvgTouchVectors(const Board& board, const Calibration& cal,
                            const std::string& arm,
                            const std::vector<TouchResidual>& touches,
                            double max_xy) {
  const double extent = 0.075, size = 250, margin = 10, top = 24;
  // A round magnification that makes the longest arrow at most 20 mm.
  double magnify = 1;
  for (double m : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0})
    if (max_xy * m <= 0.020) magnify = m;
  Svg svg(static_cast<int>(size + 2 * margin),
          static_cast<int>(size + top + 40));
  const double px = size / (2 * extent);
  auto to_svg = [&](double x, double y) {
    return std::make_pair(margin + (x + extent) * px, top + (extent - y) * px);
  };
  svg.Text(margin, 16,
           arm + ": touch residuals (arrows x" + Fix(magnify, 0) + ")", 13);
  svg.Rect(margin, top, size, size, "#fafafa", "#ccc");
  const auto c = to_svg(0, 0);
  svg.Circle(c.first, c.second, 0.050 * px, "none", "#ddd");
  for (const auto& d : board.dots) {
    Eigen::Vector3d x = d.xyz;
    auto it = cal.dot_corrections.find(d.id);
    if (it != cal.dot_corrections.end()) x += it->second;
    const auto p = to_svg(x.x(), x.y());
    svg.Circle(p.first, p.second, 3, "#bbb", "#666");
    svg.Text(p.first - 8, p.second - 6, std::to_string(d.id), 9, "end", "#666");
  }
  // Several readings of one dot stack their height labels.
  std::map<int, int> seen;
  for (const auto& t : touches) {
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();
    if (t.dot_index >= 0) {
      ref = board.dots[t.dot_index].xyz;
      auto it = cal.dot_corrections.find(board.dots[t.dot_index].id);
      if (it != cal.dot_corrections.end()) ref += it->second;
    }
    const auto p0 = to_svg(ref.x(), ref.y());
    // error_in_arm is predicted - measured; the touch sits at -error.
    const Eigen::Vector3d off = -t.error_in_board;
    const auto p1 =
        to_svg(ref.x() + magnify * off.x(), ref.y() + magnify * off.y());
    const std::string colour = t.Whitened() > 4 ? "#c0392b" : "#1f5fbf";
    if (t.dot_index < 0)
      svg.Polygon({{p0.first, p0.second - 5},
                   {p0.first - 4.5, p0.second + 3},
                   {p0.first + 4.5, p0.second + 3}},
                  "#888");
    svg.Line(p0.first, p0.second, p1.first, p1.second, colour, 1.6);
    svg.Circle(p1.first, p1.second, 2.2, colour);
    const int stack = seen[t.dot_index]++;
    svg.Text(p0.first + 6, p0.second + 12 + 10 * stack,
             (off.z() >= 0 ? "+" : "") + Fix(off.z() * kMm, 2), 9, "start",
             colour);
  }
  svg.Text(margin, top + size + 16,
           "board x right, y up; numbers: height offset (mm)", 10);
  // Legend: only the kinds drawn.
  bool large = false, top_point = false;
  for (const auto& t : touches) {
    large |= t.Whitened() > 4;
    top_point |= t.dot_index < 0;
  }
  double lx = margin;
  const double ly = top + size + 30;
  svg.Line(lx, ly - 4, lx + 14, ly - 4, "#1f5fbf", 1.6);
  svg.Text(lx + 18, ly, "touch offset", 10);
  lx += 88;
  if (large) {
    svg.Line(lx, ly - 4, lx + 14, ly - 4, "#c0392b", 1.6);
    svg.Text(lx + 18, ly, "above 4 sigma", 10);
    lx += 92;
  }
  if (top_point) {
    svg.Polygon({{lx + 5, ly - 9}, {lx + 0.5, ly - 1}, {lx + 9.5, ly - 1}},
                "#888");
    svg.Text(lx + 14, ly, "top point", 10);
  }
  return svg.str("plot touch");
}

std::string SvgDepthMap(const Camera& camera, const DepthResiduals& d,
                        const std::string& camera_label) {
  // The image region of the points (plus a margin), in cells of 5 px.
  const int cell = 5;
  double u0 = camera.color.width, v0 = camera.color.height, u1 = 0, v1 = 0;
  for (const auto& p : d.pixel) {
    if (!p.allFinite()) continue;
    u0 = std::min(u0, p.x()), v0 = std::min(v0, p.y());
    u1 = std::max(u1, p.x()), v1 = std::max(v1, p.y());
  }
  if (u1 <= u0 || v1 <= v0)
    u0 = 0, v0 = 0, u1 = camera.color.width, v1 = camera.color.height;
  u0 = std::max(0.0, std::floor(u0 / cell) * cell - 2 * cell);
  v0 = std::max(0.0, std::floor(v0 / cell) * cell - 2 * cell);
  u1 = std::min<double>(camera.color.width, u1 + 2 * cell);
  v1 = std::min<double>(camera.color.height, v1 + 2 * cell);
  const int nx = std::max(1, static_cast<int>(std::ceil((u1 - u0) / cell)));
  const int ny = std::max(1, static_cast<int>(std::ceil((v1 - v0) / cell)));
  std::vector<double> sum(nx * ny, 0);
  std::vector<int> cnt(nx * ny, 0);
  double s2 = 0;
  for (size_t i = 0; i < d.residual.size(); ++i) {
    s2 += d.residual[i] * d.residual[i];
    const int x = static_cast<int>(std::floor((d.pixel[i].x() - u0) / cell));
    const int y = static_cast<int>(std::floor((d.pixel[i].y() - v0) / cell));
    if (x < 0 || y < 0 || x >= nx || y >= ny) continue;
    sum[y * nx + x] += d.residual[i];
    ++cnt[y * nx + x];
  }
  std::vector<double> means;
  for (int k = 0; k < nx * ny; ++k)
    if (cnt[k] > 0) means.push_back(std::abs(sum[k] / cnt[k]));
  const double range = std::max(0.05e-3, Quantile(means, 0.98));
  // Scale the region to fit 300 x 260 px; image u / v axes in px.
  const double scale = std::min(300.0 / (nx * cell), 260.0 / (ny * cell));
  const double mw = nx * cell * scale, H = ny * cell * scale;
  const double ml = 50, oy = 24;
  const double W = std::max(300.0, mw);
  Svg svg(static_cast<int>(ml + W + 12), static_cast<int>(H + 145));
  svg.shape_ = "crispEdges";
  svg.Text(ml, 16,
           (camera_label.empty() ? "" : camera_label + " ") + "view " +
               std::to_string(d.view) + ": depth residual",
           13);
  svg.Rect(ml, oy, mw, H, "#eee", "#999");
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      const int k = y * nx + x;
      if (cnt[k] == 0) continue;
      svg.Rect(ml + x * cell * scale, oy + y * cell * scale, cell * scale + 0.3,
               cell * scale + 0.3, Diverging(sum[k] / cnt[k] / range));
    }
  const double ue = u0 + nx * cell, ve = v0 + ny * cell;
  XAxis(svg, ml, ml + mw, oy + H, u0, ue, NiceStep(ue - u0, 4), "image u (px)");
  YAxis(svg, ml, oy, oy + H, v0, ve, NiceStep(ve - v0, 4), "image v (px)");
  const double n = static_cast<double>(d.residual.size());
  const double ty = oy + H + 42;
  char buf[200];
  std::snprintf(buf, sizeof(buf), "%zu points (5 px cells); RMS %.3f mm,",
                d.residual.size(), n > 0 ? std::sqrt(s2 / n) * kMm : 0.0);
  svg.Text(ml, ty, buf, 10);
  std::snprintf(buf, sizeof(buf), "%.3f mm before the fit of offset %.3f mm,",
                d.raw_rms * kMm, d.nuisance[0] * kMm);
  svg.Text(ml, ty + 13, buf, 10);
  std::snprintf(buf, sizeof(buf), "tilt %.3f / %.3f mm", d.nuisance[1] * kMm,
                d.nuisance[2] * kMm);
  svg.Text(ml, ty + 26, buf, 10);
  ColourBar(svg, ml, ty + 35, W, true, Fix(-range * kMm, 3),
            "+" + Fix(range * kMm, 3), "residual, mean per cell (mm)");
  return svg.str("plot depth");
}

}  // namespace report_internal
}  // namespace touchcal
