// autotouch: autonomous touching over the dVRK's CRTK topics, a ROS 1 node
// (docs/recording.md, "Autonomous touching (autotouch)"). The operator
// touches the first 3 dots of the plan's list for the arm by hand (COAG
// pedal, as with record-session); autotouch then touches every other dot
// by itself while the dead-man pedal is held, and writes the session.
//
//   autotouch --plan PLAN.yaml --arm PSM1 --output DIR [--calibration CAL]
//             [--dry_run] [--pedal_topic TOPIC] [--resume] [--force]
//             [--rate HZ] [--workspace_margin M] [--timeout S]
//
// Exit codes: 0 the session is written (or the dry run printed); 2 usage
// or a refused output; 3 an invalid plan, calibration or journal, no
// master, no arm listening on move_cp, --timeout; 5 a safety abort (the
// arm was told to hold; the journal is kept: --resume); 130 / 143 SIGINT /
// SIGTERM (the arm was told to hold; the journal is kept).
#include "touchcal/autotouch.h"

#include <gflags/gflags.h>

#include "src/ros/autotouch_node.h"
#include "touchcal/tool_main.h"

DEFINE_string(plan, "", "the recording plan (touchcal-plan/1)");
DEFINE_string(arm, "PSM1", "the arm to touch with (one of the plan's arms)");
DEFINE_string(output, "", "the session folder to write (DIR)");
DEFINE_string(calibration, "",
              "a calibration with board -> ARM: the board pose from it "
              "instead of the seed touches' closed form");
DEFINE_bool(dry_run, false, "print every goal and send nothing");
DEFINE_string(pedal_topic, "/footpedals/clutch",
              "the dead-man pedal (sensor_msgs/Joy, buttons[0] 1 = held)");
DEFINE_bool(resume, false, "go on with the unfinished run in DIR/.record/");
DEFINE_bool(force, false, "replace a session or an unfinished run in DIR");
DEFINE_double(rate, 200, "control rate, Hz");
DEFINE_double(workspace_margin, 0.010,
              "the workspace box around the board's dots and the seed "
              "touches grows by this, m");
DEFINE_int32(workspace_points, 0,
             "after the seeds, this many COAG presses at tip positions that "
             "widen the workspace (e.g. the board's corners)");
DEFINE_double(topic_timeout, 0.100,
              "abort when measured_cp, setpoint_cp or measured_js is older "
              "than this, s");
DEFINE_double(timeout, 0,
              "stop after this many seconds without measured_cp while "
              "waiting for the seed touches (0: never)");

int main(int argc, char** argv) {
  return touchcal::RunToolMain("autotouch", [&] {
    touchcal::InitAutotouchNode(&argc, argv);
    touchcal::ParseToolFlags(
        "autotouch --plan PLAN.yaml --arm PSM1 --output DIR [--calibration "
        "CAL.yaml] [--dry_run] [--pedal_topic TOPIC] [--resume] [--force]",
        &argc, &argv);
    if (FLAGS_plan.empty() || FLAGS_output.empty())
      throw touchcal::UsageError(
          "--plan and --output are required: autotouch --plan PLAN.yaml "
          "--arm PSM1 --output DIR");
    if (!(FLAGS_workspace_margin >= 0 &&
          FLAGS_workspace_margin <= touchcal::autotouch::kMaxWorkspaceMargin))
      throw touchcal::UsageError("--workspace_margin: 0 to 0.05 m");
    if (!(FLAGS_topic_timeout > 0 && FLAGS_topic_timeout <= 1))
      throw touchcal::UsageError("--topic_timeout: more than 0, at most 1 s");
    if (!(FLAGS_timeout >= 0))
      throw touchcal::UsageError("--timeout: seconds, 0 or more");
    touchcal::AutotouchOptions o;
    o.plan = FLAGS_plan;
    o.arm = FLAGS_arm;
    o.output = FLAGS_output;
    o.calibration = FLAGS_calibration;
    o.dry_run = FLAGS_dry_run;
    o.pedal_topic = FLAGS_pedal_topic;
    o.resume = FLAGS_resume;
    o.force = FLAGS_force;
    o.rate = FLAGS_rate;
    o.workspace_margin = FLAGS_workspace_margin;
    o.workspace_points = FLAGS_workspace_points;
    o.topic_timeout = FLAGS_topic_timeout;
    o.timeout = FLAGS_timeout;
    return touchcal::RunAutotouch(o);
  });
}
