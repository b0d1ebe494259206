// Plane fitting: least squares, PCL RANSAC for large clouds (depth), and an
// exhaustive RANSAC for small point sets (touches). PCL stays inside
// src/frontend/plane_fit.cc; this header only speaks Eigen.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "touchcal/observations.h"

namespace touchcal {

struct PlaneFit {
  Plane plane;
  std::vector<size_t> inliers;  // indices into the input, ascending
  double rms = 0;               // RMS distance of the inliers to plane, m
};

// Total least squares plane through points: the normal is the right singular
// vector of the smallest singular value of the centred points, and the plane
// passes through their centroid. Normal sign: +z component >= 0 (arbitrary;
// callers orient it with OrientPlaneTowards). Throws CalibrationError for
// fewer than 3 points or (nearly) collinear points.
Plane FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points);

struct PlaneRansacOptions {
  double threshold = 1.0e-3;  // inlier distance, m
  int max_iterations = 1000;
  double probability = 0.999;
  // Least-squares refits on the inliers, each followed by re-selecting the
  // inliers against the refitted plane.
  int refit_iterations = 3;
};

// PCL RANSAC (SACMODEL_PLANE) then a least-squares refit on the inliers.
// Deterministic (PCL's fixed seed). Throws CalibrationError when fewer than
// 3 points are given or no plane with 3 inliers is found.
PlaneFit FitPlaneRansac(const std::vector<Eigen::Vector3d>& points,
                        const PlaneRansacOptions& options = {});

// For small sets (up to a few dozen points): every triple is a hypothesis;
// the plane with the most inliers wins (ties: smallest summed squared
// distance), then least-squares refits on the inliers. Deterministic, no
// PCL. Throws CalibrationError for fewer than 3 points or when every triple
// is collinear.
PlaneFit FitPlaneRansacSmall(const std::vector<Eigen::Vector3d>& points,
                             double threshold);

// Flips the plane so that viewpoint lies on its +normal side
// (SignedDistance(viewpoint) > 0).
void OrientPlaneTowards(const Eigen::Vector3d& viewpoint, Plane* plane);

}  // namespace touchcal
