// The SVG plot of a study sweep (include/touchcal/study.h, StudySweepSvg):
// one panel per metric, the RMS of every method and the CRLB against the
// sweep value, log y.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "src/core/text_util.h"
#include "touchcal/errors.h"
#include "touchcal/study.h"

namespace touchcal {
namespace {

using text::XmlEscape;

// Method colours (the CRLB is black, dashed).
const char* MethodColour(size_t k) {
  static const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                   "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                   "#bcbd22", "#17becf"};
  return kColours[k % (sizeof kColours / sizeof kColours[0])];
}

std::string Coord(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string Label(double v) { return text::Sig(v, 3); }

// Maps a value onto [lo_px, hi_px], linearly or in log10.
struct Axis {
  double lo = 0, hi = 1;
  bool log = false;
  double lo_px = 0, hi_px = 1;

  double operator()(double v) const {
    const double a = log ? std::log10(lo) : lo;
    const double b = log ? std::log10(hi) : hi;
    const double x = log ? std::log10(v) : v;
    const double f = b > a ? (x - a) / (b - a) : 0.5;
    return lo_px + f * (hi_px - lo_px);
  }
};

// The y ticks of a log axis: 1, 2, 5 times the powers of ten in range (at
// most every decade when there are many).
std::vector<double> LogTicks(double lo, double hi) {
  std::vector<double> ticks;
  const int first = static_cast<int>(std::floor(std::log10(lo)));
  const int last = static_cast<int>(std::ceil(std::log10(hi)));
  const bool decades_only = last - first > 3;
  for (int e = first; e <= last; ++e)
    for (double m : {1.0, 2.0, 5.0}) {
      if (decades_only && m != 1.0) continue;
      const double v = m * std::pow(10.0, e);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) ticks.push_back(v);
    }
  return ticks;
}

struct Series {
  std::string name;
  std::string colour;
  bool dashed = false;
  std::vector<double> y;  // per sweep point, NaN = missing
};

}  // namespace

std::string StudySweepSvg(const std::vector<StudyResult>& results) {
  // The points of the first sweep.
  const auto swept =
      std::find_if(results.begin(), results.end(),
                   [](const StudyResult& r) { return r.sweep != "none"; });
  if (swept == results.end())
    throw InputError("(command line)", "plot",
                     "a plot needs the points of a sweep (--sweep)");
  std::vector<const StudyResult*> points;
  for (const StudyResult& r : results)
    if (r.scenario == swept->scenario && r.sweep == swept->sweep)
      points.push_back(&r);
  const StudyResult& first = *points.front();
  std::vector<double> xs;
  std::string x_unit;
  for (const StudyResult* p : points) {
    const auto [value, unit] = SplitSweepValue(p->sweep_value);
    xs.push_back(value);
    x_unit = unit;
  }
  const double x_min = *std::min_element(xs.begin(), xs.end());
  const double x_max = *std::max_element(xs.begin(), xs.end());

  const int panel_w = 430, panel_h = 290, columns = 2;
  const int rows =
      static_cast<int>((first.metrics.size() + columns - 1) / columns);
  const int legend_h =
      30 + 18 * static_cast<int>((first.methods.size() + 1 + 3) / 4);
  const int width = columns * panel_w;
  const int height = 40 + rows * panel_h + legend_h;
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width
      << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
      << height << "\" font-family=\"sans-serif\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << width / 2 << "\" y=\"24\" font-size=\"15\" "
      << "text-anchor=\"middle\">"
      << XmlEscape(first.scenario + ", sweep " + first.sweep + ", " +
                   std::to_string(first.seeds) +
                   " seeds: RMS per method and "
                   "the CRLB")
      << "</text>\n";

  for (size_t j = 0; j < first.metrics.size(); ++j) {
    const StudyMetric& m = first.metrics[j];
    std::vector<Series> series;
    for (size_t k = 0; k < first.methods.size(); ++k) {
      Series s{first.methods[k], MethodColour(k), false, {}};
      for (const StudyResult* p : points) {
        const MethodMetricResult* row = p->Find(first.methods[k], m.name);
        s.y.push_back(row ? row->rms : std::nan(""));
      }
      series.push_back(s);
    }
    Series bound{"CRLB", "#000000", true, {}};
    for (const StudyResult* p : points) {
      const MethodMetricResult* row = p->Find("refined", m.name);
      bound.y.push_back(row ? row->crlb : std::nan(""));
    }
    series.push_back(bound);

    double y_min = std::numeric_limits<double>::infinity(), y_max = 0;
    for (const Series& s : series)
      for (double v : s.y)
        if (std::isfinite(v) && v > 0) {
          y_min = std::min(y_min, v);
          y_max = std::max(y_max, v);
        }
    const double ox = (j % columns) * panel_w,
                 oy = 40 + (j / columns) * panel_h;
    const double left = ox + 62, right = ox + panel_w - 18;
    const double top = oy + 26, bottom = oy + panel_h - 46;
    svg << "<text x=\"" << Coord((left + right) / 2) << "\" y=\""
        << Coord(oy + 16) << "\" font-size=\"13\" text-anchor=\"middle\">"
        << XmlEscape(m.name + " (" + m.unit + ")") << "</text>\n";
    svg << "<rect x=\"" << Coord(left) << "\" y=\"" << Coord(top)
        << "\" width=\"" << Coord(right - left) << "\" height=\""
        << Coord(bottom - top) << "\" fill=\"none\" stroke=\"#888\"/>\n";
    if (!(y_max > 0)) {
      svg << "<text x=\"" << Coord((left + right) / 2) << "\" y=\""
          << Coord((top + bottom) / 2)
          << "\" font-size=\"12\" text-anchor=\"middle\">no data</text>\n";
      continue;
    }
    // A decade at least, padded by 10 % either way.
    Axis y{y_min / 1.1, y_max * 1.1, true, bottom, top};
    if (y.hi / y.lo < 10) {
      const double mid = std::sqrt(y.hi * y.lo);
      y.lo = mid / std::sqrt(10.0);
      y.hi = mid * std::sqrt(10.0);
    }
    const bool log_x = x_min > 0 && x_max / x_min >= 8;
    // One point: mid-panel (Axis maps a zero-width range to the middle).
    const Axis x{x_min, x_max, log_x, left + 14, right - 14};
    for (double t : LogTicks(y.lo, y.hi)) {
      svg << "<line x1=\"" << Coord(left) << "\" y1=\"" << Coord(y(t))
          << "\" x2=\"" << Coord(right) << "\" y2=\"" << Coord(y(t))
          << "\" stroke=\"#e4e4e4\"/>\n"
          << "<text x=\"" << Coord(left - 5) << "\" y=\"" << Coord(y(t) + 4)
          << "\" font-size=\"10\" text-anchor=\"end\">" << Label(t)
          << "</text>\n";
    }
    for (double v : xs)
      svg << "<line x1=\"" << Coord(x(v)) << "\" y1=\"" << Coord(bottom)
          << "\" x2=\"" << Coord(x(v)) << "\" y2=\"" << Coord(bottom + 4)
          << "\" stroke=\"#888\"/>\n"
          << "<text x=\"" << Coord(x(v)) << "\" y=\"" << Coord(bottom + 16)
          << "\" font-size=\"10\" text-anchor=\"middle\">" << Label(v)
          << "</text>\n";
    svg << "<text x=\"" << Coord((left + right) / 2) << "\" y=\""
        << Coord(bottom + 34) << "\" font-size=\"11\" text-anchor=\"middle\">"
        << XmlEscape(first.sweep + (x_unit.empty() ? "" : " (" + x_unit + ")") +
                     (log_x ? ", log" : ""))
        << "</text>\n"
        << "<text x=\"" << Coord(ox + 14) << "\" y=\""
        << Coord((top + bottom) / 2) << "\" font-size=\"11\" "
        << "text-anchor=\"middle\" transform=\"rotate(-90 " << Coord(ox + 14)
        << " " << Coord((top + bottom) / 2) << ")\">"
        << XmlEscape("RMS (" + m.unit + "), log") << "</text>\n";
    for (const Series& s : series) {
      std::ostringstream line;
      int n = 0;
      for (size_t i = 0; i < xs.size(); ++i) {
        if (!std::isfinite(s.y[i]) || !(s.y[i] > 0) || !std::isfinite(xs[i]))
          continue;
        const double v = std::clamp(s.y[i], y.lo, y.hi);
        line << Coord(x(xs[i])) << "," << Coord(y(v)) << " ";
        ++n;
        if (!s.dashed)
          svg << "<circle cx=\"" << Coord(x(xs[i])) << "\" cy=\"" << Coord(y(v))
              << "\" r=\"2.5\" fill=\"" << s.colour << "\"/>\n";
      }
      if (n > 1)
        svg << "<polyline fill=\"none\" stroke=\"" << s.colour
            << "\" stroke-width=\"1.6\""
            << (s.dashed ? " stroke-dasharray=\"6,4\"" : "") << " points=\""
            << line.str() << "\"/>\n";
    }
  }
  // The legend: four entries a row.
  const double ly = 40 + rows * panel_h + 14;
  std::vector<std::pair<std::string, std::string>> entries;
  for (size_t k = 0; k < first.methods.size(); ++k)
    entries.push_back({first.methods[k], MethodColour(k)});
  entries.push_back({"CRLB (the bound)", "#000000"});
  for (size_t k = 0; k < entries.size(); ++k) {
    const double ex = 40 + (k % 4) * (width - 60) / 4.0;
    const double ey = ly + 18 * (k / 4);
    const bool dashed = k + 1 == entries.size();
    svg << "<line x1=\"" << Coord(ex) << "\" y1=\"" << Coord(ey) << "\" x2=\""
        << Coord(ex + 24) << "\" y2=\"" << Coord(ey) << "\" stroke=\""
        << entries[k].second << "\" stroke-width=\"2\""
        << (dashed ? " stroke-dasharray=\"6,4\"" : "") << "/>\n"
        << "<text x=\"" << Coord(ex + 30) << "\" y=\"" << Coord(ey + 4)
        << "\" font-size=\"11\">" << XmlEscape(entries[k].first) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace touchcal
