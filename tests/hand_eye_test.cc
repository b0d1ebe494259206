#include <gtest/gtest.h>

#include <random>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

// Views of a camera on an arm tip: T_board_arm * T_arm_tip(i) * X =
// T_board_camera(i); tip poses drawn around a nominal one with rotations of
// up to ~25 deg about varied axes.
struct HandEyeScene {
  Rigid3 X, Z;  // T_tip_camera, T_board_arm
  std::vector<Rigid3> T_arm_tip, T_camera_board;
};

HandEyeScene MakeScene(int views, double noise_t, double noise_r,
                       std::mt19937& rng) {
  HandEyeScene s;
  s.X = Rigid3::FromRotationVector({0.04, -0.03, 1.15}, {0.004, -0.006, 0.012});
  s.Z = Rigid3::FromRotationVector({1.7, 0.3, 0.2}, {0.02, 0.21, 0.24});
  std::normal_distribution<double> n01(0, 1);
  // Nominal tip pose: camera 0.3 m above the board looking down.
  const Rigid3 T_board_camera0(ExpSO3({M_PI, 0, 0}),
                               Eigen::Vector3d(0, 0, 0.3));
  for (int i = 0; i < views; ++i) {
    const Eigen::Vector3d r(0.25 * n01(rng), 0.25 * n01(rng), 0.4 * n01(rng));
    // Rotate the camera about a point near the board origin so it keeps
    // looking at the board, and vary its distance by a few cm. (With one
    // exact fixed point, t_camera_board is the same in every view and OpenCV's
    // Andreff and Li solvers lose the translation.)
    const Eigen::Vector3d pivot(0.01 * n01(rng), 0.01 * n01(rng), 0);
    const Rigid3 T_board_camera =
        Rigid3(ExpSO3(r), pivot - ExpSO3(r) * pivot) * T_board_camera0 *
        Rigid3(Eigen::Quaterniond::Identity(),
               Eigen::Vector3d(0, 0, 0.03 * n01(rng)));
    Rigid3 T_arm_tip = s.Z.inverse() * T_board_camera * s.X.inverse();
    T_arm_tip = Perturb(
        T_arm_tip, (Vector6d() << noise_t * n01(rng), noise_t * n01(rng),
                    noise_t * n01(rng), noise_r * n01(rng), noise_r * n01(rng),
                    noise_r * n01(rng))
                       .finished());
    s.T_arm_tip.push_back(T_arm_tip);
    s.T_camera_board.push_back(T_board_camera.inverse());
  }
  return s;
}

TEST(HandEyeTest, NoiseFreeEveryMethodIsExact) {
  std::mt19937 rng(11);
  const HandEyeScene s = MakeScene(6, 0, 0, rng);
  ASSERT_EQ(HandEyeMethodNames().size(), 7u);
  for (const auto& method : HandEyeMethodNames()) {
    const HandEyeResult r = SolveHandEye(s.T_arm_tip, s.T_camera_board, method);
    // Exact data: only the solvers' round-off; the issue asks 1e-6 m, 1e-5 rad.
    EXPECT_LT(TranslationError(r.T_tip_camera, s.X), 1e-6) << method;
    EXPECT_LT(RotationError(r.T_tip_camera, s.X), 1e-5) << method;
    EXPECT_LT(TranslationError(r.T_board_arm, s.Z), 1e-6) << method;
    EXPECT_LT(RotationError(r.T_board_arm, s.Z), 1e-5) << method;
  }
}

TEST(HandEyeTest, SmallKinematicNoiseGivesSmallErrors) {
  std::mt19937 rng(12);
  // 0.1 mm / 0.5 mrad of tip-pose noise over 10 views: errors stay well
  // under 2 mm / 0.5 deg for every method (lever arm 0.3 m x 0.5 mrad
  // = 0.15 mm per view).
  const HandEyeScene s = MakeScene(10, 1e-4, 5e-4, rng);
  for (const auto& method : HandEyeMethodNames()) {
    const HandEyeResult r = SolveHandEye(s.T_arm_tip, s.T_camera_board, method);
    EXPECT_LT(TranslationError(r.T_tip_camera, s.X), 2e-3) << method;
    EXPECT_LT(RotationError(r.T_tip_camera, s.X), 0.5 * M_PI / 180) << method;
    EXPECT_LT(TranslationError(r.T_board_arm, s.Z), 2e-3) << method;
  }
}

TEST(HandEyeTest, ErrorsForTooFewViewsAndUnknownMethod) {
  std::mt19937 rng(13);
  const HandEyeScene s = MakeScene(2, 0, 0, rng);
  EXPECT_THROW(SolveHandEye(s.T_arm_tip, s.T_camera_board, "park"),
               CalibrationError);
  const HandEyeScene s6 = MakeScene(6, 0, 0, rng);
  EXPECT_THROW(SolveHandEye(s6.T_arm_tip, s6.T_camera_board, "nope"),
               CalibrationError);
}

}  // namespace
}  // namespace touchcal
