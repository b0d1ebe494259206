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
  Rigid3 T_mount_tip;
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

 private:
  void AddTouches();
  void AddCamera();
  std::string MountName() const;  // "" for a fixed camera
  Rigid3 MountTip(const ViewObservations& view) const;
  double* CameraMountBlock();

  const Observations& obs_;
  const Calibration& seed_;
  RefineOptions options_;
  ceres::Problem problem_;

  std::map<std::string, PoseBlock> arm_poses_;  // T_board_<arm>
  PoseBlock camera_pose_{};  // T_board_camera or T_<arm>_tip_camera
  PoseBlock identity_pose_{0, 0, 0, 0, 0, 0, 1};
  bool has_camera_ = false;
  std::vector<std::array<double, 3>> dot_corrections_;
  std::array<double, 3> zero_correction_{0, 0, 0};
  std::map<size_t, std::array<double, 3>> depth_nuisance_;
  std::vector<DepthViewData> depth_views_;
  std::vector<ResidualEntry> entries_;
};

}  // namespace touchcal
