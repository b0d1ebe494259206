// The one residual model (include/touchcal/residuals.h): the joint
// problem's own cost terms at a calibration's transforms.
#include "touchcal/residuals.h"

#include "problems/calibration_problem.h"
#include "touchcal/rig.h"

namespace touchcal {

const char* ResidualKindName(ResidualKind kind) {
  switch (kind) {
    case ResidualKind::kTouch:
      return "touch";
    case ResidualKind::kCorner:
      return "corner";
    case ResidualKind::kDot:
      return "dot";
    case ResidualKind::kDepth:
      return "depth";
    case ResidualKind::kDepthNuisance:
      return "depth-nuisance";
    case ResidualKind::kBoard:
      return "board";
    case ResidualKind::kArmPose:
      return "arm-pose";
    case ResidualKind::kDepthScale:
      return "depth-scale";
    case ResidualKind::kTargetPose:
      return "target-pose";
    case ResidualKind::kStereoPrior:
      return "stereo-prior";
  }
  return "?";
}

const ResidualGroup* ResidualSet::Group(const std::string& name) const {
  for (const auto& g : groups)
    if (g.name == name) return &g;
  return nullptr;
}

RefineOptions ResidualModel(const Observations& obs,
                            const Calibration& calibration,
                            const RefineOptions& base) {
  RefineOptions o = base;
  if (!calibration.noise) return o;
  const NoiseModel& m = *calibration.noise;
  if (obs.camera && obs.camera->corner_sigma_px > 0 &&
      m.model_corner_sigma_px > 0)
    o.pixel_sigma_scale = m.model_corner_sigma_px / obs.camera->corner_sigma_px;
  // A further camera that sees the board from one pose kept its declared
  // sigma (Refine); the file states no estimate of the others', which take
  // the first camera's factor.
  o.more_pixel_sigma_scales.clear();
  for (size_t k = 0; k < obs.more_cameras.size(); ++k)
    o.more_pixel_sigma_scales.push_back(
        Rig::Of(obs.CameraSlice(k)).HasArmLink() ? o.pixel_sigma_scale : 1.0);
  if (m.model_arm_pose_sigma_t > 0 && m.model_arm_pose_sigma_r > 0) {
    o.arm_pose_sigma_t = m.model_arm_pose_sigma_t;
    o.arm_pose_sigma_r = m.model_arm_pose_sigma_r;
  }
  if (m.model_target_pose_sigma_t > 0 && m.model_target_pose_sigma_r > 0) {
    o.target_pose_sigma_t = m.model_target_pose_sigma_t;
    o.target_pose_sigma_r = m.model_target_pose_sigma_r;
  }
  return o;
}

ResidualSet EvaluateResiduals(const Observations& obs,
                              const Calibration& calibration,
                              const RefineOptions& options) {
  RefineOptions o = options;
  if (o.max_iterations <= 0) o.max_iterations = 100;
  CalibrationProblem problem(obs, calibration, o);
  problem.Build();
  // The per-view blocks at the calibration's transforms: for a refined
  // result the refinement's own values (the joint minimum is a minimum over
  // them too), for any other method the best they can be.
  problem.HoldSharedBlocksConstant();
  problem.Solve();
  return problem.Residuals();
}

ResidualSet EvaluateResiduals(const Observations& obs,
                              const Calibration& calibration) {
  return EvaluateResiduals(obs, calibration, ResidualModel(obs, calibration));
}

}  // namespace touchcal
