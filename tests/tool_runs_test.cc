// Successful runs of the real tools (import-session, refine-calibration,
// compare-calibrations): every importable recording of ../shared/realdata
// imports and compares, and --exclude leaves a touch out of a bundled
// session. (Failing runs are in tool_errors_test.cc.)
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/metrics.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(TOUCHCAL_BINARY_DIR) / "bin";
const fs::path kDatasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";

fs::path RealData() {
  return fs::path(TOUCHCAL_SOURCE_DIR) / ".." / "shared" / "realdata";
}



// ---- Real recordings --------------------------------------------------------

// The import-session arguments for a folder of ../shared/realdata, by its
// layout (docs/importers.md); empty when the folder is no importable layout
// (e.g. moveit-target-images: single images without robot poses).
std::vector<std::string> ImportArgs(const fs::path& folder) {
  if (fs::exists(folder / "cal_data.yaml"))
    return {"--format", "industrial-calibration"};
  for (const auto& e : fs::directory_iterator(folder)) {
    const std::string name = e.path().filename().string();
    const size_t at = name.find("pose_");  // ViSP's *pose_?Pe_N.yaml
    if (at != std::string::npos && name.compare(at + 6, 3, "Pe_") == 0)
      return {"--format", "visp", "--mount", "camera-on-arm"};
  }
  return {};
}

// Imports a recording and runs compare-calibrations on it with its default
// methods. Chessboard and ChArUco sessions used to fail here with exit 4
// ("view 0: a detected corner is not finite"): the input checks read the
// single marker's corners, never filled for these targets.
void ImportAndCompare(const fs::path& folder,
                      const std::vector<std::string>& how) {
  TempDir tmp;
  const fs::path session = tmp.path() / "session";
  std::vector<std::string> args = how;
  for (const std::string& a : std::vector<std::string>{
           "--input", folder.string(), "--output", session.string(), "--quiet"})
    args.push_back(a);
  const RunResult imported = RunTool("import-session", args, tmp.path());
  ASSERT_EQ(imported.code, 0) << imported.err;
  const RunResult r = RunTool("compare-calibrations",
                              {"--session", session.string()}, tmp.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("not finite"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("refined"), std::string::npos) << r.out;
  std::printf("%s: compare-calibrations exit %d, %zu bytes of table\n",
              folder.filename().string().c_str(), r.code, r.out.size());
}

#define REQUIRE_REALDATA(folder)                                     \
  if (!fs::is_directory(RealData() / folder))                        \
  GTEST_SKIP() << "real data not found at " << (RealData() / folder) \
               << "; it lives in ../shared/realdata beside the checkout"

TEST(RealDataTools, VispEyeInHandCompares) {
  REQUIRE_REALDATA("visp-eye-in-hand");
  ImportAndCompare(RealData() / "visp-eye-in-hand",
                   {"--format", "visp", "--mount", "camera-on-arm"});
}

TEST(RealDataTools, IndustrialCalibrationCharucoCompares) {
  REQUIRE_REALDATA("industrial-calibration-charuco");
  ImportAndCompare(RealData() / "industrial-calibration-charuco",
                   {"--format", "industrial-calibration"});
}

// Every folder there that an importer reads, including any added later.
TEST(RealDataTools, EveryImportableRecordingCompares) {
  if (!fs::is_directory(RealData()))
    GTEST_SKIP() << "real data not found at " << RealData()
                 << "; it lives in ../shared/realdata beside the checkout";
  std::vector<fs::path> folders;
  for (const auto& e : fs::directory_iterator(RealData()))
    if (e.is_directory()) folders.push_back(e.path());
  std::sort(folders.begin(), folders.end());
  int compared = 0;
  for (const fs::path& folder : folders) {
    const std::vector<std::string> how = ImportArgs(folder);
    if (how.empty()) {
      std::printf("%s: no importable layout, skipped\n",
                  folder.filename().string().c_str());
      continue;
    }
    SCOPED_TRACE(folder.filename().string());
    ImportAndCompare(folder, how);
    ++compared;
  }
  EXPECT_GE(compared, 2);  // visp-eye-in-hand, industrial-calibration-charuco
}

// ---- --exclude --------------------------------------------------------------

// datasets/hard has one 8 mm mis-touch of PSM1. refine-calibration flags it;
// --exclude on that touch removes it from the result, which records the
// exclusion.
TEST(ExcludeTool, RefineLeavesOutTheFlaggedTouch) {
  TempDir tmp;
  const std::string session = (kDatasets / "hard").string();
  const fs::path a = tmp.path() / "a.yaml", b = tmp.path() / "b.yaml";
  const RunResult r1 = RunTool(
      "refine-calibration",
      {"--session", session, "--output", a.string(), "--quiet"}, tmp.path());
  ASSERT_EQ(r1.code, 0) << r1.err;
  const Calibration with = LoadCalibration(a);
  EXPECT_TRUE(with.excluded_touches.empty());
  std::string flagged;
  for (const OutlierReport& o : with.outliers)
    if (o.group == "touch" && o.what.rfind("PSM1 dot ", 0) == 0)
      flagged = o.what.substr(9);
  ASSERT_FALSE(flagged.empty()) << "the mis-touch was not flagged";
  const std::string selector = "PSM1:" + flagged;

  const RunResult r2 = RunTool("refine-calibration",
                               {"--session", session, "--exclude", selector,
                                "--output", b.string(), "--quiet"},
                               tmp.path());
  ASSERT_EQ(r2.code, 0) << r2.err;
  const Calibration without = LoadCalibration(b);
  EXPECT_EQ(without.excluded_touches, std::vector<std::string>{selector});
  EXPECT_NE(ReadText(b).find("excluded_touches: [\"" + selector + "\"]"),
            std::string::npos)
      << ReadText(b);
  for (const OutlierReport& o : without.outliers)
    EXPECT_FALSE(o.group == "touch" && o.what.rfind("PSM1", 0) == 0) << o.what;
  // Without the robust loss the mis-touch pulls board -> PSM1 away, and
  // leaving it out brings it back to the truth.
  const Calibration truth =
      LoadCalibration(kDatasets / "hard" / "ground_truth.yaml");
  const Rigid3& T = truth.Find("board", "PSM1")->T_parent_child;
  auto error = [&](const std::vector<std::string>& extra) {
    const fs::path out = tmp.path() / "plain.yaml";
    std::vector<std::string> args = {"--session", session,    "--loss",
                                     "none",      "--output", out.string(),
                                     "--force",   "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = RunTool("refine-calibration", args, tmp.path());
    EXPECT_EQ(r.code, 0) << r.err;
    // Over the workspace (metrics.h), not at the arm base.
    return PointTransferError(
               LoadCalibration(out).Find("board", "PSM1")->T_parent_child, T,
               T.inverse(), WorkspacePoints())
        .rms;
  };
  const double e1 = error({});
  const double e2 = error({"--exclude", selector});
  std::printf(
      "hard, %s excluded: board->PSM1 workspace error without robust loss "
      "%.3f -> "
      "%.3f mm\n",
      selector.c_str(), e1 * 1e3, e2 * 1e3);
  EXPECT_LT(e2, 0.5 * e1);
}

TEST(ExcludeTool, RepeatedAndCommaSeparatedFlags) {
  TempDir tmp;
  const std::string session = (kDatasets / "hard").string();
  const fs::path out = tmp.path() / "c.yaml";
  const RunResult r =
      RunTool("refine-calibration",
              {"--session", session, "--exclude=PSM1:1,PSM2:top", "-exclude",
               "PSM2:2", "--output", out.string(), "--quiet"},
              tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(LoadCalibration(out).excluded_touches,
            (std::vector<std::string>{"PSM1:1", "PSM2:top", "PSM2:2"}));
}

TEST(ExcludeTool, BadSelectorsAreRefused) {
  TempDir tmp;
  const std::string session = (kDatasets / "hard").string();
  const fs::path out = tmp.path() / "d.yaml";
  struct Case {
    std::string tool, selector;
    int code;
    std::string expected;
  };
  for (const Case& c : std::vector<Case>{
           {"refine-calibration", "PSM1", 2, "--exclude: PSM1: no ':'"},
           {"refine-calibration", "PSM1:x", 2, "not a dot id"},
           {"refine-calibration", "PSM7:1", 3,
            "PSM7:1: the session has no arm"},
           {"refine-calibration", "PSM1:99", 3, "PSM1:99: matches no touch"},
           {"compare-calibrations", "PSM1:99", 3, "PSM1:99: matches no touch"},
           {"compare-calibrations", ":3", 2, "no arm name"}}) {
    std::vector<std::string> args = {"--session", session,    "--exclude",
                                     c.selector,  "--output", out.string()};
    const RunResult r = RunTool(c.tool, args, tmp.path());
    EXPECT_EQ(r.code, c.code) << c.tool << " " << c.selector << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos)
        << c.tool << " " << c.selector << ": " << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  const RunResult missing = RunTool(
      "refine-calibration", {"--session", session, "--exclude"}, tmp.path());
  EXPECT_EQ(missing.code, 2) << missing.err;
  EXPECT_NE(missing.err.find("--exclude: missing value"), std::string::npos)
      << missing.err;
}

TEST(ExcludeTool, CompareLeavesOutTheTouch) {
  TempDir tmp;
  const std::string session = (kDatasets / "hard").string();
  const std::vector<std::string> base = {"--session",
                                         session,
                                         "--methods",
                                         "refined",
                                         "--format",
                                         "csv",
                                         "--cross_validation=false",
                                         "--draws",
                                         "100"};
  const RunResult plain = RunTool("compare-calibrations", base, tmp.path());
  ASSERT_EQ(plain.code, 0) << plain.err;
  std::vector<std::string> args = base;
  args.push_back("--exclude");
  args.push_back("PSM1:1,PSM1:2");
  const RunResult r = RunTool("compare-calibrations", args, tmp.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("note: touches left out: PSM1:1, PSM1:2"),
            std::string::npos)
      << r.err;
  // Two fewer touches: the residual table changes.
  EXPECT_NE(r.out, plain.out);
}

}  // namespace
}  // namespace touchcal
