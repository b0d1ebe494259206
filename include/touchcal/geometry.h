// The one rigid-transform type of touchcal and its conventions.
//
// Naming: T_a_b maps coordinates in frame b into frame a, p_a = T_a_b * p_b.
// Units: metres and radians everywhere in code and files.
// Quaternions in files: [x, y, z, w] (the ROS order).
//
// Covariance convention (the calibration file spec, written once here and
// referenced everywhere else): a 6x6 matrix over [tx, ty, tz, rx, ry, rz],
// where dt is a translation perturbation in the parent frame (m) and r is a
// rotation vector applied on the left in the parent frame (rad):
//     R = Exp(r) * R_hat,   t = t_hat + dt.
// Note that the rotation perturbation does not move t (unlike the SE(3)
// left-Jacobian convention); Perturb() and BoxMinus() implement exactly this.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace touchcal {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Rotation vector <-> rotation matrix (SO(3) exponential and logarithm).
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& r);
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

struct Rigid3 {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // unit, w >= 0 kept
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaterniond& rotation,
         const Eigen::Vector3d& translation);
  Rigid3(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

  static Rigid3 Identity() { return Rigid3(); }
  // From a rotation vector (axis * angle, rad) and a translation.
  static Rigid3 FromRotationVector(const Eigen::Vector3d& r,
                                   const Eigen::Vector3d& translation);
  // T's rotation part as is (see RigidMatrixProblem to check T first).
  static Rigid3 FromMatrix(const Eigen::Matrix4d& T);

  Eigen::Matrix3d rotation() const { return q.toRotationMatrix(); }
  Eigen::Matrix4d matrix() const;
  Eigen::Vector3d rotation_vector() const { return LogSO3(rotation()); }

  Rigid3 inverse() const;
  Rigid3 operator*(const Rigid3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return q * p + t;
  }
};

// Why a 4x4 is not a rigid transform, or "" when it is: every entry
// finite, the last row [0, 0, 0, 1] (to 1e-9), the rotation part
// orthonormal (|R^T R - I| <= ortho_tolerance) with determinant +1.
std::string RigidMatrixProblem(const Eigen::Matrix4d& T,
                               double ortho_tolerance = 1e-3);

// The covariance convention above: apply a perturbation [dt, r].
Rigid3 Perturb(const Rigid3& T_hat, const Vector6d& delta);
// Inverse of Perturb: the delta with Perturb(T_hat, delta) == T.
Vector6d BoxMinus(const Rigid3& T, const Rigid3& T_hat);

// Errors between two transforms, for reports: translation distance (m) and
// rotation angle of R_a^T R_b (rad).
double TranslationError(const Rigid3& a, const Rigid3& b);
double RotationError(const Rigid3& a, const Rigid3& b);

// Jacobians of operations in the covariance convention, so that covariances
// propagate as J * Sigma * J^T.
// T_a_c = T_a_b * T_b_c: derivative of delta_ac w.r.t. delta_ab and delta_bc.
void ComposeJacobians(const Rigid3& T_a_b, const Rigid3& T_b_c, Matrix6d* J_ab,
                      Matrix6d* J_bc);
// T_b_a = T_a_b^-1: derivative of delta_ba w.r.t. delta_ab.
Matrix6d InverseJacobian(const Rigid3& T_a_b);
// p_a = T_a_b * p_b: derivative of p_a w.r.t. delta_ab (3x6).
Eigen::Matrix<double, 3, 6> TransformPointJacobian(const Rigid3& T_a_b,
                                                   const Eigen::Vector3d& p_b);

// Covariance of a composition or an inverse (independent inputs).
Matrix6d ComposeCovariance(const Rigid3& T_a_b, const Matrix6d& cov_ab,
                           const Rigid3& T_b_c, const Matrix6d& cov_bc);
Matrix6d InverseCovariance(const Rigid3& T_a_b, const Matrix6d& cov_ab);

// Rotation averaging on SO(3): the Karcher (geodesic L2) mean, iterated from
// the chordal mean. Translation: arithmetic mean. Weights optional.
Eigen::Matrix3d AverageRotations(const std::vector<Eigen::Matrix3d>& rotations,
                                 const std::vector<double>& weights = {});
Rigid3 AverageTransforms(const std::vector<Rigid3>& transforms,
                         const std::vector<double>& weights = {});

}  // namespace touchcal
