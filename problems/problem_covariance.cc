// Covariance extraction of the joint problem: the tangent-space covariance
// of every pose block (the file's convention, geometry.h), converted to the
// transforms as the file writes them, and the relative transforms between
// board-parented tools with their cross-covariances.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "problems/calibration_problem.h"

namespace touchcal {

namespace {

// Names a tangent direction of a pose block for rank messages.
std::string DirectionName(const std::string& parent, const std::string& child,
                          int k) {
  static const char* kAxes[] = {"x", "y", "z"};
  std::string frame = parent == "board" ? "the board" : parent;
  if (k < 3)
    return "translation of " + child + " along " + frame + " " + kAxes[k];
  if (parent == "board" && k == 5)
    return "rotation of " + child + " about the board normal";
  return "rotation of " + child + " about " + frame + " " + kAxes[k - 3];
}

}  // namespace

bool CalibrationProblem::ComputeCovariance(Calibration* result,
                                           std::string* message) {
  // Pose blocks in output order.
  struct Named {
    std::string parent, child;
    double* block;
  };
  std::vector<Named> poses;
  for (auto& [name, block] : arm_poses_)
    if (problem_.HasParameterBlock(block.data()))
      poses.push_back({"board", name, block.data()});
  CameraPart& first = parts_[0];
  if (first.has) {
    const FramePair last = first.rig.CameraFrames();
    poses.push_back({last.parent, last.child, first.pose.data()});
  }
  // The block is T_board_<arm>_tip; its covariance is converted to that of
  // T_<arm>_tip_board below.
  if (rig_.mount == Mount::kTargetOnArm && first.has)
    poses.push_back({"board", rig_.CarrierTip(), board_tip_pose_.data()});
  if (first.has_right && first.right_free) {
    const FramePair right = first.rig.RightEyeFrames();
    poses.push_back({right.parent, right.child, first.left_right.data()});
  }
  // The further cameras' poses and stereo extrinsics.
  for (size_t k = 1; k < parts_.size(); ++k) {
    CameraPart& part = parts_[k];
    if (!part.has) continue;
    const FramePair last = part.rig.CameraFrames();
    poses.push_back({last.parent, last.child, part.pose.data()});
    if (part.has_right && part.right_free) {
      const FramePair right = part.rig.RightEyeFrames();
      poses.push_back({right.parent, right.child, part.left_right.data()});
    }
  }
  if (poses.empty()) return true;

  // Ceres' dense SVD (Eigen's JacobiSVD) does not survive NaN or infinite
  // entries (it crashed on a calibration with the camera behind the board):
  // the residuals and the Jacobian must be finite before any covariance.
  {
    double cost = 0;
    std::vector<double> residuals;
    ceres::CRSMatrix crs;
    problem_.Evaluate(ceres::Problem::EvaluateOptions(), &cost, &residuals,
                      nullptr, &crs);
    auto finite = [](double v) { return std::isfinite(v); };
    if (!std::isfinite(cost) ||
        !std::all_of(residuals.begin(), residuals.end(), finite) ||
        !std::all_of(crs.values.begin(), crs.values.end(), finite)) {
      *message =
          "covariance not computed: the residuals or their derivatives are not "
          "finite at this "
          "calibration (a point behind the camera, or non-finite inputs)";
      return false;
    }
  }
  ceres::Covariance::Options co;
  co.null_space_rank = 0;
  co.min_reciprocal_condition_number = 1e-14;
  co.apply_loss_function = true;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = i; j < poses.size(); ++j)
      pairs.push_back({poses[i].block, poses[j].block});
  // The depth scale's marginal variance (its coupling to the camera pose is
  // in the pose covariances: s is a parameter of the same problem).
  for (const CameraPart& part : parts_)
    if (part.scale_free)
      pairs.push_back({part.depth_scale.data(), part.depth_scale.data()});
  // Dense SVD (pseudo-inverse with a condition threshold) is cubic in the
  // number of parameters; with many views a sparse QR is tried first, and
  // the SVD, which also names a weak direction, decides when it fails.
  std::unique_ptr<ceres::Covariance> covariance;
  bool ok = false;
  if (NumTangentParameters() > 150) {
    co.algorithm_type = ceres::SPARSE_QR;
    covariance = std::make_unique<ceres::Covariance>(co);
    ok = covariance->Compute(pairs, &problem_);
  }
  if (!ok) {
    co.algorithm_type = ceres::DENSE_SVD;
    covariance = std::make_unique<ceres::Covariance>(co);
    ok = covariance->Compute(pairs, &problem_);
  }
  if (!ok) {
    // Name the weak direction from the information matrix of the poses.
    ceres::Problem::EvaluateOptions eo;
    for (const auto& p : poses) eo.parameter_blocks.push_back(p.block);
    for (CameraPart& part : parts_)
      for (auto& [i, nu] : part.depth_nuisance)
        if (problem_.HasParameterBlock(nu.data()) &&
            !problem_.IsParameterBlockConstant(nu.data()))
          eo.parameter_blocks.push_back(nu.data());
    for (auto& c : dot_corrections_)
      if (problem_.HasParameterBlock(c.data()) &&
          !problem_.IsParameterBlockConstant(c.data()))
        eo.parameter_blocks.push_back(c.data());
    for (CameraPart& part : parts_) {
      for (auto& [g, nu] : part.static_nuisance)
        eo.parameter_blocks.push_back(nu.data());
      if (part.scale_free)
        eo.parameter_blocks.push_back(part.depth_scale.data());
    }
    ceres::CRSMatrix crs;
    problem_.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r)
      for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k)
        J(r, crs.cols[k]) = crs.values[k];
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(J.transpose() * J);
    const Eigen::VectorXd v = eig.eigenvectors().col(0);
    int best = 0;
    v.head(6 * poses.size()).cwiseAbs().maxCoeff(&best);
    std::ostringstream os;
    os << "covariance is rank-deficient: the data do not determine the "
       << DirectionName(poses[best / 6].parent, poses[best / 6].child, best % 6)
       << " (smallest eigenvalue of the information " << eig.eigenvalues()[0]
       << ")";
    *message = os.str();
    return false;
  }
  for (size_t k = 0; k < parts_.size(); ++k) {
    if (!parts_[k].scale_free) continue;
    const double* scale = parts_[k].depth_scale.data();
    double var = 0;
    covariance->GetCovarianceBlock(scale, scale, &var);
    const DepthScale d{scale[0], std::sqrt(std::max(var, 0.0))};
    if (k == 0)
      result->depth_scale = d;
    else
      result->camera_depth_scales[parts_[k].obs->camera->name] = d;
  }
  std::vector<Matrix6d> cov(poses.size() * poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = i; j < poses.size(); ++j) {
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> C;
      covariance->GetCovarianceBlockInTangentSpace(poses[i].block,
                                                   poses[j].block, C.data());
      cov[i * poses.size() + j] = C;
      cov[j * poses.size() + i] = C.transpose();
    }
  // The joint covariance of the blocks, with their cross-covariances (in
  // memory only; e.g. the bound of a camera<->arm transfer through the
  // hand-eye and the arm bases, src/analysis/study.cc).
  {
    PoseJointCovariance joint;
    const size_t n = poses.size();
    joint.covariance.resize(6 * n, 6 * n);
    for (size_t i = 0; i < n; ++i) {
      joint.poses.push_back({poses[i].parent, poses[i].child});
      for (size_t j = 0; j < n; ++j)
        joint.covariance.block<6, 6>(6 * i, 6 * j) = cov[i * n + j];
    }
    result->joint_covariance = std::move(joint);
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    for (auto& t : result->transforms) {
      if (t.parent == poses[i].parent && t.child == poses[i].child)
        t.covariance = cov[i * poses.size() + i];
      if (t.parent == poses[i].child &&
          t.child == poses[i].parent)  // inverted block
        t.covariance = InverseCovariance(BlockToPose(poses[i].block),
                                         cov[i * poses.size() + i]);
    }
  }
  if (rig_.mount == Mount::kTargetOnArm)
    return true;  // no board-parented tools to relate
  // Relative transforms between every pair of board-parented tools:
  // T_a_b = T_board_a^-1 * T_board_b, with the cross-covariances.
  result->relative_transforms.clear();
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = 0; j < poses.size(); ++j) {
      if (i == j || poses[i].parent != "board" || poses[j].parent != "board")
        continue;
      const Rigid3 T_board_a = BlockToPose(poses[i].block);
      const Rigid3 T_board_b = BlockToPose(poses[j].block);
      const Rigid3 T_a_board = T_board_a.inverse();
      Matrix6d J_inv_part, J_b;
      ComposeJacobians(T_a_board, T_board_b, &J_inv_part, &J_b);
      const Matrix6d J_a = J_inv_part * InverseJacobian(T_board_a);
      const Matrix6d C = J_a * cov[i * poses.size() + i] * J_a.transpose() +
                         J_b * cov[j * poses.size() + j] * J_b.transpose() +
                         J_a * cov[i * poses.size() + j] * J_b.transpose() +
                         J_b * cov[j * poses.size() + i] * J_a.transpose();
      TransformEstimate rel;
      rel.parent = poses[i].child;
      rel.child = poses[j].child;
      rel.T_parent_child = T_a_board * T_board_b;
      rel.covariance = C;
      result->relative_transforms.push_back(rel);
    }
  return true;
}

}  // namespace touchcal
