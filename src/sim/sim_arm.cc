// SimulatedArm (include/touchcal/sim_arm.h): a dVRK arm's tip touching a
// rigid board, time-stepped.
#include "touchcal/sim_arm.h"

#include <cmath>

namespace touchcal {
namespace {

// A fixed stand-in for the arm's Jacobian transpose: maps a Cartesian tip
// force (N, arm frame) to 6 joint efforts, about unit gain.
const Eigen::Matrix<double, 6, 3>& JacobianTranspose() {
  static const Eigen::Matrix<double, 6, 3> J = [] {
    Eigen::Matrix<double, 6, 3> m;
    m << 0.80, 0.30, 0.10,  //
        -0.20, 0.90, 0.20,  //
        0.10, -0.10, 1.00,  //
        0.05, 0.02, 0.00,   //
        0.00, 0.05, 0.03,   //
        0.01, 0.00, 0.02;
    return m;
  }();
  return J;
}

}  // namespace

SimulatedArm::SimulatedArm(const SimulatedArmOptions& options,
                           std::mt19937& rng)
    : options_(options), rng_(rng) {
  setpoint_ = measured_ = options_.initial_pose;
  p_cmd_ = tip_ = options_.initial_pose.t;
  effort_ = options_.gravity_effort;
  effort_.resize(6, 0.0);
  history_.push_back({0.0, tip_});
}

void SimulatedArm::MoveCp(const Rigid3& goal) { setpoint_ = goal; }

void SimulatedArm::Hold() { setpoint_ = measured_; }

void SimulatedArm::NearestSurface(const Eigen::Vector3d& p, Eigen::Vector3d* s,
                                  Eigen::Vector3d* normal,
                                  bool* in_divot) const {
  *in_divot = false;
  *normal = Eigen::Vector3d::UnitZ();
  *s = Eigen::Vector3d(p.x(), p.y(), 0.0);
  // Obstacle: an upright cylinder standing on the board.
  if (options_.obstacle_radius > 0) {
    const Eigen::Vector2d d = p.head<2>() - options_.obstacle_at.head<2>();
    if (d.norm() < options_.obstacle_radius) {
      s->z() = options_.obstacle_at.z() + options_.obstacle_height;
      return;
    }
  }
  if (!options_.divot) return;
  const double half = 0.5 * options_.divot->cone_angle_deg * M_PI / 180.0;
  const double mouth = options_.divot->MouthRadius();
  for (const Eigen::Vector3d& apex : options_.dots) {
    const Eigen::Vector2d d = p.head<2>() - apex.head<2>();
    const double r = d.norm();
    if (r >= mouth) continue;
    // In the (r, z) half-plane the wall runs from the apex along
    // u = (sin half, cos half); the nearest wall point is the projection,
    // clamped to the apex.
    const Eigen::Vector2d q(r, p.z() - apex.z());
    const Eigen::Vector2d u(std::sin(half), std::cos(half));
    const double t = std::max(0.0, q.dot(u));
    const Eigen::Vector2d w = t * u;
    const Eigen::Vector2d dir =
        r > 1e-12 ? Eigen::Vector2d(d / r) : Eigen::Vector2d::UnitX();
    *s = Eigen::Vector3d(apex.x() + w.x() * dir.x(), apex.y() + w.x() * dir.y(),
                         apex.z() + w.y());
    *normal = Eigen::Vector3d(-std::cos(half) * dir.x(),
                              -std::cos(half) * dir.y(), std::sin(half));
    *in_divot = true;
    return;
  }
}

double SimulatedArm::SurfaceHeight(const Eigen::Vector2d& xy) const {
  Eigen::Vector3d s, normal;
  bool in_divot = false;
  // Far above the surface the nearest point is straight below in the flat
  // part and on the obstacle; in a cone it is the wall point at this radius
  // only along the wall normal, so the cone is evaluated directly.
  NearestSurface(Eigen::Vector3d(xy.x(), xy.y(), 1.0), &s, &normal, &in_divot);
  if (!in_divot) return s.z();
  const double half = 0.5 * options_.divot->cone_angle_deg * M_PI / 180.0;
  for (const Eigen::Vector3d& apex : options_.dots) {
    const double r = (xy - apex.head<2>()).norm();
    if (r < options_.divot->MouthRadius()) return apex.z() + r / std::tan(half);
  }
  return 0.0;
}

void SimulatedArm::Advance(double dt) {
  now_ += dt;
  const SimulatedArmOptions& o = options_;
  p_cmd_ += (1.0 - std::exp(-dt / o.tracking_tau)) * (setpoint_.t - p_cmd_);

  const Rigid3 T_board_arm = o.T_arm_board.inverse();
  const Eigen::Vector3d c = T_board_arm * p_cmd_;
  Eigen::Vector3d s, normal;
  bool in_divot = false;
  NearestSurface(c, &s, &normal, &in_divot);
  const bool below = (c - s).dot(normal) < 0;
  Eigen::Vector3d tip_b = c;
  if (below) {
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    if (!in_contact_) {
      const double a = 2 * M_PI * u01(rng_);
      slip_dir_ = Eigen::Vector2d(std::cos(a), std::sin(a));
      const double b = 2 * M_PI * u01(rng_);
      const double r = o.friction_residual * std::sqrt(u01(rng_));
      residual_ = r * Eigen::Vector2d(std::cos(b), std::sin(b));
    }
    const double penetration = (c - s).norm();
    tip_b = s;
    if (in_divot) {
      // Friction stops the tip short of the nearest point: shift it in
      // plane by the contact's residual and put it back on the wall.
      tip_b.head<2>() += residual_;
      tip_b.z() = SurfaceHeight(tip_b.head<2>());
    } else {
      tip_b.head<2>() += o.slip_ratio * penetration * slip_dir_;
    }
    in_contact_ = true;
    const Eigen::Vector3d f_arm =
        o.T_arm_board.rotation() * (o.contact_stiffness * (tip_b - c));
    force_ = f_arm.norm();
    const Eigen::Matrix<double, 6, 1> tau = JacobianTranspose() * f_arm;
    for (int j = 0; j < 6; ++j) effort_[j] = tau[j];
  } else {
    in_contact_ = false;
    force_ = 0;
    for (int j = 0; j < 6; ++j) effort_[j] = 0;
  }
  std::normal_distribution<double> effort_noise(0.0, o.effort_noise);
  for (int j = 0; j < 6; ++j) {
    const double g =
        j < static_cast<int>(o.gravity_effort.size()) ? o.gravity_effort[j] : 0;
    effort_[j] += g + effort_noise(rng_);
  }
  tip_ = o.T_arm_board * tip_b;

  history_.push_back({now_, tip_});
  while (history_.size() > 1 && history_[1].first <= now_ - o.report_delay)
    history_.pop_front();
  std::normal_distribution<double> kin(0.0, o.kinematic_noise);
  const Eigen::Vector3d noise(kin(rng_), kin(rng_), kin(rng_));
  measured_ = Rigid3(setpoint_.q, history_.front().second + noise);
}

}  // namespace touchcal
