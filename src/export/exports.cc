// dVRK JSON (console base frame, Fixed SUJ), ROS launch and URDF exports
// and their parsers
// (docs/exports.md). Numbers are written with the fewest digits that read
// back to the same double, so a round trip is exact up to the quaternion /
// matrix / rpy conversions.
#include "touchcal/exports.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "src/core/text_util.h"
#include "src/io/yaml_io.h"
#include "touchcal/errors.h"

namespace touchcal {

namespace {

using text::ParseDouble;
using text::Trim;

using yaml_io::FormatDouble;

std::vector<std::string> Tokens(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

// ----- names
// -------------------------------------------------------------------

}  // namespace

std::string FrameNameProblem(const std::string& name) {
  if (name.empty()) return "is empty; frames need a name";
  for (const char c : name) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == '"' || c == '<' ||
        c == '>' || c == '&' || c == '\'' || c == '\\') {
      return "'" + name +
             "' contains a space, quote, backslash or XML character; ROS and "
             "URDF frame names cannot: rename it (e.g. --parent_name)";
    }
  }
  return "";
}

namespace {

void CheckFrameName(const std::string& name, const std::string& what,
                    const std::string& file) {
  const std::string problem = FrameNameProblem(name);
  if (!problem.empty()) throw InputError(file, what, problem);
}

// A ROS node / URDF joint name: letters, digits and underscores.
std::string SafeName(const std::string& s) {
  std::string out;
  for (const char c : s) {
    out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  }
  if (out.empty() || std::isdigit(static_cast<unsigned char>(out[0]))) {
    out = "t_" + out;
  }
  return out;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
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
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// ----- minimal XML: elements and attributes
// ------------------------------------

std::string StripXmlComments(const std::string& text) {
  std::string out;
  size_t pos = 0;
  while (true) {
    const size_t open = text.find("<!--", pos);
    if (open == std::string::npos) return out + text.substr(pos);
    out += text.substr(pos, open - pos);
    const size_t close = text.find("-->", open + 4);
    if (close == std::string::npos) return out;
    pos = close + 3;
  }
}

std::string XmlUnescape(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '&') {
      const size_t semi = s.find(';', i);
      if (semi != std::string::npos) {
        const std::string ent = s.substr(i + 1, semi - i - 1);
        const std::map<std::string, char> kEntities = {{"amp", '&'},
                                                       {"lt", '<'},
                                                       {"gt", '>'},
                                                       {"quot", '"'},
                                                       {"apos", '\''}};
        const auto it = kEntities.find(ent);
        if (it != kEntities.end()) {
          out += it->second;
          i = semi;
          continue;
        }
      }
    }
    out += s[i];
  }
  return out;
}

struct XmlTag {
  std::string name;
  std::map<std::string, std::string> attributes;
  size_t begin = 0, end = 0;  // [begin, end) of "<...>" in the text
  bool self_closing = false;
};

// The start tags named name in text[from, to), in order.
std::vector<XmlTag> FindTags(const std::string& text, const std::string& name,
                             size_t from = 0, size_t to = std::string::npos) {
  std::vector<XmlTag> tags;
  if (to > text.size()) to = text.size();
  size_t pos = from;
  while (true) {
    const size_t open = text.find("<" + name, pos);
    if (open == std::string::npos || open >= to) break;
    const size_t after = open + 1 + name.size();
    if (after >= text.size() ||
        !(std::isspace(static_cast<unsigned char>(text[after])) ||
          text[after] == '>' || text[after] == '/')) {
      pos = open + 1;
      continue;
    }
    XmlTag tag;
    tag.name = name;
    tag.begin = open;
    size_t i = after;
    while (i < text.size()) {
      while (i < text.size() &&
             std::isspace(static_cast<unsigned char>(text[i])))
        ++i;
      if (i >= text.size()) break;
      if (text[i] == '>') {
        ++i;
        break;
      }
      if (text[i] == '/' && i + 1 < text.size() && text[i + 1] == '>') {
        tag.self_closing = true;
        i += 2;
        break;
      }
      size_t k = i;
      while (k < text.size() && text[k] != '=' && text[k] != '>' &&
             !std::isspace(static_cast<unsigned char>(text[k])))
        ++k;
      const std::string key = text.substr(i, k - i);
      while (k < text.size() &&
             std::isspace(static_cast<unsigned char>(text[k])))
        ++k;
      if (k < text.size() && text[k] == '=') {
        ++k;
        while (k < text.size() &&
               std::isspace(static_cast<unsigned char>(text[k])))
          ++k;
        if (k < text.size() && (text[k] == '"' || text[k] == '\'')) {
          const char q = text[k];
          const size_t close = text.find(q, k + 1);
          if (close == std::string::npos) break;
          tag.attributes[key] = XmlUnescape(text.substr(k + 1, close - k - 1));
          i = close + 1;
          continue;
        }
      }
      i = k + 1;  // a malformed attribute: skip it
    }
    tag.end = i;
    tags.push_back(tag);
    pos = i;
  }
  return tags;
}

Rigid3 FromXyzQuaternion(const double v[7], const std::string& file,
                         const std::string& field) {
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    throw InputError(file, field,
                     "the quaternion (qx, qy, qz, qw) has norm " +
                         std::to_string(q.norm()) +
                         ", not 1; the order is x y z qx qy qz qw");
  }
  q.normalize();
  return Rigid3(q, Eigen::Vector3d(v[0], v[1], v[2]));
}

std::string JoinNumbers(const Eigen::Vector3d& v) {
  return FormatDouble(v.x()) + " " + FormatDouble(v.y()) + " " +
         FormatDouble(v.z());
}

// Strips // and /* */ comments outside strings (jsoncpp accepts them).
std::string StripJsonComments(const std::string& text) {
  std::string out;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) {
        out += text[++i];
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
    } else if (c == '/' && i + 1 < text.size() && text[i + 1] == '/') {
      while (i < text.size() && text[i] != '\n') ++i;
      out += '\n';
    } else if (c == '/' && i + 1 < text.size() && text[i + 1] == '*') {
      const size_t close = text.find("*/", i + 2);
      for (size_t k = i; k < (close == std::string::npos ? text.size() : close);
           ++k) {
        if (text[k] == '\n') out += '\n';  // keep line numbers
      }
      i = close == std::string::npos ? text.size() : close + 1;
    } else {
      out += c;
    }
  }
  return out;
}

// A cycle of transforms composes to the identity within these (the
// rounding of a file written by touchcal is far smaller).
constexpr double kCycleTranslationTolerance = 1e-3;             // m
constexpr double kCycleRotationTolerance = 0.1 * M_PI / 180.0;  // rad

std::string Entry(const Calibration& calibration, size_t i) {
  const TransformEstimate& e = calibration.transforms[i];
  return "transforms[" + std::to_string(i) + "] " + e.parent + "<-" + e.child;
}

// Each transform outside the breadth-first tree closes one cycle; its
// composition with the tree's chain must be the identity. InputError naming
// the cycle's transforms otherwise.
void CheckCycles(
    const Calibration& calibration,
    const std::map<std::string, Rigid3>& reached,
    const std::map<std::string, std::pair<std::string, size_t>>& via,
    const std::set<size_t>& tree, const std::string& file) {
  for (size_t i = 0; i < calibration.transforms.size(); ++i) {
    if (tree.count(i)) continue;
    const TransformEstimate& e = calibration.transforms[i];
    if (!reached.count(e.parent) || !reached.count(e.child)) continue;
    // T_child_child' : the tree's child frame against the one this entry gives.
    const Rigid3 loop =
        reached.at(e.child).inverse() * reached.at(e.parent) * e.T_parent_child;
    const double dt = loop.t.norm();
    const double dr = Eigen::AngleAxisd(loop.q.normalized()).angle();
    if (dt <= kCycleTranslationTolerance &&
        std::min(dr, 2 * M_PI - dr) <= kCycleRotationTolerance)
      continue;
    // The cycle: the tree paths from both ends up to their common frame.
    auto path_up = [&](std::string f) {
      std::vector<std::pair<std::string, size_t>> up;  // (frame, entry into it)
      while (via.count(f)) {
        up.push_back({f, via.at(f).second});
        f = via.at(f).first;
      }
      up.push_back({f, SIZE_MAX});
      return up;
    };
    auto a = path_up(e.parent);
    auto b = path_up(e.child);
    while (a.size() > 1 && b.size() > 1 &&
           a[a.size() - 2].first == b[b.size() - 2].first) {
      a.pop_back();
      b.pop_back();
    }
    std::vector<std::string> names;
    for (size_t k = 0; k + 1 < a.size(); ++k)
      names.push_back(Entry(calibration, a[k].second));
    for (size_t k = 0; k + 1 < b.size(); ++k)
      names.push_back(Entry(calibration, b[k].second));
    names.push_back(Entry(calibration, i));
    std::sort(names.begin(), names.end());
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    char numbers[160];
    std::snprintf(numbers, sizeof(numbers), "%.3f mm and %.3f deg", dt * 1e3,
                  std::min(dr, 2 * M_PI - dr) * 180 / M_PI);
    throw InputError(
        file, "transforms",
        "the transforms " + list +
            " form a cycle that does not close: composed, " +
            "they are off the identity by " + numbers +
            " (more than 1 mm or 0.1 deg), so the chain between two frames "
            "would "
            "depend on the order of the entries; remove or fix the "
            "inconsistent "
            "transform (keep a tree: one chain between any two frames)");
  }
}

}  // namespace

// ----- transforms
// ------------------------------------------------------------------

Rigid3 ResolveTransform(const Calibration& calibration,
                        const std::string& parent, const std::string& child,
                        const std::string& file) {
  struct Edge {
    std::string to;
    Rigid3 T_from_to;
    size_t index;  // in calibration.transforms
  };
  std::map<std::string, std::vector<Edge>> graph;
  for (size_t i = 0; i < calibration.transforms.size(); ++i) {
    const TransformEstimate& e = calibration.transforms[i];
    graph[e.parent].push_back({e.child, e.T_parent_child, i});
    graph[e.child].push_back({e.parent, e.T_parent_child.inverse(), i});
  }
  std::string frames;
  for (const auto& [name, edges] : graph) {
    frames += (frames.empty() ? "" : ", ") + name;
  }
  for (const std::string* f : {&parent, &child}) {
    if (!graph.count(*f)) {
      throw InputError(file, "transforms",
                       "has no frame '" + *f + "'; its frames are " +
                           (frames.empty() ? std::string("none") : frames));
    }
  }
  if (parent == child) {
    throw InputError(file, "transforms",
                     "parent and child are both '" + parent +
                         "'; choose two different frames");
  }
  // Breadth-first over the whole component of parent: the shortest chain,
  // T_parent_x accumulated on the way. Every transform that closes a cycle
  // is then checked against the chain it closes: an inconsistent cycle
  // would make the answer depend on the order of the entries.
  std::map<std::string, Rigid3> reached;
  std::map<std::string, std::pair<std::string, size_t>>
      via;  // frame -> (previous, entry)
  std::set<size_t> tree;
  reached[parent] = Rigid3::Identity();
  std::deque<std::string> queue = {parent};
  while (!queue.empty()) {
    const std::string at = queue.front();
    queue.pop_front();
    for (const Edge& e : graph.at(at)) {
      if (reached.count(e.to)) continue;
      reached[e.to] = reached.at(at) * e.T_from_to;
      via[e.to] = {at, e.index};
      tree.insert(e.index);
      queue.push_back(e.to);
    }
  }
  CheckCycles(calibration, reached, via, tree, file);
  if (reached.count(child)) return reached.at(child);
  throw InputError(file, "transforms",
                   "no chain of transforms joins '" + parent + "' and '" +
                       child + "' (frames: " + frames + ")");
}

Rigid3 DvrkCameraFlip() {
  return Rigid3(Eigen::Quaterniond(0.0, 0.0, 0.0, 1.0),
                Eigen::Vector3d::Zero());
}

Rigid3 ApplyDvrkCameraFlip(const Rigid3& T, bool parent_is_camera,
                           bool child_is_camera) {
  Rigid3 out = T;
  if (parent_is_camera) out = DvrkCameraFlip() * out;
  if (child_is_camera) out = out * DvrkCameraFlip();
  return out;
}

// ----- rpy
// ---------------------------------------------------------------------------
//
// R = Rz(y) Ry(p) Rx(r) =
//   [cy cp, cy sp sr - sy cr, cy sp cr + sy sr]
//   [sy cp, sy sp sr + cy cr, sy sp cr - cy sr]
//   [  -sp,            cp sr,            cp cr]
// yaw from the first column (undefined only when cp = 0, where any yaw
// works); then M = Rz(-yaw) R = Ry(p) Rx(r) = [cp, sp sr, sp cr; 0, cr, -sr;
// -sp, cp sr, cp cr], from which pitch (first column) and roll (second row)
// are read with entries of size 1, so the result reproduces R to rounding
// error even at the gimbal lock.

Eigen::Vector3d RotationToRpy(const Eigen::Matrix3d& R) {
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const Eigen::Matrix3d M =
      Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
  const double pitch = std::atan2(-M(2, 0), M(0, 0));
  const double roll = std::atan2(-M(1, 2), M(1, 1));
  return Eigen::Vector3d(roll, pitch, yaw);
}

Eigen::Matrix3d RpyToRotation(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// ----- dVRK
// --------------------------------------------------------------------------

namespace {

const char* const kSujArms[] = {"ECM", "PSM1", "PSM2", "PSM3"};

bool IsSujArm(const std::string& name) {
  for (const char* a : kSujArms) {
    if (name == a) return true;
  }
  return false;
}

std::string MatrixRows(const Eigen::Matrix4d& m, const std::string& indent) {
  std::ostringstream out;
  out << "[";
  for (int r = 0; r < 4; ++r) {
    out << (r ? ",\n" + indent + " [" : "[");
    for (int c = 0; c < 4; ++c) {
      out << (c ? ", " : "") << FormatDouble(m(r, c));
    }
    out << "]";
  }
  out << "]";
  return out.str();
}

// A rigid 4x4 from a JSON matrix node (the checks of the dVRK base frame).
Eigen::Matrix4d RigidMatrix(const yaml_io::Reader& r, const YAML::Node& m,
                            const std::string& path) {
  if (!m.IsSequence() || m.size() != 4) {
    r.Fail(m, path, "expected a 4x4 matrix: 4 rows of 4 numbers");
  }
  Eigen::Matrix4d out;
  for (int i = 0; i < 4; ++i) {
    const std::vector<double> row = r.Doubles(m[i], yaml_io::Index(path, i), 4);
    for (int j = 0; j < 4; ++j) out(i, j) = row[j];
  }
  const Eigen::Matrix3d R = out.topLeftCorner<3, 3>();
  const double ortho =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-6 || R.determinant() < 0) {
    r.Fail(m, path,
           "its upper-left 3x3 block is not a rotation (|R^T R - I| = " +
               std::to_string(ortho) +
               ", det = " + std::to_string(R.determinant()) +
               "); the matrix must be a rigid transform");
  }
  const Eigen::RowVector4d last = out.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    r.Fail(m[3], yaml_io::Index(path, 3), "the last row must be [0, 0, 0, 1]");
  }
  if (out.topRightCorner<3, 1>().norm() > 10.0) {
    r.Fail(m, path,
           "the translation is longer than 10 m; looks like millimetres: the "
           "dVRK uses metres");
  }
  return out;
}

// A dVRK JSON file (comments allowed), or a bare member of one as pasted
// into a console or arm file ("base-frame": {...}, "tooltip-offset": [...]),
// wrapped into an object.
YAML::Node ParseDvrkJson(const yaml_io::Reader& r, const std::string& text,
                         const std::string& file) {
  std::string body = Trim(StripJsonComments(text));
  if (!body.empty() && body[0] != '{') body = "{" + body + "}";
  try {
    return r.Parse(body);
  } catch (const InputError& e) {
    throw InputError(file, "", std::string("is not valid JSON: ") + e.what());
  }
}

}  // namespace

std::string DvrkBaseFrameToJson(const DvrkBaseFrame& frame, DvrkKeys keys) {
  const bool console = keys == DvrkKeys::kConsole;
  std::ostringstream out;
  out << "{\n  \"" << (console ? "base-frame" : "base_frame") << "\": {\n"
      << "    \"" << (console ? "reference-frame" : "reference_frame")
      << "\": " << JsonString(frame.reference_frame) << ",\n"
      << "    \"transform\": [";
  for (int r = 0; r < 4; ++r) {
    out << (r ? ",\n                  [" : "[");
    for (int c = 0; c < 4; ++c) {
      out << (c ? ", " : "") << FormatDouble(frame.transform(r, c));
    }
    out << "]";
  }
  out << "]\n  }\n}\n";
  return out.str();
}

DvrkBaseFrame DvrkBaseFrameFromJson(const std::string& text,
                                    const std::string& file) {
  const yaml_io::Reader r(file);
  const YAML::Node root = ParseDvrkJson(r, text, file);
  if (!root.IsMap()) {
    r.Fail(root, "",
           "expected a JSON object with a \"base-frame\" member "
           "{\"reference-frame\": ..., \"transform\": [[...4x4...]]}");
  }
  const char* block_key =
      yaml_io::Reader::Has(root, "base-frame")
          ? "base-frame"
          : (yaml_io::Reader::Has(root, "base_frame") ? "base_frame" : nullptr);
  if (!block_key) {
    r.Fail(root, "base-frame",
           "missing; expected {\"base-frame\": {\"reference-frame\": "
           "\"camera\", \"transform\": [[...], [...], [...], [...]]}}");
  }
  const YAML::Node block = root[block_key];
  r.ExpectMap(block, block_key);
  const std::string path(block_key);
  if (!yaml_io::Reader::Has(block, "transform")) {
    if (yaml_io::Reader::Has(block, "component")) {
      r.Fail(block, path,
             "is a moving base frame (component/interface), not a fixed "
             "transform; there is nothing to read");
    }
    r.Fail(block, path + ".transform", "missing; expected a 4x4 matrix");
  }
  DvrkBaseFrame out;
  const bool console = path == "base-frame";
  const char* ref_key =
      yaml_io::Reader::Has(block, "reference-frame")
          ? "reference-frame"
          : (yaml_io::Reader::Has(block, "reference_frame") || !console
                 ? "reference_frame"
                 : "reference-frame");
  out.reference_frame = r.String(
      r.Required(block, path, ref_key, "the name of the reference frame"),
      path + "." + ref_key);
  out.transform = RigidMatrix(r, block["transform"], path + ".transform");
  return out;
}

// ----- dVRK ECM tooltip offset
// ------------------------------------------------------------

std::string DvrkTooltipOffsetToJson(const Eigen::Matrix4d& tooltip_offset) {
  return "{\n  \"tooltip-offset\": " +
         MatrixRows(tooltip_offset, std::string(20, ' ')) + "\n}\n";
}

Eigen::Matrix4d DvrkTooltipOffsetFromJson(const std::string& text,
                                          const std::string& file) {
  const yaml_io::Reader r(file);
  const YAML::Node root = ParseDvrkJson(r, text, file);
  if (!root.IsMap() || !yaml_io::Reader::Has(root, "tooltip-offset")) {
    r.Fail(root, "tooltip-offset",
           "missing; expected {\"tooltip-offset\": [[...], [...], [...], "
           "[...]]}");
  }
  return RigidMatrix(r, root["tooltip-offset"], "tooltip-offset");
}

// ----- dVRK Fixed SUJ
// ------------------------------------------------------------------

std::string SujFixedToJson(const std::vector<SujFixedArm>& arms) {
  std::set<std::string> seen;
  for (const SujFixedArm& a : arms) {
    if (!IsSujArm(a.name)) {
      throw InputError("export", "arms",
                       "'" + a.name +
                           "' is not a Fixed SUJ arm; expected ECM, PSM1, "
                           "PSM2 or PSM3");
    }
    if (!seen.insert(a.name).second) {
      throw InputError("export", "arms", "'" + a.name + "' appears twice");
    }
  }
  std::ostringstream out;
  out << "{\n  \"arms\": [";
  for (size_t i = 0; i < arms.size(); ++i) {
    out << (i ? ",\n" : "\n")
        << "    {\n      \"name\": " << JsonString(arms[i].name)
        << ",\n      \"measured_cp\": "
        << MatrixRows(arms[i].measured_cp, "                     ")
        << "\n    }";
  }
  out << "\n  ]\n}\n";
  return out.str();
}

std::vector<SujFixedArm> SujFixedFromJson(const std::string& text,
                                          const std::string& file) {
  const yaml_io::Reader r(file);
  YAML::Node root;
  try {
    root = r.Parse(Trim(StripJsonComments(text)));
  } catch (const InputError& e) {
    throw InputError(file, "", std::string("is not valid JSON: ") + e.what());
  }
  if (!root.IsMap() || !yaml_io::Reader::Has(root, "arms")) {
    r.Fail(root, "arms",
           "missing; expected {\"arms\": [{\"name\": \"ECM\", "
           "\"measured_cp\": [[...4x4...]]}, ...]}");
  }
  const YAML::Node arms = root["arms"];
  if (!arms.IsSequence() || arms.size() != 4) {
    r.Fail(arms, "arms",
           "expected a list of the 4 arms ECM, PSM1, PSM2, PSM3 (the Fixed "
           "SUJ refuses any other count)");
  }
  std::vector<SujFixedArm> out;
  std::set<std::string> seen;
  for (size_t i = 0; i < arms.size(); ++i) {
    const std::string path = yaml_io::Index("arms", i);
    r.ExpectMap(arms[i], path);
    SujFixedArm arm;
    arm.name = r.String(r.Required(arms[i], path, "name", "the arm's name"),
                        path + ".name");
    if (!IsSujArm(arm.name)) {
      r.Fail(arms[i]["name"], path + ".name",
             "'" + arm.name + "': expected ECM, PSM1, PSM2 or PSM3");
    }
    if (!seen.insert(arm.name).second) {
      r.Fail(arms[i]["name"], path + ".name",
             "'" + arm.name + "' appears twice");
    }
    arm.measured_cp =
        RigidMatrix(r,
                    r.Required(arms[i], path, "measured_cp",
                               "the arm base's 4x4 pose in the cart frame"),
                    path + ".measured_cp");
    out.push_back(arm);
  }
  return out;
}

// ----- ROS
// ---------------------------------------------------------------------------

std::string RosStaticTransformLaunch(const NamedTransform& t,
                                     RosVersion version,
                                     const std::string& node_name) {
  CheckFrameName(t.parent, "parent", "export");
  CheckFrameName(t.child, "child", "export");
  const std::string name =
      SafeName(node_name.empty() ? t.parent + "_to_" + t.child : node_name);
  const Eigen::Vector3d& p = t.T_parent_child.t;
  const Eigen::Quaterniond& q = t.T_parent_child.q;
  std::ostringstream out;
  out << "<launch>\n"
      << "  <!-- touchcal: T_" << t.parent << "_" << t.child << ", the pose of "
      << t.child << " in " << t.parent << " (p_" << t.parent << " = T p_"
      << t.child << "); metres, quaternion x y z w. -->\n";
  if (version == RosVersion::kRos1) {
    out << "  <node pkg=\"tf2_ros\" type=\"static_transform_publisher\" "
           "name=\""
        << name << "\"\n        args=\"" << JoinNumbers(p) << " "
        << FormatDouble(q.x()) << " " << FormatDouble(q.y()) << " "
        << FormatDouble(q.z()) << " " << FormatDouble(q.w()) << " "
        << text::XmlEscape(t.parent) << " " << text::XmlEscape(t.child)
        << "\"/>\n";
  } else {
    out << "  <node pkg=\"tf2_ros\" exec=\"static_transform_publisher\" "
           "name=\""
        << name << "\"\n        args=\"--x " << FormatDouble(p.x()) << " --y "
        << FormatDouble(p.y()) << " --z " << FormatDouble(p.z()) << " --qx "
        << FormatDouble(q.x()) << " --qy " << FormatDouble(q.y()) << " --qz "
        << FormatDouble(q.z()) << " --qw " << FormatDouble(q.w())
        << " --frame-id " << text::XmlEscape(t.parent) << " --child-frame-id "
        << text::XmlEscape(t.child) << "\"/>\n";
  }
  out << "</launch>\n";
  return out.str();
}

NamedTransform ParseRosStaticTransformLaunch(const std::string& text,
                                             const std::string& file) {
  const std::string xml = StripXmlComments(text);
  const XmlTag* node = nullptr;
  const std::vector<XmlTag> nodes = FindTags(xml, "node");
  for (const XmlTag& n : nodes) {
    const auto type = n.attributes.find("type");
    const auto exec = n.attributes.find("exec");
    if ((type != n.attributes.end() &&
         type->second == "static_transform_publisher") ||
        (exec != n.attributes.end() &&
         exec->second == "static_transform_publisher")) {
      node = &n;
      break;
    }
  }
  if (!node) {
    throw InputError(file, "node",
                     "no <node ... type=\"static_transform_publisher\"> (ROS "
                     "1) or exec=\"static_transform_publisher\" (ROS 2)");
  }
  const auto args_it = node->attributes.find("args");
  if (args_it == node->attributes.end()) {
    throw InputError(file, "node.args",
                     "missing; expected args=\"x y z qx qy qz qw parent "
                     "child\"");
  }
  const std::vector<std::string> a = Tokens(args_it->second);
  const std::string field = "node.args";
  auto number = [&](const std::string& s, const std::string& what) {
    double v = 0;
    if (!ParseDouble(s, &v)) {
      throw InputError(file, field,
                       what + " '" + s +
                           "' is not a number; expected x y z "
                           "qx qy qz qw parent child");
    }
    return v;
  };
  NamedTransform out;
  const bool named = !a.empty() && a[0].rfind("--", 0) == 0;
  if (named) {
    // ROS 2: --x .. --qw .. or --roll --pitch --yaw, --frame-id,
    // --child-frame-id; missing numbers default to 0 (identity rotation).
    std::map<std::string, std::string> kv;
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i].rfind("--", 0) != 0 || i + 1 >= a.size()) {
        throw InputError(file, field,
                         "'" + a[i] + "' is not a --name value pair");
      }
      kv[a[i].substr(2)] = a[i + 1];
      ++i;
    }
    auto get = [&](const char* key, double def) {
      const auto it = kv.find(key);
      return it == kv.end() ? def : number(it->second, std::string("--") + key);
    };
    const bool has_quat =
        kv.count("qx") || kv.count("qy") || kv.count("qz") || kv.count("qw");
    const bool has_rpy =
        kv.count("roll") || kv.count("pitch") || kv.count("yaw");
    if (has_quat && has_rpy) {
      throw InputError(file, field,
                       "gives both a quaternion and roll/pitch/yaw; give one");
    }
    if (!kv.count("frame-id") || !kv.count("child-frame-id")) {
      throw InputError(file, field,
                       "needs --frame-id PARENT and --child-frame-id CHILD");
    }
    out.parent = kv.at("frame-id");
    out.child = kv.at("child-frame-id");
    const Eigen::Vector3d p(get("x", 0), get("y", 0), get("z", 0));
    if (has_rpy) {
      out.T_parent_child = Rigid3(
          RpyToRotation({get("roll", 0), get("pitch", 0), get("yaw", 0)}), p);
    } else {
      const double v[7] = {p.x(),        p.y(),        p.z(),
                           get("qx", 0), get("qy", 0), get("qz", 0),
                           get("qw", 1)};
      out.T_parent_child = FromXyzQuaternion(v, file, field);
    }
    return out;
  }
  // Positional: x y z qx qy qz qw parent child [period] or
  // x y z yaw pitch roll parent child [period].
  size_t n = a.size();
  double dummy = 0;
  const bool trailing_period = n >= 1 && ParseDouble(a[n - 1], &dummy);
  if (trailing_period) --n;
  if (n != 9 && n != 8) {
    throw InputError(file, field,
                     "has " + std::to_string(a.size()) +
                         " values; expected x y z qx qy qz qw parent child "
                         "(or x y z yaw pitch roll parent child)");
  }
  out.parent = a[n - 2];
  out.child = a[n - 1];
  const Eigen::Vector3d p(number(a[0], "x"), number(a[1], "y"),
                          number(a[2], "z"));
  if (n == 9) {
    const double v[7] = {p.x(),
                         p.y(),
                         p.z(),
                         number(a[3], "qx"),
                         number(a[4], "qy"),
                         number(a[5], "qz"),
                         number(a[6], "qw")};
    out.T_parent_child = FromXyzQuaternion(v, file, field);
  } else {
    const double yaw = number(a[3], "yaw"), pitch = number(a[4], "pitch"),
                 roll = number(a[5], "roll");
    out.T_parent_child = Rigid3(RpyToRotation({roll, pitch, yaw}), p);
  }
  return out;
}

// ----- URDF
// --------------------------------------------------------------------------

std::string UrdfFixedJoint(const NamedTransform& t,
                           const std::string& joint_name) {
  CheckFrameName(t.parent, "parent", "export");
  CheckFrameName(t.child, "child", "export");
  const std::string name =
      SafeName(joint_name.empty() ? t.parent + "_to_" + t.child : joint_name);
  const Eigen::Vector3d rpy = RotationToRpy(t.T_parent_child.rotation());
  std::ostringstream out;
  out << "<!-- touchcal: T_" << t.parent << "_" << t.child << ", the frame of "
      << t.child << " in " << t.parent
      << "; metres, rpy in radians, fixed axes: R = Rz(yaw) Ry(pitch) "
         "Rx(roll). -->\n"
      << "<joint name=\"" << name << "\" type=\"fixed\">\n"
      << "  <parent link=\"" << text::XmlEscape(t.parent) << "\"/>\n"
      << "  <child link=\"" << text::XmlEscape(t.child) << "\"/>\n"
      << "  <origin xyz=\"" << JoinNumbers(t.T_parent_child.t) << "\" rpy=\""
      << JoinNumbers(rpy) << "\"/>\n"
      << "</joint>\n";
  return out.str();
}

std::string UrdfRobot(const NamedTransform& t, const std::string& joint_name,
                      const std::string& robot_name) {
  CheckFrameName(t.parent, "parent", "export");
  CheckFrameName(t.child, "child", "export");
  if (t.parent == t.child) {
    throw InputError("export", "child",
                     "'" + t.child +
                         "' is also the parent's name; a URDF needs two "
                         "different links (rename one, e.g. --child_name)");
  }
  const std::string name =
      SafeName(robot_name.empty() ? "touchcal_" + t.parent + "_to_" + t.child
                                  : robot_name);
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n"
      << "<robot name=\"" << name << "\">\n"
      << "  <link name=\"" << text::XmlEscape(t.parent) << "\"/>\n"
      << "  <link name=\"" << text::XmlEscape(t.child) << "\"/>\n";
  std::istringstream joint(UrdfFixedJoint(t, joint_name));
  for (std::string line; std::getline(joint, line);)
    out << "  " << line << "\n";
  out << "</robot>\n";
  return out.str();
}

std::string UrdfXacroMacro(const NamedTransform& t,
                           const std::string& macro_name) {
  CheckFrameName(t.parent, "parent", "export");
  CheckFrameName(t.child, "child", "export");
  const std::string name =
      SafeName(macro_name.empty() ? "touchcal_" + t.parent + "_to_" + t.child
                                  : macro_name);
  const Eigen::Vector3d rpy = RotationToRpy(t.T_parent_child.rotation());
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n"
      << "<!-- touchcal: T_" << t.parent << "_" << t.child
      << " as a xacro macro. Include this file and call\n"
      << "       <xacro:" << name << "/> (the joint " << t.parent << " -> "
      << t.child << ") or\n"
      << "       <xacro:" << name
      << " parent=\"LINK\" child=\"LINK\"/> for other link names.\n"
      << "     The links are the including robot's. Metres, rpy in radians, "
         "fixed axes:\n"
      << "     R = Rz(yaw) Ry(pitch) Rx(roll). -->\n"
      << "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n"
      << "  <xacro:macro name=\"" << name
      << "\" params=\"parent:=" << text::XmlEscape(t.parent)
      << " child:=" << text::XmlEscape(t.child) << "\">\n"
      << "    <joint name=\"${parent}_to_${child}\" type=\"fixed\">\n"
      << "      <parent link=\"${parent}\"/>\n"
      << "      <child link=\"${child}\"/>\n"
      << "      <origin xyz=\"" << JoinNumbers(t.T_parent_child.t)
      << "\" rpy=\"" << JoinNumbers(rpy) << "\"/>\n"
      << "    </joint>\n"
      << "  </xacro:macro>\n"
      << "</robot>\n";
  return out.str();
}

NamedTransform ParseUrdfFixedJoint(const std::string& text,
                                   const std::string& file) {
  const std::string xml = StripXmlComments(text);
  const std::vector<XmlTag> joints = FindTags(xml, "joint");
  if (joints.empty()) {
    throw InputError(file, "joint", "no <joint> element");
  }
  const XmlTag& joint = joints[0];
  const size_t close =
      joint.self_closing ? joint.end : xml.find("</joint>", joint.end);
  const size_t end = close == std::string::npos ? xml.size() : close;
  auto link = [&](const char* tag) {
    const std::vector<XmlTag> t = FindTags(xml, tag, joint.end, end);
    if (t.empty() || !t[0].attributes.count("link")) {
      throw InputError(
          file, std::string("joint.") + tag,
          std::string("missing; expected <") + tag + " link=\"NAME\"/>");
    }
    return t[0].attributes.at("link");
  };
  NamedTransform out;
  out.parent = link("parent");
  out.child = link("child");
  const std::vector<XmlTag> origins = FindTags(xml, "origin", joint.end, end);
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero(), rpy = Eigen::Vector3d::Zero();
  if (!origins.empty()) {
    auto triple = [&](const char* key, Eigen::Vector3d* v) {
      const auto it = origins[0].attributes.find(key);
      if (it == origins[0].attributes.end()) return;  // URDF default: 0 0 0
      const std::vector<std::string> n = Tokens(it->second);
      if (n.size() != 3 || !ParseDouble(n[0], &v->x()) ||
          !ParseDouble(n[1], &v->y()) || !ParseDouble(n[2], &v->z())) {
        throw InputError(file, std::string("joint.origin.") + key,
                         "'" + it->second + "': expected three numbers");
      }
    };
    triple("xyz", &xyz);
    triple("rpy", &rpy);
  }
  out.T_parent_child = Rigid3(RpyToRotation(rpy), xyz);
  return out;
}

// ----- the tool
// ---------------------------------------------------------------------

namespace {

bool HasFrame(const Calibration& calibration, const std::string& frame) {
  for (const TransformEstimate& e : calibration.transforms) {
    if (e.parent == frame || e.child == frame) return true;
  }
  return false;
}

// The four Fixed SUJ entries for options (see ExportCalibration), and the
// names of those written as identity placeholders.
std::vector<SujFixedArm> SujFixedArms(const Calibration& calibration,
                                      const ExportOptions& options,
                                      const std::string& file,
                                      std::vector<std::string>* placeholders) {
  std::string reference = options.parent;
  if (reference.empty()) {
    reference = HasFrame(calibration, "ECM") ? "ECM" : "camera";
  }
  if (reference != "ECM" && reference != "camera") {
    throw InputError("--parent", "",
                     "'" + reference +
                         "': a Fixed SUJ is referenced to the ECM (the "
                         "camera on an ECM) or to the camera (a fixed "
                         "camera): expected ECM or camera");
  }
  // Calibration frame -> SUJ arm name.
  std::map<std::string, std::string> exported;
  if (!options.child.empty()) {
    const std::string name =
        options.child_name.empty() ? options.child : options.child_name;
    if (name != "PSM1" && name != "PSM2" && name != "PSM3") {
      throw InputError("--child", "",
                       "'" + name +
                           "' is not a Fixed SUJ PSM; expected PSM1, PSM2 or "
                           "PSM3 (name the frame with --child_name)");
    }
    exported[name] = options.child;
  } else {
    for (const char* psm : {"PSM1", "PSM2", "PSM3"}) {
      if (HasFrame(calibration, psm)) exported[psm] = psm;
    }
    if (exported.empty()) {
      throw InputError(file, "transforms",
                       "has no PSM1, PSM2 or PSM3 frame; choose one with "
                       "--child FRAME --child_name PSMx");
    }
  }
  std::vector<SujFixedArm> arms;
  for (const char* name : kSujArms) {
    SujFixedArm arm;
    arm.name = name;
    const auto it = exported.find(name);
    if (it != exported.end()) {
      // The same 4x4 as dvrk-json --parent <reference> --child <frame>.
      const Rigid3 T =
          ResolveTransform(calibration, reference, it->second, file);
      arm.measured_cp =
          ApplyDvrkCameraFlip(T, reference == "camera", false).matrix();
    } else if (placeholders && arm.name != "ECM") {
      placeholders->push_back(arm.name);
    }
    arms.push_back(arm);
  }
  return arms;
}

}  // namespace

std::vector<std::string> SujFixedPlaceholders(const Calibration& calibration,
                                              const ExportOptions& options) {
  std::vector<std::string> out;
  SujFixedArms(calibration, options, "calibration", &out);
  return out;
}

namespace {

// dvrk-ecm-tooltip (exports.h): tooltip-offset * T_<arm>tip_camera * R_flip.
std::string EcmTooltipExport(const Calibration& calibration,
                             const ExportOptions& options,
                             const std::string& file) {
  if (!options.child.empty() && options.child != "camera") {
    throw InputError("--child", "",
                     "'" + options.child +
                         "': the ECM tooltip offset is the camera's pose in "
                         "the ECM tip; expected camera (or no --child)");
  }
  std::string tip = options.parent;
  if (tip.empty()) {
    std::vector<std::string> tips;
    for (const TransformEstimate& e : calibration.transforms) {
      const std::string other = e.child == "camera"    ? e.parent
                                : e.parent == "camera" ? e.child
                                                       : "";
      if (other.size() > 4 && other.compare(other.size() - 4, 4, "_tip") == 0)
        tips.push_back(other);
    }
    if (tips.empty()) {
      throw InputError(file, "transforms",
                       "has no T_<arm>_tip_camera: the camera is not carried "
                       "by an arm (a fixed camera has no ECM tooltip to "
                       "register; export its PSMs with --format dvrk-json "
                       "--parent camera)");
    }
    if (tips.size() > 1) {
      throw InputError(file, "transforms",
                       "has several arm-carried cameras (" + tips[0] + ", " +
                           tips[1] + "); choose one with --parent ARM_tip");
    }
    tip = tips[0];
  }
  const Rigid3 T_tip_camera =
      ResolveTransform(calibration, tip, "camera", file);
  return DvrkTooltipOffsetToJson(
      options.current_tooltip_offset *
      ApplyDvrkCameraFlip(T_tip_camera, false, true).matrix());
}

}  // namespace

std::string CameraFlipNote(const std::string& format,
                           const std::string& where) {
  return format + ": " + where +
         " is written in the dVRK's camera convention (x left, y up, z "
         "forward): touchcal's camera frame (OpenCV: x right, y down) turned "
         "by pi about z, its x and y negated (R_flip = diag(-1, -1, 1), as "
         "dvrk_camera_registration writes; docs/exports.md, \"The "
         "camera-frame flip\")";
}

std::string ExportCalibration(const Calibration& calibration,
                              const ExportOptions& options,
                              const std::string& file,
                              std::vector<std::string>* notes) {
  auto note = [&](const std::string& where) {
    if (notes) notes->push_back(CameraFlipNote(options.format, where));
  };
  if (options.format == "suj-fixed") {
    const std::string text =
        SujFixedToJson(SujFixedArms(calibration, options, file, nullptr));
    const bool to_camera =
        options.parent == "camera" ||
        (options.parent.empty() && !HasFrame(calibration, "ECM"));
    if (to_camera) note("the camera reference of each PSM's measured_cp");
    return text;
  }
  if (options.format == "dvrk-ecm-tooltip") {
    const std::string text = EcmTooltipExport(calibration, options, file);
    note("the camera end of the tooltip-offset");
    return text;
  }
  std::string parent = options.parent, child = options.child;
  if (parent.empty() != child.empty()) {
    throw InputError("--parent/--child", "",
                     "give both frames (or neither, for a calibration with a "
                     "single transform)");
  }
  if (parent.empty()) {
    if (calibration.transforms.size() != 1) {
      std::string pairs;
      for (const TransformEstimate& e : calibration.transforms) {
        pairs += (pairs.empty() ? "" : ", ") + e.parent + " -> " + e.child;
      }
      throw InputError(file, "transforms",
                       "has " + std::to_string(calibration.transforms.size()) +
                           " transforms (" + pairs +
                           "); choose one with --parent and --child");
    }
    parent = calibration.transforms[0].parent;
    child = calibration.transforms[0].child;
  }
  const Rigid3 T = ResolveTransform(calibration, parent, child, file);
  NamedTransform named;
  named.parent = options.parent_name.empty() ? parent : options.parent_name;
  named.child = options.child_name.empty() ? child : options.child_name;
  named.T_parent_child = T;
  const std::string node = options.node_name;
  if (options.format == "dvrk-json") {
    DvrkBaseFrame frame;
    frame.reference_frame = named.parent;
    frame.transform =
        ApplyDvrkCameraFlip(T, parent == "camera", child == "camera").matrix();
    if (parent == "camera" || child == "camera")
      note(std::string("the ") + (parent == "camera" ? "parent" : "child") +
           " frame, camera,");
    return DvrkBaseFrameToJson(frame, options.dvrk_keys);
  }
  if (options.format == "ros-launch") {
    return RosStaticTransformLaunch(named, RosVersion::kRos1, node);
  }
  if (options.format == "ros2-launch") {
    return RosStaticTransformLaunch(named, RosVersion::kRos2, node);
  }
  if (options.format == "urdf") {
    return UrdfRobot(named, node, options.robot_name);
  }
  if (options.format == "urdf-xacro") {
    return UrdfXacroMacro(named, options.robot_name);
  }
  throw InputError("--format", "",
                   "'" + options.format +
                       "' is not an export format; expected dvrk-json, "
                       "ros-launch, ros2-launch, urdf, urdf-xacro, "
                       "suj-fixed or dvrk-ecm-tooltip");
}

}  // namespace touchcal
