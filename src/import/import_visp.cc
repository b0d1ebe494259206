// ViSP's hand-eye folder (apps/calibration/hand-eye/data-eye-in-hand and
// data-eye-to-hand in lagadic/visp): image-N.png, pose_rPe_N.yaml (the
// flange pose in the robot base as a vpPoseVector), the vpXmlParserCamera
// XML and the target text file. docs/importers.md describes every choice.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <system_error>

#include "src/core/text_util.h"
#include "src/import/image_limits.h"
#include "src/io/yaml_io.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"

namespace touchcal {

namespace fs = std::filesystem;
using yaml_io::Index;
using yaml_io::Reader;

namespace {

using text::Lower;
using text::ParseDouble;
using text::Trim;

constexpr double kTwoPi = 6.283185307179586;

// The longest line of a ViSP target description file (docs/importers.md).
constexpr size_t kMaxTargetLineChars = 256;

// The largest image_width / image_height read from a camera XML file.
constexpr int kMaxImageSide = 65535;

std::vector<std::string> NonEmptyLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string cur;
  for (const char c : text + "\n") {
    if (c == '\n' || c == '\r') {
      const std::string t = Trim(cur);
      if (!t.empty()) lines.push_back(t);
      cur.clear();
    } else {
      cur += c;
    }
  }
  return lines;
}

// A length with an optional unit ("0.0236 m", "23.6 mm"), in metres.
bool ParseLength(const std::string& number, const std::string& unit,
                 double* metres) {
  double v = 0;
  if (!ParseDouble(number, &v)) return false;
  const std::string u = Lower(unit);
  if (u.empty() || u == "m") {
    *metres = v;
  } else if (u == "mm") {
    *metres = v * 1e-3;
  } else if (u == "cm") {
    *metres = v * 1e-2;
  } else {
    return false;
  }
  return true;
}

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

bool IsAsciiLetter(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' ||
         c == '\v';
}

// At most this many characters of untrusted text are quoted in a message.
constexpr size_t kMaxQuoted = 80;

std::string Quote(const std::string& text) {
  if (text.size() <= kMaxQuoted) return "'" + text + "'";
  return "'" + text.substr(0, kMaxQuoted) + "...' (" +
         std::to_string(text.size()) + " characters)";
}

// "16h5", "36h11": the family token of an AprilTag description, the first
// run of digits followed by 'h' and digits (plain scanning: no std::regex,
// whose matcher recurses once per character of the line).
std::string AprilTagFamily(const std::string& line) {
  size_t i = 0;
  while (i < line.size()) {
    if (!IsDigit(line[i])) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < line.size() && IsDigit(line[j])) ++j;
    if (j + 1 < line.size() && (line[j] == 'h' || line[j] == 'H') &&
        IsDigit(line[j + 1])) {
      size_t k = j + 1;
      while (k < line.size() && IsDigit(line[k])) ++k;
      return Lower(line.substr(i, k - i));
    }
    i = j;
  }
  return "";
}

// "size: 0.0236 m" anywhere in line (case-insensitive "size", blanks around
// the colon): the number (characters of [-+0-9.eE]) and the unit (letters
// right after it, possibly none). False when the line has no such part.
bool FindSize(const std::string& line, std::string* number, std::string* unit) {
  const std::string lower = Lower(line);
  for (size_t at = lower.find("size"); at != std::string::npos;
       at = lower.find("size", at + 1)) {
    size_t i = at + 4;
    while (i < line.size() && IsBlank(line[i])) ++i;
    if (i >= line.size() || line[i] != ':') continue;
    ++i;
    while (i < line.size() && IsBlank(line[i])) ++i;
    const size_t begin = i;
    while (i < line.size() &&
           (IsDigit(line[i]) || line[i] == '-' || line[i] == '+' ||
            line[i] == '.' || line[i] == 'e' || line[i] == 'E')) {
      ++i;
    }
    if (i == begin) continue;
    *number = line.substr(begin, i - begin);
    while (i < line.size() && IsBlank(line[i])) ++i;
    const size_t unit_begin = i;
    while (i < line.size() && IsAsciiLetter(line[i])) ++i;
    *unit = line.substr(unit_begin, i - unit_begin);
    return true;
  }
  return false;
}

// "9 x 6" (the whole line: digits, blanks, 'x' or 'X', blanks, digits): the
// two digit runs. False when the line is not of that form.
bool SplitCounts(const std::string& line, std::string* nx, std::string* ny) {
  size_t i = 0;
  while (i < line.size() && IsDigit(line[i])) ++i;
  if (i == 0) return false;
  *nx = line.substr(0, i);
  while (i < line.size() && IsBlank(line[i])) ++i;
  if (i >= line.size() || (line[i] != 'x' && line[i] != 'X')) return false;
  ++i;
  while (i < line.size() && IsBlank(line[i])) ++i;
  const size_t begin = i;
  while (i < line.size() && IsDigit(line[i])) ++i;
  if (i == begin || i != line.size()) return false;
  *ny = line.substr(begin);
  return true;
}

// A run of decimal digits as an int; false when it does not fit.
bool DigitsToInt(const std::string& digits, int* value) {
  const auto r =
      std::from_chars(digits.data(), digits.data() + digits.size(), *value);
  return !digits.empty() && r.ec == std::errc() &&
         r.ptr == digits.data() + digits.size();
}

// "<prefix>image-<N>.<ext>" (image extensions, any case) -> the digits of N.
bool MatchImageName(const std::string& fname, std::string* number) {
  const size_t dot = fname.rfind('.');
  if (dot == std::string::npos) return false;
  const std::string ext = Lower(fname.substr(dot + 1));
  bool known = false;
  for (const char* e :
       {"png", "jpg", "jpeg", "bmp", "pgm", "ppm", "tif", "tiff"}) {
    if (ext == e) known = true;
  }
  if (!known) return false;
  size_t begin = dot;
  while (begin > 0 && IsDigit(fname[begin - 1])) --begin;
  if (begin == dot) return false;
  const std::string tag = "image-";
  if (begin < tag.size() ||
      Lower(fname.substr(begin - tag.size(), tag.size())) != tag) {
    return false;
  }
  *number = fname.substr(begin, dot - begin);
  return true;
}

// "<prefix>pose_<L>Pe_<N>.yaml" (L one letter; case as written) -> N.
bool MatchPoseName(const std::string& fname, std::string* number) {
  const std::string ext = ".yaml";
  if (fname.size() < ext.size() ||
      fname.compare(fname.size() - ext.size(), ext.size(), ext) != 0) {
    return false;
  }
  const size_t end = fname.size() - ext.size();
  size_t begin = end;
  while (begin > 0 && IsDigit(fname[begin - 1])) --begin;
  if (begin == end) return false;
  // "pose_" L "Pe_" is 9 characters before the digits.
  if (begin < 9) return false;
  const std::string head = fname.substr(begin - 9, 9);
  if (head.compare(0, 5, "pose_") != 0 || !IsAsciiLetter(head[5]) ||
      head.compare(6, 3, "Pe_") != 0) {
    return false;
  }
  *number = fname.substr(begin, end - begin);
  return true;
}

bool LooksLikeTargetFile(const std::string& text) {
  const std::vector<std::string> lines = NonEmptyLines(text);
  if (lines.empty()) return false;
  const std::string first = Lower(lines[0]);
  return first.find("chessboard") != std::string::npos ||
         !AprilTagFamily(first).empty() ||
         first.find("tag") != std::string::npos;
}

// ----- minimal XML: element text, comments stripped --------------------------

std::string StripXmlComments(const std::string& text) {
  std::string out;
  size_t pos = 0;
  while (true) {
    const size_t open = text.find("<!--", pos);
    if (open == std::string::npos) {
      out += text.substr(pos);
      break;
    }
    out += text.substr(pos, open - pos);
    const size_t close = text.find("-->", open + 4);
    if (close == std::string::npos) break;
    pos = close + 3;
  }
  return out;
}

// Inner text of every <tag>...</tag> (or <tag attr=...>) in text.
std::vector<std::string> XmlElements(const std::string& text,
                                     const std::string& tag) {
  std::vector<std::string> found;
  size_t pos = 0;
  while (true) {
    size_t open = text.find("<" + tag, pos);
    if (open == std::string::npos) break;
    const char after = open + tag.size() + 1 < text.size()
                           ? text[open + tag.size() + 1]
                           : '\0';
    if (after != '>' && !std::isspace(static_cast<unsigned char>(after))) {
      pos = open + 1;
      continue;
    }
    const size_t start = text.find('>', open);
    if (start == std::string::npos) break;
    const size_t close = text.find("</" + tag + ">", start);
    if (close == std::string::npos) break;
    found.push_back(text.substr(start + 1, close - start - 1));
    pos = close + tag.size() + 3;
  }
  return found;
}

std::string XmlChild(const std::string& text, const std::string& tag) {
  const std::vector<std::string> e = XmlElements(text, tag);
  return e.empty() ? std::string() : Trim(e[0]);
}

double XmlNumber(const std::string& block, const std::string& tag,
                 const std::string& file, const std::string& path) {
  const std::string text = XmlChild(block, tag);
  double v = 0;
  if (text.empty()) {
    throw InputError(file, path + "." + tag,
                     "missing; a vpXmlParserCamera model has <px>, <py>, "
                     "<u0> and <v0>");
  }
  if (!ParseDouble(text, &v)) {
    throw InputError(file, path + "." + tag, Quote(text) + " is not a number");
  }
  return v;
}

// ----- the folder
// -------------------------------------------------------------

struct Numbered {
  std::map<int, fs::path> by_index;
};

void AddNumbered(Numbered* set, int n, const fs::path& file,
                 const std::string& what) {
  const auto [it, inserted] = set->by_index.emplace(n, file);
  if (!inserted) {
    throw InputError(file.string(), "",
                     "is a second " + what + " for index " + std::to_string(n) +
                         " (also " + it->second.filename().string() +
                         "); keep one recording per folder");
  }
}

bool IgnoredText(const fs::path& file) {
  const std::string name = Lower(file.filename().string());
  for (const char* prefix : {"license", "licence", "readme", "copying",
                             "changelog", "authors", "notice"}) {
    if (name.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

}  // namespace

TargetDescription ReadVispTargetFile(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file,
      "ViSP writes the target description beside the images "
      "(chessboard-data.txt or apriltag-data.txt); or pass --target");
  const std::string name = file.string();
  // ViSP writes three short lines; a long one is not a target description
  // (and would be quoted in full in a message).
  {
    size_t line_no = 1, begin = 0;
    for (size_t i = 0; i <= text.size(); ++i) {
      if (i < text.size() && text[i] != '\n') continue;
      if (i - begin > kMaxTargetLineChars) {
        throw InputError(name, "line " + std::to_string(line_no),
                         "is " + std::to_string(i - begin) +
                             " characters long; a ViSP target description "
                             "has short lines ('Chessboard', '9 x 6', "
                             "'square size: 0.0236 m'), at most " +
                             std::to_string(kMaxTargetLineChars) +
                             " characters each");
      }
      ++line_no;
      begin = i + 1;
    }
  }
  const std::vector<std::string> lines = NonEmptyLines(text);
  TargetDescription d;
  d.source = name;
  if (lines.empty()) {
    throw InputError(name, "", "is empty; expected a ViSP target description");
  }
  const std::string first = Lower(lines[0]);
  auto size_line = [&](const std::string& what, double* metres) {
    for (const std::string& line : lines) {
      std::string number, unit;
      if (FindSize(line, &number, &unit)) {
        if (!ParseLength(number, unit, metres) || !(*metres > 0)) {
          throw InputError(name, what,
                           Quote(line) +
                               ": expected a positive length with a unit "
                               "m, cm or mm, e.g. 'size: 0.0236 m'");
        }
        if (*metres > 1.0) {
          throw InputError(name, what,
                           "is " + number + " " + unit +
                               ", larger than 1 m; looks like millimetres: "
                               "write the unit ('mm') or metres");
        }
        return;
      }
    }
    // A size line whose value is not a number ("square size: nan m").
    for (const std::string& line : lines) {
      if (Lower(line).find("size") != std::string::npos) {
        throw InputError(name, what,
                         Quote(line) +
                             ": the size is not a number; expected a "
                             "positive length with a unit m, cm or mm, e.g. "
                             "'size: 0.0236 m'");
      }
    }
    throw InputError(name, what,
                     "missing; expected a line like 'size: 0.0236 m'");
  };
  if (first.find("chessboard") != std::string::npos) {
    bool counts = false;
    for (const std::string& line : lines) {
      std::string nx, ny;
      if (SplitCounts(line, &nx, &ny)) {
        if (!DigitsToInt(nx, &d.board.target.nx) ||
            !DigitsToInt(ny, &d.board.target.ny)) {
          throw InputError(name, "inner corners",
                           Quote(line) +
                               ": the counts are too large; expected the "
                               "inner corners per row and per column, e.g. "
                               "'9 x 6'");
        }
        counts = true;
        break;
      }
    }
    if (!counts) {
      throw InputError(name, "inner corners",
                       "missing; expected a line 'NX x NY' with the inner "
                       "corners per row and per column, e.g. '9 x 6'");
    }
    d.board.target.type = "chessboard";
    size_line("square size", &d.board.target.square);
  } else {
    const std::string family = AprilTagFamily(first);
    if (family.empty()) {
      throw InputError(name, "",
                       "first line " + Quote(lines[0]) +
                           " is neither 'Chessboard' nor an AprilTag family "
                           "such as '36h11'; pass --target instead");
    }
    d.board.marker.dictionary = "DICT_APRILTAG_" + family;
    if (ArucoDictionaryId(d.board.marker.dictionary) < 0) {
      throw InputError(name, "family",
                       "AprilTag family " + Quote(family) +
                           " is not one of OpenCV's (16h5, 25h9, 36h10, "
                           "36h11); use a tag of those families");
    }
    d.board.marker.id = 0;
    d.marker_id_unknown = true;
    size_line("size", &d.board.marker.size);
  }
  // Counts of 0 or 5000 are refused here, naming this file, rather than
  // later against the assembled session.
  CheckTargetDescription(d);
  return d;
}

ColorIntrinsics ReadVispCameraXml(const fs::path& file, int width, int height) {
  const std::string name = file.string();
  const std::string text = StripXmlComments(yaml_io::ReadTextFile(
      file,
      "ViSP writes the intrinsics as a vpXmlParserCamera XML file "
      "beside the images; or pass --intrinsics FILE.xml"));
  const std::vector<std::string> cameras = XmlElements(text, "camera");
  if (cameras.empty()) {
    throw InputError(name, "camera",
                     "no <camera> element; expected a vpXmlParserCamera "
                     "file");
  }
  std::string sizes;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const std::string& cam = cameras[c];
    const std::string path = Index("camera", c);
    // The image size, when given: a whole number of pixels (checked before
    // the conversion to int, which is undefined for 1e20).
    auto image_side = [&](const char* tag) {
      const std::string t = XmlChild(cam, tag);
      if (t.empty()) return 0;
      double v = 0;
      if (!ParseDouble(t, &v) || v != std::floor(v) || v < 1 ||
          v > kMaxImageSide) {
        throw InputError(name, path + "." + tag,
                         Quote(t) +
                             " is not an image size; expected a whole "
                             "number of pixels from 1 to " +
                             std::to_string(kMaxImageSide));
      }
      return static_cast<int>(v);
    };
    const int w = image_side("image_width");
    const int h = image_side("image_height");
    sizes += (sizes.empty() ? "" : ", ") + std::to_string(w) + "x" +
             std::to_string(h);
    if (width > 0 && w > 0 && (w != width || h != height)) continue;
    const std::vector<std::string> models = XmlElements(cam, "model");
    const std::string* without = nullptr;
    const std::string* with = nullptr;
    std::string types;
    for (const std::string& m : models) {
      const std::string type = XmlChild(m, "type");
      types += (types.empty() ? "" : ", ") + type;
      if (type == "perspectiveProjWithoutDistortion") without = &m;
      if (type == "perspectiveProjWithDistortion") with = &m;
    }
    if (!with && !without) {
      throw InputError(name, path + ".model",
                       "has no perspective model (found: " +
                           (types.empty() ? std::string("none") : types) +
                           "); touchcal reads perspectiveProjWithoutDistortion "
                           "and perspectiveProjWithDistortion (the Kannala-"
                           "Brandt model is not supported)");
    }
    // With distortion when present: px..v0 were estimated with kud for the
    // raw images, and kud maps undistorted to distorted normalised
    // coordinates, x_d = x (1 + kud r^2), which is OpenCV's k1.
    const std::string& m = with ? *with : *without;
    const std::string mpath =
        path + ".model(" +
        std::string(with ? "perspectiveProjWithDistortion"
                         : "perspectiveProjWithoutDistortion") +
        ")";
    ColorIntrinsics k;
    k.width = w;
    k.height = h;
    k.fx = XmlNumber(m, "px", name, mpath);
    k.fy = XmlNumber(m, "py", name, mpath);
    k.cx = XmlNumber(m, "u0", name, mpath);
    k.cy = XmlNumber(m, "v0", name, mpath);
    if (!(k.fx > 0) || !(k.fy > 0)) {
      throw InputError(name, mpath + ".px",
                       "px and py must be positive focal lengths in pixels");
    }
    k.distortion = {0, 0, 0, 0, 0};
    if (with) {
      k.distortion[0] = XmlNumber(m, "kud", name, mpath);
      if (k.distortion[0] == 0.0) k.distortion[0] = 0.0;  // "-0" -> 0
    }
    return k;
  }
  throw InputError(name, "camera",
                   "no <camera> for " + std::to_string(width) + "x" +
                       std::to_string(height) + " images (the file has " +
                       sizes +
                       "); use the intrinsics of the camera that took them");
}

Rigid3 ReadVispPoseFile(const fs::path& file) {
  const std::string name = file.string();
  const std::string text = yaml_io::ReadTextFile(
      file, "each image-N.png needs its pose_rPe_N.yaml beside it");
  const Reader r(name);
  const YAML::Node root = r.Parse(text);
  const std::string expected =
      "expected a vpPoseVector: rows: 6, cols: 1, data: [[tx], [ty], [tz], "
      "[tux], [tuy], [tuz]] (metres, axis-angle radians)";
  if (!root.IsMap()) r.Fail(root, "", expected);
  r.ExpectMap(root, "");
  if (Reader::Has(root, "rows") && r.Int(root["rows"], "rows") != 6) {
    r.Fail(root["rows"], "rows",
           "is " + root["rows"].Scalar() + "; " + expected);
  }
  if (Reader::Has(root, "cols") && r.Int(root["cols"], "cols") != 1) {
    r.Fail(root["cols"], "cols",
           "is " + root["cols"].Scalar() + "; " + expected);
  }
  const YAML::Node data = r.Required(root, "", "data", expected);
  if (!data.IsSequence()) r.Fail(data, "data", expected);
  if (data.size() != 6) {
    r.Fail(data, "data",
           "has " + std::to_string(data.size()) + " numbers; " + expected);
  }
  double v[6];
  for (size_t i = 0; i < 6; ++i) {
    YAML::Node e = data[i];
    const std::string field = Index("data", i);
    if (e.IsSequence()) {
      if (e.size() != 1) {
        r.Fail(e, field,
               "has " + std::to_string(e.size()) + " numbers; " + expected);
      }
      e = e[0];
    }
    v[i] = r.Double(e, field);
  }
  const Eigen::Vector3d t(v[0], v[1], v[2]);
  const Eigen::Vector3d tu(v[3], v[4], v[5]);
  if (t.norm() > 10.0) {
    r.Fail(data, "data",
           "the translation is " + std::to_string(t.norm()) +
               " m from the base; looks like millimetres: vpPoseVector "
               "translations are metres");
  }
  if (tu.norm() > kTwoPi + 1e-6) {
    r.Fail(data[3], "data[3]",
           "the rotation angle |theta u| is " + std::to_string(tu.norm()) +
               " rad, more than 2 pi; looks like degrees: vpPoseVector "
               "rotations are axis-angle in radians");
  }
  return Rigid3::FromRotationVector(tu, t);
}

RecordingParts ReadVispParts(const ImportOptions& options) {
  const fs::path& dir = options.input;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw InputError(dir.string(), "",
                     "is not a folder; --input names the ViSP data folder");
  }
  Numbered images, poses;
  std::vector<fs::path> xmls, texts;
  std::vector<fs::path> entries;
  // Everything but folders: a FIFO, device or dangling link named like an
  // image or pose is then refused by name for what it is, not reported as
  // missing.
  for (const auto& e : fs::directory_iterator(dir)) {
    std::error_code kind_ec;
    if (!e.is_directory(kind_ec)) entries.push_back(e.path());
  }
  std::sort(entries.begin(), entries.end());
  // A file of the folder that is a symbolic link out of it is refused
  // before it is read (ImportOptions::allow_outside_input).
  auto check_inside = [&](const fs::path& p) {
    const std::string problem = OutsideInputProblem(options, dir, p);
    if (!problem.empty()) throw InputError(p.string(), "", problem);
  };
  auto number = [&](const std::string& digits, const fs::path& p,
                    const std::string& what) {
    int n = 0;
    if (!DigitsToInt(digits, &n)) {
      throw InputError(p.string(), "",
                       "the " + what + " number " + Quote(digits) +
                           " in the file name is too large (at most " +
                           std::to_string(std::numeric_limits<int>::max()) +
                           "); number the views 1, 2, 3, ...");
    }
    return n;
  };
  for (const fs::path& p : entries) {
    const std::string fname = p.filename().string();
    std::string digits;
    if (MatchImageName(fname, &digits)) {
      check_inside(p);
      AddNumbered(&images, number(digits, p, "image"), p, "image");
    } else if (MatchPoseName(fname, &digits)) {
      check_inside(p);
      AddNumbered(&poses, number(digits, p, "pose"), p, "robot pose file");
    } else if (Lower(p.extension().string()) == ".xml") {
      check_inside(p);
      xmls.push_back(p);
    } else if (Lower(p.extension().string()) == ".txt" && !IgnoredText(p)) {
      check_inside(p);
      texts.push_back(p);
    }
  }
  if (images.by_index.empty()) {
    throw InputError(dir.string(), "",
                     "no ViSP images (image-N.png, e.g. franka_image-1.png) "
                     "in this folder");
  }
  // Pair by N; a missing partner names the file and the one expected.
  for (const auto& [n, image] : images.by_index) {
    if (!poses.by_index.count(n)) {
      throw InputError(image.string(), "",
                       "has no robot pose: expected a pose_rPe_" +
                           std::to_string(n) + ".yaml (e.g. franka_pose_rPe_" +
                           std::to_string(n) +
                           ".yaml) beside it; add it or remove the image");
    }
  }
  for (const auto& [n, pose] : poses.by_index) {
    if (!images.by_index.count(n)) {
      throw InputError(pose.string(), "",
                       "has no image: expected an image-" + std::to_string(n) +
                           ".png (e.g. franka_image-" + std::to_string(n) +
                           ".png) beside it; add it or remove the pose file");
    }
  }
  RecordingParts parts;
  parts.mount = options.mount;
  if (parts.mount.empty()) {
    throw InputError("--mount", "",
                     "missing; a ViSP folder does not say where the camera "
                     "is: pass --mount camera-on-arm (eye-in-hand) or "
                     "--mount target-on-arm (eye-to-hand)");
  }
  for (const auto& [n, image] : images.by_index) {
    ImportedView v;
    v.image = image;
    v.T_arm_tip = ReadVispPoseFile(poses.by_index.at(n));
    parts.views.push_back(v);
  }
  // Intrinsics: --intrinsics, else the one XML file of the folder.
  fs::path xml = options.intrinsics;
  if (xml.empty()) {
    if (xmls.size() != 1) {
      std::string names;
      for (const fs::path& p : xmls) {
        names += (names.empty() ? "" : ", ") + p.filename().string();
      }
      throw InputError(dir.string(), "",
                       xmls.empty()
                           ? "no camera XML (vpXmlParserCamera) file in the "
                             "folder; add it or pass --intrinsics FILE.xml"
                           : "several XML files (" + names +
                                 "); pass --intrinsics FILE.xml to choose the "
                                 "camera parameters");
    }
    xml = xmls[0];
  }
  // The first image's size picks the <camera> of a file with several.
  cv::Mat first;
  CheckImportImage(images.by_index.begin()->second);  // before decoding
  try {
    first = cv::imread(images.by_index.begin()->second.string(),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    first.release();
  }
  parts.intrinsics = ReadVispCameraXml(xml, first.cols, first.rows);
  parts.intrinsics_source = xml.string();
  parts.notes.push_back("intrinsics from " + xml.filename().string());
  // Target: --target, else the one target text file of the folder.
  if (!options.target.empty()) {
    parts.target = ParseTargetSpec(options.target);
  } else {
    std::vector<fs::path> candidates;
    for (const fs::path& p : texts) {
      std::string text;
      try {
        text = yaml_io::ReadTextFile(p, "");
      } catch (const InputError&) {
        continue;
      }
      if (LooksLikeTargetFile(text)) candidates.push_back(p);
    }
    if (candidates.size() != 1) {
      std::string names;
      for (const fs::path& p : candidates) {
        names += (names.empty() ? "" : ", ") + p.filename().string();
      }
      throw InputError(
          dir.string(), "",
          candidates.empty()
              ? "no target description (ViSP's chessboard-data.txt or "
                "apriltag-data.txt) in the folder; add it or pass --target, "
                "e.g. --target chessboard:9x6:0.0236"
              : "several target descriptions (" + names +
                    "); pass --target to choose");
    }
    parts.target = ReadVispTargetFile(candidates[0]);
    parts.notes.push_back("target from " + candidates[0].filename().string());
  }
  return parts;
}

}  // namespace touchcal
