// Variance components of the joint problem: per noise group the chi^2 of
// its whitened residuals and its redundancy, for variance-component
// estimation (src/solve/refine.cc, docs/refinement.md).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <map>

#include "problems/calibration_problem.h"

namespace touchcal {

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
      if (e.kind == ResidualKind::kCorner || e.kind == ResidualKind::kDot)
        g = PixelGroup(e.camera);
      if (e.kind == ResidualKind::kArmPose)
        g = k < 3 ? "arm-pose-t" : "arm-pose-r";
      if (e.kind == ResidualKind::kTargetPose)
        g = k < 3 ? "target-pose-t" : "target-pose-r";
      if (e.kind == ResidualKind::kTouch) g = "touch";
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
      if (it == slot_of_view.end())
        it = slot_of_view.emplace(view, slot++).first;
      view_block[b] = it->second;
    };
    for (const auto& [v, d] : arm_pose_errors_) add(v, d.data());
    for (const CameraPart& part : parts_)
      for (const auto& [v, nu] : part.depth_nuisance)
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
          A[view_of[ca]](local_of[ca], local_of[cb]) +=
              w;  // same view by construction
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
  std::vector<Eigen::MatrixXd> X(num_views),
      L(num_views);  // view-global, view-view
  for (int v = 0; v < num_views; ++v) {
    X[v] = -A_inv_B[v] * G;
    L[v] = A_inv[v] - X[v] * A_inv_B[v].transpose();
  }
  auto inverse_entry = [&](int ca, int cb) {
    const int va = view_of[ca], vb = view_of[cb];
    if (va >= 0 && vb >= 0)
      return va == vb ? L[va](local_of[ca], local_of[cb]) : 0.0;
    if (va >= 0) return X[va](local_of[ca], global_of[cb]);
    if (vb >= 0) return X[vb](local_of[cb], global_of[ca]);
    return G(global_of[ca], global_of[cb]);
  };
  std::map<std::string, VarianceComponent> out;
  for (int r = 0; r < crs.num_rows && r < static_cast<int>(row_group.size());
       ++r) {
    if (row_group[r].empty()) continue;
    VarianceComponent& c = out[row_group[r]];
    double h = 0;
    for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a)
      for (int b = crs.rows[r]; b < crs.rows[r + 1]; ++b)
        h += crs.values[a] * crs.values[b] *
             inverse_entry(crs.cols[a], crs.cols[b]);
    c.chi2 += residuals[r] * residuals[r];
    c.redundancy += 1.0 - h;
    ++c.count;
  }
  return out;
}

}  // namespace touchcal
