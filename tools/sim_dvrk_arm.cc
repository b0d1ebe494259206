// sim-dvrk-arm: a simulated dVRK arm behind its CRTK topics, for
// autotouch's tests and demos (docs/recording.md, "Autonomous touching"),
// a ROS 1 node. The board and its true pose come from a simulated session.
//
//   sim-dvrk-arm --session SIMULATED_SESSION --arm PSM1 [--rate HZ]
//                [--latency S] [--kinematic_noise M] [--cp_type TYPE]
//                [--obstacle_dot ID] [--seed N] [--no_hold]
//                [--operator_plan PLAN.yaml [--clutch_topic TOPIC]]
//
// Runs until SIGINT / SIGTERM (exit 0). Exit codes: 2 usage; 3 a bad
// session or no master.
#include <gflags/gflags.h>

#include "src/ros/sim_arm_node.h"
#include "touchcal/tool_main.h"

DEFINE_string(session, "",
              "a simulated session (simulate-session output, with its "
              "ground_truth.yaml); a board.divot makes a divot board");
DEFINE_string(arm, "PSM1", "the arm: topics /<ARM>/...");
DEFINE_string(truth_arm, "",
              "the arm of ground_truth.yaml to take the board pose of "
              "(default: --arm)");
DEFINE_double(rate, 200, "publishing and simulation rate, Hz");
DEFINE_double(latency, 0.004, "measured_cp reports the tip this late, s");
DEFINE_double(kinematic_noise, 2e-5, "measured_cp noise per axis, m");
DEFINE_double(start_height, 0.030, "the tip above the board centre, m");
DEFINE_string(cp_type, "PoseStamped",
              "pose message type: PoseStamped or TransformStamped");
DEFINE_int32(obstacle_dot, -1,
             "an obstacle disc above this dot (-1: none), for tests");
DEFINE_double(obstacle_height, 0.006, "the obstacle above the board, m");
DEFINE_double(obstacle_radius, 0.004, "the obstacle's radius, m");
DEFINE_int32(seed, 1, "random seed (noise, slip)");
DEFINE_string(operator_plan, "",
              "a plan (touchcal-plan/1): a simulated operator touches the "
              "first 3 dots of its list for --arm by hand (COAG held 1 s "
              "each) once autotouch listens, then holds the dead-man pedal");
DEFINE_string(clutch_topic, "/footpedals/clutch",
              "the simulated operator's dead-man pedal (autotouch's "
              "--pedal_topic)");
DEFINE_bool(no_hold, false,
            "no /<ARM>/hold subscriber, like the dVRK 2.0 API, which lists "
            "move_cp but no hold");

int main(int argc, char** argv) {
  return touchcal::RunToolMain("sim-dvrk-arm", [&] {
    touchcal::InitSimArmNode(&argc, argv);
    touchcal::ParseToolFlags(
        "sim-dvrk-arm --session SIMULATED_SESSION --arm PSM1 [--rate HZ] "
        "[--latency S] [--cp_type TYPE] [--obstacle_dot ID]",
        &argc, &argv);
    if (FLAGS_session.empty())
      throw touchcal::UsageError(
          "--session is required: sim-dvrk-arm --session "
          "SIMULATED_SESSION --arm PSM1");
    touchcal::SimArmNodeOptions o;
    o.arm = FLAGS_arm;
    o.truth_arm = FLAGS_truth_arm;
    o.session = FLAGS_session;
    o.rate = FLAGS_rate;
    o.latency = FLAGS_latency;
    o.kinematic_noise = FLAGS_kinematic_noise;
    o.start_height = FLAGS_start_height;
    o.cp_type = FLAGS_cp_type;
    o.obstacle_dot = FLAGS_obstacle_dot;
    o.obstacle_height = FLAGS_obstacle_height;
    o.obstacle_radius = FLAGS_obstacle_radius;
    o.seed = static_cast<unsigned>(FLAGS_seed);
    o.hold = !FLAGS_no_hold;
    o.operator_plan = FLAGS_operator_plan;
    o.clutch_topic = FLAGS_clutch_topic;
    return touchcal::RunSimArmNode(o);
  });
}
