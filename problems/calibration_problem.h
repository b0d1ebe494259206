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
#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"

namespace touchcal {

using PoseBlock = std::array<double, 7>;

// One group of residual blocks with how to name and read them.
struct ResidualEntry {
  std::string group;  // "touch", "corner", "dot", "depth", "prior"
  std::string what;   // e.g. "PSM1 dot 3", "view 2 corner 1"
  ceres::ResidualBlockId id = nullptr;
  int size = 0;
  double sigma = 1;   // to convert whitened residuals back to units
  double unit_scale = 1;  // m -> mm (1000) or px (1)
  bool robust = false;
};

struct DepthViewData {
  size_t view = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> sigmas;
  MountLink link;
  double* delta = nullptr;  // the view's arm-pose error block
  double inflation = 1;  // sigmas = noise-model sigma * inflation
};

class CalibrationProblem {
 public:
  CalibrationProblem(const Observations& obs, const Calibration& seed,
                     const RefineOptions& options);

  void Build();
  ceres::Solver::Summary Solve();
  // Fills covariances into result; false (with a message) if rank-deficient.
  bool ComputeCovariance(Calibration* result, std::string* message);
  Calibration Result() const;
  void ResidualStatistics(Calibration* result) const;

  int NumTangentParameters() const;
  int NumResiduals() const;

  // Variance components at the current solution: per group ("pixel",
  // "arm-pose-t", "arm-pose-r") the chi^2 of its whitened residuals and its
  // redundancy r_g = n_g - sum of the leverages of its rows (the diagonal of
  // J (J^T J)^-1 J^T), so that chi2_g / r_g estimates the factor by which
  // that group's sigma^2 is off. Robust weights are applied.
  struct VarianceComponent {
    double chi2 = 0;
    double redundancy = 0;
    int count = 0;
  };
  std::map<std::string, VarianceComponent> VarianceComponents();
  int NumArmPoseErrors() const { return static_cast<int>(arm_pose_errors_.size()); }

 private:
  void AddTouches();
  void AddCamera();
  std::string MountName() const;  // "" for a fixed camera
  MountLink MountLinkOf(const ViewObservations& view) const;
  // The view's arm-pose error block (free with a prior) or the zero block.
  double* ArmPoseError(const ViewObservations& view);
  double* CameraMountBlock();
  const double* CameraMountBlock() const;

  const Observations& obs_;
  const Calibration& seed_;
  RefineOptions options_;
  ceres::Problem problem_;

  std::map<std::string, PoseBlock> arm_poses_;  // T_board_<arm>
  PoseBlock camera_pose_{};  // T_board_camera or T_<arm>_tip_camera
  PoseBlock identity_pose_{0, 0, 0, 0, 0, 0, 1};
  // Board carried by an arm (eye-to-hand): the chain's first block is
  // T_board_<arm>_tip, and camera_pose_ is T_<arm>_camera.
  bool target_on_arm_ = false;
  PoseBlock board_tip_pose_{0, 0, 0, 0, 0, 0, 1};
  bool has_camera_ = false;
  std::vector<std::array<double, 3>> dot_corrections_;
  std::array<double, 3> zero_correction_{0, 0, 0};
  std::map<size_t, std::array<double, 3>> depth_nuisance_;
  std::map<size_t, std::array<double, 6>> arm_pose_errors_;  // by view
  std::array<double, 6> zero_delta_{0, 0, 0, 0, 0, 0};
  std::vector<DepthViewData> depth_views_;
  std::vector<ResidualEntry> entries_;
};

}  // namespace touchcal
