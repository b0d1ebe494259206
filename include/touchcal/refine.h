// The joint refinement: one Ceres problem for all arms, the camera and the
// board, seeded by the closed form, with covariance.
#pragma once

#include <string>

#include "touchcal/calibration.h"
#include "touchcal/observations.h"

namespace touchcal {

struct RefineOptions {
  std::string loss = "huber";  // "huber", "cauchy", "none"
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
  int depth_effective_points = 500;
  bool compute_covariance = true;
  int max_iterations = 100;
  int num_threads = 1;
};

// Refines seed (e.g. SolveSeedMethod(obs, "closed-form")). Never throws on a
// failed solve: the result then carries the seed, labelled in status.
Calibration Refine(const Observations& obs, const Calibration& seed,
                   const RefineOptions& options = {});

}  // namespace touchcal
