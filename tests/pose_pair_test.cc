// Pose-pair sessions (docs/pose-pairs.md): the target-pose cost, the
// session format, the MoveIt / easy_handeye importers, MoveIt
// Calibration's real samples against its own published solution, and a
// Monte-Carlo of the refinement against OpenCV's hand-eye methods.
#include <gtest/gtest.h>

#include <random>

#include "problems/target_pose_cost.h"
#include "tests/test_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/report.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

fs::path MoveItSamples() {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / "moveit-pose-samples" /
         "pose_samples.json";
}

// ---- The cost ---------------------------------------------------------------

std::array<double, 7> Block(const Rigid3& T) {
  return {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()};
}

TEST(TargetPoseCost, ZeroAtTheTruthAndHandValues) {
  const Rigid3 T_board_arm =
      Rigid3::FromRotationVector({0.1, -0.2, 0.3}, {0.3, 0.1, -0.2});
  const Rigid3 T_arm_tip =
      Rigid3::FromRotationVector({2.9, 0.1, 0.2}, {0.4, 0.0, 0.3});
  const Rigid3 T_tip_camera =
      Rigid3::FromRotationVector({0.05, 0.0, 0.4}, {0.06, 0.0, 0.09});
  const Rigid3 T_camera_board =
      (T_board_arm * T_arm_tip * T_tip_camera).inverse();
  const MountLink link{T_arm_tip, false};
  const auto first = Block(T_board_arm), last = Block(T_tip_camera);
  const double delta[6] = {0, 0, 0, 0, 0, 0};
  double r[6];
  TargetPoseCost exact(T_camera_board, link, 0.002, 0.01);
  ASSERT_TRUE(exact(first.data(), last.data(), delta, r));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  // Measured 2 mm off along the camera's y and 0.02 rad about its x: the
  // prediction is 2 mm short (-1 sigma) and rotated by -0.02 rad (-2 sigma).
  const Rigid3 off(
      Rigid3::FromRotationVector({0.02, 0, 0}, {0, 0, 0}).q * T_camera_board.q,
      T_camera_board.t + Eigen::Vector3d(0, 0.002, 0));
  TargetPoseCost cost(off, link, 0.002, 0.01);
  ASSERT_TRUE(cost(first.data(), last.data(), delta, r));
  EXPECT_NEAR(r[0], 0, 1e-9);
  EXPECT_NEAR(r[1], -1, 1e-9);
  EXPECT_NEAR(r[2], 0, 1e-9);
  EXPECT_NEAR(r[3], -2, 1e-6);
  EXPECT_NEAR(r[4], 0, 1e-6);
  EXPECT_NEAR(r[5], 0, 1e-6);
}

TEST(TargetPoseCost, JacobianMatchesFiniteDifferences) {
  const Rigid3 T_board_arm =
      Rigid3::FromRotationVector({0.1, -0.2, 0.3}, {0.3, 0.1, -0.2});
  const Rigid3 T_arm_tip =
      Rigid3::FromRotationVector({2.9, 0.1, 0.2}, {0.4, 0.0, 0.3});
  const Rigid3 T_tip_camera =
      Rigid3::FromRotationVector({0.05, 0.0, 0.4}, {0.06, 0.0, 0.09});
  const Rigid3 measured =
      Rigid3::FromRotationVector({0.01, 0.02, -0.01}, {0.001, 0, 0}) *
      (T_board_arm * T_arm_tip * T_tip_camera).inverse();
  std::unique_ptr<ceres::CostFunction> cost(TargetPoseCost::Create(
      measured, MountLink{T_arm_tip, false}, 0.002, 0.01));
  auto first = Block(T_board_arm), last = Block(T_tip_camera);
  std::array<double, 6> delta = {1e-4, -2e-4, 3e-4, 1e-3, -1e-3, 2e-3};
  double* params[] = {first.data(), last.data(), delta.data()};
  double r[6], J0[6 * 7], J1[6 * 7], J2[6 * 6];
  double* jac[] = {J0, J1, J2};
  ASSERT_TRUE(cost->Evaluate(params, r, jac));
  // Central differences in every ambient coordinate.
  const int sizes[] = {7, 7, 6};
  for (int b = 0; b < 3; ++b)
    for (int k = 0; k < sizes[b]; ++k) {
      const double h = 1e-6, keep = params[b][k];
      double rp[6], rm[6];
      params[b][k] = keep + h;
      cost->Evaluate(params, rp, nullptr);
      params[b][k] = keep - h;
      cost->Evaluate(params, rm, nullptr);
      params[b][k] = keep;
      for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(jac[b][i * sizes[b] + k], (rp[i] - rm[i]) / (2 * h), 1e-4)
            << "block " << b << " coordinate " << k << " residual " << i;
    }
}

// ---- Format and importers -------------------------------------------------

TEST(PosePairSession, RoundTripsThroughTheFile) {
  std::mt19937 rng(3);
  PosePairScenario sc;
  sc.declare_target_sigma = true;
  const SimulatedPosePairs sim = SimulatePosePairs(sc, rng);
  const std::string yaml = SessionToYaml(sim.session);
  EXPECT_NE(yaml.find("target: {type: external}"), std::string::npos) << yaml;
  EXPECT_NE(
      yaml.find("target_pose_sigma: {translation: 0.001, rotation: 0.005}"),
      std::string::npos)
      << yaml;
  EXPECT_EQ(yaml.find("color:"), std::string::npos) << yaml;
  const Session back = SessionFromYaml(yaml);
  EXPECT_EQ(SessionToYaml(back), yaml);
  ASSERT_EQ(back.views.size(), 15u);
  EXPECT_TRUE(back.views[3].target_pose);
  EXPECT_FALSE(back.camera->has_color);
  // Images with an external target are refused by name.
  std::string bad = yaml;
  bad.replace(bad.find("  - {target_pose"), 5, "  - {color: c.png, ");
  try {
    SessionFromYaml(bad);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(
        std::string(e.what()).find("views[0]: has images, but board.target is "
                                   "external"),
        std::string::npos)
        << e.what();
  }
}

// MoveIt Calibration's 50 real eye-to-hand samples: the camera in the robot
// base as MoveIt's own test asserts it (handeye_solver_test.cpp: translation
// (0.659, -0.249, 0.830) and eulerAngles(0, 1, 2) (0.230, -2.540, 1.950),
// each within Eigen's isApprox(., 0.01)).
TEST(PosePairRealData, MoveItSamplesAgreeWithMoveItsSolution) {
  TempDir dir;
  const RunResult r = RunTool(
      "import-session",
      {"--format", "moveit", "--input", MoveItSamples().string(), "--mount",
       "target-on-arm", "--output", (dir.path() / "s").string()},
      dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("imported 50 pose pairs"), std::string::npos) << r.err;
  const RunResult c = RunTool("refine-calibration",
                              {"--session", (dir.path() / "s").string(),
                               "--output", (dir.path() / "cal.yaml").string()},
                              dir.path());
  ASSERT_EQ(c.code, 0) << c.err;
  const Calibration cal = LoadCalibration(dir.path() / "cal.yaml");
  const auto* t = cal.Find("arm", "camera");
  ASSERT_NE(t, nullptr);
  const Eigen::Vector3d t_ref(0.659, -0.249, 0.830),
      r_ref(0.230, -2.540, 1.950);
  const Eigen::Vector3d euler =
      t->T_parent_child.rotation().eulerAngles(0, 1, 2);
  EXPECT_TRUE(t->T_parent_child.t.isApprox(t_ref, 0.01))
      << t->T_parent_child.t.transpose();
  EXPECT_TRUE(euler.isApprox(r_ref, 0.01)) << euler.transpose();
  // Measured: 1.0 mm and 0.0014 rad (Euler) from MoveIt's rounded figures.
  EXPECT_LT((t->T_parent_child.t - t_ref).norm(), 0.002);
  // With a covariance, in the file.
  ASSERT_TRUE(t->covariance);
  const double sigma_mm =
      std::sqrt(t->covariance->topLeftCorner<3, 3>().trace()) * 1e3;
  EXPECT_GT(sigma_mm, 0.1);
  EXPECT_LT(sigma_mm, 10);
}

// The same samples as an easy_handeye2 samples file give the same result.
TEST(PosePairRealData, EasyHandeyeSamplesOfTheSameDataGiveTheSameCalibration) {
  TempDir dir;
  PosePairImportOptions o;
  o.mount = "target-on-arm";
  const Session moveit = ReadMoveItSamples(MoveItSamples(), o);
  std::ostringstream y;
  y.precision(17);
  y << "samples:\n";
  auto tf = [&](const Rigid3& T) {
    y << "{translation: {x: " << T.t.x() << ", y: " << T.t.y()
      << ", z: " << T.t.z() << "}, rotation: {x: " << T.q.x()
      << ", y: " << T.q.y() << ", z: " << T.q.z() << ", w: " << T.q.w() << "}}";
  };
  for (const View& v : moveit.views) {
    // Eye-on-base: easy_handeye records the robot as effector -> base.
    y << "  - robot: ";
    tf(v.arm_pose->inverse());
    y << "\n    tracking: ";
    tf(*v.target_pose);
    y << "\n";
  }
  WriteText(dir.path() / "lab.samples", y.str());
  // End to end through the tools, with a covariance in the file.
  const RunResult imp =
      RunTool("import-session",
              {"--format", "easy-handeye", "--input",
               (dir.path() / "lab.samples").string(), "--mount",
               "target-on-arm", "--output", (dir.path() / "eh").string()},
              dir.path());
  ASSERT_EQ(imp.code, 0) << imp.err;
  const RunResult ref = RunTool("refine-calibration",
                                {"--session", (dir.path() / "eh").string(),
                                 "--output", (dir.path() / "eh.yaml").string()},
                                dir.path());
  ASSERT_EQ(ref.code, 0) << ref.err;
  const Calibration file = LoadCalibration(dir.path() / "eh.yaml");
  ASSERT_NE(file.Find("arm", "camera"), nullptr);
  EXPECT_TRUE(file.Find("arm", "camera")->covariance);
  const Session eh = ReadEasyHandeyeSamples(dir.path() / "lab.samples", o);
  ASSERT_EQ(eh.views.size(), 50u);
  EXPECT_EQ(eh.name, "lab");
  const Observations a = Observe(moveit), b = Observe(eh);
  const Calibration ca = CalibrateObservations(a),
                    cb = CalibrateObservations(b);
  const auto* ta = ca.Find("arm", "camera");
  const auto* tb = cb.Find("arm", "camera");
  ASSERT_TRUE(ta && tb);
  EXPECT_LT((ta->T_parent_child.t - tb->T_parent_child.t).norm(), 1e-9);
  // Bad files are named.
  WriteText(
      dir.path() / "bad.samples",
      "samples:\n  - robot: {translation: [1, 2], rotation: [0, 0, 0, 1]}\n"
      "    tracking: {translation: [1, 2, 3], rotation: [0, 0, 0, 1]}\n");
  try {
    ReadEasyHandeyeSamples(dir.path() / "bad.samples", o);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "samples[0].robot.translation: expected 3 numbers"),
              std::string::npos)
        << e.what();
  }
  WriteText(dir.path() / "bad.json",
            "[[[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]]");
  try {
    ReadMoveItSamples(dir.path() / "bad.json", o);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: [0]: expected a pair"),
              std::string::npos)
        << e.what();
  }
}

// Rotations about one axis only (OpenCV #24871 solves it without a word):
// refused, naming the axis and what it leaves undetermined.
TEST(PosePairSession, RotationsAboutOneAxisAreRefusedByName) {
  std::mt19937 rng(5);
  PosePairScenario sc;
  sc.single_axis = true;
  const Observations obs = Observe(SimulatePosePairs(sc, rng).session);
  try {
    CalibrateObservations(obs);
    ADD_FAILURE() << "accepted";
  } catch (const CalibrationError& e) {
    const std::string m = e.what();
    EXPECT_NE(
        m.find("tip rotates only about one axis ([0.00, 0.00, 1.00] in the "
               "arm_tip frame"),
        std::string::npos)
        << m;
    EXPECT_NE(m.find("leaves T_arm_tip_camera undetermined along that axis"),
              std::string::npos)
        << m;
  }
}

// The report of a pose-pair session: every sample's residual in mm and
// deg, and the bad sample named to drop or re-take.
TEST(PosePairReport, NamesTheSampleToDropOrRetake) {
  std::mt19937 rng(9);
  PosePairScenario sc;
  sc.samples = 20;
  sc.declare_target_sigma = true;
  SimulatedPosePairs sim = SimulatePosePairs(sc, rng);
  // Sample 7's detection is 15 mm off (a wrong marker corner, say).
  sim.session.views[7].target_pose->t += Eigen::Vector3d(0.015, 0, 0);
  const Observations obs = Observe(sim.session);
  const Calibration cal = CalibrateObservations(obs);
  const UncertaintyReport rep = BuildUncertaintyReport(sim.session, obs, cal);
  ASSERT_EQ(rep.pose_samples.size(), 20u);
  EXPECT_NE(std::find(rep.sections.begin(), rep.sections.end(), "pose-samples"),
            rep.sections.end());
  const auto& bad = rep.pose_samples[7];
  EXPECT_TRUE(bad.flagged);
  // Part of the 15 mm goes into the sample's own arm-pose error (4.1 mm
  // measured remain); still far above the 1 mm detector sigma.
  EXPECT_GT(bad.translation_mm, 3);
  for (const auto& row : rep.pose_samples)
    if (row.view != 7) EXPECT_LT(row.sigmas, bad.sigmas);
  ASSERT_TRUE(rep.pose_advice);
  EXPECT_EQ(rep.pose_advice->view, 7u);
  EXPECT_EQ(rep.pose_advice->transform, "arm_tip<-camera");
  EXPECT_GT(rep.pose_advice->shift_mm, 0.0);
  EXPECT_NE(rep.html.find("Drop or re-take view 7"), std::string::npos);
}

// ---- Monte-Carlo
// -------------------------------------------------------------

struct Errors {
  double t2 = 0, r2 = 0;
  int n = 0;
};

// 200 simulated recordings per mount (15 samples, 1 mm / 0.29 deg detector
// noise and 0.3 mm / 0.057 deg kinematic noise, both unknown to the
// solver): refined against OpenCV's Tsai, Park and Daniilidis on the
// hand-eye (camera on the arm: arm_tip<-camera; target on the arm:
// arm<-camera), and the NEES of the refined hand-eye.
class PosePairMonteCarlo : public ::testing::TestWithParam<std::string> {};

TEST_P(PosePairMonteCarlo, RefinedBeatsOpenCvWithAnHonestCovariance) {
  const bool on_arm = GetParam() == "camera-on-arm";
  const std::string parent = on_arm ? "arm_tip" : "arm";
  std::map<std::string, Errors> errors;
  double nees_sum = 0;
  int nees_n = 0;
  const std::vector<std::string> methods = {"opencv-tsai", "opencv-park",
                                            "opencv-daniilidis"};
  for (int trial = 0; trial < 200; ++trial) {
    std::mt19937 rng(1000 + trial);
    PosePairScenario sc;
    sc.mount = GetParam();
    const SimulatedPosePairs sim = SimulatePosePairs(sc, rng);
    const Observations obs = Observe(sim.session);
    const Rigid3 truth = sim.truth.Find(parent, "camera")->T_parent_child;
    auto add = [&](const std::string& name, const Calibration& cal) {
      const auto* t = cal.Find(parent, "camera");
      ASSERT_NE(t, nullptr) << name;
      Errors& e = errors[name];
      e.t2 += (t->T_parent_child.t - truth.t).squaredNorm();
      e.r2 += std::pow(t->T_parent_child.q.angularDistance(truth.q), 2);
      ++e.n;
    };
    for (const auto& m : methods) add(m, SolveSeedMethod(obs, m));
    const Calibration refined = CalibrateObservations(obs);
    add("refined", refined);
    const auto* t = refined.Find(parent, "camera");
    ASSERT_TRUE(t->covariance);
    nees_sum += Nees(truth, t->T_parent_child, *t->covariance);
    ++nees_n;
  }
  const double nees = nees_sum / nees_n;
  std::printf(
      "pose pairs (%s), 200 trials: mean NEES of %s<-camera %.2f (6 dof)\n",
      GetParam().c_str(), parent.c_str(), nees);
  for (const auto& [name, e] : errors)
    std::printf("  %-18s RMS %.3f mm, %.4f deg\n", name.c_str(),
                std::sqrt(e.t2 / e.n) * 1e3,
                std::sqrt(e.r2 / e.n) * 180 / M_PI);
  const Errors& ref = errors["refined"];
  for (const auto& m : methods) {
    EXPECT_LE(ref.t2, errors[m].t2) << m;
    EXPECT_LE(ref.r2, errors[m].r2) << m;
  }
  EXPECT_GE(nees, 4.5);
  EXPECT_LE(nees, 7.5);
}

INSTANTIATE_TEST_SUITE_P(Mounts, PosePairMonteCarlo,
                         ::testing::Values("camera-on-arm", "target-on-arm"));

}  // namespace
}  // namespace touchcal
