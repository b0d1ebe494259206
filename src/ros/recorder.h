// record-session's node (docs/recording.md, "With the live recorder"):
// subscribes to a plan's topics, prompts each planned touch and view,
// shows the live feedback, keeps a crash-safe journal in DIR/.record/ and
// writes the session atomically at the end. Private to touchcal_ros; no
// ROS header here, so that the tool and the tests need none.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/acquisition.h"
#include "touchcal/geometry.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

struct RecorderOptions {
  std::filesystem::path plan;
  std::filesystem::path output;  // the session folder DIR
  std::filesystem::path bag;     // "" = no raw bag
  bool resume = false;
  bool force = false;
  int views = 3;
  double timeout = 0;  // s without any message; 0 = none
  // Wall time a decision waits for late messages of other topics (a pose
  // stamped inside a press that arrives after its release), s.
  double grace = 1.0;
};

// ros::init (strips ROS remapping arguments such as __name:=x from argv);
// call before parsing the tool's own flags.
void InitRecorderNode(int* argc, char** argv);

// Runs the node until the plan's touches and options.views views are
// recorded (returns 0 with the session written), or a SIGINT / SIGTERM
// (returns 128 + the signal; the journal is kept and the resume command
// printed). Throws InputError (a bad plan or message, no master, --timeout
// without a message; the journal is kept) or OutputError (a refused output).
int RunRecorder(const RecorderOptions& options);

// The touch pedal's presses, taken one at a time with the importer's rules
// (acquisition.h): record-session's touches and autotouch's seed touches.
// A released press is settled once the arm has a pose stamped after the
// release (every reading inside it has arrived), or grace seconds of wall
// time after the release was first seen (messages arriving late).
class PressTaker {
 public:
  // The next press not used yet that has been released, or nullopt.
  std::optional<PedalPress> Pending(const std::vector<PedalEvent>& events,
                                    const RecordedStreams& streams,
                                    const std::string& topic) const;
  bool Settled(const PedalPress& press, const std::vector<StampedPose>& poses,
               double wall_now, double grace);
  // The pending press is used (taken, or ignored).
  void Use();
  size_t used() const { return used_; }

 private:
  size_t used_ = 0;
  std::optional<double> release_seen_;
};

// The journal's plan_fingerprint: FNV-1a 64 of PlanToYaml(plan).
std::string PlanFingerprint(const Plan& plan);

// ---- The journal, DIR/.record/journal.yaml (touchcal-record-journal/1).
struct JournalTouch {
  size_t slot = 0;  // index of the planned touch (plan order over all arms)
  std::string arm;
  Touch touch;
  bool kept_flagged = false;  // flagged and kept by the user
};
struct JournalView {
  // Relative to DIR/.record/; depth is a stereo pair's right frame
  // (right/NNN.png). The right intrinsics and T_left_right are not kept: a
  // resumed stereo recording takes them from the camera_infos again.
  std::string color, depth;
  double t = 0;  // colour stamp, s
  std::optional<Rigid3> arm_pose;
};
struct RecordJournal {
  std::string plan_fingerprint;  // of PlanToYaml(plan)
  std::optional<ColorIntrinsics> intrinsics;
  double depth_scale = 0.001;
  std::vector<JournalTouch> touches;  // in the order they were accepted
  std::vector<JournalView> views;
};
std::string JournalToYaml(const RecordJournal& journal);
// Throws InputError naming file and field.
RecordJournal JournalFromYaml(const std::string& yaml,
                              const std::string& file_for_errors);
RecordJournal LoadJournal(const std::filesystem::path& journal_file);

// The journal to resume (journal_file), checked to be of the plan (plan_fp,
// PlanFingerprint; plan_file names it in the error). Writes nothing.
RecordJournal LoadResumedJournal(const std::filesystem::path& journal_file,
                                 const std::string& plan_fp,
                                 const std::filesystem::path& plan_file);

// The journal of a recording into out (out/.record/journal.yaml, with
// .record/color/, depth/ and right/ created): with resume, the journal
// loaded and checked to be of the plan (plan_fp, PlanFingerprint); else a
// new one, out being absent, empty, or (with force) a session folder or an
// unfinished recording to replace. Throws InputError (no journal, another
// plan) or OutputError (a refused folder).
RecordJournal StartJournal(const std::filesystem::path& out,
                           const std::string& plan_fp,
                           const std::filesystem::path& plan_file, bool resume,
                           bool force);

}  // namespace touchcal
