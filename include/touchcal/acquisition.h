// From recorded streams to a session (docs/recording.md): the rules that
// turn arm poses, pedal presses and camera frames into touches and views.
// One implementation for the bag importer (src/ros/bag_import.cc) and the
// live recorder (tools/record_session.cc); no ROS here, so that the rules
// are tested without a bag.
//
// - Touch pedal: one press->release interval is one touch, assigned to the
//   plan's arms and dots in order; every pose message of that arm stamped
//   inside [press, release] is one reading.
// - View pedal: each press selects the first colour frame stamped at or
//   after it that has a depth frame within max_pair_dt. An arm-mounted
//   camera's carrier pose is interpolated at the colour stamp; a nearest
//   pose farther than max_pose_dt is an error.
// - No view press: a fixed camera takes options.views frame pairs evenly
//   spread; an arm-mounted camera is an error.
#pragma once

#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

struct StampedPose {
  double t = 0;  // s
  Rigid3 T;      // T_<arm>_<arm>_tip
};

struct PedalEvent {
  double t = 0;
  bool pressed = false;
};

struct StampedImage {
  double t = 0;
  cv::Mat image;  // colour: CV_8UC3 BGR or CV_8UC1; depth: CV_16UC1
};

// Everything a recording holds, in time order within each stream. Topic
// names are those of the plan (for messages).
struct RecordedStreams {
  std::string source;  // the bag (or "live") for messages
  double start = 0;    // time of the first message, for relative times
  std::map<std::string, std::vector<StampedPose>> arm_poses;  // by arm
  std::vector<PedalEvent> touch_pedal, view_pedal;
  std::vector<StampedImage> color, depth;
  double depth_scale = 0.001;  // metres per depth unit
  std::optional<ColorIntrinsics> intrinsics;
  std::vector<std::string> notes;  // what the reader decided
};

struct AcquireOptions {
  int views = 3;               // fixed camera without view presses
  double max_pair_dt = 0.020;  // colour-depth pairing, s
  double max_pose_dt = 0.020;  // carrier pose to colour stamp, s
};

struct PedalPress {
  double press = 0, release = 0;
};

// A session with its images, before it is written.
struct AcquiredSession {
  Session session;  // views name color/NNN.png and depth/NNN.png
  std::vector<cv::Mat> color, depth;
  std::vector<std::string> notes;
};

// The press->release intervals of a pedal (repeated presses without a
// release count once, a release without a press is ignored); a press never
// released is an InputError naming topic and time.
std::vector<PedalPress> PedalPresses(const std::vector<PedalEvent>& events,
                                     const RecordedStreams& streams,
                                     const std::string& topic);

// The readings of poses stamped inside [press.press, press.release].
std::vector<Eigen::Vector3d> ReadingsInside(
    const std::vector<StampedPose>& poses, const PedalPress& press);

// The pose at t: exact at a message's stamp, lerp + slerp between the two
// messages around t when both are within max_dt, else the nearest one
// within max_dt; nullopt when the nearest is farther (or none).
std::optional<Rigid3> PoseAt(const std::vector<StampedPose>& poses, double t,
                             double max_dt);

// Index of the depth frame nearest t within max_dt, or -1.
int NearestDepth(const RecordedStreams& streams, double t, double max_dt);

// The whole assembly; throws InputError naming streams.source and what is
// wrong (press counts list each press with its time and planned touch).
AcquiredSession AssembleSession(const Plan& plan,
                                const RecordedStreams& streams,
                                const AcquireOptions& options = {});

// "t = 12.345 s" relative to streams.start.
std::string RelativeTime(const RecordedStreams& streams, double t);

// Writes session.yaml, color/NNN.png and depth/NNN.png into output through
// a temporary folder renamed at the end (nothing is left on failure); an
// existing non-empty output needs overwrite, and then only a touchcal
// session folder is replaced. Returns the session loaded back.
Session WriteAcquiredSession(const AcquiredSession& acquired,
                             const std::filesystem::path& output,
                             bool overwrite);

}  // namespace touchcal
