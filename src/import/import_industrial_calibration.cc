// ros-industrial/industrial_calibration's extrinsic hand-eye data file
// (cal_data.yaml): a data list of {image, pose}, poses/N.yaml with the
// flange pose in the robot base (x y z qx qy qz qw), the target_finder block
// and the camera intrinsics. docs/importers.md describes every choice.
#include <cmath>
#include <system_error>

#include "src/io/yaml_io.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"

namespace touchcal {

namespace fs = std::filesystem;
using yaml_io::Index;
using yaml_io::Join;
using yaml_io::Reader;

namespace {

// Their files are another project's format: a key touchcal does not know
// in a map it reads whole is a warning (a typo of a required key also
// fails as missing, naming the typo).
constexpr char kOtherFormat[] =
    "industrial_calibration's format; touchcal reads only the keys listed";

// Their dictionary is the integer value of cv::aruco::PREDEFINED_DICTIONARY_
// NAME (cal_data.yaml: "dictionary: 10  # DICT_6X6_250").
std::string Dictionary(const Reader& r, const YAML::Node& finder,
                       const std::string& path) {
  if (!Reader::Has(finder, "dictionary")) {
    // rct_ros_tools, industrial_calibration's predecessor, defaulted to it.
    return "DICT_6X6_250";
  }
  const YAML::Node node = finder["dictionary"];
  const int id = r.Int(node, Join(path, "dictionary"));
  const std::string name = ArucoDictionaryName(id);
  if (name.empty()) {
    r.Fail(node, Join(path, "dictionary"),
           "is " + std::to_string(id) +
               "; expected the integer of an OpenCV predefined dictionary "
               "(cv::aruco::PREDEFINED_DICTIONARY_NAME, 0 = DICT_4X4_50 to "
               "20 = DICT_APRILTAG_36h11)");
  }
  return name;
}

int PositiveInt(const Reader& r, const YAML::Node& map, const std::string& path,
                const char* key, const std::string& what) {
  const YAML::Node n = r.Required(map, path, key, what);
  const int v = r.Int(n, Join(path, key));
  if (v <= 0) {
    r.Fail(n, Join(path, key),
           "is " + std::to_string(v) + "; expected " + what);
  }
  return v;
}

double PositiveLength(const Reader& r, const YAML::Node& map,
                      const std::string& path, const char* key,
                      const std::string& what) {
  const YAML::Node n = r.Required(map, path, key, what + " in metres");
  const double v = r.Double(n, Join(path, key));
  if (!(v > 0)) {
    r.Fail(n, Join(path, key),
           "is " + n.Scalar() + "; expected " + what + " in metres (> 0)");
  }
  return v;
}

TargetDescription ParseTargetFinder(const Reader& r, const YAML::Node& root) {
  const std::string path = "target_finder";
  const YAML::Node finder = r.Required(
      root, "", "target_finder",
      "the target description {type: CharucoGridTargetFinder, rows, cols, "
      "chessboard_dim, aruco_marker_dim, dictionary}");
  r.ExpectMap(finder, path);
  const YAML::Node type_node =
      r.Required(finder, path, "type",
                 "CharucoGridTargetFinder, ArucoGridTargetFinder or "
                 "ModifiedCircleGridTargetFinder");
  const std::string type = r.String(type_node, Join(path, "type"));
  TargetDescription d;
  d.source = r.file();
  Target& t = d.board.target;
  if (type == "CharucoGridTargetFinder") {
    // industrial_calibration builds cv::aruco::CharucoBoard::create(cols,
    // rows, ...): squaresX = cols, squaresY = rows, so squares [cols, rows].
    t.type = "charuco";
    t.nx = PositiveInt(r, finder, path, "cols", "the number of square columns");
    t.ny = PositiveInt(r, finder, path, "rows", "the number of square rows");
    t.square = PositiveLength(r, finder, path, "chessboard_dim",
                              "the side of one chessboard square");
    t.marker = PositiveLength(r, finder, path, "aruco_marker_dim",
                              "the side of one ArUco marker");
    t.dictionary = Dictionary(r, finder, path);
  } else if (type == "ArucoGridTargetFinder") {
    // cv::aruco::GridBoard::create(cols, rows, marker, gap, dictionary).
    t.type = "aruco-grid";
    t.nx = PositiveInt(r, finder, path, "cols", "the number of marker columns");
    t.ny = PositiveInt(r, finder, path, "rows", "the number of marker rows");
    t.marker = PositiveLength(r, finder, path, "aruco_marker_dim",
                              "the side of one ArUco marker");
    t.separation = PositiveLength(r, finder, path, "marker_gap",
                                  "the gap between two markers");
    t.dictionary = Dictionary(r, finder, path);
  } else if (type == "ModifiedCircleGridTargetFinder") {
    r.Fail(type_node, Join(path, "type"),
           "the modified circle grid is not a touchcal target (touchcal "
           "supports chessboards, ChArUco boards, ArUco grids and single "
           "ArUco/AprilTag markers); record with a ChArUco or ArUco grid "
           "target");
  } else {
    r.Fail(type_node, Join(path, "type"),
           "'" + type +
               "' is not an industrial_calibration target finder touchcal "
               "reads; expected CharucoGridTargetFinder or "
               "ArucoGridTargetFinder");
  }
  return d;
}

// poses/N.yaml: {x, y, z, qx, qy, qz, qw} in any order, metres.
Rigid3 ReadPoseFile(const fs::path& file, const std::string& referenced_by) {
  const std::string name = file.string();
  const std::string text = yaml_io::ReadTextFile(
      file, "it is named by " + referenced_by + "; add it or fix the path");
  Reader r(name);
  r.WarnOnUnknownKeys(kOtherFormat);
  const YAML::Node root = r.Parse(text);
  const std::string expected =
      "a pose {x, y, z, qx, qy, qz, qw}: the flange in the robot base, "
      "metres and a unit quaternion";
  if (!root.IsMap()) r.Fail(root, "", "expected " + expected);
  r.ExpectMap(root, "");
  r.CheckKeys(root, "", {"x", "y", "z", "qx", "qy", "qz", "qw"}, "a pose");
  double v[7];
  const char* keys[] = {"x", "y", "z", "qx", "qy", "qz", "qw"};
  for (int i = 0; i < 7; ++i) {
    v[i] = r.Double(r.Required(root, "", keys[i], expected), keys[i]);
  }
  const Eigen::Vector3d t(v[0], v[1], v[2]);
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    r.Fail(root, "qw",
           "the quaternion (qx, qy, qz, qw) has norm " + std::to_string(norm) +
               ", not 1; check that its four numbers are complete and in "
               "the right keys");
  }
  if (t.norm() > 10.0) {
    r.Fail(root, "x",
           "the translation is " + std::to_string(t.norm()) +
               " m from the base; looks like millimetres: poses are metres");
  }
  q.normalize();
  return Rigid3(q, t);
}

}  // namespace

RecordingParts ReadIndustrialCalibrationParts(const ImportOptions& options) {
  std::error_code ec;
  fs::path file = options.input;
  const bool in_folder = fs::is_directory(file, ec);
  if (in_folder) file /= "cal_data.yaml";
  const fs::path dir = file.parent_path();
  const std::string name = file.string();
  if (in_folder) {
    // The folder's cal_data.yaml may not lead out of it.
    const std::string problem = OutsideInputProblem(options, dir, file);
    if (!problem.empty()) throw InputError(name, "", problem);
  }
  const std::string text = yaml_io::ReadTextFile(
      file,
      "--input names the folder of industrial_calibration's "
      "cal_data.yaml (or the file itself)");
  Reader r(name);
  r.WarnOnUnknownKeys(kOtherFormat);
  const YAML::Node root = r.Parse(text);
  if (!root.IsMap()) {
    r.Fail(root, "",
           "expected industrial_calibration's data file: a map with data, "
           "target_finder and intrinsics");
  }
  r.ExpectMap(root, "");
  RecordingParts parts;

  // Mount: static_camera (true: the target is on the flange) and --mount
  // must agree.
  std::string from_file;
  if (Reader::Has(root, "static_camera")) {
    from_file = r.Bool(root["static_camera"], "static_camera")
                    ? "target-on-arm"
                    : "camera-on-arm";
  }
  parts.mount = options.mount.empty() ? from_file : options.mount;
  if (parts.mount.empty()) {
    r.Fail(root, "static_camera",
           "missing, and no --mount given; pass --mount target-on-arm (fixed "
           "camera, target on the flange) or --mount camera-on-arm");
  }
  if (!from_file.empty() && !options.mount.empty() &&
      from_file != options.mount) {
    r.Fail(root["static_camera"], "static_camera",
           "is " + root["static_camera"].Scalar() + ", i.e. " + from_file +
               ", but --mount says " + options.mount + "; fix one of them");
  }

  // Intrinsics: fx fy cx cy (their CameraIntrinsics has no distortion); the
  // image size comes from the images.
  const YAML::Node intr = r.Required(root, "", "intrinsics",
                                     "the camera intrinsics {fx, fy, cx, cy}");
  r.ExpectMap(intr, "intrinsics");
  r.CheckKeys(intr, "intrinsics", {"fx", "fy", "cx", "cy"}, "intrinsics");
  ColorIntrinsics& k = parts.intrinsics;
  k.width = 0;
  k.height = 0;
  auto focal = [&](const char* key) {
    const YAML::Node n =
        r.Required(intr, "intrinsics", key, "a focal length in pixels");
    const double v = r.Double(n, Join("intrinsics", key));
    if (!(v > 0)) {
      r.Fail(n, Join("intrinsics", key), "must be a positive focal length");
    }
    return v;
  };
  k.fx = focal("fx");
  k.fy = focal("fy");
  k.cx = r.Double(r.Required(intr, "intrinsics", "cx", "the principal point"),
                  "intrinsics.cx");
  k.cy = r.Double(r.Required(intr, "intrinsics", "cy", "the principal point"),
                  "intrinsics.cy");
  k.distortion = {0, 0, 0, 0, 0};
  parts.intrinsics_source = name;
  if (!options.intrinsics.empty()) {
    // An override, e.g. with the distortion their file cannot hold.
    parts.intrinsics = ReadIntrinsicsYaml(options.intrinsics);
    parts.intrinsics_source = options.intrinsics.string();
  }

  parts.target = options.target.empty() ? ParseTargetFinder(r, root)
                                        : ParseTargetSpec(options.target);

  const YAML::Node data = r.Required(
      root, "", "data", "a list of {image: images/N.png, pose: poses/N.yaml}");
  r.ExpectSequence(data, "data");
  if (data.size() == 0) {
    r.Fail(data, "data", "is empty; expected one {image, pose} per view");
  }
  for (size_t i = 0; i < data.size(); ++i) {
    const std::string path = Index("data", i);
    const YAML::Node e = data[i];
    r.ExpectMap(e, path);
    r.CheckKeys(e, path, {"image", "pose"}, "a data entry");
    const std::string image = r.String(
        r.Required(e, path, "image", "the image path, e.g. images/0.png"),
        Join(path, "image"));
    const std::string pose = r.String(
        r.Required(e, path, "pose", "the pose file, e.g. poses/0.yaml"),
        Join(path, "pose"));
    // Both paths stay inside the folder of cal_data.yaml (absolute paths,
    // "..", symbolic links: resolved and checked) before anything is opened.
    for (const char* key : {"image", "pose"}) {
      const std::string& named = std::string(key) == "image" ? image : pose;
      const std::string problem =
          OutsideInputProblem(options, dir, dir / named);
      if (!problem.empty()) {
        r.Fail(e[key], Join(path, key), "'" + named + "' " + problem);
      }
    }
    ImportedView v;
    v.image = dir / image;
    const std::string kind = yaml_io::NonRegularFileKind(v.image);
    if (kind == "does not exist") {
      r.Fail(e["image"], Join(path, "image"),
             "image file '" + v.image.string() +
                 "' not found; add it or fix the path (relative to "
                 "cal_data.yaml)");
    }
    if (!kind.empty()) {
      r.Fail(e["image"], Join(path, "image"),
             "image '" + v.image.string() + "' " + kind +
                 "; an image must be a regular image file");
    }
    v.T_arm_tip = ReadPoseFile(dir / pose, name + " " + path + ".pose");
    parts.views.push_back(v);
  }
  if (Reader::Has(root, "camera_mount_to_camera_guess") ||
      Reader::Has(root, "target_mount_to_target_guess")) {
    parts.notes.push_back(
        "the initial guesses of cal_data.yaml are not imported (touchcal "
        "computes its own closed-form seed)");
  }
  return parts;
}

}  // namespace touchcal
