// Small text helpers shared across the library (internal header, not
// installed): whitespace trimming, lower case, strict number parsing,
// number formatting for messages and reports, and the unit factors of
// reports (files are in metres and radians, reports in mm and degrees).
#pragma once

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <system_error>

namespace touchcal {

constexpr double kMetresToMm = 1e3;
constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kDegToRad = M_PI / 180.0;

namespace text {

// A number for a message: 6 significant digits ("%.6g").
inline std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// A number with a given count of significant digits ("%.*g").
inline std::string Sig(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

// A number with a fixed count of decimals ("%.*f").
inline std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// Text for XML/HTML content and double-quoted attributes: & < > " as
// entities.
inline std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

inline std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

inline std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return s;
}

// The whole of text (after trimming; a leading '+' allowed) is one finite
// number.
inline bool ParseDouble(const std::string& text, double* value) {
  const std::string s = Trim(text);
  if (s.empty()) return false;
  const char* begin = s.data() + (s[0] == '+' ? 1 : 0);
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(begin, end, *value);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(*value);
}

}  // namespace text
}  // namespace touchcal
