#include "touchcal/plane_fit.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "touchcal/errors.h"

namespace touchcal {
namespace {

// Below this ratio of the second to the first eigenvalue of the scatter
// matrix the points are treated as collinear (round-off level: the scatter
// squares the points' condition number).
constexpr double kCollinearRatio = 1e-12;

Plane LeastSquaresOnSubset(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<size_t>& subset) {
  std::vector<Eigen::Vector3d> sel;
  sel.reserve(subset.size());
  for (size_t i : subset) sel.push_back(points[i]);
  return FitPlaneLeastSquares(sel);
}

std::vector<size_t> InliersOf(const std::vector<Eigen::Vector3d>& points,
                              const Plane& plane, double threshold) {
  std::vector<size_t> inliers;
  for (size_t i = 0; i < points.size(); ++i)
    if (std::abs(plane.SignedDistance(points[i])) <= threshold)
      inliers.push_back(i);
  return inliers;
}

double RmsOf(const std::vector<Eigen::Vector3d>& points,
             const std::vector<size_t>& subset, const Plane& plane) {
  if (subset.empty()) return 0;
  double s = 0;
  for (size_t i : subset) s += std::pow(plane.SignedDistance(points[i]), 2);
  return std::sqrt(s / subset.size());
}

// Least-squares refits alternating with inlier re-selection. Stops when the
// inlier set no longer changes or would drop below 3 points.
PlaneFit RefitOnInliers(const std::vector<Eigen::Vector3d>& points,
                        std::vector<size_t> inliers, double threshold,
                        int iterations) {
  PlaneFit fit;
  fit.plane = LeastSquaresOnSubset(points, inliers);
  for (int it = 0; it < iterations; ++it) {
    std::vector<size_t> next = InliersOf(points, fit.plane, threshold);
    if (next.size() < 3 || next == inliers) break;
    Plane candidate;
    try {
      candidate = LeastSquaresOnSubset(points, next);
    } catch (const CalibrationError&) {
      break;  // the new set is degenerate; keep the previous fit
    }
    inliers = std::move(next);
    fit.plane = candidate;
  }
  fit.inliers = std::move(inliers);
  fit.rms = RmsOf(points, fit.inliers, fit.plane);
  return fit;
}

}  // namespace

Plane FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) {
    throw CalibrationError("plane fit: need at least 3 points, got " +
                           std::to_string(points.size()));
  }
  // Centroid c; the normal minimises sum ((p - c) . n)^2 under |n| = 1: the
  // right singular vector of the smallest singular value of [p_i - c].
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - c) * (p - c).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter, Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();  // eigenvalues, descending
  if (!(s(0) > 0) || s(1) <= kCollinearRatio * s(0)) {
    throw CalibrationError(
        "plane fit: the points are collinear or coincide; no plane is "
        "defined");
  }
  Plane plane;
  plane.normal = svd.matrixV().col(2).normalized();
  if (plane.normal.z() < 0) plane.normal = -plane.normal;
  plane.d = -plane.normal.dot(c);
  return plane;
}

PlaneFit FitPlaneRansac(const std::vector<Eigen::Vector3d>& points,
                        const PlaneRansacOptions& options) {
  if (points.size() < 3) {
    throw CalibrationError("plane RANSAC: need at least 3 points, got " +
                           std::to_string(points.size()));
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()),
                                   static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  // random = false: PCL seeds its generator with a constant.
  pcl::SampleConsensusModelPlane<pcl::PointXYZ>::Ptr model(
      new pcl::SampleConsensusModelPlane<pcl::PointXYZ>(cloud, false));
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model);
  ransac.setDistanceThreshold(options.threshold);
  ransac.setMaxIterations(options.max_iterations);
  ransac.setProbability(options.probability);
  std::vector<size_t> inliers;
  if (ransac.computeModel()) {
    pcl::Indices pcl_inliers;
    ransac.getInliers(pcl_inliers);
    for (auto i : pcl_inliers) inliers.push_back(static_cast<size_t>(i));
    std::sort(inliers.begin(), inliers.end());
  }
  if (inliers.size() < 3) {
    throw CalibrationError(
        "plane RANSAC: no plane with at least 3 inliers within " +
        std::to_string(options.threshold * 1e3) + " mm among " +
        std::to_string(points.size()) + " points");
  }
  return RefitOnInliers(points, std::move(inliers), options.threshold,
                        options.refit_iterations);
}

PlaneFit FitPlaneRansacSmall(const std::vector<Eigen::Vector3d>& points,
                             double threshold) {
  const size_t n = points.size();
  if (n < 3) {
    throw CalibrationError("plane RANSAC: need at least 3 points, got " +
                           std::to_string(n));
  }
  size_t best_count = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<size_t> best_inliers;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      for (size_t k = j + 1; k < n; ++k) {
        const Eigen::Vector3d a = points[j] - points[i];
        const Eigen::Vector3d b = points[k] - points[i];
        Eigen::Vector3d normal = a.cross(b);
        // Skip (nearly) collinear triples: their normal is noise.
        if (normal.norm() <= 1e-9 * a.norm() * b.norm() || normal.norm() == 0)
          continue;
        Plane plane;
        plane.normal = normal.normalized();
        plane.d = -plane.normal.dot(points[i]);
        std::vector<size_t> inliers;
        double cost = 0;
        for (size_t m = 0; m < n; ++m) {
          const double dist = std::abs(plane.SignedDistance(points[m]));
          if (dist <= threshold) {
            inliers.push_back(m);
            cost += dist * dist;
          }
        }
        if (inliers.size() > best_count ||
            (inliers.size() == best_count && cost < best_cost)) {
          best_count = inliers.size();
          best_cost = cost;
          best_inliers = std::move(inliers);
        }
      }
    }
  }
  if (best_inliers.size() < 3) {
    throw CalibrationError(
        "plane RANSAC: the points are collinear or coincide; no plane is "
        "defined");
  }
  return RefitOnInliers(points, std::move(best_inliers), threshold, 5);
}

void OrientPlaneTowards(const Eigen::Vector3d& viewpoint, Plane* plane) {
  if (plane->SignedDistance(viewpoint) < 0) {
    plane->normal = -plane->normal;
    plane->d = -plane->d;
  }
}

}  // namespace touchcal
