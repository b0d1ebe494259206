// The joint refinement (see problems/calibration_problem.h and the cost
// headers under problems/ for the maths of each term).
#include "touchcal/refine.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <cmath>
#include <sstream>

#include "problems/arm_pose_prior_cost.h"
#include "problems/calibration_problem.h"
#include "problems/depth_nuisance_prior_cost.h"
#include "problems/depth_plane_cost.h"
#include "problems/dot_tolerance_cost.h"
#include "problems/pose_manifold.h"
#include "problems/reprojection_cost.h"
#include "problems/touch_cost.h"
#include "touchcal/errors.h"

namespace touchcal {

namespace {

constexpr double kMetresToMm = 1000.0;

PinholeModel ModelOf(const Camera& camera) {
  const auto& c = camera.color;
  return PinholeModel{c.fx,           c.fy,           c.cx,
                      c.cy,           c.distortion[0], c.distortion[1],
                      c.distortion[2], c.distortion[3], c.distortion[4]};
}

ceres::LossFunction* MakeLoss(const RefineOptions& options) {
  if (options.loss == "none") return nullptr;
  // Whitened residuals: the scale is in sigmas. Ceres' losses act on the
  // squared norm of a residual block, so a is the block's norm threshold.
  const double a = options.loss_scale_sigmas;
  if (options.loss == "huber") return new ceres::HuberLoss(a);
  if (options.loss == "cauchy") return new ceres::CauchyLoss(a);
  if (options.loss == "soft-l1") return new ceres::SoftLOneLoss(a);
  throw InputError("(options)", "loss",
                   "unknown robust loss '" + options.loss +
                       "': expected huber, cauchy, soft-l1 or none");
}

}  // namespace

CalibrationProblem::CalibrationProblem(const Observations& obs,
                                       const Calibration& seed,
                                       const RefineOptions& options)
    : obs_(obs), seed_(seed), options_(options) {}

std::string CalibrationProblem::MountName() const {
  if (!obs_.camera || obs_.camera->IsFixed()) return "";
  return obs_.camera->mount;
}

MountLink CalibrationProblem::MountLinkOf(const ViewObservations& view) const {
  if (MountName().empty() && !target_on_arm_) return MountLink{};
  if (!view.T_arm_tip)
    throw InputError("session.yaml", "views[" + std::to_string(view.view_index) + "].arm_pose",
                     "a camera or board on an arm needs the tip pose of every view");
  // Board on the arm: T_board_camera = T_board_tip * T_tip_arm(i) * T_arm_camera.
  return MountLink{*view.T_arm_tip, target_on_arm_};
}

double* CalibrationProblem::ArmPoseError(const ViewObservations& view) {
  if ((MountName().empty() && !target_on_arm_) || !view.T_arm_tip ||
      !(options_.arm_pose_sigma_t > 0 && options_.arm_pose_sigma_r > 0))
    return zero_delta_.data();
  auto it = arm_pose_errors_.find(view.view_index);
  if (it != arm_pose_errors_.end()) return it->second.data();
  auto& delta = arm_pose_errors_[view.view_index];
  delta = {0, 0, 0, 0, 0, 0};
  ResidualEntry e;
  e.group = "arm-pose";
  e.what = "view " + std::to_string(view.view_index) + " arm pose error";
  e.size = 6;
  e.id = problem_.AddResidualBlock(
      ArmPosePriorCost::Create(options_.arm_pose_sigma_t, options_.arm_pose_sigma_r),
      MakeLoss(options_), delta.data());
  e.robust = options_.loss != "none";
  entries_.push_back(e);
  return delta.data();
}

const double* CalibrationProblem::CameraMountBlock() const {
  return const_cast<CalibrationProblem*>(this)->CameraMountBlock();
}

double* CalibrationProblem::CameraMountBlock() {
  if (target_on_arm_) return board_tip_pose_.data();
  const std::string mount = MountName();
  if (mount.empty()) return identity_pose_.data();
  auto it = arm_poses_.find(mount);
  if (it == arm_poses_.end())
    throw CalibrationError("the camera rides on arm '" + mount +
                           "', but that arm has no calibrated base (it needs at least 3 "
                           "touched dots)");
  return it->second.data();
}

void CalibrationProblem::Build() {
  // Arm bases from the seed.
  for (const auto& arm : obs_.arms) {
    const auto* est = seed_.Find("board", arm.name);
    if (!est) continue;
    PoseBlock& block = arm_poses_[arm.name];
    PoseToBlock(est->T_parent_child, block.data());
  }
  // Dot corrections, seeded from the seed's when present.
  dot_corrections_.assign(obs_.board.dots.size(), {0, 0, 0});
  for (size_t i = 0; i < obs_.board.dots.size(); ++i) {
    auto it = seed_.dot_corrections.find(obs_.board.dots[i].id);
    if (it != seed_.dot_corrections.end())
      for (int k = 0; k < 3; ++k) dot_corrections_[i][k] = it->second[k];
  }

  AddTouches();
  AddCamera();

  // One manifold instance serves every pose block; the problem owns it.
  auto* pose_manifold = new PoseManifold();
  bool used = false;
  for (auto& [name, block] : arm_poses_) {
    if (!problem_.HasParameterBlock(block.data())) continue;
    problem_.SetManifold(block.data(), pose_manifold);
    used = true;
  }
  if (has_camera_ && problem_.HasParameterBlock(camera_pose_.data())) {
    problem_.SetManifold(camera_pose_.data(), pose_manifold);
    used = true;
  }
  if (target_on_arm_ && problem_.HasParameterBlock(board_tip_pose_.data())) {
    problem_.SetManifold(board_tip_pose_.data(), pose_manifold);
    used = true;
  }
  if (problem_.HasParameterBlock(identity_pose_.data())) {
    problem_.SetManifold(identity_pose_.data(), pose_manifold);
    used = true;
  }
  if (!used) delete pose_manifold;
  if (problem_.HasParameterBlock(identity_pose_.data()))
    problem_.SetParameterBlockConstant(identity_pose_.data());
  if (problem_.HasParameterBlock(zero_correction_.data()))
    problem_.SetParameterBlockConstant(zero_correction_.data());
  if (problem_.HasParameterBlock(zero_delta_.data()))
    problem_.SetParameterBlockConstant(zero_delta_.data());

  // Board tolerance priors (and the gauge).
  for (size_t i = 0; i < dot_corrections_.size(); ++i) {
    double* c = dot_corrections_[i].data();
    if (!problem_.HasParameterBlock(c)) continue;
    if (!options_.estimate_dot_corrections) {
      problem_.SetParameterBlockConstant(c);
      continue;
    }
    ResidualEntry e;
    e.group = "board";
    e.what = "dot " + std::to_string(obs_.board.dots[i].id) + " tolerance";
    e.size = 3;
    e.id = problem_.AddResidualBlock(
        DotToleranceCost::Create(obs_.board.tolerance.in_plane,
                                 obs_.board.tolerance.flatness),
        nullptr, c);
    entries_.push_back(e);
  }
}

void CalibrationProblem::AddTouches() {
  for (const auto& arm : obs_.arms) {
    auto it = arm_poses_.find(arm.name);
    if (it == arm_poses_.end()) continue;
    for (const auto& touch : arm.touches) {
      Eigen::Vector3d nominal;
      double* correction = zero_correction_.data();
      std::string what = arm.name;
      if (touch.is_top) {
        if (!obs_.board.top || !obs_.board.top->xyz) continue;  // orients only
        nominal = *obs_.board.top->xyz;
        what += " top";
      } else {
        nominal = obs_.board.dots[touch.dot_index].xyz;
        correction = dot_corrections_[touch.dot_index].data();
        what += " dot " + std::to_string(obs_.board.dots[touch.dot_index].id);
      }
      ResidualEntry e;
      e.group = "touch";
      e.what = what;
      e.size = 3;
      e.sigma = arm.touch_sigma;
      e.unit_scale = kMetresToMm;
      e.robust = options_.loss != "none";
      e.id = problem_.AddResidualBlock(
          TouchCost::Create(touch.p_in_arm, nominal, arm.touch_sigma), MakeLoss(options_),
          it->second.data(), correction);
      entries_.push_back(e);
    }
  }
}

void CalibrationProblem::AddCamera() {
  if (!obs_.camera) return;
  const Camera& camera = *obs_.camera;
  const std::string mount = MountName();
  target_on_arm_ = obs_.board.mount != "fixed";
  const std::string carrier = obs_.board.mount;
  const TransformEstimate* est =
      target_on_arm_  ? seed_.Find(carrier, "camera")
      : mount.empty() ? seed_.Find("board", "camera")
                      : seed_.Find(mount + "_tip", "camera");
  if (!est) return;
  if (obs_.NumViewsWithMarker() == 0) return;
  if (target_on_arm_) {
    const TransformEstimate* tip_board = seed_.Find(carrier + "_tip", "board");
    if (!tip_board) return;
    PoseToBlock(tip_board->T_parent_child.inverse(), board_tip_pose_.data());
  }
  PoseToBlock(est->T_parent_child, camera_pose_.data());
  has_camera_ = true;
  double* mount_block = CameraMountBlock();
  const PinholeModel model = ModelOf(camera);
  const bool marker = obs_.board.target.IsMarker();

  for (const auto& view : obs_.views) {
    if (!view.marker_found) continue;
    if ((target_on_arm_ || !mount.empty()) && !view.T_arm_tip) continue;
    const MountLink link = MountLinkOf(view);
    double* delta = ArmPoseError(view);
    const double pixel_sigma = camera.corner_sigma_px * options_.pixel_sigma_scale;
    const std::string vname = "view " + std::to_string(view.view_index);
    if (options_.use_corners) {
      for (const TargetPoint& point : ImagePoints(obs_.board, view)) {
        ResidualEntry e;
        e.group = "corner";
        e.what = vname + (marker ? " corner " : " point ") + std::to_string(point.id);
        e.size = 2;
        e.sigma = pixel_sigma;
        e.robust = options_.loss != "none";
        e.id = problem_.AddResidualBlock(
            ReprojectionCost::Create(point.px, point.p_board, model, link, pixel_sigma),
            MakeLoss(options_), mount_block, camera_pose_.data(), zero_correction_.data(), delta);
        entries_.push_back(e);
      }
    }
    if (options_.use_dot_centres) {
      for (const auto& [dot_index, u] : view.dots_px) {
        ResidualEntry e;
        e.group = "dot";
        e.what = vname + " dot " + std::to_string(obs_.board.dots[dot_index].id);
        e.size = 2;
        e.sigma = pixel_sigma;
        e.robust = options_.loss != "none";
        e.id = problem_.AddResidualBlock(
            ReprojectionCost::Create(u, obs_.board.dots[dot_index].xyz, model, link,
                                     pixel_sigma),
            MakeLoss(options_), mount_block, camera_pose_.data(),
            dot_corrections_[dot_index].data(), delta);
        entries_.push_back(e);
      }
    }
    if (options_.use_depth && view.depth_points.size() >= 3) {
      // Whitening weights at the seed: the normal of the board in the camera.
      const Rigid3 T_board_mount = BlockToPose(mount_block);
      Eigen::Quaterniond q_mt;
      Eigen::Vector3d t_mt;
      link.Evaluate(zero_delta_.data(), &q_mt, &t_mt);
      const Rigid3 T_board_camera =
          T_board_mount * Rigid3(q_mt, t_mt) * BlockToPose(camera_pose_.data());
      const Eigen::Vector3d n_in_camera =
          T_board_camera.rotation().transpose() * Eigen::Vector3d::UnitZ();
      DepthViewData data;
      data.view = view.view_index;
      data.link = link;
      data.delta = delta;
      data.points = view.depth_points;
      data.sigmas.reserve(view.depth_points.size());
      const double q2 = camera.depth.scale * camera.depth.scale / 12.0;  // quantisation
      for (const auto& p : view.depth_points) {
        const double sz = camera.depth.SigmaZ(p.z(), camera.color.fx);
        const double sigma_z = std::sqrt(sz * sz + q2);
        const double proj = std::max(std::abs(n_in_camera.dot(p)) / p.z(), 0.2);
        data.sigmas.push_back(sigma_z * proj);
      }
      if (options_.depth_effective_points > 0 &&
          data.points.size() > static_cast<size_t>(options_.depth_effective_points)) {
        const double inflate =
            std::sqrt(static_cast<double>(data.points.size()) / options_.depth_effective_points);
        for (double& s : data.sigmas) s *= inflate;
        data.inflation = inflate;
      }
      auto& nu = depth_nuisance_[view.view_index];
      nu = {0, 0, 0};
      ResidualEntry e;
      e.group = "depth";
      e.what = vname + " depth";
      e.size = 13;
      e.unit_scale = kMetresToMm;
      e.id = problem_.AddResidualBlock(
          DepthPlaneCost::Create(data.points, data.sigmas, link), nullptr, mount_block,
          camera_pose_.data(), nu.data(), delta);
      entries_.push_back(e);
      if (options_.depth_nuisance) {
        ResidualEntry p;
        p.group = "depth-nuisance";
        p.what = vname + " depth offset/tilt prior";
        p.size = 3;
        p.id = problem_.AddResidualBlock(
            DepthNuisancePriorCost::Create(options_.depth_offset_prior, options_.depth_tilt_prior),
            nullptr, nu.data());
        entries_.push_back(p);
      } else {
        problem_.SetParameterBlockConstant(nu.data());
      }
      depth_views_.push_back(std::move(data));
    }
  }
}

ceres::Solver::Summary CalibrationProblem::Solve() {
  ceres::Solver::Options so;
  // Dense QR is exact and fastest for the usual few views; with many views
  // (each with its own arm-pose error and depth nuisance blocks) its cost
  // grows with views^3, and the Schur complement, which eliminates the
  // per-view blocks first, keeps it near linear (docs/performance.md).
  so.linear_solver_type =
      NumTangentParameters() > 150 ? ceres::DENSE_SCHUR : ceres::DENSE_QR;
  so.max_num_iterations = options_.max_iterations;
  so.num_threads = options_.num_threads;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  if (options_.max_iterations > 0) ceres::Solve(so, &problem_, &summary);
  return summary;
}

int CalibrationProblem::NumTangentParameters() const {
  std::vector<double*> blocks;
  problem_.GetParameterBlocks(&blocks);
  int n = 0;
  for (double* b : blocks)
    if (!problem_.IsParameterBlockConstant(b)) n += problem_.ParameterBlockTangentSize(b);
  return n;
}
int CalibrationProblem::NumResiduals() const { return problem_.NumResiduals(); }

std::map<std::string, CalibrationProblem::VarianceComponent>
CalibrationProblem::VarianceComponents() {
  ceres::Problem::EvaluateOptions eo;
  std::vector<double*> blocks;
  problem_.GetParameterBlocks(&blocks);
  for (double* b : blocks)
    if (!problem_.IsParameterBlockConstant(b)) eo.parameter_blocks.push_back(b);
  std::vector<std::string> row_group;
  for (const auto& e : entries_) {
    eo.residual_blocks.push_back(e.id);
    for (int k = 0; k < e.size; ++k) {
      std::string g;
      if (e.group == "corner" || e.group == "dot") g = "pixel";
      if (e.group == "arm-pose") g = k < 3 ? "arm-pose-t" : "arm-pose-r";
      row_group.push_back(g);
    }
  }
  eo.apply_loss_function = true;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  problem_.Evaluate(eo, nullptr, &residuals, nullptr, &crs);
  // Leverages h_i = J_i N^+ J_i^T with N = J^T J. Rows of J are sparse (a
  // residual sees a few blocks), and the per-view blocks (arm-pose error,
  // depth nuisance) of different views never share a residual, so N is a
  // block arrow: per-view blocks A_v, their coupling B_v to the shared
  // blocks, and the shared block C. Eliminating the views first,
  //   S = C - sum_v B_v^T A_v^-1 B_v,   G = S^+ (eigen-decomposition, so a
  //   weak direction of the shared blocks does not blow up),
  //   N^-1 = [A_v^-1 + A_v^-1 B_v G B_v^T A_v^-1, -A_v^-1 B_v G; ., G],
  // gives every entry a row needs at a cost linear in the number of views.
  const int n = crs.num_cols;
  std::vector<int> view_of(n, -1), local_of(n, -1), global_of(n, -1);
  std::vector<int> view_size;
  {
    std::map<const double*, int> view_block;  // per-view block -> view slot
    int slot = 0;
    std::map<size_t, int> slot_of_view;
    auto add = [&](size_t view, const double* b) {
      auto it = slot_of_view.find(view);
      if (it == slot_of_view.end()) it = slot_of_view.emplace(view, slot++).first;
      view_block[b] = it->second;
    };
    for (const auto& [v, d] : arm_pose_errors_) add(v, d.data());
    for (const auto& [v, nu] : depth_nuisance_)
      if (!problem_.IsParameterBlockConstant(nu.data())) add(v, nu.data());
    view_size.assign(slot, 0);
    int col = 0, globals = 0;
    for (double* b : eo.parameter_blocks) {
      const int size = problem_.ParameterBlockTangentSize(b);
      auto it = view_block.find(b);
      for (int k = 0; k < size; ++k, ++col) {
        if (it != view_block.end()) {
          view_of[col] = it->second;
          local_of[col] = view_size[it->second]++;
        } else {
          global_of[col] = globals++;
        }
      }
    }
  }
  const int num_views = static_cast<int>(view_size.size());
  int g = 0;
  for (int c = 0; c < n; ++c) g += global_of[c] >= 0 ? 1 : 0;
  std::vector<Eigen::MatrixXd> A(num_views), B(num_views);
  for (int v = 0; v < num_views; ++v) {
    A[v] = Eigen::MatrixXd::Zero(view_size[v], view_size[v]);
    B[v] = Eigen::MatrixXd::Zero(view_size[v], g);
  }
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(g, g);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a) {
      const int ca = crs.cols[a];
      for (int b = crs.rows[r]; b < crs.rows[r + 1]; ++b) {
        const int cb = crs.cols[b];
        const double w = crs.values[a] * crs.values[b];
        if (view_of[ca] >= 0 && view_of[cb] >= 0) {
          A[view_of[ca]](local_of[ca], local_of[cb]) += w;  // same view by construction
        } else if (view_of[ca] >= 0) {
          B[view_of[ca]](local_of[ca], global_of[cb]) += w;
        } else if (view_of[cb] < 0) {
          C(global_of[ca], global_of[cb]) += w;
        }
      }
    }
  }
  auto pseudo_inverse = [](const Eigen::MatrixXd& M) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M);
    const Eigen::VectorXd ev = eig.eigenvalues();
    const double floor = std::max(ev.size() ? ev.maxCoeff() : 0.0, 0.0) * 1e-14;
    Eigen::VectorXd inv = Eigen::VectorXd::Zero(ev.size());
    for (int k = 0; k < ev.size(); ++k)
      if (ev[k] > floor) inv[k] = 1.0 / ev[k];
    return Eigen::MatrixXd(eig.eigenvectors() * inv.asDiagonal() *
                           eig.eigenvectors().transpose());
  };
  std::vector<Eigen::MatrixXd> A_inv_B(num_views);
  std::vector<Eigen::MatrixXd> A_inv(num_views);
  Eigen::MatrixXd S = C;
  for (int v = 0; v < num_views; ++v) {
    A_inv[v] = pseudo_inverse(A[v]);
    A_inv_B[v] = A_inv[v] * B[v];
    S -= B[v].transpose() * A_inv_B[v];
  }
  const Eigen::MatrixXd G = pseudo_inverse(S);
  std::vector<Eigen::MatrixXd> X(num_views), L(num_views);  // view-global, view-view
  for (int v = 0; v < num_views; ++v) {
    X[v] = -A_inv_B[v] * G;
    L[v] = A_inv[v] - X[v] * A_inv_B[v].transpose();
  }
  auto inverse_entry = [&](int ca, int cb) {
    const int va = view_of[ca], vb = view_of[cb];
    if (va >= 0 && vb >= 0) return va == vb ? L[va](local_of[ca], local_of[cb]) : 0.0;
    if (va >= 0) return X[va](local_of[ca], global_of[cb]);
    if (vb >= 0) return X[vb](local_of[cb], global_of[ca]);
    return G(global_of[ca], global_of[cb]);
  };
  std::map<std::string, VarianceComponent> out;
  for (int r = 0; r < crs.num_rows && r < static_cast<int>(row_group.size()); ++r) {
    if (row_group[r].empty()) continue;
    VarianceComponent& c = out[row_group[r]];
    double h = 0;
    for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a)
      for (int b = crs.rows[r]; b < crs.rows[r + 1]; ++b)
        h += crs.values[a] * crs.values[b] * inverse_entry(crs.cols[a], crs.cols[b]);
    c.chi2 += residuals[r] * residuals[r];
    c.redundancy += 1.0 - h;
    ++c.count;
  }
  return out;
}

namespace {

// Names a tangent direction of a pose block for rank messages.
std::string DirectionName(const std::string& parent, const std::string& child, int k) {
  static const char* kAxes[] = {"x", "y", "z"};
  std::string frame = parent == "board" ? "the board" : parent;
  if (k < 3) return "translation of " + child + " along " + frame + " " + kAxes[k];
  if (parent == "board" && k == 5) return "rotation of " + child + " about the board normal";
  return "rotation of " + child + " about " + frame + " " + kAxes[k - 3];
}

}  // namespace

bool CalibrationProblem::ComputeCovariance(Calibration* result, std::string* message) {
  // Pose blocks in output order.
  struct Named {
    std::string parent, child;
    double* block;
  };
  std::vector<Named> poses;
  for (auto& [name, block] : arm_poses_)
    if (problem_.HasParameterBlock(block.data())) poses.push_back({"board", name, block.data()});
  if (has_camera_) {
    const std::string mount = MountName();
    poses.push_back({target_on_arm_  ? obs_.board.mount
                     : mount.empty() ? "board"
                                     : mount + "_tip",
                     "camera", camera_pose_.data()});
  }
  // The block is T_board_<arm>_tip; its covariance is converted to that of
  // T_<arm>_tip_board below.
  if (target_on_arm_ && has_camera_)
    poses.push_back({"board", obs_.board.mount + "_tip", board_tip_pose_.data()});
  if (poses.empty()) return true;

  ceres::Covariance::Options co;
  co.null_space_rank = 0;
  co.min_reciprocal_condition_number = 1e-14;
  co.apply_loss_function = true;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = i; j < poses.size(); ++j) pairs.push_back({poses[i].block, poses[j].block});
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
    for (auto& [i, nu] : depth_nuisance_)
      if (problem_.HasParameterBlock(nu.data()) && !problem_.IsParameterBlockConstant(nu.data()))
        eo.parameter_blocks.push_back(nu.data());
    for (auto& c : dot_corrections_)
      if (problem_.HasParameterBlock(c.data()) && !problem_.IsParameterBlockConstant(c.data()))
        eo.parameter_blocks.push_back(c.data());
    ceres::CRSMatrix crs;
    problem_.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r)
      for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(J.transpose() * J);
    const Eigen::VectorXd v = eig.eigenvectors().col(0);
    int best = 0;
    v.head(6 * poses.size()).cwiseAbs().maxCoeff(&best);
    std::ostringstream os;
    os << "covariance is rank-deficient: the data do not determine the "
       << DirectionName(poses[best / 6].parent, poses[best / 6].child, best % 6)
       << " (smallest eigenvalue of the information " << eig.eigenvalues()[0] << ")";
    *message = os.str();
    return false;
  }
  std::vector<Matrix6d> cov(poses.size() * poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = i; j < poses.size(); ++j) {
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> C;
      covariance->GetCovarianceBlockInTangentSpace(poses[i].block, poses[j].block, C.data());
      cov[i * poses.size() + j] = C;
      cov[j * poses.size() + i] = C.transpose();
    }
  for (size_t i = 0; i < poses.size(); ++i) {
    for (auto& t : result->transforms) {
      if (t.parent == poses[i].parent && t.child == poses[i].child)
        t.covariance = cov[i * poses.size() + i];
      if (t.parent == poses[i].child && t.child == poses[i].parent)  // inverted block
        t.covariance =
            InverseCovariance(BlockToPose(poses[i].block), cov[i * poses.size() + i]);
    }
  }
  if (target_on_arm_) return true;  // no board-parented tools to relate
  // Relative transforms between every pair of board-parented tools:
  // T_a_b = T_board_a^-1 * T_board_b, with the cross-covariances.
  result->relative_transforms.clear();
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = 0; j < poses.size(); ++j) {
      if (i == j || poses[i].parent != "board" || poses[j].parent != "board") continue;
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

Calibration CalibrationProblem::Result() const {
  Calibration result;
  result.method = "refined";
  result.reference = "board";
  for (const auto& [name, block] : arm_poses_) {
    if (!problem_.HasParameterBlock(const_cast<double*>(block.data()))) continue;
    result.transforms.push_back({"board", name, BlockToPose(block.data()), std::nullopt});
  }
  if (has_camera_ && target_on_arm_) {
    const std::string& arm = obs_.board.mount;
    result.reference = arm;
    result.transforms.push_back({arm, "camera", BlockToPose(camera_pose_.data()), std::nullopt});
    result.transforms.push_back(
        {arm + "_tip", "board", BlockToPose(board_tip_pose_.data()).inverse(), std::nullopt});
  } else if (has_camera_) {
    const std::string mount = MountName();
    result.transforms.push_back({mount.empty() ? "board" : mount + "_tip", "camera",
                                 BlockToPose(camera_pose_.data()), std::nullopt});
  }
  if (options_.estimate_dot_corrections)
    for (size_t i = 0; i < dot_corrections_.size(); ++i)
      if (problem_.HasParameterBlock(const_cast<double*>(dot_corrections_[i].data())))
        result.dot_corrections[obs_.board.dots[i].id] =
            Eigen::Vector3d(dot_corrections_[i][0], dot_corrections_[i][1],
                            dot_corrections_[i][2]);
  return result;
}

void CalibrationProblem::ResidualStatistics(Calibration* result) const {
  // Whitened residuals per block, without the robust loss.
  // Depth is counted per point (the problem holds 13 compressed residuals
  // per view) and its chi2 is taken against the noise model's sigmas,
  // before the correlation cap, so that its variance factor reads as usual.
  std::map<std::string, ResidualGroup> groups;
  int n_total = 0;
  for (const auto& e : entries_) n_total += e.group == "depth" ? 0 : e.size;
  for (const auto& d : depth_views_) n_total += static_cast<int>(d.points.size());
  const int dof_total = std::max(1, n_total - NumTangentParameters());
  double chi2_total = 0;
  for (const auto& e : entries_) {
    const ceres::CostFunction* cost = problem_.GetCostFunctionForResidualBlock(e.id);
    std::vector<double*> blocks;
    problem_.GetParameterBlocksForResidualBlock(e.id, &blocks);
    std::vector<double> r(cost->num_residuals());
    cost->Evaluate(blocks.data(), r.data(), nullptr);
    if (e.group == "depth") continue;  // per-point statistics below
    double s2 = 0;
    for (double v : r) s2 += v * v;
    chi2_total += s2;
    ResidualGroup& g = groups[e.group];
    g.name = e.group;
    g.chi2 += s2;
    g.count += e.size;
    g.rms += s2 * e.sigma * e.sigma * e.unit_scale * e.unit_scale;
    g.unit = e.group == "touch" ? "mm" : (e.group == "corner" || e.group == "dot") ? "px" : "sigma";
    if (e.group == "board" || e.group == "depth-nuisance") g.rms = g.chi2;  // in sigmas
    const double norm = std::sqrt(s2);
    if ((e.group == "touch" || e.group == "corner" || e.group == "dot") &&
        norm > options_.outlier_threshold_sigmas)
      result->outliers.push_back({e.group, e.what, norm});
  }
  // Depth: RMS of the point-to-plane distances in mm.
  for (const auto& d : depth_views_) {
    auto it = depth_nuisance_.find(d.view);
    const double* mount = CameraMountBlock();
    const auto r = DepthPlaneCost::PointResiduals(d.points, d.sigmas, mount, d.link, d.delta,
                                                  camera_pose_.data(), it->second.data());
    ResidualGroup& g = groups["depth"];
    g.name = "depth";
    g.unit = "mm";
    for (size_t i = 0; i < r.size(); ++i) {
      const double mm = r[i] * d.sigmas[i] * kMetresToMm;
      g.rms += mm * mm;
      const double raw = r[i] * d.inflation;
      g.chi2 += raw * raw;
      chi2_total += raw * raw;
      ++g.count;
    }
  }
  result->residuals.clear();
  for (auto& [name, g] : groups) {
    if (g.count > 0) g.rms = std::sqrt(g.rms / g.count);
    // The group's share of the redundancy, in proportion to its residuals.
    const double share = static_cast<double>(dof_total) * g.count / std::max(1, n_total);
    g.variance_factor = share > 0 ? g.chi2 / share : 0;
    result->residuals.push_back(g);
  }
  result->variance_factor = chi2_total / dof_total;
}

namespace {

// chi^2/dof of a consistent model is ~ N(1, 2/dof) for large dof; above
// 1 + 3.1 sqrt(2/dof) (the 99.9 % one-sided quantile) the noise model is
// rejected and the covariance takes the observed scatter.
void ScaleCovarianceIfInconsistent(const CalibrationProblem& problem,
                                   const RefineOptions& options, Calibration* result) {
  // Only at the least-squares minimum is chi^2/dof an estimate of the noise
  // scale (evaluated at a seed, e.g. the truth for a Cramer-Rao bound, it is
  // not).
  if (!options.scale_covariance_by_variance_factor || options.max_iterations == 0) return;
  const int dof = problem.NumResiduals() - problem.NumTangentParameters();
  if (dof <= 0 || !(result->variance_factor > 0)) return;
  const double limit = 1.0 + 3.1 * std::sqrt(2.0 / dof);
  if (result->variance_factor <= limit) return;
  const double f = result->variance_factor;
  for (auto& t : result->transforms)
    if (t.covariance) *t.covariance *= f;
  for (auto& t : result->relative_transforms)
    if (t.covariance) *t.covariance *= f;
  std::ostringstream os;
  os.precision(3);
  os << "residuals are " << std::sqrt(f)
     << " times larger than the noise model (chi^2/dof " << f
     << "); covariances scaled by chi^2/dof. Check touch_sigma and corner_sigma_px, "
        "or the robot's kinematic accuracy";
  result->warnings.push_back(os.str());
}

}  // namespace

Calibration RefineOnce(const Observations& obs, const Calibration& seed,
                       const RefineOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CalibrationProblem problem(obs, seed, options);
  problem.Build();
  const ceres::Solver::Summary summary = problem.Solve();
  const bool solved = options.max_iterations == 0 || summary.IsSolutionUsable();
  if (!solved || summary.termination_type == ceres::NO_CONVERGENCE) {
    Calibration fallback = seed;
    fallback.status = "closed-form (refinement did not converge: " + summary.message + ")";
    fallback.warnings.push_back("refinement did not converge; the result is the " +
                                seed.method + " seed");
    return fallback;
  }
  Calibration result = problem.Result();
  result.status = options.max_iterations == 0 ? "evaluated at the seed" : "converged";
  problem.ResidualStatistics(&result);
  if (options.compute_covariance) {
    std::string message;
    if (!problem.ComputeCovariance(&result, &message)) result.warnings.push_back(message);
    ScaleCovarianceIfInconsistent(problem, options, &result);
  }
  for (const auto& w : obs.warnings) result.warnings.push_back(w);
  result.solver_iterations = static_cast<int>(summary.iterations.size());
  result.solver_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace touchcal

namespace touchcal {

namespace {

int NumViewsWithArmPose(const Observations& obs) {
  int n = 0;
  for (const auto& v : obs.views) n += v.marker_found && v.T_arm_tip ? 1 : 0;
  return n;
}

std::string Fixed(double v, int digits) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(digits);
  os << v;
  return os.str();
}

}  // namespace

// With a camera or board on an arm, the recorded tip poses carry an error of
// unknown size, and the pixel sigma of a real target is rarely known: both
// are estimated by variance-component estimation (Helmert / Foerstner):
// solve, then for each group g scale sigma_g^2 by chi2_g / r_g (r_g its
// redundancy), and repeat until every factor is within 5 % of 1.
Calibration Refine(const Observations& obs, const Calibration& seed,
                   const RefineOptions& options) {
  const bool has_link = obs.camera && (!obs.camera->IsFixed() || obs.board.mount != "fixed");
  if (!options.estimate_noise || options.max_iterations == 0 || !has_link ||
      !(options.arm_pose_sigma_t > 0 && options.arm_pose_sigma_r > 0) ||
      NumViewsWithArmPose(obs) < options.min_views_for_noise_estimation)
    return RefineOnce(obs, seed, options);

  const auto start = std::chrono::steady_clock::now();
  RefineOptions o = options;
  o.compute_covariance = false;
  Calibration current = seed;
  bool settled = false;
  int rounds = 0;
  std::map<std::string, double> redundancy;  // group -> r_g of the last round
  constexpr int kMaxRounds = 10;
  for (; rounds < kMaxRounds && !settled; ++rounds) {
    CalibrationProblem problem(obs, current, o);
    problem.Build();
    const ceres::Solver::Summary summary = problem.Solve();
    if (!summary.IsSolutionUsable()) break;
    const auto vc = problem.VarianceComponents();
    settled = true;
    auto update = [&](const std::string& group, double* sigma, double min_sigma) {
      auto it = vc.find(group);
      if (it == vc.end() || it->second.redundancy < 2) return;  // not estimable
      redundancy[group] = it->second.redundancy;
      const double f = std::clamp(it->second.chi2 / it->second.redundancy, 1e-4, 1e4);
      *sigma = std::max(*sigma * std::sqrt(f), min_sigma);
      if (std::abs(f - 1) > 0.05) settled = false;
    };
    update("pixel", &o.pixel_sigma_scale, 1e-3);
    update("arm-pose-t", &o.arm_pose_sigma_t, 1e-7);
    update("arm-pose-r", &o.arm_pose_sigma_r, 1e-7);
    Calibration next = problem.Result();
    next.method = seed.method;
    current = next;
  }
  // An estimated sigma^2 scatters like sigma^2 chi2(r) / r: a covariance
  // built on it is too small on average by E[r / chi2(r)] = r / (r - 2)
  // (the Student-t correction), which matters for the arm poses of a few
  // views. Each estimated group's variance takes that factor, so that the
  // covariance is honest over repeated recordings (tests/arm_chain_test.cc).
  o.compute_covariance = options.compute_covariance;
  auto inflate = [&](const std::string& group, double* sigma) {
    auto it = redundancy.find(group);
    if (it == redundancy.end()) return;
    *sigma *= std::sqrt(it->second / std::max(it->second - 2.0, 1.0));
  };
  const RefineOptions estimated = o;
  inflate("pixel", &o.pixel_sigma_scale);
  inflate("arm-pose-t", &o.arm_pose_sigma_t);
  inflate("arm-pose-r", &o.arm_pose_sigma_r);
  Calibration result = RefineOnce(obs, current, o);
  if (result.status.rfind("closed-form", 0) == 0) return RefineOnce(obs, seed, options);
  const Camera& camera = *obs.camera;
  result.warnings.insert(
      result.warnings.begin(),
      std::string(settled ? "noise estimated from the residuals"
                          : "noise estimation did not settle") +
          " (" + std::to_string(rounds) + " rounds): corner/dot 1-sigma " +
          Fixed(camera.corner_sigma_px * estimated.pixel_sigma_scale, 3) +
          " px, arm pose 1-sigma " + Fixed(estimated.arm_pose_sigma_t * 1e3, 3) + " mm, " +
          Fixed(estimated.arm_pose_sigma_r * 180 / M_PI, 4) + " deg per axis" +
          " (redundancy " + Fixed(redundancy["arm-pose-t"], 1) + " and " +
          Fixed(redundancy["arm-pose-r"], 1) +
          "; covariances include the uncertainty of these estimates)");
  result.solver_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace touchcal
