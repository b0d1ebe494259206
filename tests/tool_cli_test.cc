// The command line of the real tools (build/bin/*): --help and --version,
// refused output folders, option values that are usage errors, and the
// options of compare-calibrations, study-accuracy and simulate-session whose
// behaviour docs/tools.md describes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/version.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(TOUCHCAL_BINARY_DIR) / "bin";
const fs::path kSource = fs::path(TOUCHCAL_SOURCE_DIR);
const fs::path kDatasets = kSource / "datasets";

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Every tool built in bin/.
std::vector<std::string> Tools() {
  std::vector<std::string> tools;
  for (const auto& e : fs::directory_iterator(kBin)) {
    if (e.is_regular_file() && ::access(e.path().c_str(), X_OK) == 0) {
      tools.push_back(e.path().filename().string());
    }
  }
  std::sort(tools.begin(), tools.end());
  return tools;
}

// The flags a tool defines in its own source, tools/<tool with _>.cc.
std::set<std::string> OwnFlags(const std::string& tool) {
  std::string source = tool;
  std::replace(source.begin(), source.end(), '-', '_');
  const std::string text = ReadText(kSource / "tools" / (source + ".cc"));
  const std::regex define(R"(DEFINE_[a-z0-9]+\(\s*([A-Za-z0-9_]+)\s*,)");
  std::set<std::string> flags;
  for (std::sregex_iterator it(text.begin(), text.end(), define), end;
       it != end; ++it) {
    flags.insert((*it)[1]);
  }
  return flags;
}

// The flags listed in a help text, in order: lines "  --name ...".
std::vector<std::string> HelpFlags(const std::string& help) {
  const std::regex flag_line(R"(^  --([A-Za-z0-9_]+)\b.*)");
  std::vector<std::string> flags;
  for (const auto& line : Lines(help)) {
    std::smatch m;
    if (std::regex_match(line, m, flag_line)) flags.push_back(m[1]);
  }
  return flags;
}

std::string CMakeProjectVersion() {
  const std::string text = ReadText(kSource / "CMakeLists.txt");
  std::smatch m;
  const std::regex project(R"(project\(touchcal\s+VERSION\s+([0-9.]+))");
  if (!std::regex_search(text, m, project)) return "";
  return m[1];
}

class ToolCliTest : public ::testing::Test {
 protected:
  TempDir dir_;
  const fs::path& Scratch() const { return dir_.path(); }
  RunResult Tool(const std::string& tool, const std::vector<std::string>& a) {
    return RunTool(tool, a, Scratch());
  }
};

// ---- --help, --version ------------------------------------------------------

TEST_F(ToolCliTest, HelpListsTheToolsOwnFlagsFirstAndExitsZero) {
  const auto tools = Tools();
  ASSERT_GE(tools.size(), 8u);
  for (const std::string& tool : tools) {
    SCOPED_TRACE(tool);
    const std::set<std::string> own = OwnFlags(tool);
    ASSERT_FALSE(own.empty());
    for (const char* flag : {"--help", "--helpshort", "-h"}) {
      SCOPED_TRACE(flag);
      const RunResult r = Tool(tool, {flag});
      EXPECT_EQ(r.code, 0) << r.err;
      EXPECT_EQ(r.out.rfind("Usage: " + tool + " ", 0), 0u) << r.out;
      const std::vector<std::string> listed = HelpFlags(r.out);
      // Exactly the tool's own flags, none of gflags' or glog's ...
      EXPECT_EQ(std::set<std::string>(listed.begin(), listed.end()), own)
          << r.out;
      EXPECT_EQ(listed.size(), own.size()) << r.out;
      // ... which are at most mentioned, in one line at the end.
      EXPECT_LT(Lines(r.out).size(), 3 * own.size() + 8) << r.out;
      EXPECT_NE(Lines(r.out).back().find("--helpfull"), std::string::npos);
    }
    // Each own flag with its default and its doc line.
    const RunResult r = Tool(tool, {"--help"});
    const auto lines = Lines(r.out);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].rfind("  --", 0) != 0) continue;
      EXPECT_NE(lines[i].find("default "), std::string::npos) << lines[i];
      ASSERT_LT(i + 1, lines.size());
      EXPECT_EQ(lines[i + 1].rfind("      ", 0), 0u) << lines[i];
    }
  }
}

TEST_F(ToolCliTest, HelpfullListsTheOwnFlagsFirstThenTheOthers) {
  const RunResult r = Tool("refine-calibration", {"--helpfull"});
  EXPECT_EQ(r.code, 0) << r.err;
  const std::set<std::string> own = OwnFlags("refine-calibration");
  const std::vector<std::string> listed = HelpFlags(r.out);
  ASSERT_GT(listed.size(), own.size());
  EXPECT_EQ(std::set<std::string>(listed.begin(), listed.begin() + own.size()),
            own);
  EXPECT_NE(std::find(listed.begin(), listed.end(), "flagfile"), listed.end());
}

TEST_F(ToolCliTest, VersionIsTheToolTheCMakeVersionAndTheCommit) {
  const std::string version = CMakeProjectVersion();
  ASSERT_FALSE(version.empty());
  EXPECT_EQ(Version(), version);
  EXPECT_EQ(VersionString(), version + " (" + GitCommit() + ")");
  EXPECT_FALSE(GitCommit().empty());
  const std::regex line(
      R"(([a-z-]+) ([0-9.]+) \(([0-9a-f]{4,40}|unknown)\)\n)");
  for (const std::string& tool : Tools()) {
    SCOPED_TRACE(tool);
    const RunResult r = Tool(tool, {"--version"});
    EXPECT_EQ(r.code, 0) << r.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_match(r.out, m, line)) << r.out;
    EXPECT_EQ(m[1], tool);
    EXPECT_EQ(m[2], version);
    EXPECT_EQ(m[3], GitCommit());
  }
}

// ---- output folders
// -----------------------------------------------------------

TEST_F(ToolCliTest, FileOutputIntoAMissingFolderIsRefused) {
  const fs::path missing = Scratch() / "no-such-folder";
  const std::string out = (missing / "out.txt").string();
  const std::string session = (kDatasets / "paper-fixed-camera").string();
  const std::string cal = (Scratch() / "cal.yaml").string();
  ASSERT_EQ(
      Tool("refine-calibration", {"--session", session, "--method",
                                  "closed-form", "--quiet", "--output", cal})
          .code,
      0);
  const std::vector<std::pair<std::string, std::vector<std::string>>> runs = {
      {"refine-calibration", {"--session", session, "--output", out}},
      {"compare-calibrations", {"--session", session, "--output", out}},
      {"export-calibration",
       {"--calibration", cal, "--format", "urdf", "--parent", "board",
        "--child", "PSM1", "--output", out}},
      {"uncertainty-report",
       {"--session", session, "--calibration", cal, "--output", out}},
      {"study-accuracy", {"--seeds", "1", "--output", out}},
      {"study-accuracy", {"--seeds", "1", "--csv", out}},
      {"study-accuracy", {"--seeds", "1", "--raw", out}},
      {"study-accuracy",
       {"--seeds", "1", "--sweep", "outlier", "--values", "0", "--plot", out}},
  };
  for (const auto& [tool, args] : runs) {
    SCOPED_TRACE(tool + " " + args.back());
    const RunResult r = Tool(tool, args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("'" + missing.string() + "'"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(missing));
  }
}

TEST_F(ToolCliTest, SessionFolderIsCreatedOnlyWhenItsParentExists) {
  const fs::path missing = Scratch() / "no-such-folder";
  for (const bool fast : {true, false}) {
    SCOPED_TRACE(fast ? "fast" : "images");
    std::vector<std::string> args = {
        "--scenario", "paper-fixed-camera", "--seed",
        "1",          "--output",           (missing / "session").string()};
    if (fast) args.push_back("--fast");
    const RunResult r = Tool("simulate-session", args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("'" + missing.string() + "'"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(missing));
  }
  // The last component of a new session folder is created.
  const fs::path fresh = Scratch() / "fresh-session";
  const RunResult ok =
      Tool("simulate-session", {"--scenario", "paper-fixed-camera", "--seed",
                                "1", "--output", fresh.string(), "--fast"});
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(fs::exists(fresh / "observations.yaml"));
  // import-session: refused before the input is read.
  fs::create_directories(Scratch() / "in");
  const RunResult imp = Tool(
      "import-session",
      {"--format", "csv", "--input", (Scratch() / "in").string(), "--mount",
       "camera-on-arm", "--output", (missing / "session").string()});
  EXPECT_EQ(imp.code, 2) << imp.err;
  EXPECT_NE(imp.err.find("'" + missing.string() + "'"), std::string::npos)
      << imp.err;
  EXPECT_FALSE(fs::exists(missing));
}

// ---- option values
// ------------------------------------------------------------

TEST_F(ToolCliTest, BadNamesAreUsageErrors) {
  const std::string session = (kDatasets / "paper-fixed-camera").string();
  const std::string cal = (Scratch() / "cal.yaml").string();
  ASSERT_EQ(
      Tool("refine-calibration", {"--session", session, "--method",
                                  "closed-form", "--quiet", "--output", cal})
          .code,
      0);
  for (const char* flag : {"--child_name", "--parent_name"}) {
    for (const char* bad : {"PSM1 base", "a<b", "it's"}) {
      SCOPED_TRACE(std::string(flag) + " " + bad);
      const RunResult r =
          Tool("export-calibration",
               {"--calibration", cal, "--format", "urdf", "--parent", "board",
                "--child", "PSM1", flag, bad});
      EXPECT_EQ(r.code, 2) << r.err;
      EXPECT_NE(r.err.find(flag), std::string::npos) << r.err;
      EXPECT_TRUE(r.out.empty());
    }
  }
  const RunResult good =
      Tool("export-calibration",
           {"--calibration", cal, "--format", "urdf", "--parent", "board",
            "--child", "PSM1", "--child_name", "PSM1_base"});
  EXPECT_EQ(good.code, 0) << good.err;
  EXPECT_NE(good.out.find("PSM1_base"), std::string::npos);
  fs::create_directories(Scratch() / "in");
  for (const char* arm : {"", "board", "camera"}) {
    SCOPED_TRACE(std::string("--arm '") + arm + "'");
    const RunResult r =
        Tool("import-session",
             {"--format", "csv", "--input", (Scratch() / "in").string(),
              "--mount", "camera-on-arm", "--output",
              (Scratch() / "s").string(), std::string("--arm=") + arm});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("--arm"), std::string::npos) << r.err;
  }
}

TEST_F(ToolCliTest, SimulateSessionOutlierArmIsChecked) {
  const std::vector<std::string> base = {
      "--scenario", "paper-fixed-camera",        "--seed", "1", "--fast",
      "--output",   (Scratch() / "sim").string()};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    return Tool("simulate-session", args);
  };
  RunResult r = with({"--outlier_arm", "NOPE", "--outliers", "1"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("'NOPE'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("PSM1"), std::string::npos) << r.err;
  // Alone it would be silently ignored.
  r = with({"--outlier_arm", "PSM2"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(Scratch() / "sim"));
  r = with({"--outlier_arm", "PSM2", "--outliers", "1"});
  EXPECT_EQ(r.code, 0) << r.err;
}

// The sources (column names) of a compare-calibrations CSV.
std::set<std::string> CompareSources(const std::string& csv) {
  std::set<std::string> sources;
  const auto lines = Lines(csv);
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t a = lines[i].find(',');
    const size_t b = lines[i].find(',', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string source = lines[i].substr(a + 1, b - a - 1);
    if (!source.empty()) sources.insert(source);  // "": rows of no source
  }
  return sources;
}

TEST_F(ToolCliTest, CompareCalibrationsAddsFilesToTheDefaultMethods) {
  const std::string session = (kDatasets / "paper-fixed-camera").string();
  const fs::path cal = Scratch() / "mine.yaml";
  ASSERT_EQ(
      Tool("refine-calibration", {"--session", session, "--method", "kabsch",
                                  "--quiet", "--output", cal.string()})
          .code,
      0);
  const std::vector<std::string> base = {
      "--session", session, "--cross_validation=false", "--format", "csv",
      "--draws",   "10"};
  auto sources = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = Tool("compare-calibrations", args);
    EXPECT_EQ(r.code, 0) << r.err;
    return CompareSources(r.out);
  };
  const std::set<std::string> defaults = sources({});
  EXPECT_TRUE(defaults.count("refined")) << defaults.size();
  EXPECT_TRUE(defaults.count("closed-form"));
  // --calibrations: as well as the defaults.
  std::set<std::string> expected = defaults;
  expected.insert("mine.yaml");
  EXPECT_EQ(sources({"--calibrations", cal.string()}), expected);
  // --methods still restricts them; none: the files only.
  EXPECT_EQ(sources({"--calibrations", cal.string(), "--methods", "kabsch"}),
            (std::set<std::string>{"kabsch", "mine.yaml"}));
  EXPECT_EQ(sources({"--calibrations", cal.string(), "--methods", "none"}),
            (std::set<std::string>{"mine.yaml"}));
  EXPECT_EQ(
      Tool("compare-calibrations", {"--session", session, "--methods", "none"})
          .code,
      2);
  EXPECT_EQ(
      Tool("compare-calibrations", {"--session", session, "--calibrations",
                                    cal.string(), "--methods", "none,kabsch"})
          .code,
      2);
}

// --plot: an SVG of a sweep, refused without one; the stereo-baseline sweep
// needs a stereo camera (invalid input otherwise).
TEST_F(ToolCliTest, StudyAccuracyPlotAndStereoBaselineSweep) {
  const fs::path svg = Scratch() / "sweep.svg";
  EXPECT_EQ(Tool("study-accuracy",
                 {"--seeds", "1", "--quiet", "--plot", svg.string()})
                .code,
            2);
  EXPECT_FALSE(fs::exists(svg));
  const RunResult bad =
      Tool("study-accuracy", {"--seeds", "1", "--quiet", "--sweep",
                              "stereo-baseline", "--methods", "closed-form"});
  EXPECT_EQ(bad.code, 3) << bad.err;
  EXPECT_NE(bad.err.find("needs a stereo camera"), std::string::npos)
      << bad.err;
  const RunResult r =
      Tool("study-accuracy",
           {"--seeds", "1", "--quiet", "--sweep", "outlier", "--values", "0,5",
            "--methods", "closed-form", "--plot", svg.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string text = ReadText(svg);
  EXPECT_EQ(text.rfind("<svg xmlns=", 0), 0u) << text;
  EXPECT_NE(text.find("closed-form"), std::string::npos);
  // An existing plot is kept without --force.
  EXPECT_EQ(Tool("study-accuracy",
                 {"--seeds", "1", "--quiet", "--sweep", "outlier", "--values",
                  "0", "--methods", "closed-form", "--plot", svg.string()})
                .code,
            2);
  EXPECT_EQ(ReadText(svg), text);
}

TEST_F(ToolCliTest, StudyAccuracyCsvValueIsANumberWithItsUnit) {
  const fs::path csv = Scratch() / "study.csv";
  const fs::path raw = Scratch() / "raw.csv";
  const RunResult r =
      Tool("study-accuracy",
           {"--seeds", "1", "--sweep", "touch-noise", "--values", "0.25,1.5",
            "--methods", "closed-form", "--quiet", "--format", "csv", "--csv",
            csv.string(), "--raw", raw.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const std::string& text : {r.out, ReadText(csv), ReadText(raw)}) {
    const auto lines = Lines(text);
    ASSERT_GT(lines.size(), 2u) << text;
    EXPECT_EQ(lines[0].rfind("scenario,sweep,value,value_unit,", 0), 0u)
        << lines[0];
    std::set<std::string> values;
    for (size_t i = 1; i < lines.size(); ++i) {
      std::istringstream row(lines[i]);
      std::string scenario, sweep, value, unit;
      std::getline(row, scenario, ',');
      std::getline(row, sweep, ',');
      std::getline(row, value, ',');
      std::getline(row, unit, ',');
      EXPECT_EQ(sweep, "touch-noise");
      EXPECT_EQ(unit, "mm") << lines[i];
      size_t used = 0;
      EXPECT_NO_THROW(std::stod(value, &used)) << lines[i];
      EXPECT_EQ(used, value.size()) << lines[i];
      values.insert(value);
    }
    EXPECT_EQ(values, (std::set<std::string>{"0.25", "1.5"}));
  }
}

TEST_F(ToolCliTest, ImplausibleScenarioValuesAreWarnedAbout) {
  const fs::path scenario = Scratch() / "metres.yaml";
  std::ofstream(scenario) << "base: paper-fixed-camera\n"
                             "all_arms: {touch_noise: 1.0}\n";
  const RunResult r = Tool(
      "simulate-session", {"--scenario", scenario.string(), "--seed", "1",
                           "--fast", "--output", (Scratch() / "sim").string()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(
      r.err.find("warning: " + scenario.string() + ": arms[0].touch_noise"),
      std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("mm"), std::string::npos) << r.err;
  const RunResult plain =
      Tool("simulate-session",
           {"--scenario", "paper-fixed-camera", "--seed", "1", "--fast",
            "--output", (Scratch() / "sim2").string()});
  EXPECT_EQ(plain.code, 0) << plain.err;
  EXPECT_EQ(plain.err.find("warning"), std::string::npos) << plain.err;
}

}  // namespace
}  // namespace touchcal
