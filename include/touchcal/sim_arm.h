// A simulated dVRK arm for autonomous touching (issue 17): the arm's tip in
// its base frame, commanded by CRTK move_cp / hold, touching a rigid board.
// It is not named SimArm: that is the simulator's scenario arm
// (simulator.h). Pure and time-stepped like autotouch::Controller: a ROS
// node (sim-dvrk-arm) or a test calls Advance(dt) and reads the signals.
//
// Model (all in the arm frame; board frame z = the board normal):
//   setpoint  MoveCp(goal) sets the setpoint to goal at once (the caller
//             interpolates); Hold() sets it to the current measured pose.
//   tracking  the commanded tip p_cmd follows the setpoint as a first-order
//             lag: dp_cmd/dt = (setpoint - p_cmd) / tracking_tau.
//   contact   the board surface: the plane z = 0 of the board, with a cone
//             per dot for a divot board (apex at the dot, z = -depth, half
//             angle cone_angle/2, opening radius depth * tan(half angle)),
//             and an optional obstacle: a horizontal disc of
//             obstacle_radius at height obstacle_height above obstacle_at.
//             When p_cmd is above the surface the tip is p_cmd. Below it
//             the tip rests on the surface at the point nearest p_cmd
//             (a compliant position controller with isotropic Cartesian
//             stiffness), plus a lateral slip on the flat part of
//             slip_ratio * penetration in a direction drawn per contact,
//             and in a divot a friction-limited residual: the tip stops
//             short of the nearest point by at most friction_residual
//             (drawn per contact, uniform in a disc, kept while in
//             contact). The contact force is contact_stiffness *
//             penetration (|p_cmd - tip|) along the surface normal.
//   effort    joint_effort = gravity_effort + J^T f + N(0, effort_noise)
//             per joint, with a fixed 6x3 stand-in for the arm's Jacobian
//             transpose (about unit gain: |J^T f| ~ |f| in N).
//   signals   measured_cp is the tip report_delay ago plus N(0,
//             kinematic_noise) per axis (drawn once per Advance);
//             setpoint_cp is the setpoint; orientation is the commanded one.
// Every draw uses the std::mt19937 passed to the constructor (kept by
// reference: it must outlive the arm).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>
#include <random>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {

struct SimulatedArmOptions {
  Rigid3 T_arm_board;  // truth: where the board is in the arm frame
  // Dots (board frame, the true reference points: divot apexes for a
  // divot board) and the divot, if any.
  std::vector<Eigen::Vector3d> dots;
  std::optional<Divot> divot;
  double tracking_tau = 0.010;        // s
  double report_delay = 0.004;        // s, measured_cp latency
  double kinematic_noise = 2.0e-5;    // m per axis, per reading
  double contact_stiffness = 500;     // N/m
  double slip_ratio = 0.05;           // lateral slip / penetration (flat part)
  double friction_residual = 1.0e-4;  // m, divot
  double effort_noise = 0.01;         // per joint
  std::vector<double> gravity_effort = {0.12, -0.30, 0.50, 0.01, 0.02, 0.0};
  // Obstacle (none when obstacle_radius is 0): board frame.
  Eigen::Vector3d obstacle_at = Eigen::Vector3d::Zero();
  double obstacle_height = 0.0;
  double obstacle_radius = 0.0;
  Rigid3 initial_pose;  // the tip when the simulation starts
};

class SimulatedArm {
 public:
  SimulatedArm(const SimulatedArmOptions& options, std::mt19937& rng);

  void MoveCp(const Rigid3& goal);  // the new setpoint
  void Hold();                      // setpoint := measured pose
  void Advance(double dt);          // integrate dt seconds

  double now() const { return now_; }
  Rigid3 measured_cp() const { return measured_; }
  Rigid3 setpoint_cp() const { return setpoint_; }
  std::vector<double> joint_effort() const { return effort_; }
  // Truth for tests: the tip now (not delayed, no noise), the contact
  // force magnitude (N), whether the tip touches the board or obstacle.
  Eigen::Vector3d true_tip() const { return tip_; }
  double contact_force() const { return force_; }
  bool in_contact() const { return in_contact_; }
  const SimulatedArmOptions& options() const { return options_; }
  // Move the board (e.g. lower it to test the no-contact abort).
  void set_T_arm_board(const Rigid3& T) { options_.T_arm_board = T; }

 private:
  // The surface point nearest p (board frame), its outward normal, and
  // whether it lies in a divot.
  void NearestSurface(const Eigen::Vector3d& p_board, Eigen::Vector3d* s,
                      Eigen::Vector3d* normal, bool* in_divot) const;
  // The surface's z (board frame) under a board point's x, y.
  double SurfaceHeight(const Eigen::Vector2d& xy) const;

  SimulatedArmOptions options_;
  std::mt19937& rng_;
  double now_ = 0;
  Rigid3 setpoint_, measured_;
  Eigen::Vector3d p_cmd_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip_ = Eigen::Vector3d::Zero();
  double force_ = 0;
  bool in_contact_ = false;
  Eigen::Vector2d slip_dir_ = Eigen::Vector2d::UnitX();
  Eigen::Vector2d residual_ = Eigen::Vector2d::Zero();
  std::vector<double> effort_;
  std::deque<std::pair<double, Eigen::Vector3d>> history_;  // time, tip
};

}  // namespace touchcal
