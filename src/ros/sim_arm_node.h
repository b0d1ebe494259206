// sim-dvrk-arm's node (docs/recording.md, "Autonomous touching"): one
// simulated dVRK arm (SimulatedArm, sim_arm.h) behind the arm's CRTK
// topics, for autotouch's tests and demos. No ROS header here.
//
// Publishes, at options.rate, stamped with the node's clock:
//   /<ARM>/measured_cp  PoseStamped or TransformStamped (options.cp_type)
//   /<ARM>/setpoint_cp  the same type
//   /<ARM>/measured_js  sensor_msgs/JointState (effort; position zeros)
// With options.operator_plan (a simulated operator), also:
//   the plan's touch pedal  sensor_msgs/Joy: COAG for the 3 seed touches
//   options.clutch_topic    sensor_msgs/Joy (latched): the dead-man pedal
// Subscribes:
//   /<ARM>/move_cp      either pose type: the new setpoint
//   /<ARM>/hold         std_msgs/Empty: setpoint := measured pose (not
//                       with options.hold false: the dVRK 2.0 API lists no
//                       hold)
//   /<ARM>/sim/fault    std_msgs/String, simulation only (tests): "stall"
//                       (the tip stops following: a tracking error),
//                       "silence TOPIC" (stop publishing measured_cp,
//                       setpoint_cp or measured_js), "drop_board METRES"
//                       (move the true board that far along -normal),
//                       "clear" (undo stall and silence).
#pragma once

#include <filesystem>
#include <string>

namespace touchcal {

struct SimArmNodeOptions {
  std::string arm = "PSM1";  // the topics' namespace /<ARM>/
  // The arm of ground_truth.yaml whose pose the board has ("" = arm), so
  // that several simulated arms can share one truth (tests).
  std::string truth_arm;
  // A simulated session (simulate-session output): its session.yaml gives
  // the board (flat, or divot with board.divot), its ground_truth.yaml the
  // true T_board_<arm> and the dots' manufacturing errors.
  std::filesystem::path session;
  double rate = 200;              // Hz
  double latency = 0.004;         // s: measured_cp reports the tip this late
  double kinematic_noise = 2e-5;  // m per axis
  double start_height = 0.030;    // tip above the board centre at start, m
  std::string cp_type = "PoseStamped";  // or TransformStamped
  // Obstacle: a disc of obstacle_radius at obstacle_height above this dot
  // (none when obstacle_dot < 0).
  int obstacle_dot = -1;
  double obstacle_height = 0.006;
  double obstacle_radius = 0.004;
  unsigned seed = 1;
  bool hold = true;  // subscribe to /<ARM>/hold (--no_hold: not)
  // The simulated operator (--operator_plan PLAN.yaml): once someone
  // (autotouch) subscribes to the plan's touch pedal and to clutch_topic, it
  // touches the first 3 dots of the plan's list for the arm by hand (the tip 5
  // mm above the true dot, pressed 0.5 mm into it, COAG held 1 s, lifted), then
  // holds the dead-man pedal (latched on clutch_topic).
  std::filesystem::path operator_plan;
  std::string clutch_topic = "/footpedals/clutch";
};

void InitSimArmNode(int* argc, char** argv);

// Runs until SIGINT / SIGTERM (returns 0). Throws InputError (a bad
// session, no truth for the arm, no master).
int RunSimArmNode(const SimArmNodeOptions& options);

}  // namespace touchcal
