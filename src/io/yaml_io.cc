#include "src/io/yaml_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "touchcal/errors.h"
#include "touchcal/limits.h"
#include "touchcal/messages.h"

namespace touchcal::yaml_io {

namespace {

std::string Describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsMap()) return "a map";
  if (node.IsSequence()) return "a list";
  std::string s = node.Scalar();
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return "'" + s + "'";
}

bool ParseDoubleText(std::string s, double* value) {
  // YAML's special floats first; from_chars does not know them.
  static const char* const kNan[] = {".nan", ".NaN", ".NAN"};
  static const char* const kInf[] = {".inf", ".Inf", ".INF"};
  bool negative = false;
  std::string body = s;
  if (!body.empty() && (body[0] == '+' || body[0] == '-')) {
    negative = body[0] == '-';
    body = body.substr(1);
  }
  for (const char* n : kNan) {
    if (body == n) {
      *value = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
  }
  for (const char* i : kInf) {
    if (body == i) {
      *value = negative ? -std::numeric_limits<double>::infinity()
                        : std::numeric_limits<double>::infinity();
      return true;
    }
  }
  if (!s.empty() && s[0] == '+') s = s.substr(1);
  if (s.empty()) return false;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  const auto result = std::from_chars(begin, end, *value);
  // from_chars reports ERANGE for values outside double's range. Too large
  // (1e400) is treated as non-finite so that the caller's finiteness check
  // names it; too small (1e-400) underflows to zero, as strtod reads it.
  if (result.ec == std::errc::result_out_of_range && result.ptr == end) {
    const std::string digits(begin, end);
    const double v = std::strtod(digits.c_str(), nullptr);
    if (std::isinf(v)) {
      *value = v;
    } else {
      *value = std::signbit(v) ? -0.0 : 0.0;
    }
    return true;
  }
  return result.ec == std::errc() && result.ptr == end;
}

}  // namespace

std::string NonRegularFileKind(const std::filesystem::path& file) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status s = fs::status(file, ec);
  switch (s.type()) {
    case fs::file_type::regular:
      return "";
    case fs::file_type::not_found: {
      std::error_code lec;
      return fs::is_symlink(fs::symlink_status(file, lec))
                 ? "is a symbolic link to a missing file"
                 : "does not exist";
    }
    case fs::file_type::directory:
      return "is a directory";
    case fs::file_type::fifo:
      return "is a FIFO (named pipe), not a file";
    case fs::file_type::character:
      return "is a character device, not a file";
    case fs::file_type::block:
      return "is a block device, not a file";
    case fs::file_type::socket:
      return "is a socket, not a file";
    default:
      return ec ? "cannot be examined (" + ec.message() + ")"
                : "is not a regular file";
  }
}

std::string ReadTextFile(const std::filesystem::path& file,
                         const std::string& how_to_fix) {
  const std::string kind = NonRegularFileKind(file);
  if (kind == "does not exist") {
    throw InputError(file.string(), "", "file not found; " + how_to_fix);
  }
  if (!kind.empty()) {
    throw InputError(file.string(), "", kind + "; " + how_to_fix);
  }
  limits::CheckFileSize(file, limits::kMaxTextFileBytes, "text file");
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file.string(), "",
                     "cannot be opened for reading; check its permissions");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    throw InputError(file.string(), "", "cannot be read (I/O error)");
  }
  return text.str();
}

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string Index(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

namespace {

// The first content line of a second document (after a "---" marker that
// follows content), or 0. Found in the text: yaml-cpp 0.7's LoadAll, which
// would find it, runs without bound on some malformed inputs (found by the
// fuzzers).
size_t SecondDocumentLine(const std::string& text) {
  bool content = false, second = false;
  size_t line = 1;
  for (size_t i = 0; i < text.size(); ++line) {
    size_t end = text.find('\n', i);
    if (end == std::string::npos) end = text.size();
    const std::string l = text.substr(i, end - i);
    const bool marker =
        l.compare(0, 3, "---") == 0 &&
        (l.size() == 3 || l[3] == ' ' || l[3] == '\t' || l[3] == '\r');
    if (marker && content) second = true;
    const std::string rest = marker ? l.substr(3) : l;
    const size_t first = rest.find_first_not_of(" \t\r");
    if (first != std::string::npos && rest[first] != '#' &&
        (marker || rest[first] != '%')) {
      if (second) return line;
      content = true;
    }
    i = end + 1;
  }
  return 0;
}

}  // namespace

YAML::Node Reader::Parse(const std::string& text) const {
  limits::CheckYamlText(text, file_);
  if (const size_t line = SecondDocumentLine(text))
    throw InputError(file_, "",
                     "holds a second YAML document (after a '---' line) "
                     "(line " +
                         std::to_string(line) +
                         "); a file is one document: merge them or split the "
                         "file");
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    const std::string where =
        e.mark.is_null() ? ""
                         : " at line " + std::to_string(e.mark.line + 1) +
                               ", column " + std::to_string(e.mark.column + 1);
    throw InputError(file_, "",
                     "malformed YAML" + where + ": " + e.msg +
                         "; fix the syntax (check indentation, brackets and "
                         "quotes)");
  } catch (const YAML::Exception& e) {
    throw InputError(
        file_, "",
        std::string("malformed YAML: ") + e.what() + "; fix the syntax");
  }
}

namespace {

// " (line N)", or empty for a node without a position.
std::string LineOf(const YAML::Node& node) {
  try {
    if (node.IsDefined() && !node.Mark().is_null())
      return " (line " + std::to_string(node.Mark().line + 1) + ")";
  } catch (const YAML::Exception&) {
    // An invalid node has no position; the field path still names it.
  }
  return "";
}

}  // namespace

void Reader::Fail(const YAML::Node& node, const std::string& field,
                  const std::string& message) const {
  throw InputError(file_, field, message + LineOf(node));
}

void Reader::Warn(const YAML::Node& node, const std::string& field,
                  const std::string& message) const {
  touchcal::Warn(InputError(file_, field, message + LineOf(node)).what());
}

void Reader::ExpectMap(const YAML::Node& node, const std::string& field) const {
  if (!node.IsMap()) {
    Fail(node, field,
         "expected a map of 'key: value' entries, found " + Describe(node));
  }
  std::set<std::string> keys;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {
      Fail(kv.first, field,
           "keys must be plain names, found " + Describe(kv.first));
    }
    if (!keys.insert(kv.first.Scalar()).second) {
      Fail(kv.first, Join(field, kv.first.Scalar()),
           "appears twice; keep only one '" + kv.first.Scalar() + ":' entry");
    }
  }
}

size_t EditDistance(const std::string& a, const std::string& b) {
  // d[i][j]: the distance between a's first i and b's first j characters.
  std::vector<std::vector<size_t>> d(a.size() + 1,
                                     std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    for (size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                          d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);  // a swap
    }
  }
  return d[a.size()][b.size()];
}

namespace {

std::string Lower(const std::string& s) {
  std::string out;
  for (const char c : s)
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace

std::string DidYouMean(const std::string& key,
                       const std::vector<std::string>& known) {
  // Keys are short names; a long key is not a typo of one.
  if (key.size() > 64) return "";
  const std::string lower = Lower(key);
  std::string best;
  size_t best_distance = std::numeric_limits<size_t>::max();
  for (const std::string& k : known) {
    const size_t d = EditDistance(lower, Lower(k));
    const size_t allowed =
        std::max<size_t>(1, std::max(key.size(), k.size()) / 3);
    if (d <= allowed && d < best_distance) {
      best = k;
      best_distance = d;
    }
  }
  return best.empty() ? "" : "; did you mean " + best + "?";
}

std::string JoinAnd(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i) out += i + 1 == names.size() ? " and " : ", ";
    out += names[i];
  }
  return out;
}

int FormatMinorVersion(const std::string& format, const std::string& name) {
  const std::string major = name + "/1";
  if (format == major) return 0;
  if (format.rfind(major + ".", 0) != 0) return -1;
  const std::string minor = format.substr(major.size() + 1);
  if (minor.empty() || minor.size() > 4 ||
      minor.find_first_not_of("0123456789") != std::string::npos)
    return -1;
  return std::stoi(minor);
}

void Reader::CheckKeys(const YAML::Node& map, const std::string& path,
                       const std::vector<std::string>& known,
                       const std::string& what) const {
  if (!map.IsMap()) return;
  for (const auto& kv : map) {
    if (!kv.first.IsScalar()) continue;  // ExpectMap names it
    const std::string& key = kv.first.Scalar();
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    // The known keys when they are few enough to read in one line.
    const std::string message =
        "unknown key" + DidYouMean(key, known) +
        (known.size() <= 12 ? " (" + what + " has " + JoinAnd(known) + ")"
                            : "");
    if (lenient_why_.empty()) Fail(kv.first, Join(path, key), message);
    Warn(kv.first, Join(path, key), message + ", ignored: " + lenient_why_);
  }
}

void Reader::ExpectSequence(const YAML::Node& node,
                            const std::string& field) const {
  if (!node.IsSequence()) {
    Fail(node, field, "expected a list, found " + Describe(node));
  }
}

void Reader::AtMost(const YAML::Node& seq, const std::string& field, size_t max,
                    const std::string& what) const {
  if (seq.size() > max) {
    Fail(seq, field,
         "has " + std::to_string(seq.size()) + " entries, more than the " +
             "limit of " + std::to_string(max) + " " + what +
             " (docs/session-format.md, \"Limits\")");
  }
}

bool Reader::Has(const YAML::Node& map, const std::string& key) {
  if (!map.IsMap()) return false;
  const YAML::Node child = map[key];
  return child.IsDefined() && !child.IsNull();
}

YAML::Node Reader::Optional(const YAML::Node& map, const std::string& key) {
  if (!Has(map, key)) return YAML::Node();
  return map[key];
}

YAML::Node Reader::Required(const YAML::Node& map, const std::string& path,
                            const std::string& key,
                            const std::string& expected) const {
  if (!Has(map, key)) {
    // A present key that is a typo of the missing one says what happened.
    std::string typo;
    if (map.IsMap()) {
      for (const auto& kv : map) {
        if (kv.first.IsScalar() &&
            !DidYouMean(kv.first.Scalar(), {key}).empty())
          typo = "; the map has '" + kv.first.Scalar() +
                 "': a misspelling of " + key + "?";
      }
    }
    Fail(map, Join(path, key),
         "missing required field; expected " + expected + typo);
  }
  return map[key];
}

double Reader::DoubleOrNan(const YAML::Node& node,
                           const std::string& field) const {
  double value = 0;
  if (!node.IsScalar() || !ParseDoubleText(node.Scalar(), &value)) {
    Fail(node, field, "expected a number, found " + Describe(node));
  }
  return value;
}

double Reader::Double(const YAML::Node& node, const std::string& field) const {
  const double value = DoubleOrNan(node, field);
  if (std::isnan(value)) {
    Fail(node, field,
         "is " + Describe(node) +
             ", not a number; every number must be finite: replace it with the "
             "measured value");
  }
  if (!std::isfinite(value)) {
    const bool written_inf =
        node.Scalar().find_first_of("iI") != std::string::npos;
    Fail(node, field,
         "is " + Describe(node) +
             (written_inf ? "" : ", too large for a double (beyond 1.8e308)") +
             "; every number must be finite (no infinity): replace it with the "
             "measured value");
  }
  return value;
}

bool Underflowed(const YAML::Node& node, double value) {
  if (value != 0 || !node.IsScalar()) return false;
  const std::string& s = node.Scalar();
  const size_t e = s.find_first_of("eE");
  return s.find_first_of("123456789") < e;
}

int Reader::Int(const YAML::Node& node, const std::string& field) const {
  if (!node.IsScalar()) {
    Fail(node, field, "expected an integer, found " + Describe(node));
  }
  std::string s = node.Scalar();
  if (!s.empty() && s[0] == '+') s = s.substr(1);
  long long value = 0;
  const auto result = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || result.ec != std::errc() ||
      result.ptr != s.data() + s.size() ||
      value < std::numeric_limits<int>::min() ||
      value > std::numeric_limits<int>::max()) {
    Fail(node, field, "expected an integer, found " + Describe(node));
  }
  return static_cast<int>(value);
}

bool Reader::Bool(const YAML::Node& node, const std::string& field) const {
  bool value = false;
  if (!node.IsScalar() || !YAML::convert<bool>::decode(node, value)) {
    Fail(node, field, "expected true or false, found " + Describe(node));
  }
  return value;
}

std::string Reader::String(const YAML::Node& node,
                           const std::string& field) const {
  if (!node.IsScalar()) {
    Fail(node, field, "expected a text value, found " + Describe(node));
  }
  return node.Scalar();
}

std::vector<double> Reader::Doubles(const YAML::Node& node,
                                    const std::string& field, size_t n) const {
  if (!node.IsSequence() || node.size() != n) {
    Fail(node, field,
         "expected a list of " + std::to_string(n) + " numbers, found " +
             (node.IsSequence()
                  ? "a list of " + std::to_string(node.size()) + " entries"
                  : Describe(node)));
  }
  std::vector<double> values(n);
  for (size_t i = 0; i < n; ++i) values[i] = Double(node[i], Index(field, i));
  return values;
}

Eigen::Vector3d Reader::Vector3(const YAML::Node& node,
                                const std::string& field) const {
  const std::vector<double> v = Doubles(node, field, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Rigid3 Reader::Pose(const YAML::Node& map, const std::string& path) const {
  ExpectMap(map, path);
  const Eigen::Vector3d t =
      Vector3(Required(map, path, "xyz", "a translation [x, y, z] in metres"),
              Join(path, "xyz"));
  const std::string qfield = Join(path, "quat_xyzw");
  const YAML::Node qnode =
      Required(map, path, "quat_xyzw", "a unit quaternion [x, y, z, w]");
  const std::vector<double> c = Doubles(qnode, qfield, 4);
  Eigen::Quaterniond q(c[3], c[0], c[1], c[2]);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.6g", norm);
    Fail(qnode, qfield,
         std::string("quaternion has norm ") + buf +
             "; expected a unit quaternion in the order [x, y, z, w] (norm "
             "within 1e-3 of 1): check the order and the values");
  }
  // Normalise only real deviations: renormalising a unit quaternion can
  // change its last bit, which would break exact round trips.
  if (std::abs(norm - 1.0) > 1e-12) q.coeffs() /= norm;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  Rigid3 pose;
  pose.q = q;
  pose.t = t;
  return pose;
}

std::string FormatDouble(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof(buf), value);
  std::string s(buf, result.ptr);
  const size_t e = s.find('e');
  if (s.find('.') == std::string::npos) {
    // "1e-04" and "640" are floats to yaml-cpp but not to every YAML 1.1
    // reader; "1.0e-04" and "640.0" are floats everywhere.
    if (e == std::string::npos) {
      s += ".0";
    } else {
      s.insert(e, ".0");
    }
  }
  return s;
}

std::string FormatString(const std::string& value) {
  bool plain =
      !value.empty() &&
      (std::isalpha(static_cast<unsigned char>(value[0])) || value[0] == '_');
  for (const char c : value) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == '_' || c == '-' || c == '.' || c == '/')) {
      plain = false;
    }
  }
  if (plain) {
    std::string lower;
    for (const char c : value) {
      lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    static const std::set<std::string> kReserved = {
        "true", "false", "yes", "no", "on", "off", "y", "n", "null"};
    if (kReserved.count(lower)) plain = false;
  }
  if (plain) return value;
  std::string out = "\"";
  for (const char c : value) {
    const unsigned char u = static_cast<unsigned char>(c);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (u < 0x20 || u == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\x%02x", u);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string FormatVector3(const Eigen::Vector3d& v) {
  return "[" + FormatDouble(v.x()) + ", " + FormatDouble(v.y()) + ", " +
         FormatDouble(v.z()) + "]";
}

std::string FormatQuaternion(const Eigen::Quaterniond& q) {
  return "[" + FormatDouble(q.x()) + ", " + FormatDouble(q.y()) + ", " +
         FormatDouble(q.z()) + ", " + FormatDouble(q.w()) + "]";
}

}  // namespace touchcal::yaml_io
