// A recorded session (touchcal-session/1), exactly as in
// docs/session-format.md. Loading validates everything that can be checked
// without running a detector, and throws InputError naming file and field.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"

namespace touchcal {

struct Marker {
  std::string dictionary = "DICT_4X4_50";  // an OpenCV predefined dictionary
  int id = 0;
  double size = 0.030;  // side of the black square, m
};

// The visual target, when it is not the single marker of the paper's board.
// Board frames have z out of the printed side, towards the camera
// (docs/targets.md has each one drawn out):
// - chessboard: inner_corners = [nx, ny] (corners per row, rows), square side;
//   corner k = (c = k % nx, r = k / nx) at (c * square, -r * square, 0),
//   i.e. origin at OpenCV's first corner, x along its first row.
// - charuco: squares = [nx, ny], square and marker side, dictionary, first
//   marker id (the layout of cv::aruco::CharucoBoard with those arguments).
// - aruco-grid: markers = [nx, ny], marker side, separation, dictionary,
//   first marker id (the layout of cv::aruco::GridBoard).
//   Both in OpenCV's classic board frame (before 4.6, and MoveIt's):
//   origin at the bottom-left corner of the board, x along its bottom edge,
//   y up the printed side; OpenCV 4.6 itself puts the origin top-left with
//   y down and z into the board, which touchcal converts.
// - external: the target frame of another detector (aruco_ros,
//   apriltag_ros, MoveIt Calibration's plugin), known only through the
//   views' measured target_pose (pose-pair sessions); no images.
struct Target {
  std::string type =
      "marker";  // "marker", "chessboard", "charuco", "aruco-grid", "external"
  int nx = 0, ny = 0;
  double square = 0;       // chessboard, charuco: square side, m
  double marker = 0;       // charuco, aruco-grid: marker side, m
  double separation = 0;   // aruco-grid: gap between markers, m
  std::string dictionary;  // charuco, aruco-grid
  int first_id = 0;        // charuco, aruco-grid
  bool IsMarker() const { return type == "marker"; }
  bool IsExternal() const { return type == "external"; }
};

struct Dot {
  int id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // nominal, board frame
};

struct TopPoint {
  // Without xyz the top point only orients the normal (it is somewhere above
  // the board, on its +z side).
  std::optional<Eigen::Vector3d> xyz;
};

struct Tolerance {
  double in_plane = 1.0e-4;  // 1-sigma manufacturing error in plane, m
  double flatness = 5.0e-5;  // 1-sigma out of plane, m
};

// A divot board (docs/session-format.md, "Divot boards"): every dot is a
// conical dimple in the board's top surface (z = 0) that centres a touching
// tip. The reference point of a dot, its xyz, is the cone's apex, depth_m
// below the surface: xyz.z = -depth_m (checked). The cone's full opening
// angle is cone_angle_deg; its mouth on the surface has radius
// depth_m * tan(cone_angle_deg / 2), centred above the apex.
struct Divot {
  double cone_angle_deg = 90.0;
  double depth_m = 0.0015;
  double MouthRadius() const;  // m
};

struct Board {
  Marker marker;  // the single ArUco/AprilTag marker (target.type "marker")
  Target target;
  // "fixed", or the name of the arm whose tip carries the board (eye-to-hand:
  // a fixed camera looks at a target on the arm; views then carry that arm's
  // tip pose).
  std::string mount = "fixed";
  std::vector<Dot> dots;  // may be empty (camera-only sessions)
  std::optional<TopPoint> top;
  Tolerance tolerance;
  std::optional<Divot> divot;  // absent: flat printed dots (v1 boards)

  // Index into dots of the dot with this id, or -1.
  int DotIndex(int id) const;
  // The point of a dot the camera sees, from the dot's reference point
  // (nominal xyz, or xyz plus a correction): on a divot board the centre of
  // the divot's mouth on the surface, depth_m above the apex (the nominal
  // (x, y, 0)); on a flat board the printed dot, the point itself.
  Eigen::Vector3d SeenPoint(const Eigen::Vector3d& dot_xyz) const;
};

// One contact of a tool tip with a dot (or the top point). Several readings
// of the same contact are kept as samples; their mean is the measurement.
struct Touch {
  bool is_top = false;
  int dot = -1;  // dot id (not index); unused when is_top
  std::vector<Eigen::Vector3d> samples;  // tool tip in the arm frame, m
  Eigen::Vector3d Mean() const;
};

struct Arm {
  std::string name;
  double touch_sigma = 1.0e-3;  // 1-sigma per axis of one touch, m
  std::vector<Touch> touches;
};

struct ColorIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 615.0, fy = 615.0, cx = 320.0, cy = 240.0;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};  // OpenCV k1 k2 p1 p2 k3

  cv::Mat CameraMatrix() const;      // 3x3 CV_64F
  cv::Mat DistortionCoeffs() const;  // 1x5 CV_64F
  bool HasDistortion() const;
};

// The default sub-pixel error of depth computed by touchcal from a stereo
// pair (depth.source stereo, StereoSGBM; docs/session-format.md): 0.17 px
// measured on the simulator's endoscope with its true stereo calibration,
// rounded up for real images.
constexpr double kStereoDepthSubpixel = 0.25;

struct DepthModel {
  double scale = 0.001;  // metres per depth unit
  bool aligned_to_color = true;
  double subpixel = 0.08;   // stereo matching sub-pixel error, px
  double baseline = 0.050;  // stereo baseline, m
  // sigma_z = z^2 * subpixel / (fx * baseline)
  double SigmaZ(double z, double fx) const {
    return z * z * subpixel / (fx * baseline);
  }
};

// 1-sigma per axis of a measured target pose (T_camera_board): translation
// in m, rotation in rad (the file convention of geometry.h, camera frame).
struct PoseSigma {
  double translation = 0;
  double rotation = 0;
};

// The right eye of a stereo camera (cameras: list only): its intrinsics
// and T_left_right, the right eye's optical frame in the left's (the camera's
// own frame is the left eye's), from a stereo calibration. With a covariance
// (file convention [dt, r], geometry.h) T_left_right is refined under that
// prior; without one it is held fixed.
struct StereoPartner {
  ColorIntrinsics color;
  Rigid3 T_left_right;
  std::optional<Matrix6d> covariance;
  double Baseline() const { return T_left_right.t.norm(); }
};

// Where a camera's depth comes from: a depth image recorded with each view
// (a RealSense: "measured", the v1 camera), computed from the stereo pair
// ("stereo", needs a right eye) or none at all ("none").
enum class DepthSource { kMeasured, kStereo, kNone };
const char* DepthSourceName(DepthSource source);

struct Camera {
  std::string name = "camera";
  std::string mount = "fixed";  // or the name of the arm that carries it
  // False for a pose-pair session (board.target external): no images, so
  // no intrinsics; color is then unused and not written.
  bool has_color = true;
  ColorIntrinsics color;
  // The declared noise of the views' target_pose; without it the noise is
  // estimated (variance-component estimation, docs/refinement.md).
  std::optional<PoseSigma> target_pose_sigma;
  DepthModel depth;
  DepthSource depth_source = DepthSource::kMeasured;
  double corner_sigma_px = 0.3;
  // The right eye of a stereo pair (cameras: list only).
  std::optional<StereoPartner> right;

  bool IsFixed() const { return mount == "fixed"; }
  bool IsStereo() const { return right.has_value(); }
};

// The images one view holds of one camera (paths relative to the session
// folder; empty = not in this view).
struct ViewImages {
  std::string color;  // the (left) colour image
  std::string right;  // the right eye's image of a stereo camera
  std::string depth;  // a measured depth image
  bool Empty() const { return color.empty() && right.empty() && depth.empty(); }
};

struct View {
  std::string color;  // path relative to the session folder; empty for a
                      // pose-only view (board.target external)
  std::string depth;  // path relative to the session folder; may be empty
  // A detector's measured T_camera_board (pose-pair sessions).
  std::optional<Rigid3> target_pose;
  // T_<arm>_<arm>_tip of the arm that carries the camera or the board.
  std::optional<Rigid3> arm_pose;
  // (Last, so that {color, depth, target_pose, arm_pose} still initialises
  // a view.) The first camera's right-eye image (a stereo camera; may be
  // empty).
  std::string right;
  // The images of Session::more_cameras[k] in more[k] (empty when the view
  // does not hold that camera); more.size() == more_cameras.size().
  std::vector<ViewImages> more;
};

struct Session {
  std::string format = "touchcal-session/1";
  std::string name;
  Board board;
  std::vector<Arm> arms;
  // The first (reference) camera: the single camera of a v1 file, or
  // cameras[0] of a cameras: list. Every view holds its colour image.
  std::optional<Camera> camera;
  // cameras[1..] of a cameras: list (each with its own pose).
  std::vector<Camera> more_cameras;
  // The file used the cameras: list (SessionToYaml writes that form back;
  // it always does when a camera has a right eye or depth other than
  // measured, or there are several cameras). The same session in either
  // form is the same calibration problem.
  bool cameras_list = false;
  std::vector<View> views;

  // Folder of session.yaml; image paths are relative to it. Empty for a
  // session that only lives in memory.
  std::filesystem::path dir;

  const Arm* FindArm(const std::string& name) const;
  // Every camera, the first camera first (empty without a camera).
  std::vector<const Camera*> Cameras() const;
  // The session needs the cameras: form (several cameras, a stereo pair or
  // depth other than measured).
  bool NeedsCamerasList() const;
  // The arm that carries the camera or the board, or "" when both are fixed.
  std::string CarrierArm() const;
  bool TargetOnArm() const { return board.mount != "fixed"; }
};

// Loads and validates <path>/session.yaml (path may also name the YAML file
// itself). Checks the YAML and that every referenced image exists inside the
// session folder; image size and bit depth are checked when images are
// loaded (LoadColorImage / LoadDepthImage) and by ValidateSessionImages().
Session LoadSession(const std::filesystem::path& path);

// Writes session.yaml into dir (images are not touched). Atomic: writes a
// temporary file in dir, then renames. Without overwrite, an existing
// session.yaml is an OutputError.
void SaveSession(const Session& session, const std::filesystem::path& dir,
                 bool overwrite = true);
std::string SessionToYaml(const Session& session);

// Parses and validates session YAML held in memory (the same checks as
// LoadSession; image files are checked only when check_files is true, with
// paths relative to dir). Errors name file_for_errors.
Session SessionFromYaml(const std::string& yaml,
                        const std::filesystem::path& dir = {},
                        bool check_files = false,
                        const std::string& file_for_errors = "session.yaml");

// Applies every check of LoadSession() except the image files to a session
// built in memory (e.g. by the simulator); throws InputError.
void ValidateSession(const Session& session);

// A board on its own (make-board, plans): the board block of a file with a
// top-level `board:` map, and the file's top-level `name` ("" when absent).
// Accepted files: a board file `{name: ..., board: {...}}` (no format), a
// plan (format touchcal-plan/...: only name and board are read) or a whole
// session.yaml (format touchcal-session/1: the whole session is checked,
// images excepted). The board gets the same checks and messages as in a
// session; errors name file_for_errors and the field.
struct BoardBlock {
  std::string name;
  Board board;
};
BoardBlock BoardFromYaml(const std::string& yaml,
                         const std::string& file_for_errors);
// BoardFromYaml of a file's content (a missing or unreadable file is an
// InputError naming it).
BoardBlock LoadBoardBlock(const std::filesystem::path& file);
// The `board:` block exactly as SessionToYaml writes it ("board:\n  marker:
// ..."), to paste into a plan or a session.
std::string BoardToYaml(const Board& board);

// A fingerprint of everything the observations are made from: the
// session's content (board, arms and touches, camera, views and their arm
// poses; not its name or folder) and the bytes of every image it names.
// "fnv1a64:<16 hex digits>". Written into every calibration, so that a
// calibration is never judged against another session's data. Throws
// InputError naming an image that cannot be read.
std::string SessionFingerprint(const Session& session);

// Loads and validates every image of the session (size, bit depth).
void ValidateSessionImages(const Session& session);

// Colour image of a view: 8-bit, 1 or 3 channels, returned as 8-bit grey.
cv::Mat LoadColorImage(const Session& session, size_t view_index);
// The first camera's right-eye image of a view (a stereo camera), 8-bit
// grey, of the right eye's size.
cv::Mat LoadRightImage(const Session& session, size_t view_index);
// Depth image of a view: CV_16U of the colour size (0 = no reading).
cv::Mat LoadDepthImage(const Session& session, size_t view_index);

}  // namespace touchcal
