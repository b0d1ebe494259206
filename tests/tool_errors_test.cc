// End-to-end error handling of the real tools (bin/refine-calibration,
// bin/simulate-session): one test per error case of docs/robustness.md.
// Each bad session is a copy of a bundled dataset (datasets/ecm-mounted for
// the arm-mounted cases) with one thing broken. Every failing run must
// - exit with the documented code (docs/tools.md),
// - print one message on stderr that names the file and the field,
// - leave the output folder empty (no output, no temporary file) and print
//   nothing on stdout,
// - leave the session folder exactly as it was (content hash of every file).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(TOUCHCAL_BINARY_DIR) / "bin";
const fs::path kDatasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

// FNV-1a 64 of every file under dir (path and content), symbolic links by
// their target: "the session was not modified" means this map is equal.
std::map<std::string, uint64_t> HashTree(const fs::path& dir) {
  std::map<std::string, uint64_t> hashes;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    std::string content;
    if (e.is_symlink()) {
      content = "link:" + fs::read_symlink(e.path()).string();
    } else if (e.is_regular_file()) {
      content = ReadText(e.path());
    } else {
      content = "dir";
    }
    uint64_t h = 1469598103934665603ull;
    for (const unsigned char c : content) {
      h = (h ^ c) * 1099511628211ull;
    }
    hashes[rel] = h;
  }
  return hashes;
}

std::vector<std::string> FilesIn(const fs::path& dir) {
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    files.push_back(fs::relative(e.path(), dir).string());
  }
  return files;
}

// One dataset copied into a temp folder, an empty output folder beside it,
// and a scratch folder for the tools' stdout and stderr.
class ToolErrorsTest : public ::testing::Test {
 protected:
  void UseDataset(const std::string& name) {
    fs::copy(kDatasets / name, session_, fs::copy_options::recursive);
  }
  void SetUp() override {
    fs::create_directories(out_);
    fs::create_directories(scratch_);
  }

  fs::path SessionYaml() const { return session_ / "session.yaml"; }

  // Replaces the one occurrence of from in session.yaml (asserts that it is
  // there exactly once, so that a changed dataset cannot make a test vacuous).
  void Edit(const std::string& from, const std::string& to) {
    std::string text = ReadText(SessionYaml());
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    ASSERT_EQ(text.find(from, at + 1), std::string::npos) << from;
    text.replace(at, from.size(), to);
    WriteText(SessionYaml(), text);
  }

  // Rewrites session.yaml from a modified session (for structural edits).
  void Rewrite(const std::function<void(Session*)>& change) {
    Session s = LoadSession(session_);
    change(&s);
    WriteText(SessionYaml(), SessionToYaml(s));
  }

  std::vector<std::string> RefineArgs(
      const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> args = {"--session", session_.string(), "--output",
                                     output_.string(), "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }

  // Runs the tool on the (broken) session and checks everything a failed
  // run promises: exit code, message with each of expected, no output, no
  // change to the session.
  RunResult ExpectFailure(const std::string& tool,
                          const std::vector<std::string>& args, int code,
                          const std::vector<std::string>& expected) {
    const bool has_session = fs::exists(session_);
    const auto before =
        has_session ? HashTree(session_) : std::map<std::string, uint64_t>{};
    const auto out_before = FilesIn(out_);
    const RunResult r = RunTool(tool, args, scratch_);
    EXPECT_EQ(r.code, code) << r.err;
    for (const std::string& e : expected) {
      EXPECT_NE(r.err.find(e), std::string::npos)
          << "message lacks '" << e << "':\n"
          << r.err;
    }
    // One line "tool: error: ...". The only other lines allowed are
    // libpng's own diagnostics, which OpenCV's PNG decoder lets libpng print
    // to stderr before it fails (e.g. "libpng error: PNG input buffer is
    // incomplete" for a truncated file); the tool's line comes last.
    std::string message = r.err;
    while (message.rfind("libpng ", 0) == 0 &&
           message.find('\n') != std::string::npos) {
      message = message.substr(message.find('\n') + 1);
    }
    EXPECT_EQ(message.rfind(tool + ": error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(message.begin(), message.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(FilesIn(out_), out_before) << "output written by a failed run";
    if (has_session) {
      EXPECT_EQ(HashTree(session_), before) << "the session was modified";
    }
    return r;
  }

  RunResult ExpectRefineFailure(int code,
                                const std::vector<std::string>& expected,
                                const std::vector<std::string>& extra = {}) {
    return ExpectFailure("refine-calibration", RefineArgs(extra), code,
                         expected);
  }

  TempDir tmp_;
  fs::path session_ = tmp_.path() / "session";
  fs::path out_ = tmp_.path() / "out";
  fs::path output_ = out_ / "calibration.yaml";
  fs::path scratch_ = tmp_.path() / "scratch";
};

// ---------------------------------------------------------------------------
// Files and syntax.

TEST_F(ToolErrorsTest, MissingSession) {
  const fs::path missing = tmp_.path() / "no-such-session";
  ExpectFailure("refine-calibration",
                {"--session", missing.string(), "--output", output_.string()},
                kExitInvalidInput, {missing.string(), "not found"});
}

TEST_F(ToolErrorsTest, FolderWithoutSessionYaml) {
  fs::create_directories(session_);
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "has no session.yaml"});
}

TEST_F(ToolErrorsTest, SessionYamlIsAFolder) {
  fs::create_directories(SessionYaml());
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "is a directory"});
}

TEST_F(ToolErrorsTest, UnreadableSessionYaml) {
  UseDataset("paper-fixed-camera");
  fs::permissions(SessionYaml(), fs::perms::none);
  if (::access(SessionYaml().c_str(), R_OK) == 0) {
    fs::permissions(SessionYaml(), fs::perms::owner_all);
    GTEST_SKIP() << "running as root: permissions do not stop reading";
  }
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "cannot be opened"});
  fs::permissions(SessionYaml(), fs::perms::owner_all);
}

TEST_F(ToolErrorsTest, MalformedYaml) {
  UseDataset("paper-fixed-camera");
  Edit("  tolerance: {in_plane: 1.0e-04, flatness: 5.0e-05}",
       "  tolerance: {in_plane: 1.0e-04, flatness: [5.0e-05}");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "malformed YAML", "line 15"});
}

TEST_F(ToolErrorsTest, WrongTypeInteger) {
  UseDataset("paper-fixed-camera");
  Edit("width: 640", "width: 640.5");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.color.width",
                       "expected an integer", "'640.5'"});
}

TEST_F(ToolErrorsTest, WrongTypeListForNumber) {
  UseDataset("paper-fixed-camera");
  Edit("fx: 615.0", "fx: [615.0]");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.color.fx",
                       "expected a number, found a list"});
}

TEST_F(ToolErrorsTest, UnknownDotId) {
  UseDataset("paper-fixed-camera");
  Edit("{dot: 3, xyz: [-0.214833117", "{dot: 42, xyz: [-0.214833117");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "arms[1].touches[3].dot",
                       "dot id 42 is not on the board"});
}

TEST_F(ToolErrorsTest, DuplicateDotId) {
  UseDataset("paper-fixed-camera");
  Edit("{id: 3, xyz: [-0.035355, 0.035355",
       "{id: 2, xyz: [-0.035355, 0.035355");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "board.dots[3].id",
                       "also used by board.dots[2]"});
}

TEST_F(ToolErrorsTest, NaN) {
  UseDataset("paper-fixed-camera");
  Edit("[0.152724186, 0.093656592", "[.nan, 0.093656592");
  ExpectRefineFailure(
      kExitInvalidInput,
      {SessionYaml().string(), "arms[0].touches[2].xyz[0]", "finite"});
}

TEST_F(ToolErrorsTest, Infinity) {
  UseDataset("paper-fixed-camera");
  Edit("fy: 615.0", "fy: -.inf");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.color.fy", "finite"});
}

// Issue 25 (U2): a renamed key is not ignored (it used to calibrate with
// exit 0 and the 1 mm default, doubling that arm's covariance).
TEST_F(ToolErrorsTest, MisspelledKey) {
  UseDataset("paper-fixed-camera");
  Edit("    touch_sigma: 0.001", "    touch_sigam: 0.001");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "arms[2].touch_sigam",
                       "unknown key; did you mean touch_sigma?", "(line 42)"});
}

// Issue 25 (R10): sigmas that make the result NaN are refused at load.
TEST_F(ToolErrorsTest, ImplausibleSigmas) {
  UseDataset("paper-fixed-camera");
  Edit("    touch_sigma: 0.001", "    touch_sigma: 1e-300");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "arms[2].touch_sigma",
                       "outside the plausible range of a 1-sigma"});
  Edit("    touch_sigma: 1e-300", "    touch_sigma: 0.001");
  Edit("subpixel: 0.08", "subpixel: 1e300");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.depth.subpixel",
                       "outside the plausible range of a 1-sigma"});
}

// Issue 25 (U10): a ROS bag given as the session is named as one.
TEST_F(ToolErrorsTest, RosBagGivenAsSession) {
  fs::create_directories(session_);
  const fs::path bag = session_ / "x.bag";
  std::string text = "#ROSBAG V2.0\n";
  for (int i = 0; i < 400; ++i) text += std::string(i, ' ') + "- \n";
  WriteText(bag, text);
  ExpectFailure("refine-calibration",
                {"--session", bag.string(), "--output", output_.string()},
                kExitInvalidInput,
                {bag.string(), "not a session; it looks like a ROS 1 bag",
                 "import-session --format rosbag"});
}

// A touch written in millimetres: [89.7, 72.8, -172.9] is 207.9 m from the
// arm's base.
TEST_F(ToolErrorsTest, TouchInMillimetres) {
  UseDataset("paper-fixed-camera");
  Edit("{dot: 0, xyz: [0.089723171, 0.072780292, -0.172871964]}",
       "{dot: 0, xyz: [89.723171, 72.780292, -172.871964]}");
  ExpectRefineFailure(
      kExitInvalidInput,
      {SessionYaml().string(), "arms[0].touches[0].xyz", "207.9",
       "m from the arm's base", "looks like millimetres"});
}

TEST_F(ToolErrorsTest, ArmPoseInMillimetres) {
  UseDataset("ecm-mounted");
  Edit("arm_pose: {xyz: [-0.031679891, 0.066415896, 0.204347569]",
       "arm_pose: {xyz: [-31.679891, 66.415896, 204.347569]");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[0].arm_pose.xyz",
                       "looks like millimetres"});
}

// ---------------------------------------------------------------------------
// Images.

TEST_F(ToolErrorsTest, ColorImageOfWrongSize) {
  UseDataset("paper-fixed-camera");
  const fs::path image = session_ / "color/002.png";
  cv::Mat color = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
  cv::resize(color, color, cv::Size(320, 240));
  ASSERT_TRUE(cv::imwrite(image.string(), color));
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[2].color", "320x240",
                       "camera.color says 640x480"});
}

TEST_F(ToolErrorsTest, DepthOfWrongBitDepth) {
  UseDataset("paper-fixed-camera");
  const fs::path image = session_ / "depth/001.png";
  cv::Mat depth = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  depth.convertTo(depth, CV_8U, 1.0 / 4);
  ASSERT_TRUE(cv::imwrite(image.string(), depth));
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[1].depth", "8-bit",
                       "must be 16-bit single-channel"});
}

TEST_F(ToolErrorsTest, DepthDeclaredNotAligned) {
  UseDataset("paper-fixed-camera");
  Edit("aligned_to_color: true", "aligned_to_color: false");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.depth.aligned_to_color",
                       "aligned to the colour image"});
}

// Unaligned RealSense depth has the depth sensor's own size (848x480).
TEST_F(ToolErrorsTest, DepthNotAlignedToColor) {
  UseDataset("paper-fixed-camera");
  const fs::path image = session_ / "depth/000.png";
  cv::Mat depth = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
  cv::resize(depth, depth, cv::Size(848, 480), 0, 0, cv::INTER_NEAREST);
  ASSERT_TRUE(cv::imwrite(image.string(), depth));
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[0].depth", "848x480",
                       "aligned to colour"});
}

TEST_F(ToolErrorsTest, ImageNotPng) {
  UseDataset("paper-fixed-camera");
  const fs::path image = session_ / "color/001.png";
  const cv::Mat color = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
  std::vector<uchar> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", color, jpeg));
  WriteText(image, std::string(jpeg.begin(), jpeg.end()));
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[1].color", "not a PNG"});
}

// A PNG cut short (a copy interrupted in the lab): unreadable even as root,
// unlike a file without read permission.
TEST_F(ToolErrorsTest, TruncatedPng) {
  UseDataset("paper-fixed-camera");
  const fs::path image = session_ / "color/000.png";
  const std::string bytes = ReadText(image);
  ASSERT_GT(bytes.size(), 1000u);
  WriteText(image, bytes.substr(0, bytes.size() / 2));
  ExpectRefineFailure(
      kExitInvalidInput,
      {SessionYaml().string(), "views[0].color", "damaged or truncated PNG"});
}

// ---------------------------------------------------------------------------
// Paths.

TEST_F(ToolErrorsTest, PathLeavingSessionFolder) {
  UseDataset("paper-fixed-camera");
  // The file exists outside: the path itself is the error.
  fs::copy_file(session_ / "color/000.png", tmp_.path() / "000.png");
  Edit("{color: color/000.png,", "{color: ../000.png,");
  ExpectRefineFailure(
      kExitInvalidInput,
      {SessionYaml().string(), "views[0].color", "leaves the session folder"});
}

TEST_F(ToolErrorsTest, AbsolutePath) {
  UseDataset("paper-fixed-camera");
  const std::string absolute = (session_ / "depth/001.png").string();
  Edit("depth: depth/001.png}", "depth: " + absolute + "}");
  ExpectRefineFailure(kExitInvalidInput, {SessionYaml().string(),
                                          "views[1].depth", "absolute path"});
}

TEST_F(ToolErrorsTest, SymbolicLinkLeavingSessionFolder) {
  UseDataset("paper-fixed-camera");
  fs::rename(session_ / "color/002.png", tmp_.path() / "002.png");
  fs::create_symlink(tmp_.path() / "002.png", session_ / "color/002.png");
  ExpectRefineFailure(kExitInvalidInput, {SessionYaml().string(),
                                          "views[2].color", "symbolic link"});
}

TEST_F(ToolErrorsTest, MissingImage) {
  UseDataset("paper-fixed-camera");
  fs::remove(session_ / "depth/002.png");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[2].depth", "not found"});
}

// ---------------------------------------------------------------------------
// References between parts of the session.

TEST_F(ToolErrorsTest, CameraMountNamesUnknownArm) {
  UseDataset("ecm-mounted");
  Edit("  mount: ECM\n", "  mount: ECM2\n");
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "camera.mount", "'ECM2'",
                       "arms: PSM1, PSM2, ECM"});
}

TEST_F(ToolErrorsTest, ViewWithoutArmPose) {
  UseDataset("ecm-mounted");
  std::string text = ReadText(SessionYaml());
  const std::string view = "{color: color/002.png, depth: depth/002.png,";
  const size_t at = text.find(view);
  ASSERT_NE(at, std::string::npos);
  const size_t end = text.find("}}\n", at);
  ASSERT_NE(end, std::string::npos);
  text.replace(at, end + 3 - at,
               "{color: color/002.png, depth: depth/002.png}\n");
  WriteText(SessionYaml(), text);
  ExpectRefineFailure(kExitInvalidInput,
                      {SessionYaml().string(), "views[2].arm_pose", "missing",
                       "carried by ECM"});
}

// ---------------------------------------------------------------------------
// Data that cannot determine a calibration (exit code 4).

// Tip rotations all about one axis (the tip's z): the hand-eye transform's
// translation along that axis is free. ECM's touches are removed so that the
// camera must come from the views alone.
void MakePosesAboutOneAxis(Session* s, bool drop_ecm_touches) {
  if (drop_ecm_touches) {
    for (Arm& a : s->arms) {
      if (a.name == "ECM") a.touches.clear();
    }
  }
  const Rigid3 first = *s->views[0].arm_pose;
  for (size_t i = 0; i < s->views.size(); ++i) {
    const double angle = 0.15 * static_cast<double>(i);  // rad
    const Rigid3 spin = Rigid3::FromRotationVector(Eigen::Vector3d(0, 0, angle),
                                                   Eigen::Vector3d::Zero());
    s->views[i].arm_pose = Rigid3(
        first.q * spin.q, first.t + Eigen::Vector3d(0.002 * i, -0.001 * i, 0));
  }
}

TEST_F(ToolErrorsTest, ArmPosesAboutOneAxis) {
  UseDataset("ecm-mounted");
  Rewrite([](Session* s) { MakePosesAboutOneAxis(s, true); });
  ExpectRefineFailure(kExitCalibrationFailed,
                      {"arm_pose", "views 0, 1, 2, 3, 4, 5, 6, 7",
                       "only about one axis", "[0.00, 0.00, 1.00]",
                       "record views with the ECM tip rotated about at least "
                       "two different axes"});
}

TEST_F(ToolErrorsTest, ArmPosesAboutOneAxisForHandEyeMethod) {
  UseDataset("ecm-mounted");
  Rewrite([](Session* s) { MakePosesAboutOneAxis(s, false); });
  ExpectRefineFailure(kExitCalibrationFailed,
                      {"arm_pose", "only about one axis", "opencv-park"},
                      {"--method", "opencv-park"});
}

TEST_F(ToolErrorsTest, FewerThanThreeDistinctArmPoses) {
  UseDataset("ecm-mounted");
  Rewrite([](Session* s) {
    for (Arm& a : s->arms) {
      if (a.name == "ECM") a.touches.clear();
    }
    for (View& v : s->views) v.arm_pose = s->views[0].arm_pose;
  });
  ExpectRefineFailure(
      kExitCalibrationFailed,
      {"arm_pose", "1 distinct ECM tip pose(s)", "needs at least 3"});
}

TEST_F(ToolErrorsTest, MarkerIdInNoView) {
  UseDataset("paper-fixed-camera");
  Edit("marker: {dictionary: DICT_4X4_50, id: 0,",
       "marker: {dictionary: DICT_4X4_50, id: 7,");
  ExpectRefineFailure(kExitCalibrationFailed,
                      {"DICT_4X4_50 id 7", "board.marker",
                       "found in none of the 3 views", "session.yaml"});
}

// ---------------------------------------------------------------------------
// Outputs.

TEST_F(ToolErrorsTest, ExistingOutputNeedsForce) {
  UseDataset("paper-fixed-camera");
  WriteText(output_, "an earlier result\n");
  ExpectRefineFailure(kExitUsage,
                      {output_.string(), "already exists", "--force"});
  EXPECT_EQ(ReadText(output_), "an earlier result\n");

  // With --force the file is replaced by a complete calibration, atomically
  // (no temporary file left beside it), and the session is untouched.
  const auto before = HashTree(session_);
  const RunResult r =
      RunTool("refine-calibration", RefineArgs({"--force"}), scratch_);
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(FilesIn(out_), std::vector<std::string>{"calibration.yaml"});
  const Calibration cal = LoadCalibration(output_);
  EXPECT_EQ(cal.method, "refined");
  EXPECT_NE(cal.Find("board", "camera"), nullptr);
  EXPECT_EQ(HashTree(session_), before);
}

TEST_F(ToolErrorsTest, OutputInsideSessionNeedsFlag) {
  UseDataset("paper-fixed-camera");
  output_ = session_ / "results" / "calibration.yaml";
  ExpectRefineFailure(kExitUsage,
                      {output_.string(), "inside the session folder",
                       "--allow_output_in_session"});
  EXPECT_FALSE(fs::exists(session_ / "results"));
  // Allowed in the session, but the missing folder is still refused ...
  RunResult r = RunTool("refine-calibration",
                        RefineArgs({"--allow_output_in_session"}), scratch_);
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(session_ / "results"));
  // ... touchcal creates no output folder.
  fs::create_directory(session_ / "results");

  auto before = HashTree(session_);
  r = RunTool("refine-calibration", RefineArgs({"--allow_output_in_session"}),
              scratch_);
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NO_THROW(LoadCalibration(output_));
  // Only the new file appeared.
  auto after = HashTree(session_);
  EXPECT_EQ(after.erase("results/calibration.yaml"), 1u);
  EXPECT_EQ(after, before);
}

TEST_F(ToolErrorsTest, OutputNeverReplacesAnInput) {
  UseDataset("paper-fixed-camera");
  output_ = session_ / "color" / "001.png";
  ExpectRefineFailure(kExitUsage, {output_.string(), "input of this run"},
                      {"--force", "--allow_output_in_session"});
  output_ = SessionYaml();
  ExpectRefineFailure(kExitUsage, {output_.string(), "input of this run"},
                      {"--force", "--allow_output_in_session"});
}

// A calibration that fails after the output checks passed leaves nothing.
TEST_F(ToolErrorsTest, FailedCalibrationWritesNothingToStdout) {
  UseDataset("paper-fixed-camera");
  Edit("marker: {dictionary: DICT_4X4_50, id: 0,",
       "marker: {dictionary: DICT_4X4_50, id: 9,");
  ExpectFailure("refine-calibration", {"--session", session_.string()},
                kExitCalibrationFailed, {"found in none of the 3 views"});
}

// ---------------------------------------------------------------------------
// The output rules of every tool that writes a file: an existing output is
// refused without --force (and kept as it was), an output inside the session
// folder is refused without --allow_output_in_session, an input is never
// replaced (even with both flags), and a run with --force replaces the file
// with nothing left beside it (no temporary file). Refusals happen before
// any work, so they are cheap; the --force runs use the fastest settings.

struct WritingTool {
  std::string tool;
  // Everything but --output (and --force / --allow_output_in_session).
  std::vector<std::string> args;
  // The session the tool reads (empty: it reads none).
  bool reads_session = false;
  // An input file the tool reads, never to be replaced.
  fs::path input;
};

TEST_F(ToolErrorsTest, OutputRulesOfEveryWritingTool) {
  UseDataset("paper-fixed-camera");
  const fs::path truth = session_ / "ground_truth.yaml";
  const std::vector<WritingTool> tools = {
      {"export-calibration",
       {"--calibration", truth.string(), "--format", "urdf", "--parent",
        "camera", "--child", "PSM1"},
       false,
       truth},
      {"compare-calibrations",
       {"--session", session_.string(), "--methods", "closed-form",
        "--cross_validation=false", "--format", "csv"},
       true,
       SessionYaml()},
      {"uncertainty-report",
       {"--session", session_.string(), "--calibration", truth.string(),
        "--advice=false", "--overlay", (out_ / "overlay.png").string()},
       true,
       truth},
      {"study-accuracy",
       {"--scenario", "paper-fixed-camera", "--seeds", "1", "--methods",
        "closed-form", "--quiet"},
       false,
       {}},
  };
  for (const WritingTool& t : tools) {
    SCOPED_TRACE(t.tool);
    ASSERT_TRUE(fs::exists(kBin / t.tool)) << "tool not built";
    const fs::path output = out_ / ("result-of-" + t.tool);
    auto with = [&](const fs::path& out, std::vector<std::string> flags) {
      std::vector<std::string> args = t.args;
      args.push_back("--output");
      args.push_back(out.string());
      args.insert(args.end(), flags.begin(), flags.end());
      return args;
    };

    // 1. An existing output needs --force and is kept as it was.
    WriteText(output, "an earlier result\n");
    ExpectFailure(t.tool, with(output, {}), kExitUsage,
                  {output.string(), "already exists", "--force"});
    EXPECT_EQ(ReadText(output), "an earlier result\n");

    // 2. Never inside the session folder unless asked.
    if (t.reads_session) {
      const fs::path inside = session_ / "results" / "out.txt";
      ExpectFailure(t.tool, with(inside, {}), kExitUsage,
                    {inside.string(), "inside the session folder",
                     "--allow_output_in_session"});
      EXPECT_FALSE(fs::exists(session_ / "results"));
    }

    // 3. Never an input, whatever the flags.
    if (!t.input.empty()) {
      std::vector<std::string> flags = {"--force"};
      if (t.reads_session) flags.push_back("--allow_output_in_session");
      ExpectFailure(t.tool, with(t.input, flags), kExitUsage,
                    {t.input.string(), "input of this run"});
    }

    // 4. --force replaces the output atomically: only the expected files in
    // the output folder afterwards, and the session as it was.
    const auto before = HashTree(session_);
    const RunResult r = RunTool(t.tool, with(output, {"--force"}), scratch_);
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_NE(ReadText(output), "an earlier result\n");
    EXPECT_FALSE(ReadText(output).empty());
    for (const std::string& f : FilesIn(out_)) {
      EXPECT_TRUE(f == output.filename().string() || f == "overlay.png")
          << "unexpected file left in the output folder: " << f;
    }
    EXPECT_EQ(HashTree(session_), before) << "the session was modified";
    fs::remove(output);
    fs::remove(out_ / "overlay.png");
  }
}

// import-session writes a session folder: the same rules for a folder.
TEST_F(ToolErrorsTest, OutputRulesOfImportSession) {
  UseDataset("paper-fixed-camera");  // any folder serves as the input
  const std::vector<std::string> base = {
      "--format", "csv",           "--input", session_.string(),
      "--mount",  "camera-on-arm", "--output"};
  auto with = [&](const fs::path& out, std::vector<std::string> flags) {
    std::vector<std::string> args = base;
    args.push_back(out.string());
    args.insert(args.end(), flags.begin(), flags.end());
    return args;
  };
  const fs::path existing = out_ / "imported";
  fs::create_directories(existing);
  WriteText(existing / "notes.txt", "mine\n");
  ExpectFailure("import-session", with(existing, {}), kExitUsage,
                {existing.string(), "already exists", "--force"});
  EXPECT_EQ(ReadText(existing / "notes.txt"), "mine\n");
  const fs::path inside = session_ / "imported";
  ExpectFailure("import-session", with(inside, {"--force"}), kExitUsage,
                {inside.string(), "inside the session folder"});
  EXPECT_FALSE(fs::exists(inside));
}

// ---------------------------------------------------------------------------
// Command line.

TEST_F(ToolErrorsTest, BadCommandLines) {
  UseDataset("paper-fixed-camera");
  ExpectFailure("refine-calibration", {}, kExitUsage, {"--session"});
  ExpectFailure("refine-calibration", RefineArgs({"--no_such_flag"}),
                kExitUsage, {"unknown flag --no_such_flag"});
  ExpectFailure("refine-calibration", RefineArgs({"--loss_scale=big"}),
                kExitUsage, {"--loss_scale", "'big'"});
  ExpectFailure("refine-calibration", RefineArgs({"--method", "magic"}),
                kExitUsage, {"--method", "'magic'", "closed-form"});
  ExpectFailure("refine-calibration", RefineArgs({"--method", "opencv-park"}),
                kExitUsage, {"opencv-park", "fixed"});
  ExpectFailure("refine-calibration", RefineArgs({"--loss", "l2"}), kExitUsage,
                {"--loss", "'l2'"});
  ExpectFailure("refine-calibration", RefineArgs({"stray"}), kExitUsage,
                {"unexpected argument", "stray"});
  ExpectFailure("refine-calibration", {"--session"}, kExitUsage,
                {"--session is missing its value"});
}

TEST_F(ToolErrorsTest, SimulateSessionErrors) {
  // Unknown scenario and invalid scenario files: exit 3, nothing written.
  ExpectFailure("simulate-session",
                {"--scenario", "no-such-scenario", "--output", out_.string()},
                kExitInvalidInput, {"no-such-scenario"});
  const fs::path scenario = tmp_.path() / "bad.yaml";
  WriteText(scenario, "base: paper-fixed-camera\nnum_veiws: 3\n");
  ExpectFailure("simulate-session",
                {"--scenario", scenario.string(), "--output", out_.string()},
                kExitInvalidInput, {scenario.string(), "num_veiws"});
  // Bad flags: exit 2.
  ExpectFailure("simulate-session",
                {"--scenario", "paper-fixed-camera", "--seed", "x", "--output",
                 out_.string()},
                kExitUsage, {"--seed", "'x'"});
  ExpectFailure("simulate-session",
                {"--scenario", "paper-fixed-camera", "--output", out_.string(),
                 "--correlated_depth", "maybe"},
                kExitUsage, {"--correlated_depth"});
  ExpectFailure("simulate-session", {"--scenario", "paper-fixed-camera"},
                kExitUsage, {"--output is required"});
  // A non-empty output folder is refused before any work, and kept.
  WriteText(out_ / "notes.txt", "mine\n");
  ExpectFailure(
      "simulate-session",
      {"--scenario", "paper-fixed-camera", "--fast", "--output", out_.string()},
      kExitUsage, {out_.string(), "not empty", "--force"});
  EXPECT_EQ(ReadText(out_ / "notes.txt"), "mine\n");
  // And a good run works.
  const fs::path fresh = tmp_.path() / "fresh";
  const RunResult ok = RunTool("simulate-session",
                               {"--scenario", "paper-fixed-camera", "--fast",
                                "--output", fresh.string()},
                               scratch_);
  EXPECT_EQ(ok.code, kExitOk) << ok.err;
  EXPECT_TRUE(fs::exists(fresh / "ground_truth.yaml"));
}

}  // namespace
}  // namespace touchcal
