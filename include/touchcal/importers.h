// Importers: hand-eye recordings of other tools -> a touchcal session folder
// (docs/importers.md).
//
// Supported layouts:
// - "visp": ViSP's hand-eye folder (image-N.png + pose_rPe_N.yaml, the
//   vpXmlParserCamera XML, the chessboard / AprilTag text file);
// - "industrial-calibration": ros-industrial/industrial_calibration's
//   cal_data.yaml (data list, poses/N.yaml, target_finder, intrinsics);
// - "csv": a t,x,y,z,qx,qy,qz,qw table of tip poses with a folder of images.
//
// Every view gets arm_pose = T_<arm>_<arm>_tip, the recorded pose of the
// robot's flange (tool) frame in its base frame. camera-on-arm: the camera
// is on the tip and the target is fixed; target-on-arm: the target is on the
// tip and the camera is fixed. The arm has no touches, the board no dots,
// and the views have colour images only.
//
// Reading never writes; writing builds the session in a temporary folder
// beside the output and renames it into place at the end, so a failed import
// leaves nothing behind.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {

struct ImportOptions {
  std::string format;           // "visp", "industrial-calibration" or "csv"
  std::filesystem::path input;  // the recording's folder
  // "camera-on-arm" or "target-on-arm". May be empty for
  // industrial-calibration, whose static_camera key says it.
  std::string mount;
  std::string arm = "arm";  // name of the robot in the session
  std::string name;         // session name; default: the input folder's name
  // Target override (required for csv unless DIR/target.yaml exists): a spec
  // such as "chessboard:9x6:0.0236" or a YAML file (docs/importers.md).
  std::string target;
  // Intrinsics override: visp: a vpXmlParserCamera XML file; csv and
  // industrial-calibration: a YAML file {width, height, fx, fy, cx, cy,
  // distortion} (csv default DIR/intrinsics.yaml).
  std::filesystem::path intrinsics;
  // AprilTag / marker id when the layout names a family but no id; without
  // it the id is the one tag the images show.
  std::optional<int> tag_id;
  // csv only.
  std::filesystem::path poses;   // default DIR/poses.csv
  std::filesystem::path images;  // default DIR/images if it exists, else DIR
  std::string match = "auto";    // "auto", "name" or "order"
  // Every file the recording contains or names (images, poses, camera and
  // target files, the paths in cal_data.yaml, the default poses.csv,
  // intrinsics.yaml and target.yaml) must lie inside the input folder, with
  // symbolic links resolved; otherwise the reader refuses it (InputError
  // naming the field) before opening it. True (--allow-outside-input) lifts
  // the rule. Files given explicitly (intrinsics, target, poses, images)
  // are the user's choice and are read where they are; the images of an
  // explicit images folder must lie inside that folder.
  bool allow_outside_input = false;
};

// The visual target described by a recording: board.target or board.marker
// filled in, no dots.
struct TargetDescription {
  Board board;
  // A marker whose id the layout does not give (ViSP's AprilTag file): it is
  // found in the images, or taken from ImportOptions::tag_id.
  bool marker_id_unknown = false;
  std::string source;  // file (or "--target") it came from, for messages
};

// One recorded view before it is written.
struct ImportedView {
  std::filesystem::path image;  // source image file
  Rigid3 T_arm_tip;             // flange/tool pose in the robot base
};

// What a reader extracts from a recording, before images are checked.
struct RecordingParts {
  std::vector<ImportedView> views;
  // Intrinsics; width/height 0 means "take them from the images".
  ColorIntrinsics intrinsics;
  std::string intrinsics_source;  // file, for messages
  TargetDescription target;
  std::string mount;  // "camera-on-arm" or "target-on-arm"
  std::vector<std::string> notes;
};

// A complete import, ready to be written: session.views[i].color is
// color/NNN.png and images[i] its source file.
struct ImportedRecording {
  Session session;
  std::vector<std::filesystem::path> images;
  // Per image: a PNG that is already 8-bit grey or BGR, copied byte for byte
  // (others are decoded and written as PNG, BGRA as BGR).
  std::vector<bool> copy_as_is;
  std::vector<std::string> notes;  // what was decided, for the user
};

// Reads a recording in the layout options.format; writes nothing. Throws
// InputError (file, field, what is wrong and how to fix it).
ImportedRecording ReadRecording(const ImportOptions& options);

// The layout readers behind ReadRecording (each returns the parts; use
// AssembleRecording to check the images and build the session).
RecordingParts ReadVispParts(const ImportOptions& options);
RecordingParts ReadIndustrialCalibrationParts(const ImportOptions& options);
RecordingParts ReadCsvParts(const ImportOptions& options);

// Checks every image (decodable, 8-bit grey/BGR(A), one size, the size of
// the intrinsics), resolves an unknown marker id from the images, and builds
// the session.
ImportedRecording AssembleRecording(const RecordingParts& parts,
                                    const ImportOptions& options);

// Writes the session folder output: images as color/NNN.png (PNG sources
// copied byte for byte, others converted to PNG, grey or BGR as they are)
// and session.yaml, in a temporary folder beside output that is renamed at
// the end. An existing output is an OutputError unless overwrite; even then
// only a touchcal session folder (with session.yaml) or an empty folder is
// replaced. Returns the session as loaded back with LoadSession.
Session WriteImportedSession(const ImportedRecording& recording,
                             const std::filesystem::path& output,
                             bool overwrite);

// ReadRecording + WriteImportedSession; also refuses an output inside the
// input folder (or the reverse). notes (optional) receives what was decided.
Session ImportSession(const ImportOptions& options,
                      const std::filesystem::path& output, bool overwrite,
                      std::vector<std::string>* notes = nullptr);

// ---------------------------------------------------------------------------
// Pose-pair recordings (docs/pose-pairs.md): the robot's pose and an
// external detector's target pose per sample, no images. The session has
// board.target external, camera without intrinsics, and views with
// arm_pose and target_pose.
struct PosePairImportOptions {
  std::string mount;        // "camera-on-arm" or "target-on-arm"
  std::string arm = "arm";  // the robot's name in the session
  std::string name;         // default: the file's stem
  // The detector's declared noise (absent: estimated by the refinement).
  std::optional<PoseSigma> target_pose_sigma;
};
// MoveIt Calibration's JSON list of [eef_wrt_world 4x4, obj_wrt_sensor 4x4].
Session ReadMoveItSamples(const std::filesystem::path& file,
                          const PosePairImportOptions& options);
// easy_handeye2's samples YAML ({samples: [{robot, tracking}]}) and ROS 1
// easy_handeye's saved samples.
Session ReadEasyHandeyeSamples(const std::filesystem::path& file,
                               const PosePairImportOptions& options);

// ---------------------------------------------------------------------------
// Pieces of the readers, public for tests and for other importers.

// A target spec: "chessboard:NXxNY:SQUARE", "charuco:NXxNY:SQUARE:MARKER:
// DICT[:FIRST_ID]", "aruco-grid:NXxNY:MARKER:SEPARATION:DICT[:FIRST_ID]",
// "marker:DICT:ID|auto:SIZE" (lengths in metres), or the path of a YAML file
// with the fields of a session's board.target ({type: chessboard,
// inner_corners: [9, 6], square: 0.0236}) or board.marker ({marker:
// {dictionary, id, size}}).
TargetDescription ParseTargetSpec(const std::string& spec);

// ViSP's target text file: "Chessboard / 9 x 6 / square size: 0.0236 m" or
// "36h11 ... / size: 0.048 m" (an AprilTag family, no id).
TargetDescription ReadVispTargetFile(const std::filesystem::path& file);

// The session parser's checks of a target's board (counts, lengths,
// dictionary), reported against d.source (InputError naming the field).
void CheckTargetDescription(const TargetDescription& d);

// A vpXmlParserCamera XML file. Picks the first <camera> whose image size is
// width x height (0 = any) and its perspective model: with distortion when
// present (kud -> OpenCV k1), else without.
ColorIntrinsics ReadVispCameraXml(const std::filesystem::path& file,
                                  int width = 0, int height = 0);

// A ViSP vpPoseVector YAML file (rows: 6, cols: 1, data: [[tx], [ty], [tz],
// [tux], [tuy], [tuz]]): metres and an axis-angle rotation vector.
Rigid3 ReadVispPoseFile(const std::filesystem::path& file);

// {width, height, fx, fy, cx, cy, distortion: [k1, k2, p1, p2, k3]} YAML.
ColorIntrinsics ReadIntrinsicsYaml(const std::filesystem::path& file);

// Empty when file, which a recording contains or names, lies inside folder
// with symbolic links resolved (or options.allow_outside_input); else what
// is wrong ("leads to '/etc/passwd' (symbolic links resolved), outside the
// input folder ..."), for an InputError naming the file and the field that
// gave the path.
std::string OutsideInputProblem(const ImportOptions& options,
                                const std::filesystem::path& folder,
                                const std::filesystem::path& file);

}  // namespace touchcal
