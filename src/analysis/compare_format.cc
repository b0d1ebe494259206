// The output formats of compare-calibrations (include/touchcal/compare.h,
// FormatCompare): an aligned table, CSV, JSON and markdown, all from the
// same rows.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "src/core/text_util.h"
#include "touchcal/compare.h"
#include "touchcal/errors.h"

namespace touchcal {

// ---- Output formats
// ------------------------------------------------------------

namespace {

// A table cell's number: 3 decimals with a unit (mm, deg, px), 2 without.
std::string CellNumber(double v, const std::string& unit) {
  if (std::isnan(v)) return "";
  return text::Fixed(v, unit.empty() ? 2 : 3);
}

std::string Cell(const CompareRow* r) {
  if (!r) return "";
  std::string s = CellNumber(r->value, r->unit);
  if (std::isnan(r->value)) s = "-";
  if (!std::isnan(r->predicted))
    s += " \u00b1" + CellNumber(r->predicted, r->unit);
  return s;
}

// Display width of UTF-8 text (the table has "±" and "<-").
size_t Width(const std::string& s) {
  size_t w = 0;
  for (unsigned char c : s) w += (c & 0xC0) != 0x80;
  return w;
}

std::string Pad(const std::string& s, size_t w) {
  return s + std::string(w > Width(s) ? w - Width(s) : 0, ' ');
}

std::string Legend(const CompareResult& r) {
  std::string s = "Numbers are observed on the session";
  s += r.has_truth ? " (or against the ground truth)" : "";
  s += "; \"\u00b1x\" is the RMS that the calibration's covariance predicts "
       "for the same number (for residuals: the noise model), \"-\" = not "
       "observable without ground truth. mm, deg, px.";
  return s;
}

struct Grid {
  std::vector<std::pair<std::string, std::string>> keys;  // (item, quantity)
  std::map<std::pair<std::string, std::string>, std::string> unit, note;
};

Grid SectionGrid(const CompareResult& r, const std::string& section) {
  Grid g;
  for (const auto& row : r.rows) {
    if (row.section != section) continue;
    const auto key = std::make_pair(row.item, row.quantity);
    if (!g.unit.count(key)) g.keys.push_back(key);
    g.unit[key] = row.unit;
    if (!row.note.empty()) g.note[key] = row.note;
  }
  return g;
}

std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string Json(const std::string& s) {
  std::string q = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      q += '\\';
      q += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      q += buf;
    } else {
      q += static_cast<char>(c);
    }
  }
  return q + "\"";
}

std::string JsonNum(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string FormatTable(const CompareResult& r, bool markdown) {
  std::ostringstream os;
  os << (markdown ? "# " : "") << "compare-calibrations: "
     << (r.session_name.empty() ? "session" : r.session_name) << "\n\n";
  os << Legend(r) << "\n";
  for (const auto& [section, title] : CompareSections()) {
    const Grid g = SectionGrid(r, section);
    if (g.keys.empty()) continue;
    std::vector<std::string> header = {"item", "quantity", "unit"};
    for (const auto& s : r.sources) header.push_back(s);
    header.push_back("note");
    std::vector<std::vector<std::string>> lines;
    for (const auto& key : g.keys) {
      std::vector<std::string> line = {key.first, key.second, g.unit.at(key)};
      for (const auto& s : r.sources)
        line.push_back(Cell(r.Find(section, s, key.first, key.second)));
      auto n = g.note.find(key);
      line.push_back(n == g.note.end() ? "" : n->second);
      lines.push_back(line);
    }
    os << "\n" << (markdown ? "## " : "== ") << title << "\n\n";
    if (markdown) {
      auto out = [&](const std::vector<std::string>& cells) {
        os << "|";
        for (const auto& c : cells) os << " " << c << " |";
        os << "\n";
      };
      out(header);
      os << "|";
      for (size_t k = 0; k < header.size(); ++k)
        os << (k < 3 || k + 1 == header.size() ? "---|" : "---:|");
      os << "\n";
      for (const auto& l : lines) out(l);
    } else {
      std::vector<size_t> w(header.size());
      for (size_t k = 0; k < header.size(); ++k) {
        w[k] = Width(header[k]);
        for (const auto& l : lines) w[k] = std::max(w[k], Width(l[k]));
      }
      auto out = [&](const std::vector<std::string>& cells) {
        std::string s;
        for (size_t k = 0; k < cells.size(); ++k)
          s += Pad(cells[k], k + 1 < cells.size() ? w[k] + 2 : 0);
        while (!s.empty() && s.back() == ' ') s.pop_back();
        os << s << "\n";
      };
      out(header);
      for (const auto& l : lines) out(l);
    }
  }
  if (!r.notes.empty()) {
    os << "\n" << (markdown ? "## Notes\n\n" : "notes:\n");
    for (const auto& n : r.notes) os << (markdown ? "- " : "  ") << n << "\n";
  }
  return os.str();
}

}  // namespace

std::string FormatCompare(const CompareResult& r, const std::string& format) {
  if (format == "table") return FormatTable(r, false);
  if (format == "markdown") return FormatTable(r, true);
  if (format == "csv") {
    std::ostringstream os;
    os << "section,source,item,quantity,unit,value,predicted,note\n";
    for (const auto& row : r.rows) {
      os << Csv(row.section) << "," << Csv(row.source) << "," << Csv(row.item)
         << "," << Csv(row.quantity) << "," << Csv(row.unit) << ","
         << (std::isnan(row.value) ? "" : JsonNum(row.value)) << ","
         << (std::isnan(row.predicted) ? "" : JsonNum(row.predicted)) << ","
         << Csv(row.note) << "\n";
    }
    for (const auto& n : r.notes) os << "note,,,,,,," << Csv(n) << "\n";
    return os.str();
  }
  if (format == "json") {
    std::ostringstream os;
    os << "{\n  \"session\": " << Json(r.session_name)
       << ",\n  \"has_truth\": " << (r.has_truth ? "true" : "false")
       << ",\n  \"sources\": [";
    for (size_t k = 0; k < r.sources.size(); ++k)
      os << (k ? ", " : "") << Json(r.sources[k]);
    os << "],\n  \"rows\": [";
    for (size_t k = 0; k < r.rows.size(); ++k) {
      const auto& row = r.rows[k];
      os << (k ? "," : "") << "\n    {\"section\": " << Json(row.section)
         << ", \"source\": " << Json(row.source)
         << ", \"item\": " << Json(row.item)
         << ", \"quantity\": " << Json(row.quantity)
         << ", \"unit\": " << Json(row.unit)
         << ", \"value\": " << JsonNum(row.value)
         << ", \"predicted\": " << JsonNum(row.predicted)
         << ", \"note\": " << Json(row.note) << "}";
    }
    os << "\n  ],\n  \"notes\": [";
    for (size_t k = 0; k < r.notes.size(); ++k)
      os << (k ? "," : "") << "\n    " << Json(r.notes[k]);
    os << (r.notes.empty() ? "" : "\n  ") << "]\n}\n";
    return os.str();
  }
  throw InputError(
      "(command line)", "format",
      "unknown format '" + format + "'; expected table, csv, json or markdown");
}

}  // namespace touchcal
