// Depth points of one view against the board plane z = 0.
//
// A depth pixel gives p (camera frame), z = p.z. The sensor's spatially
// correlated error is modelled per view as a depth error along the pixel ray,
// linear in the normalised image coordinates g = (1, x/z, y/z):
//     dz = nu . g = o + a * x / z + b * y / z       (nuisance nu = [o, a, b])
// and the corrected point is p_c = p * (z - dz) / z / (1 + s), with s the
// camera's depth scale error (the depth reads (1 + s) times the true range;
// one s per camera, a shared block, 0 and constant when not estimated). The
// nuisance is the sum of a per-view part and a part shared by the views of
// one camera pose (the static field; a constant zero block when not
// modelled): nu = nu_view + nu_static. Each point's residual is
// its distance to the board plane in the board frame, whitened by the stereo
// noise projected on the board normal n (camera frame, at the seed):
//     r_i = (T_board_camera(view) * p_c,i).z / sigma_i,
//     sigma_i = sigma_z(z_i) * |n . p_i| / z_i,  sigma_z = z^2 sub / (fx b).
//
// With rho (row 3 of R_board_camera) and tau (its z translation),
//     r_i = a_i . psi,  psi = [rho, tau (1+s), nu (x) rho]        (13)
//     a_i = [p_i, 1, -(g_i (x) p_i) / z_i] / sigma_i
// i.e. the distance (1 + s) (T_board_camera * p_c,i).z in the measured
// (scaled) space, where the stereo noise and the quantisation live: a
// distance in true units would shrink every noise residual by 1 / (1 + s)
// and bias s upwards (errors in variables: 2 % on the paper setup). The
// scale enters psi only, so the rows a_i do not depend on it, and
// sum_i r_i^2 = |A psi|^2 with A the N x 13 matrix of rows a_i. With
// A = Q R (Householder QR, once at construction) the cost returns the 13
// residuals R psi: the same cost, gradient and Gauss-Newton Hessian
// (J^T J = dpsi^T A^T A dpsi) as the N point residuals, at an evaluation
// cost independent of N. Per-point residuals for statistics are computed
// by PointResiduals(). Depth outliers are removed before (RANSAC inliers),
// since a robust loss cannot act on single points here.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <vector>

#include "problems/camera_chain.h"

namespace touchcal {

struct DepthPlaneCost {
  using Vector13d = Eigen::Matrix<double, 13, 1>;

  static Vector13d Row(const Eigen::Vector3d& p, double sigma) {
    Vector13d a;
    a.head<3>() = p;
    a[3] = 1.0;
    const Eigen::Vector3d g(1.0, p.x() / p.z(), p.y() / p.z());
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k) a[4 + 3 * m + k] = -g[m] * p[k] / p.z();
    return a / sigma;
  }

  DepthPlaneCost(const std::vector<Eigen::Vector3d>& points_in_camera,
                 const std::vector<double>& sigmas, const MountLink& link)
      : link_(link) {
    // R of a QR of the stacked rows A (N x 13): |A psi| = |R psi| without
    // squaring the condition number as M = A^T A would. Built over blocks
    // of rows, QR([R; A_k]) -> R, so that memory stays small whatever N
    // (a 300k-point view would otherwise need a 31 MB matrix and its copy).
    constexpr size_t kBlock = 2048;
    factor_.setZero();
    Eigen::Matrix<double, Eigen::Dynamic, 13> stack(13 + kBlock, 13);
    size_t have = 0;  // rows of factor_ in use
    for (size_t begin = 0; begin < points_in_camera.size(); begin += kBlock) {
      const size_t end = std::min(points_in_camera.size(), begin + kBlock);
      const size_t rows = have + (end - begin);
      stack.topRows(have) = factor_.topRows(have);
      for (size_t i = begin; i < end; ++i)
        stack.row(have + i - begin) = Row(points_in_camera[i], sigmas[i]).transpose();
      Eigen::HouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 13>> qr(
          stack.topRows(rows));
      have = std::min<size_t>(13, rows);
      factor_.setZero();
      factor_.topRows(have) =
          qr.matrixQR().topRows(have).template triangularView<Eigen::Upper>();
    }
  }

  template <typename T>
  static Eigen::Matrix<T, 13, 1> Psi(const T* pose_board_mount,
                                     const MountLink& link, const T* delta,
                                     const T* pose_tip_camera,
                                     const T* nuisance,
                                     const T* static_nuisance, const T* scale) {
    // z_board(p) = rho . p + tau, read off the chain at 0 and the unit axes.
    const Eigen::Matrix<T, 3, 1> zero = Eigen::Matrix<T, 3, 1>::Zero();
    const T tau = CameraToBoard(pose_board_mount, link, delta, pose_tip_camera, zero)[2];
    Eigen::Matrix<T, 13, 1> psi;
    for (int k = 0; k < 3; ++k) {
      Eigen::Matrix<T, 3, 1> e = zero;
      e[k] = T(1);
      psi[k] = CameraToBoard(pose_board_mount, link, delta, pose_tip_camera, e)[2] - tau;
    }
    psi[3] = tau * (T(1) + scale[0]);
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k)
        psi[4 + 3 * m + k] = (nuisance[m] + static_nuisance[m]) * psi[k];
    return psi;
  }

  template <typename T>
  bool operator()(const T* pose_board_mount, const T* pose_tip_camera,
                  const T* nuisance, const T* static_nuisance, const T* scale,
                  const T* delta, T* residual) const {
    const Eigen::Matrix<T, 13, 1> psi =
        Psi(pose_board_mount, link_, delta, pose_tip_camera, nuisance,
            static_nuisance, scale);
    Eigen::Map<Eigen::Matrix<T, 13, 1>> out(residual);
    out = factor_.cast<T>() * psi;
    return true;
  }

  // Whitened per-point residuals at the given parameters (statistics only).
  static std::vector<double> PointResiduals(
      const std::vector<Eigen::Vector3d>& points_in_camera,
      const std::vector<double>& sigmas, const double* pose_board_mount,
      const MountLink& link, const double* delta, const double* pose_tip_camera,
      const double* nuisance, const double* static_nuisance,
      const double* scale) {
    const Eigen::Matrix<double, 13, 1> psi =
        Psi(pose_board_mount, link, delta, pose_tip_camera, nuisance,
            static_nuisance, scale);
    std::vector<double> r(points_in_camera.size());
    for (size_t i = 0; i < r.size(); ++i)
      r[i] = Row(points_in_camera[i], sigmas[i]).dot(psi);
    return r;
  }

  static ceres::CostFunction* Create(const std::vector<Eigen::Vector3d>& points_in_camera,
                                     const std::vector<double>& sigmas,
                                     const MountLink& link) {
    // Blocks: mount, camera, view nuisance, static nuisance, scale, delta.
    return new ceres::AutoDiffCostFunction<DepthPlaneCost, 13, 7, 7, 3, 3, 1,
                                           6>(
        new DepthPlaneCost(points_in_camera, sigmas, link));
  }

  Eigen::Matrix<double, 13, 13> factor_;
  MountLink link_;
};

}  // namespace touchcal
