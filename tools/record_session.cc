// record-session: the live recorder, a ROS 1 node (docs/recording.md,
// section 7 B). Subscribes to the plan's topics, prompts each planned touch
// ("PSM1: touch dot 3, press COAG") and view ("press CAMERA for view k of
// N"), shows the live feedback, keeps every accepted touch and view in
// DIR/.record/ at once, and writes the session atomically at the end.
//
//   record-session --plan PLAN.yaml --output DIR [--bag FILE.bag] [--resume]
//                  [--views N] [--timeout SECONDS] [--force]
//
// Exit codes: 0 the session is written; 2 usage or a refused output; 3 an
// invalid plan, message or journal, no master, or --timeout without a
// message (the journal is kept); 130 / 143 stopped by SIGINT / SIGTERM (the
// journal is kept and the resume command printed).
#include <gflags/gflags.h>

#include "src/ros/recorder.h"
#include "touchcal/tool_main.h"

DEFINE_string(plan, "", "the recording plan (touchcal-plan/1)");
DEFINE_string(output, "", "the session folder to write (DIR)");
DEFINE_string(bag, "", "also write every received message to this ROS 1 bag");
DEFINE_bool(resume, false,
            "go on with the unfinished recording in DIR/.record/");
DEFINE_int32(views, 3, "the number of views to record");
DEFINE_double(timeout, 0,
              "stop after this many seconds without any message (0: never)");
DEFINE_bool(force, false,
            "replace a session in DIR, or an unfinished recording, or --bag");

int main(int argc, char** argv) {
  return touchcal::RunToolMain("record-session", [&] {
    touchcal::InitRecorderNode(&argc, argv);
    touchcal::ParseToolFlags(
        "record-session --plan PLAN.yaml --output DIR [--bag FILE.bag] "
        "[--resume] [--views N] [--timeout SECONDS] [--force]",
        &argc, &argv);
    if (FLAGS_plan.empty() || FLAGS_output.empty())
      throw touchcal::UsageError(
          "--plan and --output are required: record-session --plan "
          "PLAN.yaml --output DIR");
    if (FLAGS_views < 1) throw touchcal::UsageError("--views: at least 1");
    if (!(FLAGS_timeout >= 0))
      throw touchcal::UsageError("--timeout: seconds, 0 or more");
    touchcal::RecorderOptions options;
    options.plan = FLAGS_plan;
    options.output = FLAGS_output;
    options.bag = FLAGS_bag;
    options.resume = FLAGS_resume;
    options.force = FLAGS_force;
    options.views = FLAGS_views;
    options.timeout = FLAGS_timeout;
    return touchcal::RunRecorder(options);
  });
}
