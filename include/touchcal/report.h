// uncertainty-report: one self-contained HTML page (inline CSS and SVG, no
// script, no external reference) answering "how good is my calibration?",
// and a PNG overlay of the calibration's reprojections on a colour image
// (the paper's Fig. 3). See docs/reports.md.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/compare.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"
#include "touchcal/session.h"

namespace touchcal {

// The weakest directions of one transform. The covariance is re-centred at
// centre_in_parent (the workspace centre, e.g. the board origin, in the
// parent frame): a perturbation [dt, r] moves the parent-frame point x of
// the transform's image by u + r x (x - centre), with
//     u = dt + r x (centre - t_hat)
// (the motion at the centre), and the rotation part is scaled by lever_arm
// (r rad moves a point at lever_arm by lever_arm * r). The eigenvectors of
// that covariance, largest first, are the directions of the smallest
// information in point-motion units, so a far-away tool origin does not
// turn its rotation uncertainty into a "translation" direction.
struct WeakDirection {
  std::string transform;   // "board<-PSM1"
  std::string name;        // e.g. "rotation about the board normal (z)"
  double sigma = 0;        // m of point motion, 1-sigma
  double information = 0;  // 1 / sigma^2, 1/m^2
  Vector6d direction = Vector6d::Zero();  // unit, [u, r * lever_arm]
  double rotation_share = 0;              // |r part|^2 of the unit direction
};
std::vector<WeakDirection> WeakDirections(
    const TransformEstimate& t,
    const Eigen::Vector3d& centre_in_parent = Eigen::Vector3d::Zero(),
    double lever_arm = 0.050);

// T_frame_board for a frame of the calibration: "board", a board-parented
// tool, "camera" (an arm-mounted camera: its first view with a pose), or
// "<arm>_tip" of an arm-mounted camera. Empty when not determined.
std::optional<Rigid3> FrameFromBoard(const Observations& obs,
                                     const Calibration& calibration,
                                     const std::string& frame);

// Predicted point-transfer 1-sigma of T_parent_child over the workspace
// (metrics.h PredictedTransferRms): the RMS error of a workspace point
// mapped from the child's frame into the parent's. The child's board pose
// comes from the calibration; an arm-mounted camera uses the first view.
// NaN without covariance.
double WorkspaceSigma(const Observations& obs, const Calibration& calibration,
                      const TransformEstimate& t);

// What to record next. Each candidate is a hypothetical observation at the
// current estimate (zero residual): a touch of dot k by arm a (measured
// where the calibration predicts it), the top point, or one more view (a
// fixed camera: a repeat of a recorded view; an arm-mounted camera: a view
// tilted by 15 degrees about the board x or y axis). The covariance with
// the candidate is the refinement's at the calibration (AdviceModel), and
// candidates are ranked by the largest WorkspaceSigma() over the transforms
// afterwards.
//
// AdviceModel: the RefineOptions used. A fixed camera and board: Refine
// with max_iterations = 0 (the calibration is the optimum; nothing to
// re-solve). A camera or board on an arm: the refinement also estimates a
// per-view error of the recorded tip poses, which the file does not store,
// so they are re-solved from the calibration (a candidate whose solve does
// not converge is dropped); its estimated noise (arm-pose
// and pixel sigmas, read back from the calibration's warning "noise
// estimated from the residuals ...") is fixed. *note says what was used.
RefineOptions AdviceModel(const Observations& obs,
                          const Calibration& calibration,
                          const RefineOptions& base, std::string* note);

struct AdviceItem {
  std::string what;            // e.g. "touch dot 3 again with ECM"
  std::string largest_before;  // transform with the largest sigma now
  double before = 0;           // its sigma now, m
  std::string largest_after;   // transform with the largest sigma after
  double after = 0;            // the largest sigma after, m
  double target_after = 0;     // largest_before's sigma after, m
  // Every transform's sigma before and after (m), by "parent<-child"; the
  // "before" values are the same model's at the calibration (they match
  // the file's covariance up to the depth nuisance, which Refine restarts
  // from zero).
  std::vector<std::pair<std::string, double>> sigma_before;
  std::vector<std::pair<std::string, double>> sigma_after;
};
struct AdviceOptions {
  RefineOptions refine;  // the model's base (see AdviceModel)
  int count = 0;         // how many to return, best first; 0 = all
  bool touches = true;
  bool views = true;
};
std::vector<AdviceItem> AdviseObservations(const Observations& obs,
                                           const Calibration& calibration,
                                           const AdviceOptions& options = {});

// Overlay of a view's colour image (BGR, the image's size): detections
// (marker corners / target points, dot centres) as green circles, their
// reprojections with the calibration as red crosses, and every arm's
// touches mapped board <- arm <- touch and projected, one colour per arm,
// with their offset from the dot magnified 10x. Throws InputError when the
// image cannot be read and CalibrationError when the calibration gives no
// camera pose for the view.
cv::Mat RenderOverlay(const Session& session, const Observations& obs,
                      const Calibration& calibration, size_t view_index);
// The overlay of any camera and eye: camera_index 0 is the first camera,
// k > 0 Session::more_cameras[k-1] (read through Observations::CameraSlice);
// right_eye the right image of a stereo camera. The image is the view's
// colour or right-eye image of that camera, projected with that eye's
// intrinsics at T_eye_board: T_camera_board from Rig::Of(slice).CameraPose,
// for the right eye T_left_right^-1 * T_camera_board with T_left_right the
// calibration's <camera> <- <camera>_right (else the session's). Detections
// are the eye's own (right_points / right_dots_px for the right eye). The
// four-argument form is camera 0's left eye. Throws InputError also when
// the view holds no such image or the camera has no right eye.
cv::Mat RenderOverlay(const Session& session, const Observations& obs,
                      const Calibration& calibration, size_t view_index,
                      int camera_index, bool right_eye);

// One overlay of the report: a camera's eye in one view.
struct ReportOverlay {
  int camera = 0;  // as PixelResidual::camera
  bool right_eye = false;
  std::string camera_name;  // Camera::name
  // "endoscope (left)", "endoscope (right)", "d435" (a camera without a
  // right eye is named alone).
  std::string title;
  // What uncertainty-report appends to the overlay file's stem: "" for the
  // first camera's left eye (the main overlay), else "-<camera>" and, for
  // a right eye, "-right" (e.g. overlay-endoscope-right.png, overlay-d435.png).
  std::string file_suffix;
  size_t view = 0;
  cv::Mat image;
};

// Spatial structure of one view's depth residuals against the noise model.
// Moran's I of the whitened residuals z_i = residual_i / sigma_i with binary
// weights w_ij = 1 for the pairs of points within radius_px of each other
// in the image (i != j):
//     I = n / W * sum_ij w_ij (z_i - m)(z_j - m) / sum_i (z_i - m)^2,
// W = sum_ij w_ij, m the mean of z. Under independent residuals (what the
// noise model declares) E[I] = -1 / (n - 1), and Var[I] is the normal-
// approximation variance
//     (n^2 S1 - n S2 + 3 W^2) / ((n^2 - 1) W^2) - E[I]^2,
// S1 = 1/2 sum_ij (w_ij + w_ji)^2, S2 = sum_i (w_i. + w_.i)^2; z = (I - E[I])
// / sqrt(Var[I]). Waves, a residual tilt or quantisation steps make nearby
// residuals alike (z >> 0); |z| <= z_limit passes.
struct DepthPatternTest {
  size_t view = 0;
  int camera = 0;              // as DepthResiduals::camera
  size_t points = 0;           // n
  double neighbour_pairs = 0;  // W / 2
  double radius_px = 0;
  double morans_i = std::nan("");
  double expected = std::nan("");  // E[I] under independence
  double z = std::nan("");
  double z_limit = 3;
  bool tested = false;  // false: fewer than 10 points or no neighbour pair
  bool pass = false;    // tested and |z| <= z_limit
  // Positive correlation within what the depth model's cap allows for: the
  // design effect 1 + k I (k the mean number of neighbours; the variance
  // of a mean of correlated residuals over that of independent ones) is at
  // most the cap's inflation^2 = points / cap (DepthResiduals::inflation).
  // Not a pass (the residuals are not independent), but expected.
  bool accounted = false;
  double design_effect = std::nan("");
  std::string finding;  // in words, e.g. "spatially correlated (Moran's ..."
};
DepthPatternTest TestDepthPattern(const DepthResiduals& depth,
                                  double radius_px = 2.0, double z_limit = 3.0);

// Can I use it: the 95% bound of the point-transfer error over the workspace
// (WorkspacePoints(), TransferBounds: the 95% quantile of the per-point
// error over the points and 500 draws of the covariance) against a
// tolerance, per arm pair, per camera<->arm pair (a fixed camera), and the
// hand-eye of a camera on an arm (first view).
struct ToleranceVerdict {
  std::string pair;  // "PSM1<->PSM2", "PSM1<->camera", "ECM_tip<->camera"
  // "point transfer", "camera to arm", "hand-eye (first view)"
  std::string what;
  double rms_m = 0;        // RMS point-transfer error, m
  double bound_m = 0;      // 95% bound, m
  double tolerance_m = 0;  // m
  bool pass = false;       // bound_m <= tolerance_m
};

struct ReportOptions {
  std::string title;              // default: from the session name
  std::string calibration_label;  // e.g. the calibration file name
  // The decision of the verdict box: the 95% point-transfer bound of every
  // pair against this, m. Default: the seed paper's 2 mm in-plane figure.
  double tolerance_m = 0.002;
  // Shown in the header when non-empty (a hook for a fingerprint of the
  // session the calibration was made from; the report computes none).
  std::string session_fingerprint;
  // Depth pattern test (TestDepthPattern): neighbour radius and |z| limit.
  double depth_pattern_radius_px = 2.0;
  double depth_pattern_z_limit = 3.0;
  // Outlier rows listed before "... and N more".
  int max_outliers_listed = 20;
  // The header's date; empty: now (UTC, ISO 8601).
  std::string date;
  AdviceOptions advice;
  bool include_advice = true;
  double outlier_threshold_sigmas = 4.0;
  // Overlay embedded in the page (data: URI) and returned; -1: first view
  // with the target found; no overlay when the session has no camera.
  int overlay_view = -1;
};

// Pose-pair sessions: one measured target pose against the calibration.
struct PoseSampleRow {
  size_t view = 0;
  double translation_mm = 0;  // |predicted - measured|, camera frame
  double rotation_deg = 0;
  double sigmas = 0;     // whitened norm (6 dof)
  bool flagged = false;  // above the outlier threshold
};
// The sample whose removal moves the hand-eye most, and by how much (the
// calibration re-solved without it).
struct PoseSampleAdvice {
  size_t view = 0;
  double sigmas = 0;
  double shift_mm = 0, shift_deg = 0;  // of the camera chain's transform
  std::string transform;               // "arm_tip<-camera"
  double sigma_mm = 0;                 // its 1-sigma (translation), for scale
};

struct UncertaintyReport {
  std::string html;
  std::vector<PoseSampleRow> pose_samples;  // pose-pair sessions only
  std::optional<PoseSampleAdvice> pose_advice;
  cv::Mat overlay;  // empty without camera (the first camera's left eye)
  // Every camera and eye with an overlay, the first camera's left eye first
  // (its image is overlay's).
  std::vector<ReportOverlay> overlays;
  std::vector<std::string> verdicts;
  std::vector<ToleranceVerdict> tolerance;  // the verdict box, in its order
  std::vector<DepthPatternTest> depth_patterns;  // per view with depth
  std::vector<WeakDirection> weak_directions;
  std::vector<AdviceItem> advice;
  std::vector<std::string> sections;  // ids of the sections written
  std::string advice_model;           // AdviceModel's note
};

UncertaintyReport BuildUncertaintyReport(const Session& session,
                                         const Observations& obs,
                                         const Calibration& calibration,
                                         const ReportOptions& options = {});

}  // namespace touchcal
