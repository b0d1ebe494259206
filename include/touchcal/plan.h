// A recording plan (touchcal-plan/1, docs/recording.md): what a ROS bag
// cannot hold. The board, the camera's mount and noise, the arms in the
// order they touch with the dots each touches, and the topic names. The
// bag importer (import-session --format rosbag) and the live recorder
// (record-session) read it; simulate-session --format rosbag writes one.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/session.h"

namespace touchcal {

// One planned touch: a dot id of the board, or the top point.
struct PlannedTouch {
  bool is_top = false;
  int dot = -1;
  std::string Name() const;  // "dot 3" or "top"
};

struct PlanArm {
  std::string name;
  double touch_sigma = 1.0e-3;  // 1-sigma per axis of one touch, m
  std::vector<PlannedTouch> dots;
};

// The topics of a recording; the defaults are the dVRK's and the RealSense
// ROS wrapper's.
struct PlanTopics {
  std::string color = "/camera/color/image_raw";
  std::string depth = "/camera/aligned_depth_to_color/image_raw";
  std::string camera_info = "/camera/color/camera_info";
  std::string touch_pedal = "/footpedals/coag";
  std::string view_pedal = "/footpedals/camera";
  // A stereo pair (the dVRK endoscope): the right eye's image and
  // camera_info; both empty for a single camera. A stereo plan has no depth
  // topic (depth empty).
  std::string right;
  std::string right_camera_info;
  bool IsStereo() const { return !right.empty(); }
  // The dVRK video pipeline's stereo endoscope, ROS 1 (jhu-dvrk/dvrk_video:
  // one gscam per eye in the namespaces <rig>/left and <rig>/right, e.g.
  // launch/jhu_daVinci_Si_video.launch views /<rig>/left/image_raw; rig
  // jhu_daVinci by default in the JHU launch files):
  // /jhu_daVinci/left/image_raw + /jhu_daVinci/left/camera_info and the
  // right equivalents; no depth topic. (Its ROS 2 launch files add a
  // camera/ level: /jhu_daVinci/left/camera/image_raw.)
  void UseDvrkStereo();
  std::map<std::string, std::string>
      arms;  // overrides; default /<ARM>/measured_cp
  std::string Arm(const std::string& arm) const;
};

struct PlanCamera {
  std::string name = "d435";
  std::string mount = "fixed";  // or the name of the arm carrying it
  double corner_sigma_px = 0.3;
  double subpixel = 0.08;   // stereo matching error, px
  double baseline = 0.050;  // m
};

struct Plan {
  std::string format = "touchcal-plan/1";
  std::string name;  // session name ("" = the caller's default)
  Board board;
  PlanCamera camera;
  std::vector<PlanArm> arms;
  PlanTopics topics;
  size_t NumTouches() const;
  const PlanArm* FindArm(const std::string& name) const;
};

// Parses and checks a plan; throws InputError naming file_for_errors and
// the field (a dot the board does not have, an arm named twice, a camera
// mount that is not one of the arms, a topic that is not a ROS name).
Plan PlanFromYaml(const std::string& yaml, const std::string& file_for_errors);
Plan LoadPlan(const std::filesystem::path& file);
std::string PlanToYaml(const Plan& plan);

// The plan a session was recorded with: its name, board, camera (mount,
// corner and depth noise), and each arm's touches in order as its dots.
Plan PlanForSession(const Session& session);

}  // namespace touchcal
