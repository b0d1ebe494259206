// A divot board seen by a camera (issue 25, U13): the camera sees each
// divot's mouth on the surface, the touches rest at the apexes, depth_m
// below. The simulator renders the divots (the mouth and the cone's dark
// interior) and the dot observation projects the mouth's centre. Before,
// the dot observation projected the apex: on the paper's fixed D435 with a
// 90-degree, 2.5 mm divot board the rendered sessions gave board<-camera
// NEES far above its 6 dof.
#include <gtest/gtest.h>

#include <random>

#include "tests/test_util.h"
#include "touchcal/board_print.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

Scenario DivotScenario() {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.board = WithDivots(sc.board, Divot{90.0, 0.0025}, "paper");
  sc.num_views = 2;
  return sc;
}

TEST(DivotSession, TheCameraSeesTheMouthAndTheTouchIsTheApex) {
  const Board b = DivotScenario().board;
  const Eigen::Vector3d apex = b.dots[0].xyz;
  EXPECT_DOUBLE_EQ(apex.z(), -0.0025);
  EXPECT_EQ(b.SeenPoint(apex), Eigen::Vector3d(apex.x(), apex.y(), 0.0));
  const Board flat = BuiltinScenario("paper-fixed-camera").board;
  EXPECT_EQ(flat.SeenPoint(flat.dots[0].xyz), flat.dots[0].xyz);
}

// A scenario file's board.divot makes the base's board a divot board.
TEST(DivotSession, ScenarioFilesGiveADivotBoard) {
  TempDir dir;
  const auto file = dir.path() / "divots.yaml";
  WriteText(file,
            "base: paper-fixed-camera\n"
            "board: {divot: {cone_angle_deg: 90, depth_m: 0.0025}}\n");
  const Scenario sc = LoadScenario(file);
  ASSERT_TRUE(sc.board.divot.has_value());
  EXPECT_DOUBLE_EQ(sc.board.divot->depth_m, 0.0025);
  for (const Dot& d : sc.board.dots) EXPECT_DOUBLE_EQ(d.xyz.z(), -0.0025);
  WriteText(file,
            "base: paper-fixed-camera\n"
            "board: {divot: {cone_angle_deg: 10, depth_m: 0.0025}}\n");
  try {
    LoadScenario(file);
    ADD_FAILURE() << "a 10-degree cone was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("board.divot.cone_angle_deg"),
              std::string::npos)
        << e.what();
  }
}

// Rendered sessions (images, the front end's marker, dot and depth
// detection) calibrated end to end: board<-camera and board<-PSM1 within
// their claimed covariance. 6 dof: a NEES above 22.5 has p < 1e-3.
TEST(DivotSession, RenderedDivotSessionCalibratesWithinItsCovariance) {
  const Scenario sc = DivotScenario();
  std::mt19937 rng(3);
  {
    TempDir dir;
    const SimulatedSession sim = SimulateSession(sc, rng);
    WriteSimulatedSession(sim, dir.path(), false);
    const Session session = LoadSession(dir.path());
    ASSERT_TRUE(session.board.divot.has_value());
    // The front end finds every divot's mouth where the truth puts it.
    const Observations obs = Observe(session);
    for (size_t v = 0; v < obs.views.size(); ++v) {
      ASSERT_EQ(obs.views[v].dots_px.size(), sc.board.dots.size());
      const Rigid3& T = sim.truth.T_camera_board[v];
      for (const auto& [i, px] : obs.views[v].dots_px) {
        // The mouth's centre: depth_m above the (true) apex.
        const Eigen::Vector3d mouth =
            T * (sim.truth.true_dots[i] + Eigen::Vector3d(0, 0, 0.0025));
        const Eigen::Vector2d expected =
            ProjectPoints({mouth}, session.camera->color)[0];
        EXPECT_LT((px - expected).norm(), 0.5) << "view " << v << " dot " << i;
      }
    }
    const Calibration cal = CalibrateObservations(obs);
    for (const char* arm : {"camera", "PSM1"}) {
      const TransformEstimate* est = cal.Find("board", arm);
      const TransformEstimate* t = sim.truth.truth.Find("board", arm);
      ASSERT_TRUE(est && t && est->covariance) << arm;
      const double nees = PrintedNees(*est, *t);
      EXPECT_LT(nees, 22.5) << arm;
      EXPECT_LT((est->T_parent_child.t - t->T_parent_child.t).norm(), 1.5e-3)
          << arm;
    }
    for (const auto& g : cal.residuals)
      if (g.name == "dot" || g.name == "corner")
        EXPECT_LT(g.variance_factor, 3.0) << g.name;
  }
}

// U14: a divot centres the tip, so its touches scatter ~0.03 mm while a
// plan's touch_sigma describes a hand-guided touch (0.8 mm). Observation-
// level sessions of the same board with such touches: the touch group's
// chi^2/dof is ~1e-3, and the refinement says the covariance is
// pessimistic; with a touch_sigma that fits the touches it says nothing.
Scenario TightTouches(double touch_sigma) {
  Scenario sc = DivotScenario();
  sc.fast_dot_centres = true;
  for (SimArm& a : sc.arms) {
    a.touch_noise = 3.0e-5;
    a.touch_sigma = touch_sigma;
  }
  return sc;
}

int PessimisticTouchWarnings(const Calibration& cal) {
  int n = 0;
  for (const std::string& w : cal.warnings)
    n += w.rfind("pessimistic noise model: touch residuals", 0) == 0;
  return n;
}

TEST(DivotSession, TouchesFarInsideTouchSigmaAreWarned) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    const Calibration cal = CalibrateObservations(
        SimulateObservations(TightTouches(8e-4), rng, nullptr));
    ASSERT_EQ(PessimisticTouchWarnings(cal), 1) << trial;
    for (const std::string& w : cal.warnings)
      if (w.rfind("pessimistic", 0) == 0) std::printf("%s\n", w.c_str());
  }
  for (int trial = 0; trial < 3; ++trial) {
    const Calibration cal = CalibrateObservations(
        SimulateObservations(TightTouches(3e-5), rng, nullptr));
    EXPECT_EQ(PessimisticTouchWarnings(cal), 0) << trial;
    // On its share of the dof the touch group looks pessimistic even here
    // (0.57 to 0.66): the test takes its redundancy.
    for (const auto& g : cal.residuals)
      if (g.name == "touch")
        std::printf("touch_sigma 0.03 mm: touch chi^2 / its dof share %.2f\n",
                    g.variance_factor);
  }
}

}  // namespace
}  // namespace touchcal
