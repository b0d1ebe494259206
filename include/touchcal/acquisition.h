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
// - Stereo (a plan with right topics, e.g. the dVRK endoscope): the right
//   frame plays the depth frame's part in the pairing; no depth.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>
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
  StampedImage() = default;
  StampedImage(double t_, cv::Mat image_, std::function<cv::Mat()> load_ = {})
      : t(t_), image(std::move(image_)), load(std::move(load_)) {}
  double t = 0;
  cv::Mat image;  // colour: CV_8UC3 BGR or CV_8UC1; depth: CV_16UC1
  // A bag reader's frame holds no pixels: load decodes them from the bag
  // (only for the frames that become views, so that the import's memory
  // does not grow with the bag's length; docs/robustness.md).
  std::function<cv::Mat()> load;
  // image, or what load decodes when image is empty.
  cv::Mat Pixels() const { return image.empty() && load ? load() : image; }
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
  // A stereo recording (plan.topics.right set): the right eye's frames, its
  // intrinsics and the right optical frame in the left's
  // (StereoFromProjection).
  std::vector<StampedImage> right;
  std::optional<ColorIntrinsics> right_intrinsics;
  std::optional<Rigid3> T_left_right;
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
  // A stereo camera: the right eye's image of each view (right/NNN.png).
  std::vector<cv::Mat> right;
};

// The rectification and projection of one eye, as a camera_info holds them
// (row-major R 3x3 and P 3x4).
struct EyeRectification {
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 12> P{};
};

// T_left_right of a stereo pair from its two camera_infos (ROS stereo
// convention, image_pipeline's StereoCameraModel): the rectified right camera
// sits at the left rectified one's x = B, y = By, with P_right[0][3] = -fx' B
// and P_right[1][3] = -fy' By (0 for a horizontal pair); P_left has no
// translation. The images touchcal stores are image_raw with the K and D of
// camera_info, i.e. the unrectified optical frames, and R maps an eye's
// unrectified frame into its rectified one (p_rect = R p_raw), so
//     T_left_right = (R_left^T R_right, R_left^T [B, By, 0]),
// which is the plain baseline (I, [B, 0, 0]) when both R are the identity
// (already rectified images). InputError naming source and the field
// (left_topic / right_topic ".P" or ".R"): a left P with a translation, a
// zero or non-finite baseline, a projection with fx' <= 0, an R that is not
// a rotation.
Rigid3 StereoFromProjection(const EyeRectification& left,
                            const EyeRectification& right,
                            const std::string& source,
                            const std::string& left_topic,
                            const std::string& right_topic);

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
// Index of the frame of frames nearest t within max_dt, or -1 (the last
// of equally near frames).
int NearestFrame(const std::vector<StampedImage>& frames, double t,
                 double max_dt);
// The same for frames in time order (as the bag readers leave them), in
// O(log n): AssembleSession pairs frames with it when they are in order.
int NearestFrameInOrder(const std::vector<StampedImage>& frames, double t,
                        double max_dt);

// The whole assembly; throws InputError naming streams.source and what is
// wrong (press counts list each press with its time and planned touch).
// A stereo plan (plan.topics.right set): each view pairs a left frame with
// the right frame nearest its stamp within max_pair_dt (in place of a depth
// frame); the camera gets the right eye (streams.right_intrinsics,
// T_left_right) and depth source none; left frames without a right partner
// are reported in the notes.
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
