// Realistic recorded sessions with ground truth, and a fast observation-level
// mode (no rendering) for Monte-Carlo studies. Every random draw comes from
// the one std::mt19937 passed in; nothing reseeds inside.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {

struct SimArm {
  std::string name;
  // Ground truth T_board_<arm>.
  Rigid3 T_board_arm;
  double touch_sigma = 1.0e-3;  // declared in the session
  double touch_noise = 1.0e-3;  // actual 1-sigma per axis
  double scale_error = 0.0;     // systematic: p_arm *= (1 + scale_error)
  int samples_per_touch = 1;
  double sample_jitter = 1.0e-4;  // spread of repeated readings, m
  std::vector<int> touched_dots;  // dot ids; empty = all
  bool touch_top = true;
  // Mis-touch outliers: this many touches displaced by outlier_size in a
  // random in-plane direction.
  int outliers = 0;
  double outlier_size = 8.0e-3;
};

struct SimDepthError {
  // Spatially correlated depth error field, per view: constant offset, a
  // smooth tilt (depth error linear in the normalised image coordinates)
  // and a low-frequency waviness. All 1-sigma, m.
  double offset_sigma = 3.0e-4;
  double tilt_sigma = 3.0e-4;  // error at the image edge
  double wave_amplitude = 1.0e-4;
  double wave_length = 0.05;  // m on the board
  // false: one field drawn per view (independent frames). true: the field is
  // drawn once per camera and is the same in every view (a fixed camera's
  // frames, or every pose of an arm-mounted camera: one field in the camera
  // frame). Scenario key depth_error.static (or depth_field.static).
  bool is_static = false;
};

// One drawn realisation of the correlated depth error field (one view).
// error(u, v, p) = offset + tilt_x * (u - cx) / (width / 2)
//                         + tilt_y * (v - cy) / (height / 2)
//                + sum_k wave_amplitude * sin(2 pi (dir_k . p_xy) / wave_length
//                                             + phase_k)
// with p the point in the camera frame (its x, y in metres, so the waves are
// smooth on the board). Added to the true depth z (camera z), in metres.
struct SimDepthField {
  double offset = 0;
  Eigen::Vector2d tilt = Eigen::Vector2d::Zero();
  double wave_amplitude = 0;
  double wave_length = 0.05;
  std::vector<Eigen::Vector2d> wave_directions;  // unit, camera x/y
  std::vector<double> wave_phases;               // rad
  double Evaluate(const ColorIntrinsics& intrinsics, double u, double v,
                  const Eigen::Vector3d& p_in_camera) const;
};

// A further camera of the rig (Session::more_cameras), fixed above the
// board: its own intrinsics, depth (measured, or none) or right eye, pose
// and image formation. It sees the same truth (true dots, board) in every
// view. Its measured depth has its own correlated fields drawn from the
// scenario's depth_error (correlated_depth, depth_noise_factor and
// depth_edge_holes apply too); depth_scale_bias and depth_misregistration_px
// are the first camera's only.
struct SimExtraCamera {
  // name (folder and frame name), color, depth, depth_source (kMeasured or
  // kNone), corner_sigma_px, right (a stereo pair; T_left_right drawn from
  // its covariance when it has one). mount must stay "fixed".
  Camera camera;
  Rigid3 T_board_camera;  // ground truth
  double blur_sigma_px = 0.8;
  double image_noise = 2.0;  // grey levels, 1-sigma
  int supersample = 4;
  double depth_hole_fraction = 0.02;
  int depth_border_px = 8;
};

struct Scenario {
  std::string name = "paper-fixed-camera";
  Board board;  // nominal board written into the session
  Camera camera;
  bool has_camera = true;
  std::vector<SimArm> arms;

  // Fixed camera: ground-truth T_board_camera. Arm-mounted camera: the
  // hand-eye T_<mount>_tip_camera, and per view the tip poses are drawn
  // looking at the board from about camera_distance.
  Rigid3 T_board_camera;
  Rigid3 T_tip_camera;
  int num_views = 1;
  double camera_distance = 0.30;  // m
  double view_spread_deg = 20.0;  // tilt of the arm-mounted views

  // Board manufacturing error (true dots = nominal + error), 1-sigma.
  double board_in_plane_error = 1.0e-4;
  double board_flatness_error = 5.0e-5;

  // Image formation.
  double blur_sigma_px = 0.8;
  double image_noise = 2.0;  // grey levels, 1-sigma
  // Colour images as 8-bit grey PNGs (one noise draw per pixel): a third of
  // the file size, for bundled datasets (the front end works on grey).
  bool grey_images = false;
  double corner_noise_px = 0.3;  // fast mode: corner detection noise
  int supersample = 4;           // anti-aliasing factor
  double depth_hole_fraction = 0.02;
  int depth_border_px = 8;  // invalid band at the left of the depth image
  SimDepthError depth_error;
  bool correlated_depth = true;
  // Depth scale error of an uncalibrated stereo camera: the depth reads
  // (1 + depth_scale_bias) times the true range along each pixel ray (the
  // stored z is (1 + b) z_true; noise and the correlated field are added
  // after the scaling). Fraction, e.g. 0.015 = 1.5 % long.
  double depth_scale_bias = 0.0;
  // Depth-to-colour misregistration of the aligned depth map, px: the depth
  // pixel (u, v) holds the depth that belongs to colour pixel
  // (u + du, v + dv), i.e. the depth image is the true one shifted by
  // (-du, -dv). The front end back-projects it along colour pixel (u, v).
  Eigen::Vector2d depth_misregistration_px = Eigen::Vector2d::Zero();
  // Fast mode: depth points per view (uniform on the board region).
  int fast_depth_points = 2000;

  // ---- added by the simulator (all optional in scenario files) ----
  // Board drawing: a white square of this half side, black dots of
  // dot_diameter at the true dot positions, a printed circle line.
  double board_half_size = 0.07;
  double dot_diameter = 0.0035;
  double printed_circle_radius = 0.05;  // 0 = no printed circle
  double printed_line_width = 6.0e-4;
  // The table (seen around the board) lies this far below the board plane.
  double table_offset = 0.02;
  // Actual depth noise = depth_noise_factor * the declared stereo model
  // (0 = noise-free depth while the session still declares the model).
  double depth_noise_factor = 1.0;
  // Depth readings at the board rim (depth jumps) are dropped like a D435.
  bool depth_edge_holes = true;
  // Recorded tip pose of an arm-mounted camera: kinematic noise, 1-sigma
  // per axis (translation m, rotation rad, left perturbation).
  double arm_pose_noise_t = 0.0;
  double arm_pose_noise_r = 0.0;
  // Fast mode: quantise depth to camera.depth.scale like the PNGs; region of
  // the depth points: within fast_depth_radius of the centre, outside the
  // marker square grown by fast_depth_margin.
  bool fast_quantize_depth = true;
  double fast_depth_radius = 0.06;
  double fast_depth_margin = 0.004;
  // Fast mode: also fill ViewObservations::dots_px (projected true dots +
  // N(0, dot_noise_px)).
  bool fast_dot_centres = false;
  double dot_noise_px = 0.3;

  // Further fixed cameras (Session::more_cameras, in this order; needs the
  // first camera). Scenario key more_cameras (docs/simulator.md). Their
  // random draws come after every draw of the first camera (full mode: after
  // its images), so that adding one changes nothing of the first camera's
  // session and images.
  std::vector<SimExtraCamera> more_cameras;
};

// Throws InputError (file = source, field = the scenario key) when the
// scenario is inconsistent (unknown mount arm, no views, negative sigmas...).
void ValidateScenario(const Scenario& scenario, const std::string& source);

// Values that are valid but implausible for a dVRK bench, most likely a
// unit mistake (scenario lengths are metres, angles radians unless the key
// says _deg, image noise pixels): touch noise above 10 mm, pixel noise above
// 5 px, depth subpixel above 1 px, camera and arm-base distances outside
// 0.05..5 m, ... One message per field, "<source>: <field>: <why>; <likely
// mistake>", for the tools to print as warnings; empty when all is
// plausible.
std::vector<std::string> ScenarioWarnings(const Scenario& scenario,
                                          const std::string& source);

// Named scenarios: "paper-fixed-camera", "ecm-mounted", "hard",
// "noise-free-fixed", "noise-free-ecm", "endoscope-ecm" (a stereo endoscope
// on the ECM, no depth), "d435-plus-endoscope" (that endoscope on the ECM
// and a fixed D435 with depth, camera "d435", seeing a larger board).
std::vector<std::string> BuiltinScenarioNames();
Scenario BuiltinScenario(const std::string& name);
// A scenario YAML: "base: <builtin>" plus overrides (docs/simulator.md).
Scenario LoadScenario(const std::filesystem::path& file);
// NAME or FILE.
Scenario ResolveScenario(const std::string& name_or_file);

// Drawn truth of one simulated session.
struct SimTruth {
  Calibration truth;                       // method: truth
  std::vector<Eigen::Vector3d> true_dots;  // board frame
  std::vector<Rigid3> T_camera_board;      // per view
  // Arm-mounted camera: true T_<arm>_<arm>_tip per view (the session records
  // these with arm_pose_noise).
  std::vector<Rigid3> T_arm_tip;
  // Per view; all zero when the correlated field is off; all equal when
  // depth_error.is_static.
  std::vector<SimDepthField> depth_fields;
  // The depth errors of the scenario (copied; ground_truth.yaml records
  // them under simulated_depth when any differs from the default).
  double depth_scale_bias = 0.0;
  Eigen::Vector2d depth_misregistration_px = Eigen::Vector2d::Zero();
  bool depth_field_static = false;
  // The mis-touches that were displaced (arm, dot id, displacement in the
  // board frame).
  struct Outlier {
    std::string arm;
    int dot = -1;
    Eigen::Vector3d displacement_in_board = Eigen::Vector3d::Zero();
  };
  std::vector<Outlier> outliers;
  // Scenario::more_cameras[k]'s correlated depth field per view
  // ([camera][view]; empty for a camera without measured depth).
  std::vector<std::vector<SimDepthField>> more_depth_fields;
};

struct SimulatedSession {
  Session session;  // session.dir empty until written
  SimTruth truth;
  std::vector<cv::Mat> color;  // CV_8UC3 per view (CV_8U: grey_images)
  std::vector<cv::Mat> depth;  // CV_16U per view (none: depth source none)
  std::vector<cv::Mat> right;  // CV_8UC3 per view of a stereo camera
  // Scenario::more_cameras[k]'s images, [camera][view] (depth empty without
  // measured depth, right without a right eye).
  std::vector<std::vector<cv::Mat>> more_color, more_depth, more_right;
};

// Full rendering mode. The truth's calibration also holds every extra
// camera's T_board_<name> and a right eye's T_<name>_<name>_right.
SimulatedSession SimulateSession(const Scenario& scenario, std::mt19937& rng);
// Writes session.yaml, color/NNN.png, depth/NNN.png, right/NNN.png,
// <camera>/{color,depth,right}/NNN.png of every extra camera,
// ground_truth.yaml.
void WriteSimulatedSession(const SimulatedSession& sim,
                           const std::filesystem::path& dir, bool overwrite);

// The true depth errors recorded in a ground_truth.yaml (simulated_depth:
// {depth_scale_bias, depth_misregistration_px, depth_field_static}). A file
// without the block (older files, or all defaults) gives the defaults.
// Throws InputError naming the file and field for a malformed block.
struct SimDepthTruth {
  double depth_scale_bias = 0.0;
  Eigen::Vector2d depth_misregistration_px = Eigen::Vector2d::Zero();
  bool depth_field_static = false;
};
SimDepthTruth LoadSimDepthTruth(const std::filesystem::path& ground_truth);
SimDepthTruth SimDepthTruthFromYaml(const std::string& yaml,
                                    const std::string& file_for_errors);
// The ground_truth.yaml text of a simulated session: CalibrationToYaml of
// the truth plus the simulated_depth block when any depth error differs
// from the default (so files of scenarios without them are unchanged).
std::string GroundTruthToYaml(const SimTruth& truth);

// Fast observation-level mode: the same truth draws, observations directly
// (corners with pixel noise, depth points with the stereo noise model and the
// correlated field, touches). Of the first camera only: extra cameras are
// not observed yet (their truth, drawn after every other draw, is in *truth).
Observations SimulateObservations(const Scenario& scenario, std::mt19937& rng,
                                  SimTruth* truth);

// A readable dump of fast-mode observations (simulate-session --fast):
// touches, per-view corners, poses and plane, and the depth point count.
std::string ObservationsToYaml(const Observations& observations);

// ---- Pose-pair sessions (docs/pose-pairs.md) --------------------------------
// An easy_handeye / MoveIt-style recording: per sample the robot's recorded
// tip pose (with kinematic noise) and a detector's T_camera_target (with
// detection noise), no images.
struct PosePairScenario {
  std::string mount = "camera-on-arm";  // or "target-on-arm"
  int samples = 15;
  double rotation_spread_deg = 30;   // tip rotations: uniform in a ball
  double translation_spread = 0.10;  // tip positions: +- this per axis, m
  // Rotations about one axis only (a degenerate set, OpenCV #24871).
  bool single_axis = false;
  double target_sigma_t = 1.0e-3;  // detector, camera frame, m per axis
  double target_sigma_r = 5.0e-3;  // rad per axis
  double robot_sigma_t = 0.3e-3;   // recorded tip pose, base frame
  double robot_sigma_r = 1.0e-3;
  // Write camera.target_pose_sigma (the true detector noise); else the
  // refinement estimates it.
  bool declare_target_sigma = false;
};
struct SimulatedPosePairs {
  Session session;  // in memory (session.dir empty)
  Calibration truth;
};
SimulatedPosePairs SimulatePosePairs(const PosePairScenario& scenario,
                                     std::mt19937& rng);

}  // namespace touchcal
