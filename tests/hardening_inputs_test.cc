// Issue 18 (hardening, round 2), the input side: impossible geometry (D2),
// inconsistent cycles of transforms (D13), invalid covariances and
// intrinsics (D15) and the wording of input errors (D16). Each test failed
// before its fix.
#include <fcntl.h>
#include <glog/logging.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/exports.h"
#include "touchcal/importers.h"
#include "touchcal/input_checks.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/png_io.h"
#include "touchcal/refine.h"
#include "touchcal/report.h"
#include "touchcal/rig.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"
#include "touchcal/tool_main.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kDatasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";

// Replaces the one occurrence of from in text (asserted unique, so that a
// changed dataset cannot make a test vacuous).
std::string Replaced(std::string text, const std::string& from,
                     const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The InputError message of f, or "" (with a test failure) when f does not
// throw one.
template <typename F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

// ---------------------------------------------------------------------------
// D2: a calibration that puts the camera behind the board.

class CameraBehindBoardTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    session_ = new Session(LoadSession(kDatasets / "paper-fixed-camera"));
    obs_ = new Observations(Observe(*session_));
  }
  static void TearDownTestSuite() {
    delete obs_;
    delete session_;
  }
  // The bundled truth with board<-camera moved to z (the camera under the
  // board, looking away from it).
  static Calibration Behind(double z) {
    Calibration cal =
        LoadCalibration(kDatasets / "paper-fixed-camera" / "ground_truth.yaml");
    for (auto& t : cal.transforms)
      if (t.parent == "board" && t.child == "camera")
        t.T_parent_child.t.z() = z;
    cal.views.clear();
    return cal;
  }
  static Session* session_;
  static Observations* obs_;
};
Session* CameraBehindBoardTest::session_ = nullptr;
Observations* CameraBehindBoardTest::obs_ = nullptr;

TEST_F(CameraBehindBoardTest, TruthIsInFrontOfTheCamera) {
  EXPECT_EQ(CameraBehindBoard(*obs_, Behind(0.29)), "");
  EXPECT_NO_THROW(CheckCalibrationGeometry(*obs_, Behind(0.29), "cal.yaml"));
}

TEST_F(CameraBehindBoardTest, RefusedNamingFileAndTransform) {
  for (const double z : {-1.0, -0.29, -0.05}) {
    const std::string what = InputErrorOf(
        [&] { CheckCalibrationGeometry(*obs_, Behind(z), "my/cal.yaml"); });
    EXPECT_EQ(what.rfind("my/cal.yaml: transforms (board<-camera): ", 0), 0u)
        << what;
    EXPECT_NE(what.find("behind the board in view 0"), std::string::npos)
        << what;
  }
}

TEST_F(CameraBehindBoardTest, RefineRefusesSuchASeed) {
  RefineOptions options;
  EXPECT_THROW(Refine(*obs_, Behind(-0.29), options), CalibrationError);
}

// The advice used to crash in Ceres' dense SVD (segfault) on this input.
TEST_F(CameraBehindBoardTest, AdviceDoesNotCrash) {
  Calibration cal = Behind(-0.29);
  for (auto& t : cal.transforms) t.covariance = Matrix6d::Identity() * 1e-6;
  std::vector<AdviceItem> items;
  EXPECT_NO_THROW(items = AdviseObservations(*obs_, cal));
  EXPECT_TRUE(items.empty());
}

TEST_F(CameraBehindBoardTest, ReportBuilderRefuses) {
  ReportOptions options;
  options.calibration_label = "behind.yaml";
  const std::string what = InputErrorOf([&] {
    BuildUncertaintyReport(*session_, *obs_, Behind(-0.05), options);
  });
  EXPECT_EQ(what.rfind("behind.yaml: transforms (board<-camera)", 0), 0u)
      << what;
}

TEST(CameraBehindBoardToolTest, UncertaintyReportExitsThreeInsteadOfCrashing) {
  TempDir tmp;
  const fs::path truth = kDatasets / "paper-fixed-camera" / "ground_truth.yaml";
  const std::string text =
      Replaced(ReadText(truth), "child: camera, xyz: [0.03, -0.075, 0.29]",
               "child: camera, xyz: [0.03, -0.075, -0.29]");
  const fs::path cal = tmp.path() / "behind.yaml";
  WriteText(cal, text);
  const RunResult r =
      RunTool("uncertainty-report",
              {"--session", (kDatasets / "paper-fixed-camera").string(),
               "--calibration", cal.string(), "--output",
               (tmp.path() / "r.html").string()},
              tmp.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find(cal.string() + ": transforms (board<-camera)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "r.html"));
}

// ---------------------------------------------------------------------------
// D13: cycles of transforms that do not close.

TransformEstimate Entry(const std::string& parent, const std::string& child,
                        double x) {
  TransformEstimate e;
  e.parent = parent;
  e.child = child;
  e.T_parent_child =
      Rigid3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0, 0));
  return e;
}

TEST(CycleTest, InconsistentCycleIsRefusedWhateverTheOrder) {
  // X->Y->Z says 0.2 m, X->Z says 0: the old answer was -0.2 or +0.2 m
  // (or 0) depending on the order of the entries.
  std::vector<TransformEstimate> entries = {
      Entry("X", "Y", 0.1), Entry("Y", "Z", 0.1), Entry("X", "Z", 0.0)};
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
    return a.parent + a.child < b.parent + b.child;
  });
  int orders = 0;
  do {
    Calibration cal;
    cal.transforms = entries;
    const std::string what =
        InputErrorOf([&] { ResolveTransform(cal, "X", "Z", "c.yaml"); });
    EXPECT_NE(what.find("c.yaml: transforms: "), std::string::npos) << what;
    EXPECT_NE(what.find("cycle that does not close"), std::string::npos)
        << what;
    for (const char* name : {"X<-Y", "Y<-Z", "X<-Z"})
      EXPECT_NE(what.find(name), std::string::npos) << name << " in " << what;
    EXPECT_NE(what.find("200.000 mm"), std::string::npos) << what;
    ++orders;
  } while (std::next_permutation(
      entries.begin(), entries.end(), [](const auto& a, const auto& b) {
        return a.parent + a.child < b.parent + b.child;
      }));
  EXPECT_EQ(orders, 6);
}

TEST(CycleTest, ConsistentCycleAndTreeAreAccepted) {
  Calibration cal;
  cal.transforms = {Entry("X", "Y", 0.1), Entry("Y", "Z", 0.1),
                    Entry("X", "Z", 0.2 + 1e-6)};
  EXPECT_NEAR(ResolveTransform(cal, "X", "Z").t.x(), 0.2, 2e-6);
  EXPECT_NEAR(ResolveTransform(cal, "Z", "Y").t.x(), -0.1, 2e-6);
  cal.transforms.pop_back();
  EXPECT_NEAR(ResolveTransform(cal, "X", "Z").t.x(), 0.2, 1e-12);
}

TEST(CycleTest, RotationOffByMoreThanATenthOfADegreeIsRefused) {
  Calibration cal;
  cal.transforms = {Entry("A", "B", 0.1), Entry("B", "C", 0.1),
                    Entry("A", "C", 0.2)};
  cal.transforms[2].T_parent_child.q = Eigen::Quaterniond(
      Eigen::AngleAxisd(0.2 * M_PI / 180, Eigen::Vector3d::UnitZ()));
  const std::string what =
      InputErrorOf([&] { ResolveTransform(cal, "A", "B"); });
  EXPECT_NE(what.find("0.200 deg"), std::string::npos) << what;
}

TEST(CycleTest, RelativeTransformRefusesDisagreeingEntries) {
  Calibration cal;
  cal.reference = "board";
  cal.transforms = {Entry("board", "A", 0.1), Entry("board", "B", 0.3),
                    Entry("A", "B", 0.0)};
  const std::string what =
      InputErrorOf([&] { RelativeTransform(cal, "A", "B"); });
  EXPECT_NE(what.find("gives two different A<-B"), std::string::npos) << what;
  EXPECT_NE(what.find("200.000 mm"), std::string::npos) << what;
  cal.transforms[2].T_parent_child.t.x() = 0.2;  // consistent
  EXPECT_NEAR(RelativeTransform(cal, "A", "B").t.x(), 0.2, 1e-12);
  EXPECT_NEAR(RelativeTransform(cal, "B", "A").t.x(), -0.2, 1e-12);
}

TEST(CycleTest, ExportCalibrationExitsThree) {
  TempDir tmp;
  const fs::path cal = tmp.path() / "cycle.yaml";
  WriteText(
      cal,
      "format: touchcal-calibration/1\nmethod: m\nreference: X\ntransforms:\n"
      "  - {parent: X, child: Z, xyz: [0.0, 0.0, 0.0], quat_xyzw: [0.0, 0.0, "
      "0.0, 1.0]}\n"
      "  - {parent: X, child: Y, xyz: [0.1, 0.0, 0.0], quat_xyzw: [0.0, 0.0, "
      "0.0, 1.0]}\n"
      "  - {parent: Y, child: Z, xyz: [0.1, 0.0, 0.0], quat_xyzw: [0.0, 0.0, "
      "0.0, 1.0]}\n");
  const RunResult r =
      RunTool("export-calibration",
              {"--calibration", cal.string(), "--format", "ros2-launch",
               "--parent", "X", "--child", "Z", "--output",
               (tmp.path() / "out.launch.xml").string()},
              tmp.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("cycle that does not close"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "out.launch.xml"));
}

// ---------------------------------------------------------------------------
// D15: covariances and intrinsics validated on load.

std::string CalibrationWithCovariance(const std::string& covariance) {
  return "format: touchcal-calibration/1\nmethod: m\nreference: "
         "board\ntransforms:\n"
         "  - {parent: board, child: PSM1, xyz: [0.1, 0.0, 0.0], quat_xyzw: "
         "[0.0, 0.0, 0.0, 1.0],\n"
         "     covariance: [" +
         covariance + "]}\n";
}

std::string CovarianceText(const Matrix6d& C) {
  std::string s;
  for (int i = 0; i < 36; ++i) {
    std::ostringstream os;
    os.precision(17);
    os << C(i / 6, i % 6);
    s += (i ? ", " : "") + os.str();
  }
  return s;
}

TEST(CovarianceTest, IndefiniteCovarianceIsRefused) {
  // Symmetric, positive diagonal, but indefinite: tx and ty correlated by
  // more than 1 (the file gave "1.73 mm").
  Matrix6d C = Matrix6d::Identity() * 1e-6;
  C(0, 1) = C(1, 0) = 2e-6;
  const std::string what = InputErrorOf([&] {
    CalibrationFromYaml(CalibrationWithCovariance(CovarianceText(C)), "c.yaml");
  });
  EXPECT_EQ(
      what.rfind(
          "c.yaml: transforms[0].covariance: is not positive semi-definite", 0),
      0u)
      << what;
}

TEST(CovarianceTest, PositiveSemiDefiniteIsAccepted) {
  Matrix6d C = Matrix6d::Identity() * 1e-6;
  C(0, 1) = C(1, 0) = 0.5e-6;
  C(5, 5) = 0;  // semi-definite: a direction without variance
  const Calibration cal = CalibrationFromYaml(
      CalibrationWithCovariance(CovarianceText(C)), "c.yaml");
  ASSERT_TRUE(cal.transforms[0].covariance);
  EXPECT_EQ((*cal.transforms[0].covariance)(0, 1), 0.5e-6);
}

class SessionTextTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::copy(kDatasets / "paper-fixed-camera", dir_,
             fs::copy_options::recursive);
    text_ = ReadText(dir_ / "session.yaml");
  }
  // Loads the session with from replaced by to; the InputError's message.
  std::string ErrorWith(const std::string& from, const std::string& to) {
    WriteText(dir_ / "session.yaml", Replaced(text_, from, to));
    return InputErrorOf([&] { LoadSession(dir_); });
  }
  TempDir tmp_;
  fs::path dir_ = tmp_.path() / "session";
  std::string text_;
};

TEST_F(SessionTextTest, HugeDistortionIsRefused) {
  const std::string k1 = ErrorWith("distortion: [0.0,", "distortion: [-1e308,");
  EXPECT_NE(k1.find("camera.color.distortion[0]: k1 is -1e+308, not a "
                    "plausible distortion"),
            std::string::npos)
      << k1;
  const std::string p1 =
      ErrorWith("distortion: [0.0, 0.0, 0.0,", "distortion: [0.0, 0.0, 1e308,");
  EXPECT_NE(p1.find("camera.color.distortion[2]: p1 is 1e+308"),
            std::string::npos)
      << p1;
  EXPECT_EQ(p1.find("collinear"), std::string::npos) << p1;
}

TEST_F(SessionTextTest, ImplausibleFocalLengthIsRefused) {
  const std::string what = ErrorWith("fx: 615.0", "fx: 1.0e9");
  EXPECT_NE(
      what.find(
          "camera.color.fx: is 1e+09 pixels, not a plausible focal length"),
      std::string::npos)
      << what;
}

TEST_F(SessionTextTest, PlausibleIntrinsicsStillLoad) {
  WriteText(dir_ / "session.yaml",
            Replaced(text_, "distortion: [0.0, 0.0, 0.0, 0.0, 0.0]",
                     "distortion: [-0.4, 0.2, 0.001, -0.002, -50.0]"));
  EXPECT_EQ(LoadSession(dir_).camera->color.distortion[4], -50.0);
}

TEST(ScenarioIntrinsicsTest, HugeDistortionAndFocalLengthAreRefused) {
  Scenario s = BuiltinScenario("paper-fixed-camera");
  EXPECT_NO_THROW(ValidateScenario(s, "sc.yaml"));
  s.camera.color.distortion[0] = -1e308;
  std::string what = InputErrorOf([&] { ValidateScenario(s, "sc.yaml"); });
  EXPECT_NE(what.find("sc.yaml: camera.color.distortion[0]: not a plausible"),
            std::string::npos)
      << what;
  s = BuiltinScenario("paper-fixed-camera");
  s.camera.color.fy = 1e12;
  what = InputErrorOf([&] { ValidateScenario(s, "sc.yaml"); });
  EXPECT_NE(what.find("camera.color.fy: not a plausible focal length"),
            std::string::npos)
      << what;
}

// ---------------------------------------------------------------------------
// D16: messages.

TEST_F(SessionTextTest, UnderflowIsNotCalledInfinite) {
  // 1e-400 reads as 0 where 0 is valid ...
  WriteText(dir_ / "session.yaml",
            Replaced(text_, "{id: 2, xyz: [0.0, 0.05, 0.0]}",
                     "{id: 2, xyz: [1e-400, 0.05, 0.0]}"));
  EXPECT_EQ(LoadSession(dir_).board.dots[2].xyz.x(), 0.0);
  // ... and is called too small where it is not.
  const std::string what = ErrorWith("size: 0.03}", "size: 1e-400}");
  EXPECT_NE(what.find("board.marker.size: is 1e-400, too small for a double"),
            std::string::npos)
      << what;
  EXPECT_EQ(what.find("finite"), std::string::npos) << what;
}

TEST_F(SessionTextTest, HugeDistanceIsNotCalledMillimetres) {
  const std::string what = ErrorWith("{id: 0, xyz: [0.05, 0.0, 0.0]}",
                                     "{id: 0, xyz: [1e308, 0.0, 0.0]}");
  EXPECT_NE(what.find("board.dots[0].xyz: is [1e+308, 0, 0]"),
            std::string::npos)
      << what;
  EXPECT_NE(what.find("not a plausible distance"), std::string::npos) << what;
  EXPECT_EQ(what.find("millimetres"), std::string::npos) << what;
  EXPECT_EQ(what.find("inf"), std::string::npos) << what;
  // Still millimetres when it looks like it.
  const std::string mm = ErrorWith("{id: 0, xyz: [0.05, 0.0, 0.0]}",
                                   "{id: 0, xyz: [50.0, 0.0, 0.0]}");
  EXPECT_NE(mm.find("looks like millimetres"), std::string::npos) << mm;
}

TEST(CalibrationTextTest, HugeTranslationIsNotCalledMillimetres) {
  const std::string what = InputErrorOf([&] {
    CalibrationFromYaml(
        "format: touchcal-calibration/1\ntransforms:\n"
        "  - {parent: board, child: PSM1, xyz: [1.5e308, 1.5e308, 0.0], "
        "quat_xyzw: [0.0, 0.0, 0.0, 1.0]}\n",
        "c.yaml");
  });
  EXPECT_NE(what.find("transforms[0].xyz: is [1.5e+308, 1.5e+308, 0] (beyond "
                      "1e308 m long), not a "
                      "plausible distance"),
            std::string::npos)
      << what;
  EXPECT_EQ(what.find("inf m"), std::string::npos) << what;
}

TEST_F(SessionTextTest, NanIsCalledNotANumber) {
  const std::string what = ErrorWith("size: 0.03}", "size: .nan}");
  EXPECT_NE(what.find("board.marker.size: is '.nan', not a number"),
            std::string::npos)
      << what;
}

TEST_F(SessionTextTest, ImageThatIsADirectoryOrFifo) {
  fs::remove(dir_ / "color" / "001.png");
  fs::create_directory(dir_ / "color" / "001.png");
  std::string what = InputErrorOf([&] { LoadSession(dir_); });
  EXPECT_NE(what.find("views[1].color: image 'color/001.png' is a directory"),
            std::string::npos)
      << what;
  EXPECT_EQ(what.find("not found"), std::string::npos) << what;
  fs::remove(dir_ / "color" / "001.png");
  ASSERT_EQ(::mkfifo((dir_ / "color" / "001.png").c_str(), 0644), 0);
  what = InputErrorOf([&] { LoadSession(dir_); });
  EXPECT_NE(what.find("image 'color/001.png' is a FIFO (named pipe)"),
            std::string::npos)
      << what;
  what = InputErrorOf(
      [&] { ReadPngFile(dir_ / "color" / "001.png"); });  // must not block
  EXPECT_NE(what.find("is a FIFO"), std::string::npos) << what;
  what = InputErrorOf([&] { ReadPngFile("/dev/null"); });
  EXPECT_NE(what.find("/dev/null: is a character device"), std::string::npos)
      << what;
  what = InputErrorOf([&] { LoadCalibration(dir_ / "color"); });
  EXPECT_NE(what.find("is a directory"), std::string::npos) << what;
}

TEST(ImportMessageTest, XmlImageWidthIsRangeChecked) {
  TempDir tmp;
  const fs::path xml = tmp.path() / "camera.xml";
  WriteText(
      xml,
      "<?xml version=\"1.0\"?>\n<root>\n  <camera>\n    <name>Camera</name>\n"
      "    <image_width>1e20</image_width>\n    "
      "<image_height>480</image_height>\n"
      "    <model>\n      <type>perspectiveProjWithoutDistortion</type>\n"
      "      <px>600</px>\n      <py>600</py>\n      <u0>320</u0>\n      "
      "<v0>240</v0>\n"
      "    </model>\n  </camera>\n</root>\n");
  const std::string what =
      InputErrorOf([&] { ReadVispCameraXml(xml, 640, 480); });
  EXPECT_NE(
      what.find(
          xml.string() +
          ": camera[0].image_width: '1e20' is not an image size; expected a "
          "whole number of pixels"),
      std::string::npos)
      << what;
  EXPECT_EQ(what.find("-2147483648"), std::string::npos) << what;
}

// A board problem found when the imported session is assembled names the
// target's file, not "<imported session>".
TEST(ImportMessageTest, BoardErrorOfAnImportNamesTheTargetFile) {
  TempDir tmp;
  RecordingParts parts;
  for (int i = 0; i < 3; ++i) {
    const fs::path image = tmp.path() / ("img" + std::to_string(i) + ".png");
    ASSERT_TRUE(cv::imwrite(image.string(),
                            cv::Mat(48, 64, CV_8UC1, cv::Scalar(100 + i))));
    parts.views.push_back(
        {image, Rigid3::FromRotationVector(Eigen::Vector3d(0.1 * i, 0.2, 0),
                                           Eigen::Vector3d(0.3, 0, 0.2))});
  }
  parts.intrinsics.width = parts.intrinsics.height = 0;  // from the images
  parts.intrinsics.fx = parts.intrinsics.fy = 60;
  parts.intrinsics.cx = 31.5;
  parts.intrinsics.cy = 23.5;
  parts.intrinsics_source = "camera.xml";
  parts.mount = "camera-on-arm";
  parts.target.source = "chessboard-data.txt";
  parts.target.board.target.type = "chessboard";
  parts.target.board.target.nx = 9;
  parts.target.board.target.ny = 6;
  parts.target.board.target.square = 23.6;  // millimetres
  ImportOptions options;
  options.input = tmp.path();
  options.arm = "PSM1";
  const std::string what =
      InputErrorOf([&] { AssembleRecording(parts, options); });
  EXPECT_EQ(what.rfind("chessboard-data.txt: target.square: ", 0), 0u) << what;
}

TEST(MessageTest, ControlCharactersAreEscaped) {
  const InputError e(std::string("a\nb\0c.yaml", 10), "arms[0].name",
                     "'PSM\x01' is bad\r");
  const std::string what = e.what();
  EXPECT_EQ(what, "a\\nb\\0c.yaml: arms[0].name: 'PSM\\x01' is bad\\r");
  EXPECT_EQ(e.file(), std::string("a\nb\0c.yaml", 10));  // the raw name
}

TEST_F(SessionTextTest, NameWithNewlineOrNulStaysOnOneLine) {
  const std::string what = ErrorWith("mount: fixed", "mount: \"EC\\nM\\0x\"");
  EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  EXPECT_NE(what.find("'EC\\nM\\0x' is neither 'fixed' nor the name of an arm"),
            std::string::npos)
      << what;
}

TEST(MessageTest, DeepNestingIsNamed) {
  for (const std::string& text :
       {std::string(100000, '['),
        "a:\n" + std::string(100000, '[') + std::string(100000, ']'),
        [] {
          std::string s;
          for (int i = 0; i < 100000; ++i) s += "- ";
          return s + "x\n";
        }(),
        [] {
          std::string s;
          for (int i = 0; i < 3000; ++i) s += std::string(i, ' ') + "k:\n";
          return s;
        }()}) {
    const std::string what =
        InputErrorOf([&] { CalibrationFromYaml(text, "deep.yaml"); });
    EXPECT_NE(what.find("nesting deeper than 64 levels"), std::string::npos)
        << what.substr(0, 200);
  }
  // Ordinary nesting, quotes and brackets in strings are not counted.
  const Calibration cal = CalibrationFromYaml(
      "format: touchcal-calibration/1\nmethod: \"[[[[ {{{{ "
      "don't\"\ntransforms: []\n"
      "warnings: ['it''s [', \"]]] [[[\"]  # [[[[\n",
      "ok.yaml");
  EXPECT_EQ(cal.warnings.size(), 2u);
}

// Ceres logs through glog; the tools keep it quiet (the k1 = -1e308 run
// printed 57 lines of Ceres dump even with --quiet).
TEST(MessageTest, ToolsSilenceGlog) {
  testing::internal::CaptureStderr();
  const int code = RunToolMain("t", [] {
    LOG(WARNING) << "ceres-like warning";
    LOG(ERROR) << "ceres-like error";
    return 0;
  });
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(code, 0);
  EXPECT_EQ(err, "");
}

}  // namespace
}  // namespace touchcal
