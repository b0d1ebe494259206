#include "touchcal/rig.h"

namespace touchcal {

const char* MountName(Mount mount) {
  switch (mount) {
    case Mount::kNoCamera:
      return "no-camera";
    case Mount::kFixedCamera:
      return "fixed-camera";
    case Mount::kCameraOnArm:
      return "camera-on-arm";
    case Mount::kTargetOnArm:
      return "target-on-arm";
  }
  return "?";
}

Rig Rig::Of(const Board& board, const std::optional<Camera>& camera,
            const std::string& camera_frame) {
  Rig rig;
  rig.camera_frame = camera_frame;
  if (!camera) return rig;
  // The session format allows one carrier at most (validated on load): the
  // board on an arm, or the camera on an arm.
  if (board.mount != "fixed") {
    rig.mount = Mount::kTargetOnArm;
    rig.carrier = board.mount;
  } else if (camera->mount != "fixed") {
    rig.mount = Mount::kCameraOnArm;
    rig.carrier = camera->mount;
  } else {
    rig.mount = Mount::kFixedCamera;
  }
  return rig;
}

std::string Rig::Reference() const {
  return mount == Mount::kTargetOnArm ? carrier : "board";
}

FramePair Rig::CameraFrames() const {
  switch (mount) {
    case Mount::kCameraOnArm:
      return {CarrierTip(), camera_frame};
    case Mount::kTargetOnArm:
      return {carrier, camera_frame};
    default:
      return {"board", camera_frame};
  }
}

std::optional<FramePair> Rig::FirstFrames() const {
  switch (mount) {
    case Mount::kCameraOnArm:
      return FramePair{"board", carrier};
    case Mount::kTargetOnArm:
      return FramePair{CarrierTip(), "board"};
    default:
      return std::nullopt;
  }
}

std::optional<Rigid3> Rig::First(const Calibration& calibration) const {
  const auto frames = FirstFrames();
  if (!frames) return Rigid3::Identity();
  const TransformEstimate* t = calibration.Find(frames->parent, frames->child);
  if (!t) return std::nullopt;
  // Target on an arm: the file holds T_<arm>_tip_board; First is its inverse.
  return mount == Mount::kTargetOnArm ? t->T_parent_child.inverse() : t->T_parent_child;
}

std::optional<Rigid3> Rig::Last(const Calibration& calibration) const {
  const FramePair frames = CameraFrames();
  const TransformEstimate* t = calibration.Find(frames.parent, frames.child);
  if (!t) return std::nullopt;
  return t->T_parent_child;
}

Rigid3 Rig::Link(const Rigid3& recorded_tip, const Vector6d& delta) const {
  if (!HasArmLink()) return Rigid3::Identity();
  const Rigid3 corrected = Perturb(recorded_tip, delta);
  return mount == Mount::kTargetOnArm ? corrected.inverse() : corrected;
}

Rigid3 Rig::CameraPose(const Rigid3& first, const std::optional<Rigid3>& recorded_tip,
                       const Vector6d& delta, const Rigid3& last) const {
  if (!HasArmLink()) return first * last;
  return first * Link(*recorded_tip, delta) * last;
}

std::optional<Rigid3> Rig::CameraPose(const Calibration& calibration,
                                      const ViewObservations& view,
                                      const Vector6d* delta) const {
  if (!HasCamera()) return std::nullopt;
  const auto first = First(calibration);
  const auto last = Last(calibration);
  if (!first || !last) return std::nullopt;
  if (HasArmLink() && !view.T_arm_tip) return std::nullopt;
  Vector6d d = Vector6d::Zero();
  if (delta) {
    d = *delta;
  } else {
    auto it = calibration.arm_pose_errors.find(view.view_index);
    if (it != calibration.arm_pose_errors.end()) d = it->second;
  }
  return CameraPose(*first, view.T_arm_tip, d, *last);
}

}  // namespace touchcal
