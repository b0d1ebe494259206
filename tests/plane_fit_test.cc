#include "touchcal/plane_fit.h"

#include <gtest/gtest.h>

#include <random>

#include "touchcal/board_alignment.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

// Points on z = z0 + a x + b y, a grid of (2k+1)^2 over [-h, h]^2.
std::vector<Eigen::Vector3d> TiltedGrid(double z0, double a, double b, int k,
                                        double h) {
  std::vector<Eigen::Vector3d> points;
  for (int i = -k; i <= k; ++i)
    for (int j = -k; j <= k; ++j) {
      const double x = h * i / k, y = h * j / k;
      points.emplace_back(x, y, z0 + a * x + b * y);
    }
  return points;
}

TEST(PlaneFitTest, LeastSquaresHandCase) {
  // Four corners of a unit square at z = 1: n = +z, d = -1.
  const Plane plane =
      FitPlaneLeastSquares({{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}});
  EXPECT_NEAR(plane.normal.z(), 1.0, 1e-12);
  EXPECT_NEAR(plane.d, -1.0, 1e-12);
}

TEST(PlaneFitTest, LeastSquaresSymmetricNoiseAveragesOut) {
  // z = +/- e alternating on a symmetric pattern: the LS plane is z = 0
  // exactly (the offsets cancel pairwise by symmetry).
  std::vector<Eigen::Vector3d> p = {
      {1, 0, 0.01}, {-1, 0, 0.01}, {0, 1, -0.01}, {0, -1, -0.01}};
  const Plane plane = FitPlaneLeastSquares(p);
  EXPECT_NEAR(plane.normal.z(), 1.0, 1e-12);
  EXPECT_NEAR(plane.d, 0.0, 1e-12);
}

TEST(PlaneFitTest, RansacRejectsOutliersAndRecoversTiltedPlane) {
  std::vector<Eigen::Vector3d> points = TiltedGrid(0.3, 0.1, -0.05, 10, 0.05);
  const size_t n_good = points.size();
  points.emplace_back(0.0, 0.0, 0.35);    // 5 cm in front
  points.emplace_back(0.01, 0.02, 0.25);  // 5 cm behind
  PlaneRansacOptions options;
  options.threshold = 1e-3;
  const PlaneFit fit = FitPlaneRansac(points, options);
  // Normal of z - a x - b y - z0 = 0 is (-a, -b, 1) normalised.
  const Eigen::Vector3d expected = Eigen::Vector3d(-0.1, 0.05, 1).normalized();
  EXPECT_NEAR(std::abs(fit.plane.normal.dot(expected)), 1.0, 1e-12);
  // d: the plane passes through (0, 0, z0).
  EXPECT_NEAR(fit.plane.SignedDistance({0, 0, 0.3}), 0.0, 1e-12);
  EXPECT_EQ(fit.inliers.size(), n_good);
  EXPECT_EQ(fit.inliers.back(), n_good - 1);  // both outliers excluded
  EXPECT_NEAR(fit.rms, 0.0, 1e-12);
}

TEST(PlaneFitTest, RansacOnNoisyDepthIsAccurate) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 2e-4);
  std::vector<Eigen::Vector3d> points = TiltedGrid(0.3, 0.2, 0.1, 30, 0.05);
  for (auto& p : points) p.z() += noise(rng);
  PlaneRansacOptions options;
  options.threshold = 6e-4;  // 3 sigma
  const PlaneFit fit = FitPlaneRansac(points, options);
  const Eigen::Vector3d expected = Eigen::Vector3d(-0.2, -0.1, 1).normalized();
  // 3721 points with 0.2 mm noise over 10 cm: tilt error ~ 0.2 mm /
  // (sqrt(N) * 2.9 cm) ~ 1e-4 rad; 1e-3 rad leaves a wide margin.
  EXPECT_LT(std::acos(std::min(1.0, std::abs(fit.plane.normal.dot(expected)))),
            1e-3);
  EXPECT_LT(std::abs(fit.plane.SignedDistance({0, 0, 0.3})), 3e-5);
  EXPECT_GT(fit.inliers.size(), 0.98 * points.size());  // 3 sigma keeps 99.7%
}

TEST(PlaneFitTest, SmallRansacRejectsOutOfPlaneTouch) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 8; ++k) {
    const double a = k * M_PI / 4;
    points.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), -0.1);
  }
  points[3].z() += 0.008;  // a mis-touch 8 mm above the board
  const PlaneFit fit = FitPlaneRansacSmall(points, 3e-3);
  EXPECT_EQ(fit.inliers, (std::vector<size_t>{0, 1, 2, 4, 5, 6, 7}));
  EXPECT_NEAR(std::abs(fit.plane.normal.z()), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(fit.plane.d), 0.1, 1e-12);
}

TEST(PlaneFitTest, DegenerateInputThrows) {
  EXPECT_THROW(FitPlaneLeastSquares({{0, 0, 0}, {1, 0, 0}}), CalibrationError);
  EXPECT_THROW(FitPlaneLeastSquares({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}),
               CalibrationError);
  EXPECT_THROW(
      FitPlaneRansacSmall({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}}, 1e-3),
      CalibrationError);
  EXPECT_THROW(FitPlaneRansac({{0, 0, 0}, {1, 0, 0}}), CalibrationError);
}

TEST(PlaneFitTest, OrientTowardsViewpoint) {
  Plane plane;
  plane.normal = Eigen::Vector3d(0, 0, 1);
  plane.d = -0.3;  // z = 0.3; the origin is on the -n side
  OrientPlaneTowards(Eigen::Vector3d::Zero(), &plane);
  EXPECT_NEAR(plane.normal.z(), -1.0, 1e-15);
  EXPECT_NEAR(plane.d, 0.3, 1e-15);
  EXPECT_GT(plane.SignedDistance(Eigen::Vector3d::Zero()), 0);
}

// The paper's alignment by hand: marker 3 mm in front of the depth plane and
// tilted by 5 deg; the aligned pose lies on the plane along the viewing ray
// and has the plane's normal.
TEST(AlignmentTest, MarkerMovesOntoPlaneAlongItsRay) {
  const Eigen::Vector3d t_pnp(0.02, 0.01, 0.300);
  // Board z towards the camera: R = Rx(pi) (z -> -z), then a 5 deg tilt.
  const Eigen::Matrix3d R_pnp = ExpSO3(Eigen::Vector3d(0, 5 * M_PI / 180, 0)) *
                                ExpSO3(Eigen::Vector3d(M_PI, 0, 0));
  const Rigid3 T_pnp(R_pnp, t_pnp);
  Plane plane;  // z = 0.303, oriented towards the camera
  plane.normal = Eigen::Vector3d(0, 0, -1);
  plane.d = 0.303;
  const Rigid3 T = AlignPoseToPlane(T_pnp, plane);
  // On the ray: t' = t * 0.303 / 0.300.
  EXPECT_NEAR((T.t - t_pnp * (0.303 / 0.300)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.rotation().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 0.0,
              1e-12);
  // x' is the PnP x axis projected into the plane: here (cos 5, 0, ...) ->
  // (1, 0, 0) after removing its z component.
  EXPECT_NEAR((T.rotation().col(0) - Eigen::Vector3d(1, 0, 0)).norm(), 0.0,
              1e-12);
  EXPECT_NEAR(T.rotation().determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace touchcal
