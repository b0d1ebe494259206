// The joint problem: parameter blocks, residual bookkeeping, and the steps
// Build -> Solve -> Covariance -> Result. Internal to the library (the public
// entry point is touchcal::Refine in include/touchcal/refine.h).
#pragma once

#include <ceres/ceres.h>

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "problems/camera_chain.h"
#include "problems/parameter_arena.h"
#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"
#include "touchcal/residuals.h"
#include "touchcal/rig.h"

namespace touchcal {

using PoseBlock = Block<7>;

// One group of residual blocks with how to name and read them.
struct ResidualEntry {
  ResidualKind kind = ResidualKind::kTouch;
  std::string what;  // e.g. "PSM1 dot 3", "view 2 corner 1"
  ceres::ResidualBlockId id = nullptr;
  int size = 0;
  double sigma = 1;       // to convert whitened residuals back to units
  double sigma_r = 1;     // target poses: the rotation part's sigma (rad)
  double unit_scale = 1;  // m -> mm (1000) or px (1)
  bool robust = false;
  // What the residual is of (for the per-element ResidualSet).
  int view = -1;   // camera terms
  int camera = 0;  // camera terms: 0 = the first camera, k = more_cameras[k-1]
  int index = 0;   // target point id or dot id
  Eigen::Vector2d detected = Eigen::Vector2d::Zero();  // pixel terms
  bool right_eye = false;  // pixel terms of a stereo camera's right image
  const ArmObservations* arm = nullptr;  // touches
  int touch_index = -1;
  double* arm_block = nullptr;  // touches: the arm's T_board_<arm> block
};

struct DepthViewData {
  size_t view = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> sigmas;
  MountLink link;
  double* delta = nullptr;            // the view's arm-pose error block
  double* nuisance = nullptr;         // the view's own [o, a, b]
  double* static_nuisance = nullptr;  // its camera pose's shared [o, a, b]
  double inflation = 1;               // sigmas = noise-model sigma * inflation
  // 1-sigma of the nuisance's prior [o, a, b] (view part + static part).
  std::array<double, 3> nuisance_sigma{0, 0, 0};
};

// The variance-component group of camera k's corners and dots (0 = the
// first camera): "pixel", then "pixel-1", "pixel-2", ... (each camera's
// pixel sigma is estimated on its own), and the factor on camera k's
// corner_sigma_px (RefineOptions::pixel_sigma_scale and
// more_pixel_sigma_scales).
inline std::string PixelGroup(int camera) {
  return camera <= 0 ? "pixel" : "pixel-" + std::to_string(camera);
}
inline double PixelSigmaScale(const RefineOptions& options, size_t camera) {
  if (camera == 0 || camera > options.more_pixel_sigma_scales.size())
    return options.pixel_sigma_scale;
  return options.more_pixel_sigma_scales[camera - 1];
}

class CalibrationProblem {
 public:
  CalibrationProblem(const Observations& obs, const Calibration& seed,
                     const RefineOptions& options);

  void Build();
  ceres::Solver::Summary Solve();
  // Fills covariances into result; false (with a message) if rank-deficient.
  bool ComputeCovariance(Calibration* result, std::string* message);
  Calibration Result() const;
  // Every residual at the current parameters, per element and per group
  // (the one residual model, include/touchcal/residuals.h).
  ResidualSet Residuals() const;
  // Holds the shared blocks (transforms, dot corrections, depth scale)
  // constant, so that
  // Solve() fits only the per-view blocks (arm-pose errors, depth nuisance).
  void HoldSharedBlocksConstant();
  // Tangent parameters of the full problem (as built, before any block was
  // held constant): the redundancy of the statistics.
  int NumModelParameters() const { return model_parameters_; }

  int NumTangentParameters() const;
  int NumResiduals() const;

  // Variance components at the current solution: per group ("pixel",
  // "arm-pose-t", "arm-pose-r", "target-pose-t", "target-pose-r", "touch")
  // the chi^2 of its whitened residuals and its
  // redundancy r_g = n_g - sum of the leverages of its rows (the diagonal of
  // J (J^T J)^-1 J^T), so that chi2_g / r_g estimates the factor by which
  // that group's sigma^2 is off. Robust weights are applied.
  struct VarianceComponent {
    double chi2 = 0;
    double redundancy = 0;
    int count = 0;
  };
  std::map<std::string, VarianceComponent> VarianceComponents();
  int NumArmPoseErrors() const {
    return static_cast<int>(arm_pose_errors_.size());
  }
  const Rig& rig() const { return rig_; }
  // The depth scale s of some camera is a free parameter of this problem.
  bool EstimatesDepthScale() const {
    for (const CameraPart& p : parts_)
      if (p.scale_free) return true;
    return false;
  }

 private:
  // One camera of the problem: its observations (obs_ itself for the first
  // camera, Observations::CameraSlice for the others), its rig and its own
  // blocks. The arms, the board's dot corrections, the board on an arm and
  // the views' arm-pose errors are shared by every camera.
  struct CameraPart {
    const Observations* obs = nullptr;
    Rig rig;
    // The chain's Last block (rig.h): T_board_camera, T_<arm>_tip_camera or
    // T_<arm>_camera.
    PoseBlock pose;
    bool has = false;  // the camera's blocks are in the problem
    // A stereo camera's T_left_right (frames camera <- camera_right):
    // fixed, or free under its stereo-calibration prior
    // (pose_prior_cost.h). Used when some view has right-eye observations.
    PoseBlock left_right;
    bool has_right = false;
    bool right_free = false;
    std::map<size_t, Block<3>> depth_nuisance;  // by view
    // Static depth field per camera pose group (only groups of >= 2 views).
    std::map<int, Block<3>> static_nuisance;
    std::map<size_t, int> static_group;     // view -> camera pose group
    std::map<int, int> static_group_views;  // group -> number of depth views
    Block<1> depth_scale;
    bool scale_free = false;
    std::vector<DepthViewData> depth_views;
  };

  void AddTouches();
  void AddCamera(size_t index);
  // Seeds T_left_right (the seed's camera <- camera_right, else the
  // session's stereo calibration) and adds its prior; false without right-eye
  // observations.
  bool AddRightEye(CameraPart& part);
  MountLink MountLinkOf(const Rig& rig, const ViewObservations& view) const;
  // The view's arm-pose error block (free with a prior) or the zero block.
  double* ArmPoseError(const Rig& rig, const ViewObservations& view);
  double* CameraMountBlock(const Rig& rig);
  const double* CameraMountBlock(const Rig& rig) const;
  // Groups the depth views by camera pose (static_group): a fixed camera
  // is one pose; an arm-carried camera one pose per distinct recorded tip
  // pose.
  void GroupDepthViewsByCameraPose(CameraPart& part);

  const Observations& obs_;
  const Calibration& seed_;
  RefineOptions options_;
  Rig rig_;
  int model_parameters_ = 0;
  // Every parameter block lives in arena_ (parameter_arena.h says why),
  // declared before the problem that points into it; the constructor
  // allocates the fixed blocks, Build the rest.
  ParameterArena arena_;
  ceres::Problem problem_;

  std::map<std::string, PoseBlock> arm_poses_;  // T_board_<arm>
  PoseBlock identity_pose_;                     // [0 0 0 0 0 0 1], constant
  // Board carried by an arm (eye-to-hand): the chain's First block,
  // T_board_<arm>_tip.
  PoseBlock board_tip_pose_;
  // The further cameras' observations (CameraSlice), then every camera's
  // part, the first camera first; both sized once in the constructor.
  std::vector<Observations> slices_;
  std::vector<CameraPart> parts_;
  std::vector<Block<3>> dot_corrections_;
  Block<3> zero_correction_;
  Block<3> zero_static_;
  std::map<size_t, Block<6>> arm_pose_errors_;  // by view
  Block<6> zero_delta_;
  std::vector<ResidualEntry> entries_;
};

}  // namespace touchcal
