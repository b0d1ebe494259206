// The joint problem (problems/calibration_problem.h): parameter blocks from
// the seed, one residual block per observation through the rig's camera
// chain (include/touchcal/rig.h), and the residuals of the current
// parameters (the one residual model, include/touchcal/residuals.h). The
// cost terms are one per header under problems/.
#include "problems/calibration_problem.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "problems/depth_plane_cost.h"
#include "problems/diagonal_prior_cost.h"
#include "problems/pose_manifold.h"
#include "problems/pose_prior_cost.h"
#include "problems/reprojection_cost.h"
#include "problems/stereo_reprojection_cost.h"
#include "problems/target_pose_cost.h"
#include "problems/touch_cost.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"

namespace touchcal {

namespace {

constexpr double kMetresToMm = 1000.0;

PinholeModel ModelOf(const ColorIntrinsics& c) {
  return PinholeModel{c.fx,
                      c.fy,
                      c.cx,
                      c.cy,
                      c.distortion[0],
                      c.distortion[1],
                      c.distortion[2],
                      c.distortion[3],
                      c.distortion[4]};
}

// 1-sigma prior of a view's depth nuisance [o, a, b] (dz = o + a x/z +
// b y/z along the ray, problems/depth_plane_cost.h) for a camera that sees
// the board at T_camera_board: the sensor's own field (depth_offset_prior,
// depth_tilt_prior), and for stereo depth computed with a T_left_right known
// only to its covariance, the field that calibration's error gives (added
// in quadrature, each term on its own: a conservative diagonal). A rotation
// error about the left eye's y axis (vergence, dtheta_y) shifts every
// disparity by f dtheta_y, i.e. the depth by z^2 dtheta_y / b, where on the
// board plane n . p = n . t, z = z0 / (1 + (n_x x + n_y y) / (n_z z)), so
// z^2 ~ z0^2 (1 - 2 n_x/n_z x/z - 2 n_y/n_z y/z): o = k dtheta_y,
// a = 2 k |n_x/n_z| dtheta_y, b = 2 k |n_y/n_z| dtheta_y with k = z0^2 / b.
// One about the optical axis (dtheta_z) shifts disparities by f dtheta_z y/z:
// b = k dtheta_z. (A baseline error scales depth: the depth scale's prior;
// a rotation about x misaligns the rows: matching noise.)
std::array<double, 3> DepthNuisanceSigma(const Camera& camera,
                                         const Rigid3& T_camera_board,
                                         const RefineOptions& options) {
  std::array<double, 3> sigma{options.depth_offset_prior,
                              options.depth_tilt_prior,
                              options.depth_tilt_prior};
  if (camera.depth_source != DepthSource::kStereo || !camera.right ||
      !camera.right->covariance)
    return sigma;
  const Matrix6d& cov = *camera.right->covariance;  // [dt, r]
  const Eigen::Vector3d n = T_camera_board.rotation().col(2);
  const double nz = std::max(std::abs(n.z()), 0.2);
  const double z0 = std::abs(n.dot(T_camera_board.t)) / nz;
  const double k = z0 * z0 / camera.right->Baseline();
  const double vergence = std::sqrt(cov(4, 4)), roll = std::sqrt(cov(5, 5));
  sigma[0] = std::hypot(sigma[0], k * vergence);
  sigma[1] = std::hypot(sigma[1], 2 * k * std::abs(n.x()) / nz * vergence);
  sigma[2] = std::sqrt(sigma[2] * sigma[2] +
                       std::pow(2 * k * std::abs(n.y()) / nz * vergence, 2) +
                       std::pow(k * roll, 2));
  return sigma;
}

std::array<double, 3> Scaled(std::array<double, 3> sigma, double k) {
  for (double& s : sigma) s *= k;
  return sigma;
}

ceres::LossFunction* MakeLoss(const RefineOptions& options) {
  // Whitened residuals: the scale is in sigmas. Ceres' losses act on the
  // squared norm of a residual block, so a is the block's norm threshold.
  const double a = options.loss_scale_sigmas;
  switch (options.loss) {
    case Loss::kNone:
      return nullptr;
    case Loss::kHuber:
      return new ceres::HuberLoss(a);
    case Loss::kCauchy:
      return new ceres::CauchyLoss(a);
    case Loss::kSoftL1:
      return new ceres::SoftLOneLoss(a);
  }
  return nullptr;
}

// Doubles for every block Build can create: a pose per arm, the camera,
// the board-on-tip, the identity and T_left_right; a correction per dot and the
// zero one; per view a depth nuisance, a static group and an arm-pose error,
// and their zero blocks; the depth scale.
// Every further camera adds its pose, T_left_right, per view a depth
// nuisance and a static group, and its depth scale.
size_t ArenaCapacity(const Observations& obs) {
  const size_t views = obs.views.size();
  size_t more = 0;
  for (const CameraObservations& c : obs.more_cameras)
    more += 7 * 2 + 3 * 2 * c.views.size() + 1;
  return 7 * (obs.arms.size() + 4) + 3 * (obs.board.dots.size() + 1) +
         3 * (2 * views + 1) + 6 * (views + 1) + 1 + more;
}

}  // namespace

CalibrationProblem::CalibrationProblem(const Observations& obs,
                                       const Calibration& seed,
                                       const RefineOptions& options)
    : obs_(obs),
      seed_(seed),
      options_(options),
      rig_(Rig::Of(obs)),
      arena_(ArenaCapacity(obs)) {
  for (size_t k = 0; k < obs.more_cameras.size(); ++k)
    slices_.push_back(obs.CameraSlice(k));
  parts_.resize(1 + slices_.size());
  parts_[0].obs = &obs_;
  parts_[0].rig = rig_;
  for (size_t k = 0; k < slices_.size(); ++k) {
    parts_[k + 1].obs = &slices_[k];
    parts_[k + 1].rig = Rig::Of(slices_[k]);
  }
  // The first camera's blocks first, in the order of a one-camera problem.
  parts_[0].pose = arena_.New<7>();
  identity_pose_ = arena_.New<7>();
  identity_pose_[6] = 1;
  board_tip_pose_ = arena_.New<7>();
  board_tip_pose_[6] = 1;
  zero_correction_ = arena_.New<3>();
  zero_static_ = arena_.New<3>();
  zero_delta_ = arena_.New<6>();
  parts_[0].depth_scale = arena_.New<1>();
  for (size_t k = 1; k < parts_.size(); ++k) {
    parts_[k].pose = arena_.New<7>();
    parts_[k].depth_scale = arena_.New<1>();
  }
}

MountLink CalibrationProblem::MountLinkOf(const Rig& rig,
                                          const ViewObservations& view) const {
  if (!rig.HasArmLink()) return MountLink{};
  if (!view.T_arm_tip)
    throw InputError(
        "session.yaml",
        "views[" + std::to_string(view.view_index) + "].arm_pose",
        "a camera or board on an arm needs the tip pose of every view");
  // Board on the arm: T_board_camera = T_board_tip * T_tip_arm(i) *
  // T_arm_camera.
  return MountLink{*view.T_arm_tip, rig.mount == Mount::kTargetOnArm};
}

double* CalibrationProblem::ArmPoseError(const Rig& rig,
                                         const ViewObservations& view) {
  if (!rig.HasArmLink() || !view.T_arm_tip ||
      !(options_.arm_pose_sigma_t > 0 && options_.arm_pose_sigma_r > 0))
    return zero_delta_.data();
  auto it = arm_pose_errors_.find(view.view_index);
  if (it != arm_pose_errors_.end()) return it->second.data();
  auto& delta =
      arm_pose_errors_.emplace(view.view_index, arena_.New<6>()).first->second;
  auto seeded = seed_.arm_pose_errors.find(view.view_index);
  if (seeded != seed_.arm_pose_errors.end())
    for (int k = 0; k < 6; ++k) delta[k] = seeded->second[k];
  ResidualEntry e;
  e.kind = ResidualKind::kArmPose;
  e.what = "view " + std::to_string(view.view_index) + " arm pose error";
  e.size = 6;
  e.view = static_cast<int>(view.view_index);
  e.id = problem_.AddResidualBlock(
      DiagonalPriorCost<6>::Create(
          {options_.arm_pose_sigma_t, options_.arm_pose_sigma_t,
           options_.arm_pose_sigma_t, options_.arm_pose_sigma_r,
           options_.arm_pose_sigma_r, options_.arm_pose_sigma_r}),
      MakeLoss(options_), delta.data());
  e.robust = options_.loss != Loss::kNone;
  entries_.push_back(e);
  return delta.data();
}

const double* CalibrationProblem::CameraMountBlock(const Rig& rig) const {
  return const_cast<CalibrationProblem*>(this)->CameraMountBlock(rig);
}

double* CalibrationProblem::CameraMountBlock(const Rig& rig) {
  switch (rig.mount) {
    case Mount::kTargetOnArm:
      return board_tip_pose_.data();
    case Mount::kCameraOnArm: {
      auto it = arm_poses_.find(rig.carrier);
      if (it == arm_poses_.end())
        throw CalibrationError(
            "the camera rides on arm '" + rig.carrier +
            "', but that arm has no calibrated base (it needs at least 3 "
            "touched dots)");
      return it->second.data();
    }
    default:
      return identity_pose_.data();
  }
}

void CalibrationProblem::Build() {
  // Arm bases from the seed.
  for (const auto& arm : obs_.arms) {
    const auto* est = seed_.Find("board", arm.name);
    if (!est) continue;
    PoseBlock& block =
        arm_poses_.emplace(arm.name, arena_.New<7>()).first->second;
    PoseToBlock(est->T_parent_child, block.data());
  }
  // Dot corrections, seeded from the seed's when present.
  dot_corrections_.clear();
  for (size_t i = 0; i < obs_.board.dots.size(); ++i) {
    dot_corrections_.push_back(arena_.New<3>());
    auto it = seed_.dot_corrections.find(obs_.board.dots[i].id);
    if (it != seed_.dot_corrections.end())
      for (int k = 0; k < 3; ++k) dot_corrections_[i][k] = it->second[k];
  }

  AddTouches();
  for (size_t k = 0; k < parts_.size(); ++k) AddCamera(k);

  // One manifold instance serves every pose block; the problem owns it.
  auto* pose_manifold = new PoseManifold();
  bool used = false;
  auto set_manifold = [&](double* block) {
    if (!problem_.HasParameterBlock(block)) return;
    problem_.SetManifold(block, pose_manifold);
    used = true;
  };
  for (auto& [name, block] : arm_poses_) set_manifold(block.data());
  for (CameraPart& part : parts_) {
    if (part.has) set_manifold(part.pose.data());
    if (part.has_right) set_manifold(part.left_right.data());
  }
  if (rig_.mount == Mount::kTargetOnArm) set_manifold(board_tip_pose_.data());
  set_manifold(identity_pose_.data());
  if (!used) delete pose_manifold;
  for (double* constant : {identity_pose_.data(), zero_correction_.data(),
                           zero_delta_.data(), zero_static_.data()})
    if (problem_.HasParameterBlock(constant))
      problem_.SetParameterBlockConstant(constant);
  for (CameraPart& part : parts_)
    if (part.has_right && !part.right_free)
      problem_.SetParameterBlockConstant(part.left_right.data());

  // Board tolerance priors (and the gauge).
  for (size_t i = 0; i < dot_corrections_.size(); ++i) {
    double* c = dot_corrections_[i].data();
    if (!problem_.HasParameterBlock(c)) continue;
    if (!options_.estimate_dot_corrections) {
      problem_.SetParameterBlockConstant(c);
      continue;
    }
    ResidualEntry e;
    e.kind = ResidualKind::kBoard;
    e.what = "dot " + std::to_string(obs_.board.dots[i].id) + " tolerance";
    e.size = 3;
    e.index = obs_.board.dots[i].id;
    const Tolerance& tol = obs_.board.tolerance;
    e.id = problem_.AddResidualBlock(
        DiagonalPriorCost<3>::Create(
            {tol.in_plane, tol.in_plane, tol.flatness}),
        nullptr, c);
    entries_.push_back(e);
  }
  model_parameters_ = NumTangentParameters();
}

void CalibrationProblem::HoldSharedBlocksConstant() {
  auto hold = [&](double* block) {
    if (problem_.HasParameterBlock(block))
      problem_.SetParameterBlockConstant(block);
  };
  for (auto& [name, block] : arm_poses_) hold(block.data());
  hold(board_tip_pose_.data());
  for (CameraPart& part : parts_) {
    hold(part.pose.data());
    if (part.has_right) hold(part.left_right.data());
    hold(part.depth_scale.data());
  }
  for (auto& c : dot_corrections_) hold(c.data());
}

void CalibrationProblem::AddTouches() {
  for (const auto& arm : obs_.arms) {
    auto it = arm_poses_.find(arm.name);
    if (it == arm_poses_.end()) continue;
    for (size_t k = 0; k < arm.touches.size(); ++k) {
      const TouchObservation& touch = arm.touches[k];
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
      e.kind = ResidualKind::kTouch;
      e.what = what;
      e.size = 3;
      e.sigma = arm.touch_sigma;
      e.unit_scale = kMetresToMm;
      e.robust = options_.loss != Loss::kNone;
      e.arm = &arm;
      e.touch_index = static_cast<int>(k);
      e.index = touch.is_top ? -1 : obs_.board.dots[touch.dot_index].id;
      e.arm_block = it->second.data();
      e.id = problem_.AddResidualBlock(
          TouchCost::Create(touch.p_in_arm, nominal, arm.touch_sigma),
          MakeLoss(options_), it->second.data(), correction);
      entries_.push_back(e);
    }
  }
}

void CalibrationProblem::AddCamera(size_t index) {
  CameraPart& part = parts_[index];
  const Observations& obs = *part.obs;
  const Rig& rig = part.rig;
  if (!obs.camera || !rig.HasCamera()) return;
  const Camera& camera = *obs.camera;
  const FramePair last = rig.CameraFrames();
  const TransformEstimate* est = seed_.Find(last.parent, last.child);
  if (!est) return;
  if (obs.NumViewsWithMarker() == 0) return;
  if (rig.mount == Mount::kTargetOnArm) {
    const auto first = rig.First(seed_);
    if (!first) return;
    PoseToBlock(*first, board_tip_pose_.data());
  }
  PoseToBlock(est->T_parent_child, part.pose.data());
  part.has = true;
  double* camera_pose = part.pose.data();
  double* mount_block = CameraMountBlock(rig);
  const PinholeModel model = ModelOf(camera.color);
  const bool right_eye = AddRightEye(part);
  const PinholeModel right_model =
      right_eye ? ModelOf(camera.right->color) : model;
  const bool marker = obs.board.target.IsMarker();
  const bool robust = options_.loss != Loss::kNone;
  GroupDepthViewsByCameraPose(part);
  // Names of the further cameras' terms start with the camera's name.
  const std::string prefix = index == 0 ? "" : camera.name + " ";

  for (const auto& view : obs.views) {
    if (!view.marker_found) continue;
    if (rig.HasArmLink() && !view.T_arm_tip) continue;
    const MountLink link = MountLinkOf(rig, view);
    double* delta = ArmPoseError(rig, view);
    const double pixel_sigma =
        camera.corner_sigma_px * PixelSigmaScale(options_, index);
    const std::string vname =
        prefix + "view " + std::to_string(view.view_index);
    // A point seen by the left eye, or by the right eye through
    // T_left_right (right_eye).
    const size_t camera_index = index;
    auto add_pixel = [&](ResidualKind kind, const std::string& what,
                         int point_index, const Eigen::Vector2d& u,
                         const Eigen::Vector3d& p_board, double* correction,
                         bool right_eye = false) {
      ResidualEntry e;
      e.kind = kind;
      e.what = what;
      e.size = 2;
      e.sigma = pixel_sigma;
      e.robust = robust;
      e.view = static_cast<int>(view.view_index);
      e.camera = static_cast<int>(camera_index);
      e.index = point_index;
      e.detected = u;
      e.right_eye = right_eye;
      e.id = right_eye ? problem_.AddResidualBlock(
                             StereoReprojectionCost::Create(
                                 u, p_board, right_model, link, pixel_sigma),
                             MakeLoss(options_), mount_block, camera_pose,
                             part.left_right.data(), correction, delta)
                       : problem_.AddResidualBlock(
                             ReprojectionCost::Create(u, p_board, model, link,
                                                      pixel_sigma),
                             MakeLoss(options_), mount_block, camera_pose,
                             correction, delta);
      entries_.push_back(e);
    };
    if (view.T_camera_board_measured) {
      // A detector's pose of the target (pose-pair sessions): the declared
      // sigmas, or the options' (estimated by variance components).
      const double st = camera.target_pose_sigma
                            ? camera.target_pose_sigma->translation
                            : options_.target_pose_sigma_t;
      const double sr = camera.target_pose_sigma
                            ? camera.target_pose_sigma->rotation
                            : options_.target_pose_sigma_r;
      ResidualEntry e;
      e.kind = ResidualKind::kTargetPose;
      e.what = vname + " target pose";
      e.size = 6;
      e.sigma = st;
      e.sigma_r = sr;
      e.robust = robust;
      e.view = static_cast<int>(view.view_index);
      e.camera = static_cast<int>(index);
      e.id = problem_.AddResidualBlock(
          TargetPoseCost::Create(*view.T_camera_board_measured, link, st, sr),
          MakeLoss(options_), mount_block, camera_pose, delta);
      entries_.push_back(e);
    }
    if (options_.use_corners)
      for (const TargetPoint& point : ImagePoints(obs.board, view))
        add_pixel(ResidualKind::kCorner,
                  vname + (marker ? " corner " : " point ") +
                      std::to_string(point.id),
                  point.id, point.px, point.p_board, zero_correction_.data());
    if (options_.use_dot_centres)
      for (const auto& [dot_index, u] : view.dots_px)
        add_pixel(
            ResidualKind::kDot,
            vname + " dot " + std::to_string(obs.board.dots[dot_index].id),
            obs.board.dots[dot_index].id, u,
            obs.board.SeenPoint(obs.board.dots[dot_index].xyz),
            dot_corrections_[dot_index].data());
    if (right_eye && options_.use_corners)
      for (const TargetPoint& point : view.right_points)
        add_pixel(ResidualKind::kCorner,
                  vname + " right" + (marker ? " corner " : " point ") +
                      std::to_string(point.id),
                  point.id, point.px, point.p_board, zero_correction_.data(),
                  true);
    if (right_eye && options_.use_dot_centres)
      for (const auto& [dot_index, u] : view.right_dots_px)
        add_pixel(ResidualKind::kDot,
                  vname + " right dot " +
                      std::to_string(obs.board.dots[dot_index].id),
                  obs.board.dots[dot_index].id, u,
                  obs.board.SeenPoint(obs.board.dots[dot_index].xyz),
                  dot_corrections_[dot_index].data(), true);
    if (options_.use_depth && view.depth_points.size() >= 3) {
      // Whitening weights at the seed: the normal of the board in the camera.
      Eigen::Quaterniond q_mt;
      Eigen::Vector3d t_mt;
      link.Evaluate(delta, &q_mt, &t_mt);
      const Rigid3 T_board_camera = BlockToPose(mount_block) *
                                    Rigid3(q_mt, t_mt) *
                                    BlockToPose(camera_pose);
      DepthViewData data;
      data.view = view.view_index;
      data.link = link;
      data.delta = delta;
      data.points = view.depth_points;
      data.sigmas = DepthPointSigmas(camera, T_board_camera, view.depth_points);
      const double f = std::clamp(options_.depth_static_fraction, 0.0, 1.0);
      const int group = part.static_group.at(view.view_index);
      const int group_views = part.static_group_views[group];
      // The cap of a view's depth information. The unmodelled correlated
      // errors repeat, like the static nuisance, in the frames of one camera
      // pose (the field's waviness, and the staircase of the depth units
      // when the stereo noise is below one unit: a fixed D435 at 1 mm
      // units), with the same share f: N views of one pose with errors
      // correlated by f from view to view carry N / (1 + (N - 1) f) views'
      // information (the variance of their mean is (1 + (N - 1) f) / N of
      // one view's), so each view is capped at cap / (1 + (N - 1) f)
      // points.
      const double cap = options_.depth_effective_points /
                         (1.0 + (std::max(group_views, 1) - 1) * f);
      if (options_.depth_effective_points > 0 &&
          static_cast<double>(data.points.size()) > cap) {
        const double inflate =
            std::sqrt(static_cast<double>(data.points.size()) / cap);
        for (double& s : data.sigmas) s *= inflate;
        data.inflation = inflate;
      }
      // The view's nuisance: its own part plus its camera pose's static
      // part, splitting the prior variance by depth_static_fraction.
      auto& nu = part.depth_nuisance.emplace(view.view_index, arena_.New<3>())
                     .first->second;
      const bool shared = options_.depth_nuisance && f > 0 && group_views >= 2;
      const std::array<double, 3> nuisance_sigma =
          DepthNuisanceSigma(camera, T_board_camera.inverse(), options_);
      double* static_nu = zero_static_.data();
      if (shared) {
        auto inserted = part.static_nuisance.emplace(group, Block<3>());
        if (inserted.second) inserted.first->second = arena_.New<3>();
        static_nu = inserted.first->second.data();
        if (inserted.second) {
          ResidualEntry p;
          p.kind = ResidualKind::kDepthNuisance;
          p.what = prefix + "camera pose " + std::to_string(group) +
                   " static depth offset/tilt prior";
          p.size = 3;
          p.id = problem_.AddResidualBlock(DiagonalPriorCost<3>::Create(Scaled(
                                               nuisance_sigma, std::sqrt(f))),
                                           nullptr, static_nu);
          entries_.push_back(p);
        }
      }
      double* scale = part.depth_scale.data();
      ResidualEntry e;
      e.kind = ResidualKind::kDepth;
      e.what = vname + " depth";
      e.size = 13;
      e.unit_scale = kMetresToMm;
      e.view = static_cast<int>(view.view_index);
      e.camera = static_cast<int>(index);
      e.id = problem_.AddResidualBlock(
          DepthPlaneCost::Create(data.points, data.sigmas, link), nullptr,
          mount_block, camera_pose, nu.data(), static_nu, scale, delta);
      entries_.push_back(e);
      const double k = shared ? std::sqrt(1 - f) : 1.0;
      if (options_.depth_nuisance && k > 0) {
        ResidualEntry p;
        p.kind = ResidualKind::kDepthNuisance;
        p.what = vname + " depth offset/tilt prior";
        p.size = 3;
        p.view = static_cast<int>(view.view_index);
        p.camera = static_cast<int>(index);
        p.id = problem_.AddResidualBlock(
            DiagonalPriorCost<3>::Create(Scaled(nuisance_sigma, k)), nullptr,
            nu.data());
        entries_.push_back(p);
      } else {
        problem_.SetParameterBlockConstant(nu.data());
      }
      data.nuisance = nu.data();
      data.nuisance_sigma = nuisance_sigma;
      data.static_nuisance = static_nu;
      part.depth_views.push_back(std::move(data));
    }
  }
  if (part.depth_views.empty()) return;
  // The camera's depth scale: free with its prior, or 0 and constant.
  const DepthScale* seeded = nullptr;
  if (index == 0 && seed_.depth_scale) seeded = &*seed_.depth_scale;
  if (index > 0) {
    auto it = seed_.camera_depth_scales.find(camera.name);
    if (it != seed_.camera_depth_scales.end()) seeded = &it->second;
  }
  if (seeded) part.depth_scale[0] = seeded->value;
  if (options_.estimate_depth_scale && options_.depth_scale_prior > 0) {
    part.scale_free = true;
    ResidualEntry p;
    p.kind = ResidualKind::kDepthScale;
    p.what = prefix + "depth scale prior";
    p.size = 1;
    p.camera = static_cast<int>(index);
    p.id = problem_.AddResidualBlock(
        DiagonalPriorCost<1>::Create({options_.depth_scale_prior}), nullptr,
        part.depth_scale.data());
    entries_.push_back(p);
  } else {
    part.depth_scale[0] = 0;
    problem_.SetParameterBlockConstant(part.depth_scale.data());
  }
}

bool CalibrationProblem::AddRightEye(CameraPart& part) {
  const Camera& camera = *part.obs->camera;
  if (!camera.right) return false;
  bool any = false;
  for (const auto& view : part.obs->views)
    any = any || !view.right_points.empty() || !view.right_dots_px.empty();
  if (!any) return false;
  const StereoPartner& right = *camera.right;
  const FramePair frames = part.rig.RightEyeFrames();
  // Allocated here, only for a stereo camera: a single camera's blocks keep
  // their places in the arena.
  part.left_right = arena_.New<7>();
  const TransformEstimate* seeded = seed_.Find(frames.parent, frames.child);
  PoseToBlock(seeded ? seeded->T_parent_child : right.T_left_right,
              part.left_right.data());
  part.has_right = true;
  part.right_free = right.covariance.has_value();
  if (part.right_free) {
    ResidualEntry p;
    p.kind = ResidualKind::kStereoPrior;
    p.what = frames.parent + " <- " + frames.child + " stereo prior";
    p.size = 6;
    p.id = problem_.AddResidualBlock(
        PosePriorCost::Create(right.T_left_right, *right.covariance), nullptr,
        part.left_right.data());
    entries_.push_back(p);
  }
  return true;
}

void CalibrationProblem::GroupDepthViewsByCameraPose(CameraPart& part) {
  // A camera that does not move (fixed, or looking at a board on an arm)
  // has one pose; a camera on an arm one per distinct recorded tip pose.
  std::vector<std::pair<Rigid3, int>> poses;
  for (const auto& view : part.obs->views) {
    if (!view.marker_found || view.depth_points.size() < 3) continue;
    int group = 0;
    if (part.rig.mount == Mount::kCameraOnArm && view.T_arm_tip) {
      group = -1;
      for (const auto& [pose, g] : poses)
        if (pose.t == view.T_arm_tip->t &&
            pose.q.coeffs() == view.T_arm_tip->q.coeffs())
          group = g;
      if (group < 0) {
        group = static_cast<int>(poses.size());
        poses.push_back({*view.T_arm_tip, group});
      }
    }
    part.static_group[view.view_index] = group;
    if (options_.use_depth) ++part.static_group_views[group];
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
  if (options_.max_iterations > 0 && NumTangentParameters() > 0)
    ceres::Solve(so, &problem_, &summary);
  return summary;
}

int CalibrationProblem::NumTangentParameters() const {
  std::vector<double*> blocks;
  problem_.GetParameterBlocks(&blocks);
  int n = 0;
  for (double* b : blocks)
    if (!problem_.IsParameterBlockConstant(b))
      n += problem_.ParameterBlockTangentSize(b);
  return n;
}
int CalibrationProblem::NumResiduals() const { return problem_.NumResiduals(); }

Calibration CalibrationProblem::Result() const {
  Calibration result;
  result.method = "refined";
  result.reference = rig_.Reference();
  for (const auto& [name, block] : arm_poses_) {
    if (!problem_.HasParameterBlock(const_cast<double*>(block.data())))
      continue;
    result.transforms.push_back(
        {"board", name, BlockToPose(block.data()), std::nullopt});
  }
  for (const CameraPart& part : parts_) {
    if (!part.has) continue;
    const FramePair last = part.rig.CameraFrames();
    result.transforms.push_back(
        {last.parent, last.child, BlockToPose(part.pose.data()), std::nullopt});
    if (part.has_right) {
      const FramePair right = part.rig.RightEyeFrames();
      result.transforms.push_back({right.parent, right.child,
                                   BlockToPose(part.left_right.data()),
                                   std::nullopt});
    }
    if (&part == &parts_[0] && rig_.mount == Mount::kTargetOnArm)
      // The file holds First's inverse.
      result.transforms.push_back(
          {rig_.CarrierTip(), "board",
           BlockToPose(board_tip_pose_.data()).inverse(), std::nullopt});
  }
  if (options_.estimate_dot_corrections)
    for (size_t i = 0; i < dot_corrections_.size(); ++i)
      if (problem_.HasParameterBlock(
              const_cast<double*>(dot_corrections_[i].data())))
        result.dot_corrections[obs_.board.dots[i].id] =
            Eigen::Vector3d(dot_corrections_[i][0], dot_corrections_[i][1],
                            dot_corrections_[i][2]);
  for (size_t k = 0; k < parts_.size(); ++k) {
    if (!parts_[k].scale_free) continue;
    const DepthScale scale{parts_[k].depth_scale[0], 0};
    if (k == 0)
      result.depth_scale = scale;
    else
      result.camera_depth_scales[parts_[k].obs->camera->name] = scale;
  }
  for (const auto& [view, d] : arm_pose_errors_) {
    Vector6d delta;
    for (int k = 0; k < 6; ++k) delta[k] = d[k];
    result.arm_pose_errors[view] = delta;
  }
  return result;
}

ResidualSet CalibrationProblem::Residuals() const {
  // Whitened residuals per block, without the robust loss. Depth is counted
  // per point (the problem holds 13 compressed residuals per view) and its
  // chi2 is taken against the noise model's sigmas, before the correlation
  // cap, so that its variance factor reads as usual.
  ResidualSet set;
  std::map<ResidualKind, ResidualGroup> groups;
  int n_total = 0;
  for (const auto& e : entries_)
    n_total += e.kind == ResidualKind::kDepth ? 0 : e.size;
  for (const CameraPart& part : parts_)
    for (const auto& d : part.depth_views)
      n_total += static_cast<int>(d.points.size());
  const int dof_total = std::max(1, n_total - model_parameters_);
  double chi2_total = 0;
  auto group = [&](ResidualKind kind, const char* unit) -> ResidualGroup& {
    ResidualGroup& g = groups[kind];
    g.name = ResidualKindName(kind);
    g.unit = unit;
    return g;
  };
  for (const auto& e : entries_) {
    if (e.kind == ResidualKind::kDepth) continue;  // per-point statistics below
    const ceres::CostFunction* cost =
        problem_.GetCostFunctionForResidualBlock(e.id);
    std::vector<double*> blocks;
    problem_.GetParameterBlocksForResidualBlock(e.id, &blocks);
    std::vector<double> r(cost->num_residuals(), 0.0);
    // A point behind the camera has no residual: counted as a large one.
    if (!cost->Evaluate(blocks.data(), r.data(), nullptr))
      for (double& v : r) v = 1e3;
    double s2 = 0;
    for (double v : r) s2 += v * v;
    chi2_total += s2;
    const bool pixel =
        e.kind == ResidualKind::kCorner || e.kind == ResidualKind::kDot;
    const bool in_sigmas = e.kind == ResidualKind::kBoard ||
                           e.kind == ResidualKind::kDepthNuisance ||
                           e.kind == ResidualKind::kDepthScale ||
                           e.kind == ResidualKind::kArmPose ||
                           e.kind == ResidualKind::kStereoPrior ||
                           e.kind == ResidualKind::kTargetPose;
    ResidualGroup& g = group(e.kind, e.kind == ResidualKind::kTouch ? "mm"
                                     : pixel                        ? "px"
                                                                    : "sigma");
    g.chi2 += s2;
    g.count += e.size;
    // Groups of priors report their RMS in sigmas.
    g.rms +=
        in_sigmas ? s2 : s2 * e.sigma * e.sigma * e.unit_scale * e.unit_scale;
    const double norm = std::sqrt(s2);
    if ((e.kind == ResidualKind::kTouch || pixel) &&
        norm > options_.outlier_threshold_sigmas)
      set.outliers.push_back({ResidualKindName(e.kind), e.what, norm});
    if (e.kind == ResidualKind::kTouch) {
      TouchResidual t;
      t.arm = e.arm->name;
      t.touch_index = e.touch_index;
      const TouchObservation& obs_touch = e.arm->touches[e.touch_index];
      t.dot_index = obs_touch.is_top ? -1 : obs_touch.dot_index;
      t.dot_id = e.index;
      t.sigma = e.sigma;
      t.error_in_arm = Eigen::Vector3d(r[0], r[1], r[2]) * e.sigma;
      t.error_in_board = BlockToPose(e.arm_block).rotation() * t.error_in_arm;
      set.touches.push_back(t);
    } else if (e.kind == ResidualKind::kTargetPose) {
      TargetPoseResidual t;
      t.view = static_cast<size_t>(e.view);
      t.error_t = Eigen::Vector3d(r[0], r[1], r[2]) * e.sigma;
      t.error_r = Eigen::Vector3d(r[3], r[4], r[5]) * e.sigma_r;
      t.sigma_t = e.sigma;
      t.sigma_r = e.sigma_r;
      set.target_poses.push_back(t);
      if (norm > options_.outlier_threshold_sigmas)
        set.outliers.push_back({ResidualKindName(e.kind), e.what, norm});
    } else if (pixel) {
      PixelResidual p;
      p.view = static_cast<size_t>(e.view);
      p.camera = e.camera;
      p.kind = ResidualKindName(e.kind);
      p.index = e.index;
      p.detected = e.detected;
      p.predicted = e.detected + Eigen::Vector2d(r[0], r[1]) * e.sigma;
      p.sigma_px = e.sigma;
      p.right_eye = e.right_eye;
      set.pixels.push_back(p);
    }
  }
  // Depth: point-to-plane distances after the view's nuisance.
  for (size_t k = 0; k < parts_.size(); ++k)
    for (const auto& d : parts_[k].depth_views) {
      const CameraPart& part = parts_[k];
      const double* mount = CameraMountBlock(part.rig);
      const double* nu = d.nuisance;
      const double* st = d.static_nuisance;
      const auto r = DepthPlaneCost::PointResiduals(
          d.points, d.sigmas, mount, d.link, d.delta, part.pose.data(), nu, st,
          part.depth_scale.data());
      const double zero[3] = {0, 0, 0};
      const auto r_raw = DepthPlaneCost::PointResiduals(
          d.points, d.sigmas, mount, d.link, d.delta, part.pose.data(), zero,
          zero, part.depth_scale.data());
      DepthResiduals out;
      out.view = d.view;
      out.camera = static_cast<int>(k);
      out.nuisance =
          Eigen::Vector3d(nu[0] + st[0], nu[1] + st[1], nu[2] + st[2]);
      out.nuisance_sigma = Eigen::Vector3d(
          d.nuisance_sigma[0], d.nuisance_sigma[1], d.nuisance_sigma[2]);
      out.pixel = ProjectPoints(d.points, part.obs->camera->color);
      out.inflation = d.inflation;
      ResidualGroup& g = group(ResidualKind::kDepth, "mm");
      double raw2 = 0;
      for (size_t i = 0; i < r.size(); ++i) {
        const double metres = r[i] * d.sigmas[i];
        out.residual.push_back(metres);
        out.sigma.push_back(d.sigmas[i] / d.inflation);
        raw2 += std::pow(r_raw[i] * d.sigmas[i], 2);
        g.rms += metres * metres * kMetresToMm * kMetresToMm;
        const double whitened = r[i] * d.inflation;
        g.chi2 += whitened * whitened;
        chi2_total += whitened * whitened;
        ++g.count;
      }
      out.raw_rms = r.empty() ? 0 : std::sqrt(raw2 / r.size());
      set.depth.push_back(std::move(out));
    }
  for (auto& [kind, g] : groups) {
    if (g.count > 0) g.rms = std::sqrt(g.rms / g.count);
    // The group's share of the redundancy, in proportion to its residuals.
    const double share =
        static_cast<double>(dof_total) * g.count / std::max(1, n_total);
    g.variance_factor = share > 0 ? g.chi2 / share : 0;
    set.groups.push_back(g);
  }
  set.variance_factor = n_total > 0 ? chi2_total / dof_total : 0;
  return set;
}

}  // namespace touchcal
