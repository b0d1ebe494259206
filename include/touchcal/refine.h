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
  double depth_offset_prior = 1.0e-3;  // m, 1-sigma of offset
  double depth_tilt_prior = 1.0e-3;    // m per unit normalised coordinate
  bool compute_covariance = true;
  int max_iterations = 100;
  int num_threads = 1;
};

// Refines seed (e.g. SolveSeedMethod(obs, "closed-form")). Never throws on a
// failed solve: the result then carries the seed, labelled in status.
Calibration Refine(const Observations& obs, const Calibration& seed,
                   const RefineOptions& options = {});

}  // namespace touchcal
