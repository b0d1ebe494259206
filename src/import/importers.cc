// The parts of the importers shared by every layout: dispatch, target specs,
// intrinsics files, image checks, the AprilTag id, and the atomic write of
// the session folder (docs/importers.md).
#include "touchcal/importers.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <system_error>

#include "src/core/text_util.h"
#include "src/import/image_limits.h"
#include "src/io/yaml_io.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/output_folder.h"
#include "touchcal/png_io.h"
#include "touchcal/target.h"

namespace touchcal {

namespace fs = std::filesystem;
using yaml_io::Join;
using yaml_io::Reader;

namespace {

using text::Num;
using text::ParseDouble;
using text::Trim;

constexpr char kImportedSession[] = "<imported session>";

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string cur;
  for (const char c : s) {
    if (c == sep) {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

bool ParseInt(const std::string& text, int* value) {
  const std::string s = Trim(text);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *value);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// The message of an InputError without its "file: field: " prefix and
// without the " (line N)" of a YAML text built here (it is not the user's).
std::string BareMessage(const InputError& e) {
  std::string prefix = e.file() + ": ";
  if (!e.field().empty()) prefix += e.field() + ": ";
  std::string what = e.what();
  if (what.rfind(prefix, 0) == 0) what = what.substr(prefix.size());
  const size_t line = what.rfind(" (line ");
  if (line != std::string::npos && what.back() == ')') what.erase(line);
  return what;
}

// A YAML node as one line of flow style, to embed in a session text.
std::string FlowYaml(const YAML::Node& node) {
  YAML::Emitter e;
  e.SetMapFormat(YAML::Flow);
  e.SetSeqFormat(YAML::Flow);
  e << node;
  return e.c_str();
}

// Runs the session parser's checks of a board (target or marker fields) and
// reports any problem against the file the board came from.
void CheckBoard(const Board& board, const std::string& source) {
  Session s;
  s.board = board;
  s.camera = Camera();
  View v;
  v.color = "color/000.png";
  s.views.push_back(v);
  try {
    ValidateSession(s);
  } catch (const InputError& e) {
    std::string field = e.field();
    if (field.rfind("board.", 0) == 0) field = field.substr(6);
    throw InputError(source, field, BareMessage(e));
  }
}

// "9x6" -> 9, 6.
bool ParseCounts(const std::string& text, int* nx, int* ny) {
  std::string s = text;
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  const size_t x = s.find('x');
  if (x == std::string::npos) return false;
  return ParseInt(s.substr(0, x), nx) && ParseInt(s.substr(x + 1), ny);
}

TargetDescription TargetFromYamlFile(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file,
      "pass --target as a spec (e.g. chessboard:9x6:0.0236) or the "
      "path of a target YAML file");
  const Reader r(file.string());
  const YAML::Node root = r.Parse(text);
  r.ExpectMap(root, "");
  TargetDescription d;
  d.source = file.string();
  // Either {marker: {...}}, {type: marker, ...} or the fields of
  // board.target. Parsed by the session parser, so that the checks and
  // messages are the same as for a session file.
  YAML::Node marker;
  bool is_marker = false;
  if (Reader::Has(root, "marker") && root["marker"].IsMap()) {
    marker = root["marker"];
    r.ExpectMap(marker, "marker");
    is_marker = true;
  } else if (Reader::Has(root, "type") && root["type"].IsScalar() &&
             root["type"].Scalar() == "marker") {
    marker = root;
    is_marker = true;
  }
  if (is_marker) {
    d.board.target = Target();
    d.board.marker.dictionary = r.String(
        r.Required(marker, "marker", "dictionary",
                   "an OpenCV dictionary name, e.g. DICT_APRILTAG_36h11"),
        "marker.dictionary");
    d.board.marker.size =
        r.Double(r.Required(marker, "marker", "size",
                            "the side of the black square in metres"),
                 "marker.size");
    if (Reader::Has(marker, "id") &&
        !(marker["id"].IsScalar() && marker["id"].Scalar() == "auto")) {
      d.board.marker.id = r.Int(marker["id"], "marker.id");
    } else {
      d.marker_id_unknown = true;
      d.board.marker.id = 0;
    }
    CheckBoard(d.board, d.source);
    return d;
  }
  // A session board.target: let the session parser read it, so that the
  // checks and messages are those of a session file.
  const std::string session_yaml =
      "format: touchcal-session/1\nboard:\n  target: " + FlowYaml(root) +
      "\narms: []\ncamera: {color: {width: 640, height: 480, fx: 600.0, "
      "fy: 600.0, cx: 320.0, cy: 240.0}}\nviews: [{color: x.png}]\n";
  try {
    d.board = SessionFromYaml(session_yaml, {}, false, file.string()).board;
  } catch (const InputError& e) {
    std::string field = e.field();
    if (field.rfind("board.target.", 0) == 0) field = field.substr(13);
    if (field == "board.target") field = "";
    throw InputError(file.string(), field, BareMessage(e));
  }
  return d;
}

// Decodes an image for the checks; InputError if it cannot be used.
// What the image decoders print on stderr while they run: libjpeg and
// libtiff report damaged data there ("Premature end of JPEG file") rather
// than to the caller. fd 2 goes to a temporary file for the duration.
class StderrCapture {
 public:
  StderrCapture() {
    std::fflush(stderr);
    file_ = std::tmpfile();
    saved_ = file_ ? ::dup(2) : -1;
    if (saved_ >= 0) ::dup2(::fileno(file_), 2);
  }
  ~StderrCapture() { Finish(); }
  StderrCapture(const StderrCapture&) = delete;
  StderrCapture& operator=(const StderrCapture&) = delete;

  // Restores stderr; what was printed meanwhile (at most 4 kB).
  std::string Finish() {
    std::string said;
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, 2);
      ::close(saved_);
      saved_ = -1;
      std::rewind(file_);
      char buf[4096];
      said.assign(buf, std::fread(buf, 1, sizeof(buf), file_));
    }
    if (file_) std::fclose(file_);
    file_ = nullptr;
    return said;
  }

 private:
  std::FILE* file_ = nullptr;
  int saved_ = -1;
};

// The bytes of a file (already checked against the image size limits).
std::string ReadBinaryFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in) {
    throw InputError(file.string(), "",
                     "cannot be read; check its permissions");
  }
  return bytes.str();
}

// The first line of a decoder's message, trimmed and at most 200 chars.
std::string FirstLine(const std::string& text) {
  std::string line = Trim(text.substr(0, text.find('\n')));
  if (line.size() > 200) line = line.substr(0, 200) + "...";
  return line;
}

cv::Mat ProbeImage(const fs::path& file, const std::string& referenced_by) {
  const std::string named_by = referenced_by.empty()
                                   ? std::string()
                                   : " (named by " + referenced_by + ")";
  const std::string kind = yaml_io::NonRegularFileKind(file);
  if (kind == "does not exist") {
    throw InputError(
        file.string(), "",
        "image file not found" + named_by + "; add the image or fix the path");
  }
  if (!kind.empty()) {
    throw InputError(file.string(), "",
                     kind + named_by +
                         "; an image must be a regular image file (PNG, "
                         "JPEG, BMP or TIFF)");
  }
  const ImageHeader header =
      CheckImportImage(file, referenced_by);  // limits before decoding
  cv::Mat image;
  std::string decoder_said;
  if (header.format == "PNG") {
    // libpng through png_io: its errors come back as the reason, and
    // nothing is printed.
    image = DecodePng(ReadBinaryFile(file), file.string());
  } else {
    StderrCapture capture;
    try {
      image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      image.release();
    }
    decoder_said = FirstLine(capture.Finish());
  }
  if (image.empty() || !decoder_said.empty()) {
    throw InputError(
        file.string(), "",
        "cannot be decoded as an image" + named_by +
            (decoder_said.empty()
                 ? std::string()
                 : " (the " +
                       (header.format.empty() ? std::string("image")
                                              : header.format) +
                       " decoder says: " + decoder_said + ")") +
            "; it is damaged or truncated, or not a PNG, JPEG, BMP or TIFF "
            "image: re-export it");
  }
  if (image.depth() != CV_8U) {
    throw InputError(file.string(), "",
                     "is not an 8-bit image (depth " +
                         std::to_string(image.elemSize1() * 8) +
                         " bits); touchcal sessions need 8-bit grey or "
                         "colour images: convert it first");
  }
  if (image.channels() != 1 && image.channels() != 3 && image.channels() != 4) {
    throw InputError(file.string(), "",
                     "has " + std::to_string(image.channels()) +
                         " channels; expected grey (1), BGR (3) or BGRA (4)");
  }
  return image;
}

cv::Mat ToGrey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(
      image, grey,
      image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

bool IsPng(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return ext == ".png";
}

std::string ViewPath(size_t i, size_t n) {
  size_t digits = 3;
  for (size_t m = n > 0 ? n - 1 : 0; m >= 1000; m /= 10) ++digits;
  std::string number = std::to_string(i);
  if (number.size() < digits) number.insert(0, digits - number.size(), '0');
  return "color/" + number + ".png";
}

// Chooses the marker id from the images (ViSP's AprilTag file names a family
// and a size, not an id).
int MarkerIdFromImages(const RecordingParts& parts,
                       const std::vector<cv::Mat>& greys) {
  const std::string& dict = parts.target.board.marker.dictionary;
  std::map<int, std::vector<size_t>> seen;
  for (size_t i = 0; i < greys.size(); ++i) {
    for (const int id : DetectMarkerIds(greys[i], dict)) {
      seen[id].push_back(i);
    }
  }
  if (seen.size() == 1) return seen.begin()->first;
  if (seen.empty()) {
    throw InputError(parts.target.source, "id",
                     "no " + dict + " tag was found in any of the " +
                         std::to_string(greys.size()) +
                         " images, so its id cannot be chosen; check the tag "
                         "family and the images, or pass --tag_id ID");
  }
  std::string list;
  for (const auto& [id, views] : seen) {
    list += (list.empty() ? "" : ", ") + std::string("id ") +
            std::to_string(id) + " in " + std::to_string(views.size()) +
            " image(s) (e.g. " +
            parts.views[views[0]].image.filename().string() + ")";
  }
  throw InputError(parts.target.source, "id",
                   "the layout gives a tag family but no id, and the images "
                   "show " +
                       std::to_string(seen.size()) + " different " + dict +
                       " ids: " + list +
                       "; pass --tag_id ID to choose the calibration tag");
}

// Removes a folder tree, ignoring errors (cleanup on failure).
void RemoveQuietly(const fs::path& p) {
  std::error_code ec;
  fs::remove_all(p, ec);
}

fs::path Normalised(const fs::path& p) {
  fs::path n = p.lexically_normal();
  if (!n.empty() && n.filename().empty() && n.has_parent_path()) {
    n = n.parent_path();
  }
  return n;
}

// The folder a recording lives in: --input itself, or for
// industrial-calibration (whose --input may name cal_data.yaml) the folder
// of that file.
fs::path RecordingFolder(const ImportOptions& options) {
  std::error_code ec;
  if (options.format == "industrial-calibration" &&
      fs::is_regular_file(options.input, ec)) {
    const fs::path parent = Normalised(options.input).parent_path();
    return parent.empty() ? fs::path(".") : parent;
  }
  return options.input;
}

}  // namespace

void CheckTargetDescription(const TargetDescription& d) {
  CheckBoard(d.board, d.source);
}

std::string OutsideInputProblem(const ImportOptions& options,
                                const fs::path& folder, const fs::path& file) {
  if (options.allow_outside_input) return "";
  if (IsInsideFolder(file, folder)) return "";
  std::error_code ec;
  const fs::path abs = fs::absolute(file, ec);
  const fs::path resolved = fs::weakly_canonical(ec ? file : abs, ec);
  const std::string where =
      !ec && resolved.lexically_normal() != abs.lexically_normal()
          ? "leads to '" + resolved.string() + "' (symbolic links resolved),"
          : "is";
  return where + " outside the input folder '" + folder.string() +
         "'; an importer reads only files inside --input: copy the file "
         "into the recording, or pass --allow-outside-input to read it "
         "anyway";
}

TargetDescription ParseTargetSpec(const std::string& spec) {
  const std::string field = "--target";
  std::error_code ec;
  if (spec.empty()) {
    throw InputError(field, "",
                     "is empty; give a spec such as chessboard:9x6:0.0236 or "
                     "the path of a target YAML file");
  }
  const std::vector<std::string> p = Split(spec, ':');
  const std::string type = Trim(p[0]);
  const bool known = type == "chessboard" || type == "charuco" ||
                     type == "aruco-grid" || type == "marker";
  if (!known || p.size() == 1) {
    if (fs::exists(spec, ec)) return TargetFromYamlFile(spec);
    throw InputError(
        field, "",
        "'" + spec +
            "' is neither a target spec nor an existing file; expected "
            "chessboard:NXxNY:SQUARE, charuco:NXxNY:SQUARE:MARKER:DICT[:"
            "FIRST_ID], aruco-grid:NXxNY:MARKER:SEPARATION:DICT[:FIRST_ID], "
            "marker:DICT:ID|auto:SIZE (metres), or a YAML file");
  }
  TargetDescription d;
  d.source = field;
  auto fail = [&](const std::string& usage) {
    throw InputError(field, "",
                     "'" + spec + "' is not a valid " + type +
                         " spec; expected " + usage + " (lengths in metres)");
  };
  auto length = [&](const std::string& text, const std::string& usage) {
    double v = 0;
    if (!ParseDouble(text, &v)) fail(usage);
    return v;
  };
  if (type == "chessboard") {
    const std::string usage =
        "chessboard:NXxNY:SQUARE, e.g. chessboard:9x6:0.0236";
    if (p.size() != 3) fail(usage);
    d.board.target.type = "chessboard";
    if (!ParseCounts(p[1], &d.board.target.nx, &d.board.target.ny)) {
      fail(usage);
    }
    d.board.target.square = length(p[2], usage);
  } else if (type == "charuco" || type == "aruco-grid") {
    const bool charuco = type == "charuco";
    const std::string usage =
        charuco ? "charuco:NXxNY:SQUARE:MARKER:DICT[:FIRST_ID], e.g. "
                  "charuco:5x7:0.036:0.018:DICT_6X6_250"
                : "aruco-grid:NXxNY:MARKER:SEPARATION:DICT[:FIRST_ID], e.g. "
                  "aruco-grid:4x3:0.0256:0.0066:DICT_4X4_250";
    if (p.size() != 5 && p.size() != 6) fail(usage);
    Target& t = d.board.target;
    t.type = type;
    if (!ParseCounts(p[1], &t.nx, &t.ny)) fail(usage);
    if (charuco) {
      t.square = length(p[2], usage);
      t.marker = length(p[3], usage);
    } else {
      t.marker = length(p[2], usage);
      t.separation = length(p[3], usage);
    }
    t.dictionary = Trim(p[4]);
    if (p.size() == 6 && !ParseInt(p[5], &t.first_id)) fail(usage);
  } else {
    const std::string usage =
        "marker:DICT:ID|auto:SIZE, e.g. marker:DICT_APRILTAG_36h11:auto:0.048";
    if (p.size() != 4) fail(usage);
    d.board.marker.dictionary = Trim(p[1]);
    if (Trim(p[2]) == "auto") {
      d.marker_id_unknown = true;
    } else if (!ParseInt(p[2], &d.board.marker.id)) {
      fail(usage);
    }
    d.board.marker.size = length(p[3], usage);
  }
  CheckBoard(d.board, d.source);
  return d;
}

ColorIntrinsics ReadIntrinsicsYaml(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file,
      "give the colour intrinsics as a YAML file {width, height, fx, fy, cx, "
      "cy, distortion} (--intrinsics FILE)");
  const Reader r(file.string());
  const YAML::Node root = r.Parse(text);
  r.ExpectMap(root, "");
  // The camera.color block of a session, parsed by the session parser so
  // that the checks (principal point inside the image, 4 or 5 distortion
  // numbers, ...) are those of a session file.
  const std::string session_yaml =
      "format: touchcal-session/1\nboard: {marker: {dictionary: DICT_4X4_50, "
      "id: 0, size: 0.03}}\narms: []\ncamera: {color: " +
      FlowYaml(root) + "}\nviews: [{color: x.png}]\n";
  try {
    return SessionFromYaml(session_yaml, {}, false, file.string())
        .camera->color;
  } catch (const InputError& e) {
    std::string field = e.field();
    if (field.rfind("camera.color.", 0) == 0) field = field.substr(13);
    if (field == "camera.color") field = "";
    throw InputError(file.string(), field, BareMessage(e));
  }
}

ImportedRecording ReadRecording(const ImportOptions& options) {
  if (options.arm.empty()) {
    throw InputError("--arm", "", "is empty; name the robot, e.g. --arm PSM1");
  }
  RecordingParts parts;
  if (options.format == "visp") {
    parts = ReadVispParts(options);
  } else if (options.format == "industrial-calibration") {
    parts = ReadIndustrialCalibrationParts(options);
  } else if (options.format == "csv") {
    parts = ReadCsvParts(options);
  } else {
    throw InputError("--format", "",
                     "'" + options.format +
                         "' is not a supported layout; expected visp, "
                         "industrial-calibration or csv");
  }
  return AssembleRecording(parts, options);
}

ImportedRecording AssembleRecording(const RecordingParts& parts,
                                    const ImportOptions& options) {
  if (parts.views.empty()) {
    throw InputError(options.input.string(), "",
                     "the recording has no views (no image with its pose); "
                     "check the folder");
  }
  if (parts.mount != "camera-on-arm" && parts.mount != "target-on-arm") {
    throw InputError("--mount", "",
                     "'" + parts.mount +
                         "' is not a mount; expected camera-on-arm (the "
                         "camera is on the robot's tip) or target-on-arm "
                         "(the target is on the tip, the camera is fixed)");
  }
  // Images: decodable, 8-bit, all one size; grey copies only when the
  // marker id has to be found in them.
  const bool need_ids = parts.target.marker_id_unknown && !options.tag_id;
  std::vector<cv::Mat> greys;
  std::vector<bool> copy_as_is;
  int width = 0, height = 0;
  std::string first;
  for (const ImportedView& v : parts.views) {
    const cv::Mat image = ProbeImage(v.image, "");
    copy_as_is.push_back(IsPng(v.image) && image.channels() != 4);
    if (width == 0) {
      width = image.cols;
      height = image.rows;
      first = v.image.filename().string();
    } else if (image.cols != width || image.rows != height) {
      throw InputError(v.image.string(), "",
                       "is " + std::to_string(image.cols) + "x" +
                           std::to_string(image.rows) + " pixels but " + first +
                           " is " + std::to_string(width) + "x" +
                           std::to_string(height) +
                           "; every image of a session has the camera's size");
    }
    if (need_ids) greys.push_back(ToGrey(image));
  }
  ColorIntrinsics k = parts.intrinsics;
  if (k.width == 0 || k.height == 0) {
    k.width = width;
    k.height = height;
  } else if (k.width != width || k.height != height) {
    throw InputError(parts.intrinsics_source, "width",
                     "the intrinsics are for " + std::to_string(k.width) + "x" +
                         std::to_string(k.height) + " pixels but the images (" +
                         first + ") are " + std::to_string(width) + "x" +
                         std::to_string(height) +
                         "; use the intrinsics of this image size");
  }
  if (!(k.cx > 0 && k.cx < k.width && k.cy > 0 && k.cy < k.height)) {
    throw InputError(parts.intrinsics_source, "cx",
                     "the principal point (" + Num(k.cx) + ", " + Num(k.cy) +
                         ") is outside the " + std::to_string(k.width) + "x" +
                         std::to_string(k.height) +
                         " images; these intrinsics are not for these images");
  }

  ImportedRecording out;
  out.notes = parts.notes;
  out.copy_as_is = copy_as_is;
  Session& s = out.session;
  if (options.name.empty()) {
    std::error_code ec;
    const fs::path folder = fs::absolute(RecordingFolder(options), ec);
    s.name =
        Normalised(ec ? RecordingFolder(options) : folder).filename().string();
  } else {
    s.name = options.name;
  }
  s.board = parts.target.board;
  s.board.dots.clear();
  s.board.top.reset();
  if (parts.target.marker_id_unknown) {
    if (options.tag_id) {
      s.board.marker.id = *options.tag_id;
      out.notes.push_back("marker id " + std::to_string(*options.tag_id) +
                          " from --tag_id");
    } else {
      s.board.marker.id = MarkerIdFromImages(parts, greys);
      out.notes.push_back("marker id " + std::to_string(s.board.marker.id) +
                          ": the only " + s.board.marker.dictionary +
                          " id seen in the images");
    }
  }
  Arm arm;
  arm.name = options.arm;
  s.arms.push_back(arm);
  Camera camera;
  camera.color = k;
  const bool camera_on_arm = parts.mount == "camera-on-arm";
  camera.mount = camera_on_arm ? options.arm : "fixed";
  s.board.mount = camera_on_arm ? "fixed" : options.arm;
  s.camera = camera;
  for (size_t i = 0; i < parts.views.size(); ++i) {
    View v;
    v.color = ViewPath(i, parts.views.size());
    v.arm_pose = parts.views[i].T_arm_tip;
    s.views.push_back(v);
    out.images.push_back(parts.views[i].image);
  }
  // Everything the session parser checks (arm name, mm-looking poses, ...),
  // before anything is written.
  try {
    ValidateSession(s);
  } catch (const InputError& e) {
    std::string field = e.field();
    if (field.rfind("arms[0].name", 0) == 0) {
      throw InputError("--arm", "", BareMessage(e));
    }
    const size_t open = field.find('[');
    if (field.rfind("views[", 0) == 0 && open != std::string::npos) {
      const size_t i = std::strtoul(field.c_str() + open + 1, nullptr, 10);
      if (i < parts.views.size()) {
        throw InputError(parts.views[i].image.string(), "pose", BareMessage(e));
      }
    }
    // The board and the intrinsics came from input files: name those.
    if (field.rfind("board.", 0) == 0 && !parts.target.source.empty())
      throw InputError(parts.target.source, field.substr(6), BareMessage(e));
    if (field.rfind("camera.color", 0) == 0 && !parts.intrinsics_source.empty())
      throw InputError(parts.intrinsics_source, field.substr(7),
                       BareMessage(e));
    throw InputError(kImportedSession, field, BareMessage(e));
  }
  return out;
}

Session WriteImportedSession(const ImportedRecording& recording,
                             const fs::path& output, bool overwrite) {
  const fs::path out = Normalised(output);
  if (out.empty() || out.filename() == "." || out.filename() == "..") {
    throw OutputError("'" + output.string() +
                      "': expected the path of a new session folder");
  }
  std::error_code ec;
  const bool exists = fs::exists(fs::symlink_status(out, ec));
  if (exists) {
    if (!overwrite) {
      throw OutputError("'" + out.string() +
                        "': already exists; use --force to replace it");
    }
    // Only a folder touchcal wrote, holding nothing else (D4).
    CheckReplaceableOutputFolder(out);
  }
  CheckOutputFolderExists(out);  // the session folder itself is created
  // Built in a hidden folder beside the output, then swapped in with one
  // atomic rename (ReplaceFolderAtomic): at every moment the output is the
  // old session or the complete new one.
  fs::path tmp = CreateTemporaryFolderBeside(out, "import");
  try {
    fs::create_directories(tmp / "color");
    const Session& s = recording.session;
    for (size_t i = 0; i < s.views.size(); ++i) {
      const fs::path& src = recording.images.at(i);
      const fs::path dst = tmp / s.views[i].color;
      const bool as_is =
          i < recording.copy_as_is.size() && recording.copy_as_is[i];
      if (as_is) {
        // Byte for byte: the session reads exactly what was recorded (and
        // what AssembleRecording checked; ValidateSessionImages below checks
        // the copy).
        if (!fs::is_regular_file(src, ec)) {
          throw InputError(src.string(), "",
                           "image file not found (it was there when the "
                           "recording was read); add it back and import "
                           "again");
        }
        fs::copy_file(src, dst, ec);
        if (ec) {
          throw OutputError("'" + dst.string() + "': cannot copy " +
                            src.string() + ": " + ec.message());
        }
      } else {
        const cv::Mat image = ProbeImage(src, "");
        cv::Mat to_write = image;
        if (image.channels() == 4) {
          cv::cvtColor(image, to_write, cv::COLOR_BGRA2BGR);
        }
        bool written = false;
        try {
          written = cv::imwrite(dst.string(), to_write);
        } catch (const cv::Exception&) {
          written = false;
        }
        if (!written) {
          throw OutputError("'" + dst.string() + "': cannot write the PNG");
        }
      }
    }
    SaveSession(s, tmp, /*overwrite=*/false);
    // The parser's own checks, on the folder as it will be.
    ValidateSessionImages(LoadSession(tmp));
    // Checked again just before the swap: the folder may have changed
    // while the images were read.
    if (exists) CheckReplaceableOutputFolder(out);
    const fs::path built = tmp;
    tmp.clear();  // ReplaceFolderAtomic removes it on failure
    ReplaceFolderAtomic(built, out);
  } catch (const fs::filesystem_error& e) {
    if (!tmp.empty()) RemoveQuietly(tmp);
    throw OutputError("'" + out.string() + "': " + e.what());
  } catch (...) {
    if (!tmp.empty()) RemoveQuietly(tmp);
    throw;
  }
  return LoadSession(out);
}

Session ImportSession(const ImportOptions& options, const fs::path& output,
                      bool overwrite, std::vector<std::string>* notes) {
  std::error_code ec;
  const fs::path input_dir = RecordingFolder(options);
  if (!fs::is_directory(input_dir, ec)) {
    throw InputError(options.input.string(), "",
                     fs::exists(options.input, ec)
                         ? "is not a folder; --input names the recording's "
                           "folder"
                         : "not found; --input names the recording's folder");
  }
  CheckOutputOutsideSession(output, input_dir);
  if (IsInsideFolder(input_dir, output)) {
    throw OutputError("'" + output.string() + "': contains the input folder '" +
                      input_dir.string() +
                      "'; choose an output outside the recording");
  }
  // A killed earlier run may have left temporaries (or, without
  // RENAME_EXCHANGE, the old session moved aside): cleaned or put back
  // first.
  const fs::path out = Normalised(output);
  CleanStaleTemporaries(out.has_parent_path() ? out.parent_path() : ".");
  // Refuse early, before the (possibly slow) reading of the images.
  if (!overwrite && fs::exists(fs::symlink_status(output, ec))) {
    throw OutputError("'" + output.string() +
                      "': already exists; use --force to replace it");
  }
  if (overwrite) CheckReplaceableOutputFolder(out);
  const ImportedRecording recording = ReadRecording(options);
  Session session = WriteImportedSession(recording, output, overwrite);
  if (notes) *notes = recording.notes;
  return session;
}

}  // namespace touchcal
