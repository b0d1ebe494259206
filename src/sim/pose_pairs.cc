// Simulated pose-pair sessions (include/touchcal/simulator.h,
// docs/pose-pairs.md): a robot moves a camera over a fixed target (or a
// target in front of a fixed camera); each sample records the tip pose with
// kinematic noise and a detector's T_camera_target with detection noise.
#include <cmath>
#include <random>

#include "touchcal/simulator.h"

namespace touchcal {

namespace {

Eigen::Vector3d Gaussian3(std::mt19937& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

// T with a left perturbation: R = Exp(r) R, t = t + dt.
Rigid3 Perturbed(const Rigid3& T, const Eigen::Vector3d& dt,
                 const Eigen::Vector3d& r) {
  return Rigid3(Rigid3::FromRotationVector(r, Eigen::Vector3d::Zero()).q * T.q,
                T.t + dt);
}

// A rotation vector uniform in the ball of the given radius (rad).
Eigen::Vector3d InBall(std::mt19937& rng, double radius) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(u(rng), u(rng), u(rng));
  } while (v.norm() > 1.0);
  return v * radius;
}

}  // namespace

SimulatedPosePairs SimulatePosePairs(const PosePairScenario& sc,
                                     std::mt19937& rng) {
  const bool on_arm = sc.mount == "camera-on-arm";
  const std::string arm = "arm";
  const double spread = sc.rotation_spread_deg * M_PI / 180;
  // A tool flange 40 cm in front of the robot, 30 cm up, pointing down.
  const Rigid3 T_arm_tip0(
      Rigid3::FromRotationVector(Eigen::Vector3d(M_PI, 0, 0),
                                 Eigen::Vector3d::Zero())
          .q,
      Eigen::Vector3d(0.40, 0.0, 0.30));
  SimulatedPosePairs out;
  Session& s = out.session;
  s.name = "sim-pose-pairs";
  s.board.target.type = "external";
  Arm a;
  a.name = arm;
  s.arms.push_back(a);
  Camera camera;
  camera.has_color = false;
  if (sc.declare_target_sigma)
    camera.target_pose_sigma = PoseSigma{sc.target_sigma_t, sc.target_sigma_r};

  // The unknowns.
  Rigid3 T_tip_camera, T_arm_board;  // camera on the arm
  Rigid3 T_arm_camera, T_tip_board;  // target on the arm
  if (on_arm) {
    camera.mount = arm;
    T_tip_camera = Rigid3::FromRotationVector(
        Eigen::Vector3d(0.05, -0.03, 0.4), Eigen::Vector3d(0.06, 0.01, 0.09));
    // The target 0.4 m in front of the nominal camera, facing it.
    const Rigid3 T_camera_board0 = Rigid3::FromRotationVector(
        Eigen::Vector3d(M_PI, 0, 0), Eigen::Vector3d(0.01, -0.02, 0.40));
    T_arm_board = T_arm_tip0 * T_tip_camera * T_camera_board0;
  } else {
    s.board.mount = arm;
    T_tip_board = Rigid3::FromRotationVector(Eigen::Vector3d(0.02, 0.1, -0.2),
                                             Eigen::Vector3d(0.0, 0.02, 0.05));
    // A camera 0.6 m above the nominal target, looking down at it.
    T_arm_camera = T_arm_tip0 * T_tip_board *
                   Rigid3::FromRotationVector(Eigen::Vector3d(0, 0, 0.3),
                                              Eigen::Vector3d(0.02, 0.01, 0.6));
  }
  s.camera = camera;

  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < sc.samples; ++i) {
    Eigen::Vector3d r;
    if (sc.single_axis) {
      r = Eigen::Vector3d(0, 0, u(rng) * spread);  // about the tool's z only
    } else {
      r = InBall(rng, spread);
    }
    const Eigen::Vector3d dt(u(rng) * sc.translation_spread,
                             u(rng) * sc.translation_spread,
                             u(rng) * sc.translation_spread);
    // Rotation in the tool frame (a wrist motion), translation in the base.
    const Rigid3 T_arm_tip(
        T_arm_tip0.q * Rigid3::FromRotationVector(r, Eigen::Vector3d::Zero()).q,
        T_arm_tip0.t + dt);
    const Rigid3 T_camera_board =
        on_arm ? (T_arm_tip * T_tip_camera).inverse() * T_arm_board
               : T_arm_camera.inverse() * T_arm_tip * T_tip_board;
    View v;
    v.arm_pose = Perturbed(T_arm_tip, Gaussian3(rng, sc.robot_sigma_t),
                           Gaussian3(rng, sc.robot_sigma_r));
    v.target_pose = Perturbed(T_camera_board, Gaussian3(rng, sc.target_sigma_t),
                              Gaussian3(rng, sc.target_sigma_r));
    s.views.push_back(v);
  }

  Calibration& truth = out.truth;
  truth.method = "truth";
  truth.reference = "board";
  if (on_arm) {
    truth.transforms.push_back(
        {"board", arm, T_arm_board.inverse(), std::nullopt});
    truth.transforms.push_back(
        {arm + "_tip", "camera", T_tip_camera, std::nullopt});
  } else {
    truth.transforms.push_back({arm, "camera", T_arm_camera, std::nullopt});
    truth.transforms.push_back(
        {arm + "_tip", "board", T_tip_board, std::nullopt});
  }
  return out;
}

}  // namespace touchcal
