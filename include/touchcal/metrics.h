// Accuracy metrics shared by tests, compare-calibrations and the studies.
#pragma once

#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"

namespace touchcal {

// The workspace of the paper's checks, board frame: points within 50 mm of
// the board origin (horizontal radius), 0-50 mm above it, on a 10 mm grid.
std::vector<Eigen::Vector3d> WorkspacePoints(double radius = 0.050,
                                             double height = 0.050,
                                             double step = 0.010);

// Point-transfer error of an estimated T_a_b against the true one: points of
// the workspace (board frame) are expressed in frame b with the truth, then
// mapped into a by both; RMS and max of the distance (m).
struct TransferError {
  double rms = 0;
  double max = 0;
};
TransferError PointTransferError(const Rigid3& T_a_b_estimated,
                                 const Rigid3& T_a_b_true,
                                 const Rigid3& T_b_board_true,
                                 const std::vector<Eigen::Vector3d>& workspace);

// RMS over the workspace predicted by a covariance of T_a_b (same
// convention as geometry.h): sqrt(mean_x trace(J_x Sigma J_x^T)).
double PredictedTransferRms(const Rigid3& T_a_b, const Matrix6d& cov_a_b,
                            const Rigid3& T_b_board,
                            const std::vector<Eigen::Vector3d>& workspace);

// T_a_b between two tools of a calibration with a common parent (e.g.
// board -> PSM1, board -> PSM2 gives PSM1 <- PSM2 ... a = first, b = second),
// looked up in transforms or relative_transforms. Throws CalibrationError
// when absent.
Rigid3 RelativeTransform(const Calibration& calibration, const std::string& a,
                         const std::string& b);

// Normalised estimation error squared: d^T Sigma^-1 d with d = BoxMinus(true,
// estimated).
double Nees(const Rigid3& T_true, const Rigid3& T_estimated, const Matrix6d& cov);

}  // namespace touchcal
