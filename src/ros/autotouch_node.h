// autotouch's node (docs/recording.md, "Autonomous touching"): the seed
// touches by hand with the touch pedal (record-session's rules), then
// autotouch::Controller (autotouch.h) run at a fixed rate on the arm's
// CRTK topics under a dead-man pedal; every touch goes into the recorder's
// journal (DIR/.record/journal.yaml) at once and the session is written
// atomically at the end. No ROS header here.
#pragma once

#include <filesystem>
#include <string>

namespace touchcal {

struct AutotouchOptions {
  std::filesystem::path plan;
  std::string arm = "PSM1";
  std::filesystem::path output;       // the session folder DIR
  std::filesystem::path calibration;  // "" = the board pose from the seeds
  bool dry_run = false;               // print every goal, send nothing
  bool resume = false;
  bool force = false;
  std::string pedal_topic = "/footpedals/clutch";  // the dead-man pedal
  double rate = 200;                               // control rate, Hz
  double workspace_margin = 0.010;  // m, around the board's dots and seeds
  // After the seeds, this many more COAG presses, each at a tip position
  // that widens the workspace (e.g. the board's corners); not journaled.
  int workspace_points = 0;
  // An arm topic older than this stops the run (autotouch::Limits).
  double topic_timeout = 0.100;  // s
  double timeout = 0;  // s without any arm message before the motion; 0 none
  double grace = 1.0;  // s, late messages of a seed touch (record-session's)
};

// The exit code of a safety abort (the arm was told to hold; the journal
// is kept, resume with --resume).
constexpr int kExitAborted = 5;

void InitAutotouchNode(int* argc, char** argv);

// Returns 0 (every dot touched and the session written, or the dry run
// printed), kExitAborted, or 128 + a signal (SIGINT / SIGTERM: the arm was
// told to hold, the journal kept). Throws InputError (plan, calibration,
// journal, no master, no arm listening) or OutputError.
int RunAutotouch(const AutotouchOptions& options);

}  // namespace touchcal
