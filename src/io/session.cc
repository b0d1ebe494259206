// Reading and validating touchcal-session/1 (docs/session-format.md); the
// writer is session_writer.cc, the image reader session_images.cc.
//
// The parser checks everything it can without images: types, required
// fields, finiteness, plausible units (metres, not millimetres), references
// between parts (dot ids, arm names, the camera mount) and that every image
// path stays inside the session folder and exists. Every error is an
// InputError naming the file, the field path (arms[1].touches[3].dot) and the
// line, and says what was expected.
#include "touchcal/session.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "src/core/text_util.h"
#include "src/io/session_internal.h"
#include "src/io/yaml_io.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/limits.h"
#include "touchcal/png_io.h"

namespace touchcal {

namespace fs = std::filesystem;
using session_internal::SessionFile;
using text::Num;
using yaml_io::Index;
using yaml_io::Join;
using yaml_io::Reader;

namespace {

constexpr char kSessionFormat[] = "touchcal-session/1";

// Anything farther than this from its frame's origin is not on a surgical
// robot's workspace: it is almost certainly a length in millimetres.
constexpr double kMaxDistance = 10.0;  // m
// Plausible intrinsics: a focal length above this many pixels is a unit
// mix-up, and OpenCV distortion coefficients of real lenses are a few units
// at most (|k| > 100 maps every pixel off the image).
constexpr double kMaxFocalPx = 1e5;
constexpr double kMaxDistortion = 100.0;
// The largest variance of a prior covariance (m^2, rad^2), the calibration
// reader's limit.
constexpr double kMaxPriorVariance = 100.0;

// The message for a point or translation farther than max_m: a length in
// millimetres when within 1000 times the limit, else not a distance at all
// (1e308, whose length overflows to infinity).
std::string TooFar(const Eigen::Vector3d& p, const std::string& from,
                   double max_m) {
  const double longest = p.cwiseAbs().maxCoeff();
  const double length =
      longest > 0 ? longest * (p / longest).norm() : 0.0;  // no overflow
  if (std::isfinite(length) && length <= 1000 * max_m) {
    return "is " + Num(length) + " m from " + from +
           "; looks like millimetres; the format uses metres (divide by 1000)";
  }
  return "is [" + Num(p.x()) + ", " + Num(p.y()) + ", " + Num(p.z()) + "] (" +
         (std::isfinite(length) ? Num(length) + " m"
                                : std::string("beyond 1e308 m")) +
         " from " + from +
         "), not a plausible distance; the format uses metres and "
         "everything lies within " +
         Num(max_m) + " m";
}

std::string JoinIds(const std::vector<int>& ids) {
  std::string s;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (i) s += ", ";
    if (i == 12) return s + "...";
    s += std::to_string(ids[i]);
  }
  return s;
}

// ---------------------------------------------------------------------------
// Parser.

// The keys of each map of touchcal-session/1 (docs/session-format.md).
using Keys = std::vector<std::string>;
const Keys kRootKeys = {"format", "name",    "board", "arms",
                        "camera", "cameras", "views"};
const Keys kBoardKeys = {"marker", "target",    "mount", "dots",
                         "top",    "tolerance", "divot"};
const Keys kMarkerKeys = {"dictionary", "id", "size"};
const Keys kTargetKeys = {"type",       "inner_corners", "squares",
                          "markers",    "square",        "marker",
                          "separation", "dictionary",    "first_id"};
const Keys kDotKeys = {"id", "xyz"};
const Keys kTopKeys = {"xyz"};
const Keys kToleranceKeys = {"in_plane", "flatness"};
const Keys kDivotKeys = {"cone_angle_deg", "depth_m"};
// kinematics (per arm) and a touch's quat_xyzw and joints are part of the
// format's design (dVRK kinematics, /work/shared/design) that this touchcal
// reads but does not use yet.
const Keys kArmKeys = {"name", "touch_sigma", "touches", "kinematics"};
const Keys kTouchKeys = {"dot", "xyz", "samples", "quat_xyzw", "joints"};
const Keys kCameraKeys = {"name",  "mount",           "color",
                          "depth", "corner_sigma_px", "target_pose_sigma",
                          "right"};
const Keys kIntrinsicsKeys = {"width", "height", "fx",        "fy",
                              "cx",    "cy",     "distortion"};
const Keys kDepthKeys = {"source", "scale", "aligned_to_color", "subpixel",
                         "baseline"};
const Keys kRightKeys = {"color", "T_left_right"};
const Keys kStereoPoseKeys = {"xyz", "quat_xyzw", "covariance"};
const Keys kPoseSigmaKeys = {"translation", "rotation"};
const Keys kViewKeys = {"color",  "depth",       "right",
                        "images", "target_pose", "arm_pose"};
const Keys kViewImageKeys = {"color", "right", "depth"};
const Keys kPoseKeys = {"xyz", "quat_xyzw"};

class SessionParser {
 public:
  SessionParser(std::string file, fs::path dir, bool check_files)
      : r_(std::move(file)), dir_(std::move(dir)), check_files_(check_files) {}

  Session Parse(const std::string& text) {
    const YAML::Node root = r_.Parse(text);
    if (!root.IsDefined() || root.IsNull()) {
      r_.Fail(root, "",
              "the file is empty; expected a touchcal session starting with "
              "'format: touchcal-session/1'");
    }
    r_.ExpectMap(root, "");
    Session s;
    s.dir = dir_;
    s.format = ParseFormat(root);
    r_.CheckKeys(root, "", kRootKeys, "a session");
    if (Reader::Has(root, "name")) s.name = r_.String(root["name"], "name");
    s.board = ParseBoard(r_.Required(
        root, "", "board", "a map with marker, dots and optional top"));
    CheckNotBothMoving(root, s.board);
    ParseArms(root, &s);
    CheckBoardMount(root, s);
    ParseCameras(root, &s);
    ParseViews(root, &s);
    return s;
  }

  // The board (and name) of a board file, a plan or a whole session.
  BoardBlock ParseBoardFile(const std::string& text) {
    const YAML::Node root = r_.Parse(text);
    if (!root.IsDefined() || root.IsNull()) {
      r_.Fail(root, "",
              "the file is empty; expected a board file with a top-level "
              "'board:' map (the board block of a session)");
    }
    r_.ExpectMap(root, "");
    if (Reader::Has(root, "format")) {
      const std::string format = r_.String(root["format"], "format");
      if (format.rfind("touchcal-session/", 0) == 0) {
        Session s = Parse(text);
        return {s.name, s.board};
      }
      if (format.rfind("touchcal-plan/", 0) != 0) {
        r_.Fail(root["format"], "format",
                "'" + format +
                    "': expected a board file (a top-level 'board:' map and "
                    "no format), a plan (touchcal-plan/1) or a session "
                    "(touchcal-session/1)");
      }
    }
    // A plan's other keys are the plan parser's; a board file has two.
    if (!Reader::Has(root, "format"))
      r_.CheckKeys(root, "", {"name", "board"}, "a board file");
    BoardBlock block;
    if (Reader::Has(root, "name")) {
      block.name = r_.String(root["name"], "name");
    }
    block.board = ParseBoard(r_.Required(
        root, "", "board",
        "a map with marker, dots and optional top (the board block of a "
        "session)"));
    return block;
  }

 private:
  std::string ParseFormat(const YAML::Node& root) {
    if (!Reader::Has(root, "format")) {
      r_.Fail(root, "format",
              "missing required field; a session file starts with "
              "'format: touchcal-session/1'");
    }
    const std::string format = r_.String(root["format"], "format");
    const int minor = yaml_io::FormatMinorVersion(format, "touchcal-session");
    if (minor > 0)
      r_.WarnOnUnknownKeys("the file is " + format +
                           ", newer than the touchcal-session/1.0 that this "
                           "touchcal reads");
    // The session as read is version 1 (keys of a newer minor are dropped).
    if (minor >= 0) return kSessionFormat;
    std::string why;
    if (format.rfind("touchcal-calibration/", 0) == 0) {
      why =
          "this is a calibration file, not a session; pass the session "
          "folder or its session.yaml";
    } else if (format.rfind("touchcal-session/", 0) == 0) {
      why = "this version is not supported; this touchcal reads " +
            std::string(kSessionFormat);
    } else {
      why = "expected 'touchcal-session/1'";
    }
    r_.Fail(root["format"], "format", "'" + format + "': " + why);
  }

  double Positive(const YAML::Node& node, const std::string& field,
                  const std::string& unit_hint) {
    const double v = r_.Double(node, field);
    if (!(v > 0)) {
      r_.Fail(
          node, field,
          (yaml_io::Underflowed(node, v)
               ? "is " + node.Scalar() +
                     ", too small for a double (below ~1e-308, it reads as 0)"
               : "is " + Num(v)) +
              "; must be > 0 (" + unit_hint + ")");
    }
    return v;
  }

  // A positive length that must be below max_m; larger values are reported
  // as millimetres.
  double Length(const YAML::Node& node, const std::string& field, double max_m,
                const std::string& hint) {
    const double v = Positive(node, field, hint);
    if (v > 1000 * max_m) {
      r_.Fail(node, field,
              "is " + Num(v) + " m, not a plausible length (at most " +
                  Num(max_m) + " m); the format uses metres");
    }
    if (v > max_m) {
      r_.Fail(node, field,
              "is " + Num(v) + " m, larger than " + Num(max_m) +
                  " m; looks like millimetres; the format uses metres "
                  "(divide by 1000)");
    }
    return v;
  }

  // A key of the format's design that this touchcal accepts but does not
  // use: one warning per key and file.
  void NotUsedYet(const YAML::Node& map, const std::string& path,
                  const std::string& key) {
    if (!Reader::Has(map, key) || !not_used_.insert(key).second) return;
    r_.Warn(map[key], Join(path, key),
            "the dVRK kinematics model is not used by this touchcal "
            "version; ignored");
  }

  // A positive 1-sigma within range.
  double Sigma(const YAML::Node& node, const std::string& field,
               const session_internal::SigmaRange& range,
               const std::string& hint) {
    const double v = Positive(node, field, hint);
    session_internal::CheckSigma(r_, node, field, v, range);
    return v;
  }

  Eigen::Vector3d Point(const YAML::Node& node, const std::string& field,
                        const std::string& origin) {
    const Eigen::Vector3d p = r_.Vector3(node, field);
    if (p.norm() > kMaxDistance)
      r_.Fail(node, field, TooFar(p, origin, kMaxDistance));
    return p;
  }

  Marker ParseMarker(const YAML::Node& node) {
    const std::string path = "board.marker";
    r_.ExpectMap(node, path);
    r_.CheckKeys(node, path, kMarkerKeys, "board.marker");
    Marker m;
    const YAML::Node dict =
        r_.Required(node, path, "dictionary",
                    "an OpenCV dictionary name, e.g. DICT_4X4_50");
    m.dictionary = r_.String(dict, Join(path, "dictionary"));
    const int dict_id = ArucoDictionaryId(m.dictionary);
    if (dict_id < 0) {
      r_.Fail(dict, Join(path, "dictionary"),
              UnknownDictionaryMessage(m.dictionary));
    }
    const YAML::Node id =
        r_.Required(node, path, "id", "the marker's id in its dictionary");
    m.id = r_.Int(id, Join(path, "id"));
    const int size =
        cv::aruco::getPredefinedDictionary(dict_id)->bytesList.rows;
    if (m.id < 0 || m.id >= size) {
      r_.Fail(id, Join(path, "id"),
              "is " + std::to_string(m.id) + "; " + m.dictionary +
                  " has ids 0 to " + std::to_string(size - 1));
    }
    m.size = Length(r_.Required(node, path, "size",
                                "the side of the black square in metres, "
                                "e.g. 0.030"),
                    Join(path, "size"), 1.0,
                    "side of the black square in metres, e.g. 0.030");
    return m;
  }

  // A dictionary name from the list of OpenCV's predefined ones.
  std::string Dictionary(const YAML::Node& node, const std::string& field) {
    const std::string name = r_.String(node, field);
    if (ArucoDictionaryId(name) < 0) {
      r_.Fail(node, field, UnknownDictionaryMessage(name));
    }
    return name;
  }

  // [nx, ny]: two positive integers.
  void Counts(const YAML::Node& node, const std::string& field, int min,
              const std::string& what, int* nx, int* ny) {
    if (!node.IsSequence() || node.size() != 2) {
      r_.Fail(node, field, "expected two integers [nx, ny]: " + what);
    }
    *nx = r_.Int(node[0], Index(field, 0));
    *ny = r_.Int(node[1], Index(field, 1));
    if (*nx < min || *ny < min || *nx > 1000 || *ny > 1000) {
      r_.Fail(node, field,
              "is [" + std::to_string(*nx) + ", " + std::to_string(*ny) +
                  "]; each must be " + std::to_string(min) + " to 1000 (" +
                  what + ")");
    }
  }

  Target ParseTarget(const YAML::Node& node) {
    const std::string path = "board.target";
    r_.ExpectMap(node, path);
    r_.CheckKeys(node, path, kTargetKeys, "board.target");
    Target t;
    const YAML::Node type = r_.Required(
        node, path, "type", "one of chessboard, charuco, aruco-grid");
    t.type = r_.String(type, Join(path, "type"));
    const std::string length_hint = "a length in metres, e.g. 0.025";
    auto length = [&](const char* key, const std::string& what) {
      return Length(r_.Required(node, path, key, what + " in metres"),
                    Join(path, key), 1.0, length_hint);
    };
    auto dictionary = [&]() {
      t.dictionary = Dictionary(
          r_.Required(node, path, "dictionary",
                      "the markers' OpenCV dictionary, e.g. DICT_6X6_250"),
          Join(path, "dictionary"));
      if (Reader::Has(node, "first_id")) {
        t.first_id = r_.Int(node["first_id"], Join(path, "first_id"));
        if (t.first_id < 0) {
          r_.Fail(node["first_id"], Join(path, "first_id"),
                  "is negative; marker ids start at 0");
        }
      }
    };
    if (t.type == "chessboard") {
      Counts(r_.Required(node, path, "inner_corners",
                         "[corners per row, rows] of inner corners, e.g. "
                         "[9, 6]"),
             Join(path, "inner_corners"), 2,
             "inner corners per row and per column", &t.nx, &t.ny);
      t.square = length("square", "the side of one square");
    } else if (t.type == "charuco") {
      Counts(r_.Required(node, path, "squares",
                         "[squares along x, squares along y], e.g. [5, 7]"),
             Join(path, "squares"), 2, "squares along x and y", &t.nx, &t.ny);
      t.square = length("square", "the side of one square");
      t.marker = length("marker", "the side of one marker");
      if (!(t.marker < t.square)) {
        r_.Fail(node["marker"], Join(path, "marker"),
                "is " + Num(t.marker) + " m, not smaller than the square (" +
                    Num(t.square) +
                    " m); a ChArUco marker sits inside its "
                    "white square");
      }
      dictionary();
    } else if (t.type == "aruco-grid") {
      Counts(r_.Required(node, path, "markers",
                         "[markers along x, markers along y], e.g. [4, 3]"),
             Join(path, "markers"), 1, "markers along x and y", &t.nx, &t.ny);
      t.marker = length("marker", "the side of one marker");
      t.separation = length("separation", "the gap between markers");
      dictionary();
    } else if (t.type == "external") {
      // Another detector's target frame: nothing to describe (pose-pair
      // sessions, docs/pose-pairs.md).
    } else {
      r_.Fail(type, Join(path, "type"),
              "'" + t.type +
                  "' is not a target type; expected chessboard, charuco, "
                  "aruco-grid or external (a single ArUco or AprilTag "
                  "marker is board.marker instead)");
    }
    if (!t.dictionary.empty()) {
      const int size =
          cv::aruco::getPredefinedDictionary(ArucoDictionaryId(t.dictionary))
              ->bytesList.rows;
      const int needed = t.type == "charuco" ? (t.nx * t.ny) / 2 : t.nx * t.ny;
      if (t.first_id + needed > size) {
        r_.Fail(node, path,
                "needs marker ids " + std::to_string(t.first_id) + " to " +
                    std::to_string(t.first_id + needed - 1) + " but " +
                    t.dictionary + " has ids 0 to " + std::to_string(size - 1) +
                    "; use a larger dictionary or a smaller first_id");
      }
    }
    return t;
  }

  Board ParseBoard(const YAML::Node& node) {
    r_.ExpectMap(node, "board");
    r_.CheckKeys(node, "board", kBoardKeys, "board");
    Board b;
    const bool has_marker = Reader::Has(node, "marker");
    const bool has_target = Reader::Has(node, "target");
    if (has_marker && has_target) {
      r_.Fail(node["target"], "board.target",
              "the board has both marker and target; give exactly one: "
              "marker for the single ArUco/AprilTag marker, target for a "
              "chessboard, ChArUco or ArUco grid");
    }
    if (has_target) {
      b.target = ParseTarget(node["target"]);
    } else {
      b.marker = ParseMarker(r_.Required(
          node, "board", "marker",
          "{dictionary: DICT_4X4_50, id: 0, size: 0.030} (or target: for a "
          "chessboard, ChArUco or ArUco grid)"));
    }
    if (Reader::Has(node, "mount")) {
      b.mount = r_.String(node["mount"], "board.mount");
      // The arm is checked once the arms are known (CheckMounts).
    }
    const YAML::Node dots = Reader::Optional(node, "dots");
    if (dots.IsDefined() && !dots.IsNull()) {
      r_.ExpectSequence(dots, "board.dots");
    }
    std::map<int, size_t> seen;
    const size_t num_dots = dots.IsSequence() ? dots.size() : 0;
    for (size_t i = 0; i < num_dots; ++i) {
      const std::string path = Index("board.dots", i);
      const YAML::Node d = dots[i];
      r_.ExpectMap(d, path);
      r_.CheckKeys(d, path, kDotKeys, "a dot");
      Dot dot;
      const YAML::Node id = r_.Required(d, path, "id", "an integer dot id");
      dot.id = r_.Int(id, Join(path, "id"));
      dot.xyz = Point(r_.Required(d, path, "xyz",
                                  "the dot centre [x, y, z] in the board "
                                  "frame, metres"),
                      Join(path, "xyz"), "the board centre");
      const auto [it, inserted] = seen.emplace(dot.id, i);
      if (!inserted) {
        r_.Fail(id, Join(path, "id"),
                "dot id " + std::to_string(dot.id) + " is also used by " +
                    Index("board.dots", it->second) +
                    "; every dot needs its own id");
      }
      b.dots.push_back(dot);
    }
    if (Reader::Has(node, "top")) {
      const YAML::Node top = node["top"];
      r_.ExpectMap(top, "board.top");
      r_.CheckKeys(top, "board.top", kTopKeys, "board.top");
      TopPoint t;
      if (Reader::Has(top, "xyz")) {
        const YAML::Node xyz = top["xyz"];
        t.xyz = Point(xyz, "board.top.xyz", "the board centre");
        if (!(t.xyz->z() > 0)) {
          r_.Fail(xyz, "board.top.xyz",
                  "has z = " + Num(t.xyz->z()) +
                      "; the top point is above the board, on the +z side "
                      "(towards the arms and the camera)");
        }
      }
      b.top = t;
    }
    if (Reader::Has(node, "tolerance")) {
      const YAML::Node tol = node["tolerance"];
      r_.ExpectMap(tol, "board.tolerance");
      r_.CheckKeys(tol, "board.tolerance", kToleranceKeys, "board.tolerance");
      const std::string hint = "a 1-sigma manufacturing error in metres";
      if (Reader::Has(tol, "in_plane")) {
        b.tolerance.in_plane =
            Sigma(tol["in_plane"], "board.tolerance.in_plane",
                  session_internal::kToleranceSigma, hint);
      }
      if (Reader::Has(tol, "flatness")) {
        b.tolerance.flatness =
            Sigma(tol["flatness"], "board.tolerance.flatness",
                  session_internal::kToleranceSigma, hint);
      }
    }
    if (Reader::Has(node, "divot")) b.divot = ParseDivot(node["divot"], b);
    return b;
  }

  Divot ParseDivot(const YAML::Node& node, const Board& b) {
    const std::string path = "board.divot";
    r_.ExpectMap(node, path);
    r_.CheckKeys(node, path, kDivotKeys, "board.divot");
    Divot d;
    const YAML::Node angle =
        r_.Required(node, path, "cone_angle_deg",
                    "the cone's full opening angle in degrees, e.g. 90");
    d.cone_angle_deg = r_.Double(angle, Join(path, "cone_angle_deg"));
    if (!(d.cone_angle_deg >= 30 && d.cone_angle_deg <= 150)) {
      r_.Fail(angle, Join(path, "cone_angle_deg"),
              "is " + Num(d.cone_angle_deg) +
                  "; expected a full cone angle in degrees in [30, 150]");
    }
    d.depth_m = Length(r_.Required(node, path, "depth_m",
                                   "the apex depth below the surface, m"),
                       Join(path, "depth_m"), 0.01,
                       "the apex depth below the surface in metres");
    for (size_t i = 0; i < b.dots.size(); ++i) {
      if (std::abs(b.dots[i].xyz.z() + d.depth_m) > 1e-6) {
        r_.Fail(node, Join(Index("board.dots", i), "xyz"),
                "has z = " + Num(b.dots[i].xyz.z()) +
                    "; on a divot board a dot's xyz is the divot apex, "
                    "depth_m below the surface: z = -" +
                    Num(d.depth_m));
      }
    }
    return d;
  }

  Touch ParseTouch(const YAML::Node& node, const std::string& path,
                   const Board& board) {
    r_.ExpectMap(node, path);
    r_.CheckKeys(node, path, kTouchKeys, "a touch");
    NotUsedYet(node, path, "quat_xyzw");
    NotUsedYet(node, path, "joints");
    Touch t;
    const YAML::Node dot =
        r_.Required(node, path, "dot", "the id of the touched dot, or 'top'");
    if (dot.IsScalar() && dot.Scalar() == "top") {
      t.is_top = true;
      if (!board.top) {
        r_.Fail(dot, Join(path, "dot"),
                "touches the top point but the board has none; add "
                "'top: {}' (or top: {xyz: [...]}) to board");
      }
    } else {
      if (!dot.IsScalar()) {
        r_.Fail(dot, Join(path, "dot"),
                "expected a dot id (an integer from board.dots) or 'top'");
      }
      t.dot = r_.Int(dot, Join(path, "dot"));
      if (board.DotIndex(t.dot) < 0) {
        std::vector<int> ids;
        for (const Dot& d : board.dots) ids.push_back(d.id);
        r_.Fail(dot, Join(path, "dot"),
                "dot id " + std::to_string(t.dot) + " is not on the board (" +
                    (ids.empty() ? std::string("board.dots is empty")
                                 : "board.dots has ids " + JoinIds(ids)) +
                    "); fix the id or add the dot");
      }
    }
    const bool has_xyz = Reader::Has(node, "xyz");
    const bool has_samples = Reader::Has(node, "samples");
    if (has_xyz == has_samples) {
      r_.Fail(node, path,
              std::string(has_xyz ? "has both xyz and samples"
                                  : "has neither xyz nor samples") +
                  "; give exactly one: xyz: [x, y, z] for one reading or "
                  "samples: [[x, y, z], ...] for several readings of one "
                  "contact");
    }
    const std::string origin = "the arm's base frame origin";
    if (has_xyz) {
      t.samples.push_back(Point(node["xyz"], Join(path, "xyz"), origin));
    } else {
      const YAML::Node samples = node["samples"];
      const std::string spath = Join(path, "samples");
      r_.ExpectSequence(samples, spath);
      r_.AtMost(samples, spath, limits::kMaxSamplesPerTouch,
                "samples per touch");
      if (samples.size() == 0) {
        r_.Fail(samples, spath,
                "is empty; give at least one reading [x, y, z]");
      }
      for (size_t k = 0; k < samples.size(); ++k) {
        t.samples.push_back(Point(samples[k], Index(spath, k), origin));
      }
    }
    return t;
  }

  void ParseArms(const YAML::Node& root, Session* s) {
    const YAML::Node arms = r_.Required(
        root, "", "arms",
        "a list of arms, each {name: PSM1, touches: [...]} (may be [] when "
        "only the camera is calibrated)");
    r_.ExpectSequence(arms, "arms");
    r_.AtMost(arms, "arms", limits::kMaxArms, "arms");
    // The arm that carries the camera may have no touches (hand-eye alone
    // places it); find it before checking touches.
    std::set<std::string> carriers;
    if (s->board.mount != "fixed") carriers.insert(s->board.mount);
    for (const auto& [cam, field] : CameraNodes(root)) {
      if (cam.IsMap() && Reader::Has(cam, "mount") && cam["mount"].IsScalar() &&
          cam["mount"].Scalar() != "fixed")
        carriers.insert(cam["mount"].Scalar());
    }
    std::map<std::string, size_t> names;
    for (size_t i = 0; i < arms.size(); ++i) {
      const std::string path = Index("arms", i);
      const YAML::Node a = arms[i];
      r_.ExpectMap(a, path);
      r_.CheckKeys(a, path, kArmKeys, "an arm");
      NotUsedYet(a, path, "kinematics");
      Arm arm;
      const YAML::Node name =
          r_.Required(a, path, "name", "the arm's name, e.g. PSM1");
      arm.name = r_.String(name, Join(path, "name"));
      if (arm.name.empty()) {
        r_.Fail(name, Join(path, "name"), "is empty; name the arm, e.g. PSM1");
      }
      if (arm.name == "board" || arm.name == "camera" || arm.name == "fixed") {
        r_.Fail(name, Join(path, "name"),
                "'" + arm.name +
                    "' is reserved (board and camera are frames, fixed is a "
                    "camera mount); rename the arm");
      }
      const auto [it, inserted] = names.emplace(arm.name, i);
      if (!inserted) {
        r_.Fail(name, Join(path, "name"),
                "arm '" + arm.name + "' is also " + Index("arms", it->second) +
                    "; every arm needs its own name (merge their touches)");
      }
      if (Reader::Has(a, "touch_sigma")) {
        arm.touch_sigma =
            Sigma(a["touch_sigma"], Join(path, "touch_sigma"),
                  session_internal::kTouchSigma,
                  "the 1-sigma per axis of one touch in metres, e.g. 1.0e-3");
      }
      const bool carries_camera = carriers.count(arm.name) > 0;
      const std::string tpath = Join(path, "touches");
      if (!Reader::Has(a, "touches") && !carries_camera) {
        r_.Fail(a, tpath,
                "missing required field; expected a list of touches "
                "{dot: N, xyz: [x, y, z]}");
      }
      const YAML::Node touches = Reader::Optional(a, "touches");
      if (touches.IsDefined() && !touches.IsNull()) {
        r_.ExpectSequence(touches, tpath);
        r_.AtMost(touches, tpath, limits::kMaxTouchesPerArm, "touches per arm");
        std::set<int> distinct;
        for (size_t k = 0; k < touches.size(); ++k) {
          arm.touches.push_back(
              ParseTouch(touches[k], Index(tpath, k), s->board));
          if (!arm.touches.back().is_top)
            distinct.insert(arm.touches.back().dot);
        }
        if (distinct.size() < 3 && !(carries_camera && touches.size() == 0)) {
          r_.Fail(touches, tpath,
                  "arm " + arm.name + " touches " +
                      std::to_string(distinct.size()) +
                      " distinct dot(s); needs at least 3 distinct, "
                      "non-collinear dots to fix its pose: touch more dots");
        }
      }
      s->arms.push_back(arm);
    }
  }

  std::string ArmNames(const Session& s) {
    std::string names;
    for (const Arm& a : s.arms) names += (names.empty() ? "" : ", ") + a.name;
    return names.empty() ? "none" : names;
  }

  // The camera blocks with their field paths: root.camera (v1) or the
  // entries of root.cameras (checked to be a non-empty list, not both).
  std::vector<std::pair<YAML::Node, std::string>> CameraNodes(
      const YAML::Node& root) {
    std::vector<std::pair<YAML::Node, std::string>> nodes;
    const bool one = Reader::Has(root, "camera");
    if (Reader::Has(root, "cameras")) {
      const YAML::Node list = root["cameras"];
      if (one)
        r_.Fail(list, "cameras",
                "the session has both camera and cameras; give one: camera "
                "for a single camera, or cameras for a list of them");
      r_.ExpectSequence(list, "cameras");
      if (list.size() == 0)
        r_.Fail(list, "cameras",
                "is empty; list at least one camera, or remove cameras");
      r_.AtMost(list, "cameras", limits::kMaxCameras, "cameras");
      for (size_t i = 0; i < list.size(); ++i)
        nodes.emplace_back(list[i], Index("cameras", i));
    } else if (one) {
      nodes.emplace_back(root["camera"], "camera");
    }
    return nodes;
  }

  void CheckNotBothMoving(const YAML::Node& root, const Board& board) {
    if (board.mount == "fixed") return;
    for (const auto& [cam, field] : CameraNodes(root)) {
      if (!cam.IsMap() || !Reader::Has(cam, "mount")) continue;
      const YAML::Node mount = cam["mount"];
      const std::string name = r_.String(mount, Join(field, "mount"));
      if (name == "fixed") continue;
      r_.Fail(mount, Join(field, "mount"),
              "is '" + name + "' but the board is carried by " + board.mount +
                  "; touchcal calibrates a camera on an arm looking at a "
                  "fixed board, or a fixed camera looking at a board on an "
                  "arm, not both moving: set one mount to fixed");
    }
  }

  void ParseCameras(const YAML::Node& root, Session* s) {
    const auto nodes = CameraNodes(root);
    s->cameras_list = Reader::Has(root, "cameras");
    std::map<std::string, std::string> names;  // name -> field
    for (const auto& [node, field] : nodes) {
      Camera c = ParseCamera(node, *s, field, s->cameras_list);
      if (s->cameras_list) {
        // Camera names name frames and the views' images.
        const YAML::Node name_node = Reader::Optional(node, "name");
        if (!Reader::Has(node, "name"))
          r_.Fail(node, Join(field, "name"),
                  "missing required field; every camera of a cameras: list "
                  "has a name (its views' images are listed under it)");
        if (c.name.empty() || c.name == "board" || c.name == "fixed" ||
            s->FindArm(c.name))
          r_.Fail(name_node, Join(field, "name"),
                  "'" + c.name +
                      "' cannot name a camera (empty, a frame or an arm's "
                      "name); rename the camera");
        if (s->camera && c.name == "camera")
          r_.Fail(name_node, Join(field, "name"),
                  "'camera' names the first camera's frame in calibrations; "
                  "rename this camera");
        const auto [it, inserted] = names.emplace(c.name, field);
        if (!inserted)
          r_.Fail(name_node, Join(field, "name"),
                  "camera '" + c.name + "' is also " + it->second +
                      "; every camera needs its own name");
        const Camera* first = s->camera ? &*s->camera : nullptr;
        if (first && !c.IsFixed() && !first->IsFixed() &&
            c.mount != first->mount)
          r_.Fail(node["mount"], Join(field, "mount"),
                  "is '" + c.mount + "' but " + first->name + " rides on " +
                      first->mount +
                      "; the cameras of one session ride on one arm at most "
                      "(each view has one arm_pose)");
        if (first && first->IsFixed() && !c.IsFixed())
          r_.Fail(node["mount"], Join(field, "mount"),
                  "is '" + c.mount +
                      "' but the first camera is fixed; list the camera on "
                      "the arm first (its views carry the arm's pose)");
      }
      if (!s->camera) {
        s->camera = c;
      } else {
        s->more_cameras.push_back(c);
      }
    }
  }

  void CheckBoardMount(const YAML::Node& root, const Session& s) {
    if (s.board.mount == "fixed") return;
    const YAML::Node mount = root["board"]["mount"];
    const Arm* arm = s.FindArm(s.board.mount);
    if (!arm) {
      r_.Fail(mount, "board.mount",
              "'" + s.board.mount +
                  "' is neither 'fixed' nor the name of an arm (arms: " +
                  ArmNames(s) +
                  "); use fixed or the name of the arm whose tip carries the "
                  "board");
    }
    for (const Arm& a : s.arms) {
      if (!a.touches.empty()) {
        r_.Fail(mount, "board.mount",
                "the board is carried by " + s.board.mount +
                    " (it moves between views), but arm " + a.name +
                    " has touches; touches need a fixed board: record them "
                    "in a separate session with board.mount: fixed");
      }
    }
    if (!Reader::Has(root, "camera") && !Reader::Has(root, "cameras")) {
      r_.Fail(mount, "board.mount",
              "the board is carried by an arm but the session has no "
              "camera; a moving board is calibrated through camera views");
    }
  }

  // One camera: the v1 `camera:` block (prefix "camera", list false) or an
  // entry of the `cameras:` list (prefix "cameras[i]", list true: a right
  // eye and depth.source are accepted).
  Camera ParseCamera(const YAML::Node& node, const Session& s,
                     const std::string& prefix, bool list) {
    r_.ExpectMap(node, prefix);
    r_.CheckKeys(node, prefix, kCameraKeys, "a camera");
    Camera c;
    if (Reader::Has(node, "name"))
      c.name = r_.String(node["name"], Join(prefix, "name"));
    if (Reader::Has(node, "mount")) {
      const YAML::Node mount = node["mount"];
      c.mount = r_.String(mount, Join(prefix, "mount"));
      if (c.mount != "fixed" && !s.FindArm(c.mount)) {
        std::string names;
        for (const Arm& a : s.arms)
          names += (names.empty() ? "" : ", ") + a.name;
        r_.Fail(mount, Join(prefix, "mount"),
                "'" + c.mount +
                    "' is neither 'fixed' nor the name of an arm (arms: " +
                    (names.empty() ? "none" : names) +
                    "); use fixed or the name of the arm that carries the "
                    "camera");
      }
    }
    // A pose-pair session (board.target external) has no images and so
    // needs no intrinsics.
    if (s.board.target.IsExternal() && !Reader::Has(node, "color")) {
      c.has_color = false;
      ParseCameraNoise(node, prefix, &c);
      return c;
    }
    const YAML::Node color = r_.Required(
        node, prefix, "color",
        "the colour intrinsics {width, height, fx, fy, cx, cy, distortion}");
    c.color = ParseIntrinsics(color, Join(prefix, "color"));
    ParseDepth(node, prefix, list, &c);
    if (Reader::Has(node, "corner_sigma_px")) {
      c.corner_sigma_px =
          Sigma(node["corner_sigma_px"], Join(prefix, "corner_sigma_px"),
                session_internal::kCornerSigma,
                "1-sigma of a marker corner in pixels, e.g. 0.3");
    }
    ParseCameraNoise(node, prefix, &c);
    if (Reader::Has(node, "right")) {
      if (!list)
        r_.Fail(node["right"], Join(prefix, "right"),
                "a stereo camera is described in the cameras: list, not in "
                "camera: (docs/session-format.md, \"Several cameras and "
                "stereo\"); write cameras: [{name: ..., right: {...}}]");
      c.right = ParseRight(node["right"], Join(prefix, "right"));
    }
    if (c.depth_source == DepthSource::kStereo && !c.right) {
      r_.Fail(node["depth"]["source"], Join(prefix, "depth.source"),
              "is stereo but the camera has no right eye; add right: "
              "{color: {...}, T_left_right: {...}} or use measured / none");
    }
    return c;
  }

  // Colour intrinsics {width, height, fx, fy, cx, cy, distortion} at cp.
  ColorIntrinsics ParseIntrinsics(const YAML::Node& color,
                                  const std::string& cp) {
    r_.ExpectMap(color, cp);
    r_.CheckKeys(color, cp, kIntrinsicsKeys, "the intrinsics");
    ColorIntrinsics k;
    auto pixels = [&](const char* key) {
      const YAML::Node n =
          r_.Required(color, cp, key, "a positive integer (pixels)");
      const int v = r_.Int(n, Join(cp, key));
      if (v <= 0 || v > 100000) {
        r_.Fail(n, Join(cp, key),
                "is " + std::to_string(v) +
                    "; expected the image size in pixels (1 to 100000)");
      }
      return v;
    };
    k.width = pixels("width");
    k.height = pixels("height");
    if (static_cast<uint64_t>(k.width) * static_cast<uint64_t>(k.height) >
        limits::kMaxImagePixels) {
      r_.Fail(color, cp,
              "is " + std::to_string(k.width) + "x" + std::to_string(k.height) +
                  " pixels, more than the limit of " +
                  std::to_string(limits::kMaxImagePixels) +
                  " pixels (docs/session-format.md, \"Limits\"); check width "
                  "and height");
    }
    auto focal = [&](const char* key) {
      const YAML::Node n =
          r_.Required(color, cp, key, "the focal length in pixels");
      const double f = Positive(n, Join(cp, key), "focal length in pixels");
      if (f > kMaxFocalPx) {
        r_.Fail(n, Join(cp, key),
                "is " + Num(f) +
                    " pixels, not a plausible focal length (at most " +
                    Num(kMaxFocalPx) +
                    " pixels); give the focal length in pixels, not in "
                    "millimetres or micrometres");
      }
      return f;
    };
    k.fx = focal("fx");
    k.fy = focal("fy");
    auto centre = [&](const char* key, int size) {
      const YAML::Node n =
          r_.Required(color, cp, key, "the principal point in pixels");
      const double v = r_.Double(n, Join(cp, key));
      if (!(v > 0 && v < size)) {
        r_.Fail(n, Join(cp, key),
                "is " + Num(v) + "; the principal point must lie inside the " +
                    "image (0 to " + std::to_string(size) + " pixels)");
      }
      return v;
    };
    k.cx = centre("cx", k.width);
    k.cy = centre("cy", k.height);
    if (Reader::Has(color, "distortion")) {
      const YAML::Node d = color["distortion"];
      const std::string dp = Join(cp, "distortion");
      if (!d.IsSequence() || (d.size() != 4 && d.size() != 5)) {
        r_.Fail(d, dp,
                "expected 5 numbers [k1, k2, p1, p2, k3] (OpenCV order; 4 "
                "numbers mean k3 = 0)");
      }
      for (size_t i = 0; i < 5; ++i) {
        k.distortion[i] = i < d.size() ? r_.Double(d[i], Index(dp, i)) : 0.0;
        if (std::abs(k.distortion[i]) > kMaxDistortion) {
          static const char* const kNames[] = {"k1", "k2", "p1", "p2", "k3"};
          r_.Fail(
              d[i], Index(dp, i),
              std::string(kNames[i]) + " is " + Num(k.distortion[i]) +
                  ", not a plausible distortion coefficient (|value| at most " +
                  Num(kMaxDistortion) +
                  "); expected OpenCV's [k1, k2, p1, p2, k3] of this camera");
        }
      }
    }
    return k;
  }

  // The camera's depth block: the measured-depth noise model, and in a
  // cameras: list its source (measured, stereo or none).
  void ParseDepth(const YAML::Node& node, const std::string& prefix, bool list,
                  Camera* c) {
    if (Reader::Has(node, "depth")) {
      const YAML::Node depth = node["depth"];
      const std::string dp = Join(prefix, "depth");
      r_.ExpectMap(depth, dp);
      r_.CheckKeys(depth, dp, kDepthKeys, "depth");
      if (Reader::Has(depth, "source")) {
        const YAML::Node src = depth["source"];
        if (!list)
          r_.Fail(src, Join(dp, "source"),
                  "depth sources are set in the cameras: list; the camera: "
                  "block always has measured depth (remove source)");
        const std::string name = r_.String(src, Join(dp, "source"));
        if (name == "measured") {
          c->depth_source = DepthSource::kMeasured;
        } else if (name == "stereo") {
          c->depth_source = DepthSource::kStereo;
        } else if (name == "none") {
          c->depth_source = DepthSource::kNone;
        } else {
          r_.Fail(src, Join(dp, "source"),
                  "'" + name +
                      "': expected measured (depth images, e.g. a "
                      "RealSense), stereo (from the right eye) or none");
        }
        if (c->depth_source != DepthSource::kMeasured) {
          for (const char* key : {"scale", "aligned_to_color", "baseline"}) {
            if (Reader::Has(depth, key))
              r_.Fail(depth[key], Join(dp, key),
                      std::string("only measured depth has ") + key +
                          " (the source is " + name + "); remove it");
          }
          if (c->depth_source == DepthSource::kNone &&
              Reader::Has(depth, "subpixel"))
            r_.Fail(depth["subpixel"], Join(dp, "subpixel"),
                    "the camera has no depth (source none); remove subpixel");
        }
      }
      DepthModel& m = c->depth;
      if (Reader::Has(depth, "scale")) {
        m.scale = Length(depth["scale"], Join(dp, "scale"), 0.1,
                         "metres per depth unit, e.g. 0.001");
      }
      if (Reader::Has(depth, "aligned_to_color")) {
        const YAML::Node a = depth["aligned_to_color"];
        m.aligned_to_color = r_.Bool(a, Join(dp, "aligned_to_color"));
        if (!m.aligned_to_color) {
          r_.Fail(a, Join(dp, "aligned_to_color"),
                  "is false; touchcal needs depth images aligned to the "
                  "colour image (one depth pixel per colour pixel). Record "
                  "with alignment on (RealSense: rs2::align to the colour "
                  "stream) and set aligned_to_color: true");
        }
      }
      if (c->depth_source == DepthSource::kStereo)
        m.subpixel = kStereoDepthSubpixel;
      if (Reader::Has(depth, "subpixel")) {
        m.subpixel = Sigma(depth["subpixel"], Join(dp, "subpixel"),
                           session_internal::kSubpixelSigma,
                           "stereo matching error in pixels, e.g. 0.08");
      }
      if (Reader::Has(depth, "baseline")) {
        m.baseline = Length(depth["baseline"], Join(dp, "baseline"), 1.0,
                            "stereo baseline in metres, e.g. 0.050");
      }
    }
  }

  // right: {color: {intrinsics}, T_left_right: {xyz, quat_xyzw,
  // covariance: [36]}} of a stereo camera.
  StereoPartner ParseRight(const YAML::Node& node, const std::string& path) {
    r_.ExpectMap(node, path);
    r_.CheckKeys(node, path, kRightKeys, "right");
    StereoPartner right;
    right.color = ParseIntrinsics(
        r_.Required(node, path, "color",
                    "the right eye's intrinsics {width, height, fx, fy, cx, "
                    "cy, distortion}"),
        Join(path, "color"));
    const std::string tp = Join(path, "T_left_right");
    const YAML::Node t = r_.Required(
        node, path, "T_left_right",
        "the right eye in the left eye's frame {xyz, quat_xyzw, optional "
        "covariance}");
    r_.ExpectMap(t, tp);
    r_.CheckKeys(t, tp, kStereoPoseKeys, "T_left_right");
    right.T_left_right = r_.Pose(t, tp);
    const double baseline = right.Baseline();
    if (!(baseline > 1e-4) || baseline > 1.0) {
      r_.Fail(t["xyz"], Join(tp, "xyz"),
              "gives a baseline of " + Num(baseline) +
                  " m; a stereo pair's baseline is 0.1 mm to 1 m (the format "
                  "uses metres)");
    }
    if (Reader::Has(t, "covariance")) {
      const std::string cp = Join(tp, "covariance");
      const std::vector<double> v = r_.Doubles(t["covariance"], cp, 36);
      Matrix6d cov;
      for (int i = 0; i < 36; ++i) cov(i / 6, i % 6) = v[i];
      if (!cov.isApprox(cov.transpose(), 1e-9) ||
          cov.llt().info() != Eigen::Success) {
        r_.Fail(t["covariance"], cp,
                "is not a symmetric positive definite 6x6 matrix (36 "
                "numbers, row-major, order [tx, ty, tz, rx, ry, rz])");
      }
      // As in a calibration file: a prior of 1e300 weighs nothing and
      // makes the result's covariance overflow.
      if (cov.diagonal().maxCoeff() > kMaxPriorVariance)
        r_.Fail(t["covariance"], cp,
                "has a variance of " + Num(cov.diagonal().maxCoeff()) +
                    "; a prior's variances are at most " +
                    Num(kMaxPriorVariance) +
                    " (m^2, rad^2: a 1-sigma of 10 m or 10 rad); leave the "
                    "covariance out to hold T_left_right fixed");
      right.covariance = cov;
    }
    return right;
  }

  // <prefix>.target_pose_sigma: {translation: m, rotation: rad}.
  void ParseCameraNoise(const YAML::Node& node, const std::string& prefix,
                        Camera* c) {
    if (!Reader::Has(node, "target_pose_sigma")) return;
    const std::string p = Join(prefix, "target_pose_sigma");
    const YAML::Node n = node["target_pose_sigma"];
    r_.ExpectMap(n, p);
    r_.CheckKeys(n, p, kPoseSigmaKeys, "target_pose_sigma");
    PoseSigma sigma;
    sigma.translation =
        Sigma(r_.Required(n, p, "translation", "1-sigma per axis in metres"),
              Join(p, "translation"), session_internal::kPoseSigmaTranslation,
              "1-sigma per axis in metres, e.g. 0.002");
    sigma.rotation =
        Sigma(r_.Required(n, p, "rotation", "1-sigma per axis in radians"),
              Join(p, "rotation"), session_internal::kPoseSigmaRotation,
              "1-sigma per axis in radians, e.g. 0.01");
    c->target_pose_sigma = sigma;
  }

  std::string ImagePath(const YAML::Node& node, const std::string& field) {
    const std::string rel = r_.String(node, field);
    const fs::path full =
        ResolveInsideSession(dir_, rel, r_.file(), field);  // InputError
    if (check_files_) {
      const std::string kind = yaml_io::NonRegularFileKind(full);
      if (kind == "does not exist") {
        r_.Fail(node, field,
                "image file '" + rel + "' not found in the session folder " +
                    (dir_.empty() ? std::string(".") : dir_.string()) +
                    "; fix the path (relative to session.yaml) or add the "
                    "image");
      }
      if (!kind.empty()) {
        r_.Fail(node, field,
                "image '" + rel + "' " + kind +
                    "; an image must be a regular PNG file (fix the path, "
                    "relative to "
                    "session.yaml)");
      }
    }
    return rel;
  }

  // The images of a view of a cameras: session: images: {<camera>: {color,
  // right, depth}}. The first camera's colour image is in every view; the
  // other cameras' images are optional; right needs a stereo camera, depth
  // a camera with measured depth.
  void ParseViewImages(const YAML::Node& v, const std::string& path,
                       const Session& s, View* view) {
    for (const char* key : {"color", "depth", "right"}) {
      if (Reader::Has(v, key))
        r_.Fail(v[key], Join(path, key),
                "a view of a cameras: session lists its images per camera: "
                "images: {<camera name>: {color: ..., right: ..., depth: "
                "...}}");
    }
    const std::string ip = Join(path, "images");
    const YAML::Node images =
        r_.Required(v, path, "images",
                    "the view's images per camera, e.g. images: {" +
                        s.camera->name + ": {color: color/000.png}}");
    r_.ExpectMap(images, ip);
    const std::vector<const Camera*> cameras = s.Cameras();
    view->more.assign(s.more_cameras.size(), ViewImages());
    for (const auto& entry : images) {
      const std::string name = entry.first.Scalar();
      const std::string cp = Join(ip, name);
      size_t k = 0;
      while (k < cameras.size() && cameras[k]->name != name) ++k;
      if (k == cameras.size()) {
        std::string names;
        for (const Camera* c : cameras)
          names += (names.empty() ? "" : ", ") + c->name;
        r_.Fail(entry.first, cp,
                "'" + name + "' is not a camera of this session (cameras: " +
                    names + ")");
      }
      const Camera& cam = *cameras[k];
      const YAML::Node m = entry.second;
      r_.ExpectMap(m, cp);
      r_.CheckKeys(m, cp, kViewImageKeys, "a camera's images");
      ViewImages out;
      out.color =
          ImagePath(r_.Required(m, cp, "color",
                                "the camera's (left) colour image path, e.g. "
                                "color/000.png"),
                    Join(cp, "color"));
      if (Reader::Has(m, "right")) {
        if (!cam.IsStereo())
          r_.Fail(m["right"], Join(cp, "right"),
                  "camera " + name +
                      " has no right eye; describe it (right: {color, "
                      "T_left_right}) or remove the right image");
        out.right = ImagePath(m["right"], Join(cp, "right"));
      }
      if (Reader::Has(m, "depth")) {
        if (cam.depth_source != DepthSource::kMeasured)
          r_.Fail(m["depth"], Join(cp, "depth"),
                  "camera " + name + " has depth source " +
                      DepthSourceName(cam.depth_source) +
                      ", not measured; depth images need depth: {source: "
                      "measured}");
        out.depth = ImagePath(m["depth"], Join(cp, "depth"));
      }
      if (k == 0) {
        view->color = out.color;
        view->right = out.right;
        view->depth = out.depth;
      } else {
        view->more[k - 1] = out;
      }
    }
    if (view->color.empty())
      r_.Fail(images, Join(ip, s.camera->name),
              "missing; every view holds the first camera's (" +
                  s.camera->name + ") colour image");
  }

  void ParseViews(const YAML::Node& root, Session* s) {
    const bool has_views = Reader::Has(root, "views");
    const YAML::Node views = Reader::Optional(root, "views");
    if (has_views) r_.ExpectSequence(views, "views");
    if (has_views) r_.AtMost(views, "views", limits::kMaxViews, "views");
    const size_t n = has_views ? views.size() : 0;
    if (!s->camera) {
      if (n > 0) {
        r_.Fail(views, "views",
                "the session has views but no camera; add a camera section "
                "with its colour intrinsics, or remove the views");
      }
      if (s->arms.empty()) {
        r_.Fail(root, "arms",
                "is empty and there is no camera: nothing to calibrate; add "
                "arms with touches or a camera with views");
      }
      return;
    }
    if (n == 0) {
      r_.Fail(has_views ? views : root, "views",
              "the session has a camera but no views; add views "
              "[{color: color/000.png, depth: depth/000.png}, ...] or remove "
              "the camera section");
    }
    const Camera& cam = *s->camera;
    for (size_t i = 0; i < n; ++i) {
      const std::string path = Index("views", i);
      const YAML::Node v = views[i];
      r_.ExpectMap(v, path);
      r_.CheckKeys(v, path, kViewKeys, "a view");
      for (const char* key : {"target_pose", "arm_pose"}) {
        if (Reader::Has(v, key) && v[key].IsMap())
          r_.CheckKeys(v[key], Join(path, key), kPoseKeys, "a pose");
      }
      View view;
      const bool external = s->board.target.IsExternal();
      if (external && !s->more_cameras.empty())
        r_.Fail(root["cameras"], "cameras",
                "a pose-pair session (board.target external) has one "
                "camera; list only the camera whose target poses the views "
                "hold");
      if (external) {
        if (Reader::Has(v, "color") || Reader::Has(v, "depth"))
          r_.Fail(v, path,
                  "has images, but board.target is external (a pose-pair "
                  "session: each view is a measured target_pose); describe "
                  "the target to use the images, or remove them");
        view.target_pose = r_.Pose(
            r_.Required(v, path, "target_pose",
                        "the measured T_camera_target {xyz, quat_xyzw}"),
            Join(path, "target_pose"));
      } else if (s->cameras_list) {
        ParseViewImages(v, path, *s, &view);
        if (Reader::Has(v, "target_pose"))
          view.target_pose =
              r_.Pose(v["target_pose"], Join(path, "target_pose"));
      } else {
        view.color =
            ImagePath(r_.Required(v, path, "color",
                                  "the colour image path, e.g. color/000.png"),
                      Join(path, "color"));
        if (Reader::Has(v, "depth")) {
          view.depth = ImagePath(v["depth"], Join(path, "depth"));
        }
        if (Reader::Has(v, "target_pose"))
          view.target_pose =
              r_.Pose(v["target_pose"], Join(path, "target_pose"));
      }
      if (view.target_pose && view.target_pose->t.norm() > kMaxDistance)
        r_.Fail(v["target_pose"]["xyz"], Join(path, "target_pose.xyz"),
                TooFar(view.target_pose->t, "the camera", kMaxDistance));
      const bool has_pose = Reader::Has(v, "arm_pose");
      const std::string carrier = s->CarrierArm();
      if (carrier.empty() && has_pose) {
        r_.Fail(v["arm_pose"], Join(path, "arm_pose"),
                "the camera and the board are fixed (camera.mount and "
                "board.mount: fixed) but this view has an arm pose; set "
                "camera.mount (or board.mount) to the arm that carries the "
                "camera (or the board), or remove arm_pose");
      }
      if (!carrier.empty() && !has_pose) {
        r_.Fail(
            v, Join(path, "arm_pose"),
            "missing; the " + std::string(cam.IsFixed() ? "board" : "camera") +
                " is carried by " + carrier +
                ", so every view needs that arm's tip pose T_" + carrier + "_" +
                carrier + "_tip as arm_pose: {xyz: [...], quat_xyzw: [...]}");
      }
      if (has_pose) {
        const std::string pp = Join(path, "arm_pose");
        view.arm_pose = r_.Pose(v["arm_pose"], pp);
        if (view.arm_pose->t.norm() > kMaxDistance) {
          r_.Fail(v["arm_pose"]["xyz"], Join(pp, "xyz"),
                  TooFar(view.arm_pose->t, "the arm's base", kMaxDistance));
        }
      }
      s->views.push_back(view);
    }
  }

  Reader r_;
  fs::path dir_;
  bool check_files_;
  std::set<std::string> not_used_;  // keys warned about by NotUsedYet
};

// What a ROS bag passed as a session is ("a ROS 1 bag (#ROSBAG V2.0)"),
// with the import-session --format that reads it; empty for anything else.
std::string BagKind(const fs::path& path, std::string* format) {
  std::error_code ec;
  *format = "rosbag2";
  if (fs::is_directory(path, ec))
    return fs::exists(path / "metadata.yaml", ec) &&
                   !fs::exists(path / "session.yaml", ec)
               ? "a rosbag2 folder (metadata.yaml)"
               : "";
  std::ifstream in(path, std::ios::binary);
  char head[16] = {};
  in.read(head, sizeof head);
  const std::string magic(head, static_cast<size_t>(in.gcount()));
  const std::string ext = path.extension().string();
  if (magic.rfind("#ROSBAG V", 0) == 0) {
    *format = "rosbag";
    return "a ROS 1 bag (" + magic.substr(0, 12) + ")";
  }
  if (magic.rfind("\x89MCAP", 0) == 0 || ext == ".mcap")
    return "an MCAP bag (rosbag2)";
  if (magic.rfind(std::string("SQLite format 3\0", 16), 0) == 0 ||
      ext == ".db3")
    return "a rosbag2 SQLite bag (.db3)";
  return "";
}

}  // namespace

void session_internal::CheckSigma(const Reader& r, const YAML::Node& node,
                                  const std::string& field, double value,
                                  const SigmaRange& range) {
  if (value >= range.min && value <= range.max) return;
  const std::string unit = range.unit;
  std::string why = "outside the plausible range of a 1-sigma, " +
                    Num(range.min) + " to " + Num(range.max) + " " + unit +
                    " (docs/session-format.md, \"Numbers\")";
  if (unit == "m" && value > range.max && value <= 1000 * range.max)
    why += "; looks like millimetres; the format uses metres (divide by 1000)";
  r.Fail(node, field, "is " + Num(value) + " " + unit + ", " + why);
}

std::string session_internal::SessionFile(const Session& session) {
  return session.dir.empty() ? std::string("<in-memory session>")
                             : (session.dir / "session.yaml").string();
}

// ---------------------------------------------------------------------------
// Small members.

double Divot::MouthRadius() const {
  return depth_m * std::tan(0.5 * cone_angle_deg * M_PI / 180.0);
}

int Board::DotIndex(int id) const {
  for (size_t i = 0; i < dots.size(); ++i) {
    if (dots[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

Eigen::Vector3d Board::SeenPoint(const Eigen::Vector3d& dot_xyz) const {
  if (!divot) return dot_xyz;
  return dot_xyz + Eigen::Vector3d(0.0, 0.0, divot->depth_m);
}

Eigen::Vector3d Touch::Mean() const {
  if (samples.empty()) {
    return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : samples) sum += s;
  return sum / static_cast<double>(samples.size());
}

cv::Mat ColorIntrinsics::CameraMatrix() const {
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  K.at<double>(0, 0) = fx;
  K.at<double>(1, 1) = fy;
  K.at<double>(0, 2) = cx;
  K.at<double>(1, 2) = cy;
  return K;
}

cv::Mat ColorIntrinsics::DistortionCoeffs() const {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(0, i) = distortion[i];
  return d;
}

bool ColorIntrinsics::HasDistortion() const {
  for (const double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

const char* DepthSourceName(DepthSource source) {
  switch (source) {
    case DepthSource::kMeasured:
      return "measured";
    case DepthSource::kStereo:
      return "stereo";
    case DepthSource::kNone:
      return "none";
  }
  return "measured";
}

std::vector<const Camera*> Session::Cameras() const {
  std::vector<const Camera*> all;
  if (camera) all.push_back(&*camera);
  for (const Camera& c : more_cameras) all.push_back(&c);
  return all;
}

bool Session::NeedsCamerasList() const {
  if (!more_cameras.empty()) return true;
  return camera &&
         (camera->right || camera->depth_source != DepthSource::kMeasured);
}

std::string Session::CarrierArm() const {
  if (camera && !camera->IsFixed()) return camera->mount;
  if (board.mount != "fixed") return board.mount;
  return "";
}

const Arm* Session::FindArm(const std::string& arm_name) const {
  for (const Arm& a : arms) {
    if (a.name == arm_name) return &a;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------
// Load, validate, save.

Session LoadSession(const fs::path& path) {
  std::string bag_format;
  const std::string bag = BagKind(path, &bag_format);
  if (!bag.empty())
    throw InputError(path.string(), "",
                     "not a session; it looks like " + bag +
                         ": make a session of it with import-session "
                         "--format " +
                         bag_format +
                         " --input BAG --plan PLAN.yaml (docs/recording.md)");
  std::error_code ec;
  fs::path file = path;
  if (fs::is_directory(path, ec)) {
    file = path / "session.yaml";
    if (!fs::exists(file, ec)) {
      throw InputError(file.string(), "",
                       "the folder has no session.yaml; pass a session "
                       "folder (the one that holds session.yaml)");
    }
  }
  const std::string text = yaml_io::ReadTextFile(
      file,
      "pass a session folder that contains session.yaml, or the "
      "session.yaml file itself");
  fs::path dir = file.parent_path();
  if (dir.empty()) dir = ".";
  return SessionFromYaml(text, dir, /*check_files=*/true, file.string());
}

Session SessionFromYaml(const std::string& yaml, const fs::path& dir,
                        bool check_files, const std::string& file_for_errors) {
  SessionParser parser(file_for_errors, dir, check_files);
  try {
    return parser.Parse(yaml);
  } catch (const YAML::Exception& e) {
    // The parser checks node kinds before use; this is a last guard so that
    // no yaml-cpp exception escapes as anything but an InputError.
    throw InputError(file_for_errors, "",
                     std::string("unexpected YAML structure: ") + e.what());
  }
}

void ValidateSession(const Session& session) {
  SessionFromYaml(SessionToYaml(session), session.dir, /*check_files=*/false,
                  SessionFile(session));
}

BoardBlock BoardFromYaml(const std::string& yaml,
                         const std::string& file_for_errors) {
  SessionParser parser(file_for_errors, {}, /*check_files=*/false);
  try {
    return parser.ParseBoardFile(yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(file_for_errors, "",
                     std::string("unexpected YAML structure: ") + e.what());
  }
}

BoardBlock LoadBoardBlock(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file,
      "pass a board file (a top-level 'board:' map), a plan or a "
      "session.yaml");
  return BoardFromYaml(text, file.string());
}

}  // namespace touchcal
