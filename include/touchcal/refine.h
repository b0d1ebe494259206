// The joint refinement: one Ceres problem for all arms, the camera and the
// board, seeded by the closed form, with covariance.
#pragma once

#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/methods.h"
#include "touchcal/observations.h"

namespace touchcal {

struct RefineOptions {
  Loss loss = Loss::kHuber;
  double loss_scale_sigmas = 3.0;
  double outlier_threshold_sigmas = 4.0;
  bool use_depth = true;
  bool use_corners = true;
  bool use_dot_centres = true;
  bool estimate_dot_corrections = true;
  // Per-view depth nuisance (offset + tilt) with these 1-sigma priors.
  bool depth_nuisance = true;
  // Depth error model per view: dz = offset + a * x/z + b * y/z along the
  // ray (x/z, y/z normalised image coordinates).
  // Defaults: a D435-like sensor at 0.2-0.5 m (offset of a few tenths of a
  // mm, tilt of a few tenths of a mm at the image edge).
  double depth_offset_prior = 0.3e-3;  // m, 1-sigma of offset
  double depth_tilt_prior = 0.7e-3;    // m per unit normalised coordinate
  // Depth errors that the nuisance does not model (quantisation patterns,
  // waviness) are correlated across pixels, so n pixels carry less than n
  // independent readings: a view's depth information is capped at that of
  // this many independent points (sigmas scaled by sqrt(n / cap)); 0 = no cap.
  // They repeat in the frames of one camera pose with the share
  // depth_static_fraction f (below): N views of one pose carry
  // N / (1 + (N - 1) f) views' information, so each is capped at
  // cap / (1 + (N - 1) f) points (docs/refinement.md).
  int depth_effective_points = 500;
  // The nuisance of a view is the sum of a part shared by every view of one
  // camera pose (a fixed camera, or an arm-carried camera at identical
  // recorded tip poses: the sensor's static field, which averaging frames
  // does not remove) and a per-view part. depth_static_fraction is the
  // static part's share of the prior variance above (the per-view part has
  // the rest): 0 = independent per view (the model before issue 16),
  // 1 = one field per camera pose. With one view per pose it changes
  // nothing. The default 0.75 keeps board<-camera's NEES honest in both
  // worlds of the paper setup (per-view field 4.8, static field 6.2; 0
  // gives 10 on a static field, 1 scales covariances on a per-view field:
  // tests/depth_scale_mc_test.cc, docs/accuracy.md) and in the 10 frames of
  // the fixed D435 of d435-plus-endoscope (tests/fixed_camera_frames_test.cc).
  double depth_static_fraction = 0.75;
  // Depth scale error s of the camera: the depth reads (1 + s) times the
  // true range (RealSense D4xx: about +-2 % of distance out of the box).
  // Estimated jointly, one s per camera, with a zero-mean prior of
  // depth_scale_prior (1-sigma, relative); false = s fixed at 0.
  bool estimate_depth_scale = true;
  double depth_scale_prior = 0.03;
  // Named warnings for residual groups whose chi^2 is far above their
  // share of the dof (chi-square test p < misfit_p_value and chi^2/dof >
  // misfit_ratio): a misfit that the model does not explain.
  double misfit_p_value = 1e-3;
  double misfit_ratio = 1.5;
  // Error of the recorded tip poses of the arm that carries the camera or
  // the board (kinematics, timing), 1-sigma per axis in the arm's base
  // frame: a 6-dof error per view, estimated with this prior. 0 = exact.
  double arm_pose_sigma_t = 1.0e-3;  // m
  double arm_pose_sigma_r = 2.0e-3;  // rad
  // Noise of the views' measured target poses (pose-pair sessions), 1-sigma
  // per axis in the camera frame: the session's camera.target_pose_sigma
  // when it declares one (Refine takes it from there), else these starting
  // values, estimated from the residuals (estimate_noise).
  double target_pose_sigma_t = 2.0e-3;  // m
  double target_pose_sigma_r = 1.0e-2;  // rad
  // Estimate the arm-pose sigmas and the scale of the pixel sigma from the
  // residuals (variance-component estimation: re-solve with sigma_g^2 *=
  // chi2_g / redundancy_g until they settle) when at least
  // min_views_for_noise_estimation views carry arm poses.
  bool estimate_noise = true;
  int min_views_for_noise_estimation = 4;
  // Multiplies camera.corner_sigma_px (set by the estimation).
  double pixel_sigma_scale = 1.0;
  // The same for the further cameras (Observations::more_cameras[k]'s
  // corner_sigma_px); a missing entry is pixel_sigma_scale. Each camera's
  // scale is estimated from its own corner and dot residuals: their
  // detectors' noise differs (resolution, blur, the board's size in
  // pixels), and one scale pooled over an endoscope's many points would
  // set a D435's sigma too.
  std::vector<double> more_pixel_sigma_scales;
  bool compute_covariance = true;
  // When the residuals are clearly larger than the noise model says (overall
  // chi^2/dof above its 99.9 % quantile for the problem's redundancy), the
  // sigmas were too optimistic: scale every covariance by chi^2/dof (the a
  // posteriori variance factor) and say so in the warnings. Not applied with
  // max_iterations = 0 (a problem evaluated at its seed is not at the minimum).
  bool scale_covariance_by_variance_factor = true;
  int max_iterations = 100;
  int num_threads = 1;
};

// Refines seed (e.g. SolveSeedMethod(obs, "closed-form")). Never throws on a
// failed solve: the result then carries the seed, labelled in status.
Calibration Refine(const Observations& obs, const Calibration& seed,
                   const RefineOptions& options = {});

}  // namespace touchcal
