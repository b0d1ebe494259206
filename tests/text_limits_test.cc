// Issue 25, R6: the 16 MiB text limit holds for every text input the
// tools read: the pose-pair importers' YAML/JSON, the scenario file and
// export-calibration's --current_tooltip_offset, and a character device
// such as /dev/zero is refused instead of read forever.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// A file just over the text limit, sparse (no disk is used), whose first
// bytes look like the format's start.
fs::path OversizedText(const fs::path& dir, const std::string& name,
                       const std::string& head) {
  const fs::path file = dir / name;
  std::ofstream(file) << head;
  fs::resize_file(file, limits::kMaxTextFileBytes + 1);
  return file;
}

TEST(TextLimits, ReadTextFileRefusesLargeFilesAndDevices) {
  TempDir dir;
  const fs::path big = OversizedText(dir.path(), "big.json", "{\"a\": [");
  try {
    limits::ReadTextFile(big);
    FAIL() << "an oversized file was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.json"), std::string::npos)
        << e.what();
  }
  try {
    limits::ReadTextFile("/dev/zero", "give a JSON file");
    FAIL() << "/dev/zero was read";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/dev/zero"), std::string::npos) << what;
    EXPECT_NE(what.find("character device"), std::string::npos) << what;
    EXPECT_NE(what.find("give a JSON file"), std::string::npos) << what;
  }
  const fs::path ok = dir.path() / "ok.txt";
  std::ofstream(ok) << "hello";
  EXPECT_EQ(limits::ReadTextFile(ok), "hello");
}

TEST(TextLimits, ExportRefusesOversizedOrDeviceTooltipOffset) {
  TempDir dir;
  const fs::path cal = dir.path() / "cal.yaml";
  std::ofstream(cal) << "format: touchcal-calibration/1\nmethod: refined\n"
                        "reference: board\ntransforms: []\n";
  const fs::path big =
      OversizedText(dir.path(), "offset.json", "{\"tooltip-offset\": [[");
  for (const std::string& offset : {big.string(), std::string("/dev/zero")}) {
    const RunResult r =
        RunTool("export-calibration",
                {"--calibration", cal.string(), "--format", "dvrk-ecm-tooltip",
                 "--current_tooltip_offset", offset},
                dir.path());
    EXPECT_EQ(r.code, 3) << offset << ": " << r.err;
    EXPECT_NE(r.err.find(offset), std::string::npos) << r.err;
  }
}

TEST(TextLimits, PosePairImportRefusesOversizedMoveItFile) {
  TempDir dir;
  const fs::path big =
      OversizedText(dir.path(), "samples.json", "{\"samples\": [");
  const RunResult r =
      RunTool("import-session",
              {"--format", "moveit", "--input", big.string(), "--mount",
               "target-on-arm", "--output", (dir.path() / "s").string()},
              dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("samples.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("more than the limit"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "s"));
}

TEST(TextLimits, ScenarioFileIsBounded) {
  TempDir dir;
  const fs::path big =
      OversizedText(dir.path(), "scenario.yaml", "base: paper-fixed-camera\n");
  const RunResult r = RunTool("simulate-session",
                              {"--scenario", big.string(), "--seed", "1",
                               "--output", (dir.path() / "s").string()},
                              dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("scenario.yaml"), std::string::npos) << r.err;
  const RunResult dev = RunTool("simulate-session",
                                {"--scenario", "/dev/zero", "--seed", "1",
                                 "--output", (dir.path() / "t").string()},
                                dir.path());
  EXPECT_EQ(dev.code, 3) << dev.err;
  EXPECT_NE(dev.err.find("character device"), std::string::npos) << dev.err;
}

}  // namespace
}  // namespace touchcal
