// The rig of a session, decided once: how the camera and the board are
// mounted, which arm carries one of them, the names of the frames, and the
// camera pose of every view. Every part of touchcal that needs the mount
// (closed form, the joint problem, covariance extraction, compare, report,
// exports) asks this type instead of re-reading strings of the session.
//
// The camera pose of view i is one chain in every mount:
//     T_board_camera(i) = First * Link(i) * Last
//   fixed camera:   First = I,                 Link = I,                 Last =
//   T_board_camera camera on arm:  First = T_board_<arm>,     Link =
//   T_<arm>_<arm>_tip(i), Last = T_<arm>_tip_camera target on arm:  First =
//   T_board_<arm>_tip, Link = T_<arm>_<arm>_tip(i)^-1, Last = T_<arm>_camera
// where T_<arm>_<arm>_tip(i) is the recorded tip pose corrected by the view's
// arm-pose error delta = [dt, r] (geometry.h convention, arm base frame:
// R = Exp(r) R_recorded, t = t_recorded + dt).
#pragma once

#include <optional>
#include <string>
#include <utility>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {

enum class Mount {
  kNoCamera,     // touches only
  kFixedCamera,  // camera and board fixed
  kCameraOnArm,  // eye-in-hand: the camera rides on an arm (e.g. the ECM)
  kTargetOnArm,  // eye-to-hand: the board rides on an arm's tip
};

// "no-camera", "fixed-camera", "camera-on-arm", "target-on-arm".
const char* MountName(Mount mount);

// A (parent, child) frame pair of a calibration transform.
struct FramePair {
  std::string parent;
  std::string child;
};

struct Rig {
  Mount mount = Mount::kNoCamera;
  std::string carrier;  // the arm that carries the camera or the board
  // The camera's frame in calibrations: "camera" for the first (or only)
  // camera, its name for the further cameras of a session
  // (Observations::camera_frame).
  std::string camera_frame = "camera";

  static Rig Of(const Board& board, const std::optional<Camera>& camera,
                const std::string& camera_frame = "camera");
  static Rig Of(const Session& session) {
    return Of(session.board, session.camera);
  }
  static Rig Of(const Observations& obs) {
    return Of(obs.board, obs.camera, obs.camera_frame);
  }

  bool HasCamera() const { return mount != Mount::kNoCamera; }
  // Views carry the carrier's recorded tip pose (camera or board on an arm).
  bool HasArmLink() const {
    return mount == Mount::kCameraOnArm || mount == Mount::kTargetOnArm;
  }
  std::string CarrierTip() const { return carrier + "_tip"; }
  // The frame that calibrations are expressed in: "board", or the carrier's
  // base frame when the board moves with it.
  std::string Reference() const;

  // The calibration transform that holds Last: board<-camera,
  // <arm>_tip<-camera or <arm><-camera.
  FramePair CameraFrames() const;
  // The calibration transform that holds First (as written to files):
  // board<-<arm> (camera on arm) or <arm>_tip<-board (target on arm, whose
  // inverse is First); none for a fixed camera.
  std::optional<FramePair> FirstFrames() const;
  // A stereo camera's T_left_right: camera <- camera_right (or <name> <-
  // <name>_right for a further camera).
  FramePair RightEyeFrames() const {
    return {camera_frame, camera_frame + "_right"};
  }

  // First and Last from a calibration; empty when it lacks them.
  std::optional<Rigid3> First(const Calibration& calibration) const;
  std::optional<Rigid3> Last(const Calibration& calibration) const;
  // Link(i) from the recorded tip pose and the view's arm-pose error.
  Rigid3 Link(const Rigid3& recorded_tip, const Vector6d& delta) const;

  // T_board_camera = First * Link * Last (recorded_tip unused when fixed).
  Rigid3 CameraPose(const Rigid3& first,
                    const std::optional<Rigid3>& recorded_tip,
                    const Vector6d& delta, const Rigid3& last) const;
  // T_board_camera of a view under a calibration, with the calibration's
  // solved arm-pose error of that view (Calibration::arm_pose_errors) unless
  // delta is given. Empty when a transform of the chain or the view's tip
  // pose is missing.
  std::optional<Rigid3> CameraPose(const Calibration& calibration,
                                   const ViewObservations& view,
                                   const Vector6d* delta = nullptr) const;
};

}  // namespace touchcal
