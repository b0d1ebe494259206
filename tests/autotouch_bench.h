// A closed loop of autotouch::Controller and SimulatedArm for the tests and
// the study: the paper's 8-dot board (flat, or with 90-degree, 2.5 mm
// divots), PSM1's true base pose, 3 manual seed touches with the
// simulator's touch noise, the operator's workspace points at the board's
// corners.
#pragma once

#include <functional>
#include <random>

#include "touchcal/autotouch.h"
#include "touchcal/sim_arm.h"
#include "touchcal/simulator.h"

namespace touchcal::autotouch_bench {

inline Board PaperBoard(bool divot) {
  Board b = BuiltinScenario("paper-fixed-camera").board;
  if (divot) {
    b.divot = Divot{90.0, 0.0025};
    for (Dot& d : b.dots) d.xyz.z() = -b.divot->depth_m;
  }
  return b;
}

inline Eigen::Vector3d Gaussian(std::mt19937& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  const double x = n(rng), y = n(rng), z = n(rng);
  return {x, y, z};
}

struct Bench {
  Board board;
  Rigid3 T_arm_board;  // truth
  autotouch::Setup setup;
  SimulatedArmOptions arm_options;
};

// seed_sigma: the manual touch noise (1-sigma per axis, m).
inline Bench MakeBench(bool divot, std::mt19937& rng,
                       double seed_sigma = 0.5e-3) {
  Bench b;
  b.board = PaperBoard(divot);
  b.T_arm_board = BuiltinScenario("paper-fixed-camera")
                      .arms[0]
                      .T_board_arm.inverse();  // PSM1
  b.setup.board = b.board;
  b.setup.arm = "PSM1";
  for (const Dot& d : b.board.dots) b.setup.dots.push_back(d.id);
  for (int id : {0, 3, 5}) {
    Touch t;
    t.dot = id;
    t.samples.push_back(b.T_arm_board * b.board.dots[b.board.DotIndex(id)].xyz +
                        Gaussian(rng, seed_sigma));
    b.setup.seed_touches.push_back(t);
  }
  for (double x : {-0.065, 0.065})
    for (double y : {-0.065, 0.065})
      b.setup.workspace_points.push_back(
          b.T_arm_board * Eigen::Vector3d(x, y, 0.0) + Gaussian(rng, 1e-3));
  b.arm_options.T_arm_board = b.T_arm_board;
  for (const Dot& d : b.board.dots) b.arm_options.dots.push_back(d.xyz);
  b.arm_options.divot = b.board.divot;
  // The tip rests 5 mm above the last seed dot, tool pointing down the
  // board normal.
  const Eigen::Vector3d n = b.T_arm_board.rotation().col(2);
  b.arm_options.initial_pose =
      Rigid3(Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), -n),
             b.T_arm_board * b.board.dots[b.board.DotIndex(5)].xyz + 0.005 * n +
                 Eigen::Vector3d(0, 0, 0));
  return b;
}

// What one closed-loop run saw.
struct RunLog {
  int moves = 0, holds = 0;
  bool finished = false, aborted = false;
  std::string message;  // of the kHold / kFinished / kAborted command
  double end_time = 0;
};

// The inputs of one step from the arm (stamps: now; the hook may change them).
inline autotouch::Inputs Read(const SimulatedArm& arm, bool pedal) {
  autotouch::Inputs in;
  in.now = arm.now();
  in.measured_cp = arm.measured_cp();
  in.setpoint_cp = arm.setpoint_cp();
  in.joint_effort = arm.joint_effort();
  in.pedal_held = pedal;
  in.stamp_measured_cp = in.stamp_setpoint_cp = in.stamp_measured_js = in.now;
  return in;
}

// Steps controller and arm at dt until finished, aborted or max_time. The
// hook sees (and may change) every step's inputs before the controller, and
// every command after it.
using Hook = std::function<void(autotouch::Inputs*)>;
using CommandHook =
    std::function<void(const autotouch::Command&, const SimulatedArm&)>;
inline RunLog RunLoop(autotouch::Controller* ctrl, SimulatedArm* arm, double dt,
                      double max_time, const Hook& hook = nullptr,
                      const CommandHook& on_command = nullptr) {
  RunLog log;
  using Kind = autotouch::Command::Kind;
  while (arm->now() < max_time) {
    autotouch::Inputs in = Read(*arm, true);
    if (hook) hook(&in);
    const autotouch::Command c = ctrl->Step(in);
    if (on_command) on_command(c, *arm);
    switch (c.kind) {
      case Kind::kMoveCp:
        arm->MoveCp(c.goal);
        ++log.moves;
        break;
      case Kind::kHold:
        arm->Hold();
        ++log.holds;
        log.message = c.message;
        break;
      case Kind::kAborted:
        arm->Hold();
        log.aborted = true;
        log.message = c.message;
        break;
      case Kind::kFinished:
        log.finished = true;
        log.message = c.message;
        break;
      case Kind::kNone:
        break;
    }
    if (log.finished || log.aborted) break;
    arm->Advance(dt);
  }
  log.end_time = arm->now();
  return log;
}

}  // namespace touchcal::autotouch_bench
