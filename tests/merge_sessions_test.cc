// merge-sessions (tools/merge_sessions.cc, docs/recording.md section 11):
// the views of one session with the arms of an arm-only session, as
// autotouch writes it; another board, an existing output and missing flags
// are refused with nothing written.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

fs::path Dataset(const std::string& name) {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name;
}

// An arm-only session of the dataset's board: PSM1 with its touches moved
// 1 mm along x (as autotouch's would differ), no camera, no views.
Session ArmOnly(const Session& s) {
  Session a;
  a.name = "auto";
  a.board = s.board;
  Arm psm1 = *s.FindArm("PSM1");
  for (Touch& t : psm1.touches)
    for (Eigen::Vector3d& p : t.samples) p.x() += 0.001;
  a.arms = {psm1};
  return a;
}

RunResult Merge(const fs::path& views, const fs::path& arms,
                const fs::path& out, const fs::path& scratch) {
  return RunTool("merge-sessions",
                 {"--views", views.string(), "--arms", arms.string(),
                  "--output", out.string()},
                 scratch);
}

TEST(MergeSessions, TakesTheViewsAndReplacesTheArm) {
  TempDir dir;
  const Session views = LoadSession(Dataset("paper-fixed-camera"));
  const Session arm_only = ArmOnly(views);
  fs::create_directories(dir.path() / "auto");
  SaveSession(arm_only, dir.path() / "auto", false);
  const fs::path out = dir.path() / "merged";
  const RunResult r = Merge(views.dir, dir.path() / "auto", out, dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Session m = LoadSession(out);
  EXPECT_EQ(m.name, views.name);
  ASSERT_EQ(m.views.size(), views.views.size());
  for (size_t v = 0; v < m.views.size(); ++v) {
    EXPECT_EQ(
        cv::norm(LoadColorImage(m, v), LoadColorImage(views, v), cv::NORM_INF),
        0)
        << v;
    EXPECT_EQ(
        cv::norm(LoadDepthImage(m, v), LoadDepthImage(views, v), cv::NORM_INF),
        0)
        << v;
  }
  ASSERT_EQ(m.arms.size(), views.arms.size());
  for (const Arm& a : views.arms) {
    const Arm* got = m.FindArm(a.name);
    ASSERT_NE(got, nullptr) << a.name;
    const Arm& want = a.name == "PSM1" ? arm_only.arms[0] : a;
    ASSERT_EQ(got->touches.size(), want.touches.size()) << a.name;
    for (size_t k = 0; k < want.touches.size(); ++k)
      EXPECT_EQ(got->touches[k].samples, want.touches[k].samples) << a.name;
  }
  // An existing output needs --force.
  const RunResult again =
      Merge(views.dir, dir.path() / "auto", out, dir.path());
  EXPECT_EQ(again.code, 2) << again.err;
}

TEST(MergeSessions, RefusesAnotherBoardAndMissingFlags) {
  TempDir dir;
  const Session views = LoadSession(Dataset("paper-fixed-camera"));
  Session other = ArmOnly(views);
  other.board.dots[3].xyz.x() += 0.002;
  fs::create_directories(dir.path() / "other");
  SaveSession(other, dir.path() / "other", false);
  const fs::path out = dir.path() / "merged";
  const RunResult r = Merge(views.dir, dir.path() / "other", out, dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(
      r.err.find((dir.path() / "other" / "session.yaml").string() + ": board"),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  const RunResult usage =
      RunTool("merge-sessions", {"--views", views.dir.string()}, dir.path());
  EXPECT_EQ(usage.code, 2) << usage.err;
  EXPECT_NE(usage.err.find("--arms"), std::string::npos) << usage.err;
}

}  // namespace
}  // namespace touchcal
