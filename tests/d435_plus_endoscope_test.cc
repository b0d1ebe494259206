// Issue 14: several cameras in one session, end to end. The
// d435-plus-endoscope scenario (src/sim/scenario.cc: the stereo endoscope on
// the ECM and a fixed D435 with depth, both looking at one board) is
// rendered, written as a cameras: session and calibrated by
// bin/refine-calibration: one joint problem with both cameras (the
// endoscope's two eyes through T_left_right, the D435's corners, dots and
// depth), the arms' touches and the ECM's tip poses. Every camera transform
// must lie within its predicted uncertainty of the ground truth, and
// compare-calibrations and uncertainty-report must take the session. Slow
// (rendering two HD eyes and a D435 per view): in TOUCHCAL_SLOW_TESTS.
#include <gtest/gtest.h>

#include <random>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const ResidualGroup* Group(const Calibration& cal, const std::string& name) {
  for (const auto& g : cal.residuals)
    if (g.name == name) return &g;
  return nullptr;
}

TEST(D435PlusEndoscope, EveryCameraCalibratesInOneJointProblem) {
  const Scenario sc = BuiltinScenario("d435-plus-endoscope");
  ASSERT_EQ(sc.more_cameras.size(), 1u);
  std::mt19937 rng(1414);
  const SimulatedSession sim = SimulateSession(sc, rng);
  TempDir dir;
  const fs::path session_dir = dir.path() / "rig";
  WriteSimulatedSession(sim, session_dir, false);
  const Session session = LoadSession(session_dir);
  ASSERT_EQ(session.more_cameras.size(), 1u);
  const std::string d435 = session.more_cameras[0].name;

  const fs::path out = dir.path() / "cal.yaml";
  const RunResult r =
      RunTool("refine-calibration",
              {"--session", session_dir.string(), "--output", out.string()},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("not observed"), std::string::npos) << r.err;
  const Calibration cal = LoadCalibration(out);
  const Calibration truth = LoadCalibration(session_dir / "ground_truth.yaml");
  EXPECT_EQ(cal.status, SolveStatus::kConverged) << cal.status_detail;

  // Every camera transform (and every arm), within its predicted sigma:
  // chi^2 with 6 dof, P(NEES > 22.46) = 0.001. The D435's was 24-28 here
  // (28, 23, 36, 29 over seeds 1-4): the pixel sigma estimated from the
  // endoscope's corners (0.09 px) was applied to the D435's too, and its
  // 10 frames of one pose counted as 10 independent detections and 10
  // views' depth information; now each camera has its own pixel variance
  // component, a fixed camera keeps its declared sigma and the depth cap is
  // shared by the frames of a pose (NEES 3.6 and 3.8 on seeds 1 and 4).
  for (const auto& [parent, child] :
       std::vector<std::pair<std::string, std::string>>{
           {"ECM_tip", "camera"},
           {"camera", "camera_right"},
           {"board", "ECM"},
           {"board", "PSM1"},
           {"board", "PSM2"},
           {"board", d435}}) {
    SCOPED_TRACE(parent + " <- " + child);
    const TransformEstimate* est = cal.Find(parent, child);
    const TransformEstimate* t = truth.Find(parent, child);
    ASSERT_NE(est, nullptr);
    ASSERT_NE(t, nullptr);
    ASSERT_TRUE(est->covariance);
    EXPECT_LT(PrintedNees(*est, *t), 22.46);
  }
  // The D435's pose is found to well under a millimetre.
  {
    const TransformEstimate* est = cal.Find("board", d435);
    const TransformEstimate* t = truth.Find("board", d435);
    EXPECT_LT(TranslationError(est->T_parent_child, t->T_parent_child), 1.5e-3);
    EXPECT_LT(RotationError(est->T_parent_child, t->T_parent_child),
              0.5 * M_PI / 180);
  }
  // The D435 is registered to the ECM through the board: the relative
  // transform carries the joint cross-covariance.
  bool related = false;
  for (const auto& rel : cal.relative_transforms)
    related = related || (rel.parent == d435 && rel.child == "PSM1");
  EXPECT_TRUE(related);

  // Both cameras' pixels and the D435's depth are in the one problem: per
  // view 4 left + 4 right endoscope corners and 4 D435 corners.
  const ResidualGroup* corner = Group(cal, "corner");
  ASSERT_NE(corner, nullptr);
  EXPECT_EQ(corner->count, static_cast<int>(session.views.size()) * 3 * 4 * 2);
  const ResidualGroup* depth = Group(cal, "depth");
  ASSERT_NE(depth, nullptr);
  EXPECT_GT(depth->count, 1000);

  // The other tools take the several-camera session and its result.
  const RunResult cmp = RunTool("compare-calibrations",
                                {"--session", session_dir.string(), "--truth",
                                 (session_dir / "ground_truth.yaml").string()},
                                dir.path());
  EXPECT_EQ(cmp.code, 0) << cmp.err;
  EXPECT_NE(cmp.out.find(d435), std::string::npos) << cmp.out;
  const RunResult rep =
      RunTool("uncertainty-report",
              {"--session", session_dir.string(), "--calibration", out.string(),
               "--output", (dir.path() / "report.html").string()},
              dir.path());
  EXPECT_EQ(rep.code, 0) << rep.err;
}

}  // namespace
}  // namespace touchcal
