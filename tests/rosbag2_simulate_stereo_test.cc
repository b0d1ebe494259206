// simulate-session --format rosbag2 (and rosbag, with ROS 1) on a stereo
// scenario (issue 14, endoscope-ecm: a pair with a rotation between the
// eyes): a stereo bag with its plan and ground truth that imports to the
// session simulated in-process with the same seed (T_left_right with its
// rotation to 1e-9), the same ground truth; a scenario with further cameras is
// refused before anything is simulated or written. Label slow (full-size
// endoscope images).
#include <gtest/gtest.h>

#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

TEST(SimulateStereoBag, ImportsToTheSimulatedSession) {
  TempDir dir;
  const std::string d = dir.path().string();
  // What the tool simulates: the scenario with the flags' overrides.
  Scenario scenario = BuiltinScenario("endoscope-ecm");
  scenario.num_views = 2;
  scenario.supersample = 1;
  std::mt19937 rng(3);
  const SimulatedSession sim = SimulateSession(scenario, rng);
  ASSERT_FALSE(
      sim.session.camera->right->T_left_right.q.toRotationMatrix().isIdentity(
          1e-6));  // the writer carries a rotation
  std::vector<std::pair<std::string, std::string>> outputs = {
      {"rosbag2", "rec.mcap"}, {"rosbag2", "rec2"}};
#ifdef TOUCHCAL_HAVE_ROS
  outputs.push_back({"rosbag", "rec1.bag"});
#endif
  for (const auto& [format, name] : outputs) {
    SCOPED_TRACE(name);
    const fs::path bag = dir.path() / name;
    const RunResult sim_run = RunTool(
        "simulate-session",
        {"--scenario", "endoscope-ecm", "--seed", "3", "--num_views", "2",
         "--supersample", "1", "--format", format, "--output", bag.string()},
        dir.path());
    ASSERT_EQ(sim_run.code, 0) << sim_run.err;
    const std::string stem = (dir.path() / fs::path(name).stem()).string();
    const fs::path plan = stem + ".plan.yaml";
    const fs::path truth = stem + ".ground_truth.yaml";
    ASSERT_TRUE(fs::exists(plan));
    ASSERT_TRUE(fs::exists(truth));
    const fs::path out = d + "/in-" + name;
    const RunResult r =
        RunTool("import-session",
                {"--format", format, "--input", bag.string(), "--plan",
                 plan.string(), "--output", out.string()},
                dir.path());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("stereo baseline"), std::string::npos) << r.err;
    const Session s = LoadSession(out);
    ExpectSimulatedSession(s, sim);
    // The session holds the stereo calibration the scenario gives (its
    // nominal T_left_right, checked above); the ground truth beside the bag
    // is the in-process simulation's, with the true camera_right.
    EXPECT_EQ(ReadText(truth), GroundTruthToYaml(sim.truth));
    EXPECT_NE(ReadText(truth).find("child: camera_right"), std::string::npos);
  }
}

TEST(SimulateStereoBag, FurtherCamerasAreRefused) {
  TempDir dir;
  for (const std::string format : {"rosbag2", "rosbag"}) {
    const fs::path bag =
        dir.path() / (format == "rosbag" ? "rec.bag" : "rec.db3");
    const RunResult r = RunTool("simulate-session",
                                {"--scenario", "d435-plus-endoscope",
                                 "--format", format, "--output", bag.string()},
                                dir.path());
    EXPECT_EQ(r.code, 2) << r.err;
#ifndef TOUCHCAL_HAVE_ROS
    if (format == "rosbag") continue;  // refused for want of ROS 1
#endif
    EXPECT_NE(r.err.find("has 1 extra camera(s) (more_cameras), which bags do "
                         "not hold yet"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(bag));
    EXPECT_FALSE(fs::exists(dir.path() / "rec.plan.yaml"));
  }
}

}  // namespace
}  // namespace touchcal
