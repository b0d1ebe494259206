// Input limits (include/touchcal/limits.h, issue 18 D10/D11): oversized or
// hostile inputs are refused from their size or header, before the work
// they would cause; depth points per view are bounded.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "src/import/image_limits.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"
#include "touchcal/messages.h"
#include "touchcal/observations.h"
#include "touchcal/plan.h"
#include "touchcal/png_io.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kDatasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";

uint32_t Crc32(const std::string& bytes) {
  uint32_t c = 0xFFFFFFFFu;
  for (const unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::string Be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16),
          static_cast<char>(v >> 8), static_cast<char>(v)};
}

std::string Chunk(const std::string& type, const std::string& data) {
  return Be32(static_cast<uint32_t>(data.size())) + type + data +
         Be32(Crc32(type + data));
}

// A valid-looking PNG of a few dozen bytes whose IHDR claims width x height
// at the given bit depth and colour type, with a tiny (empty) IDAT.
std::string HugeHeaderPng(uint32_t width, uint32_t height, int bit_depth,
                          int colour_type) {
  std::string ihdr = Be32(width) + Be32(height);
  ihdr += static_cast<char>(bit_depth);
  ihdr += static_cast<char>(colour_type);
  ihdr += std::string(3, '\0');  // compression, filter, interlace
  const std::string empty_zlib("\x78\x9c\x03\x00\x00\x00\x00\x01", 8);
  return std::string("\x89PNG\r\n\x1a\n", 8) + Chunk("IHDR", ihdr) +
         Chunk("IDAT", empty_zlib) + Chunk("IEND", "");
}

// The paper-fixed-camera dataset in dir with its camera declared
// width x height (principal point at the centre).
fs::path SessionOfSize(const fs::path& dir, int width, int height) {
  const fs::path s = dir / "s";
  fs::copy(kDatasets / "paper-fixed-camera", s, fs::copy_options::recursive);
  std::string yaml = ReadText(s / "session.yaml");
  const std::string from =
      "color: {width: 640, height: 480, fx: 615.0, fy: 615.0, cx: 320.0, cy: "
      "240.0,";
  const size_t at = yaml.find(from);
  EXPECT_NE(at, std::string::npos);
  yaml.replace(at, from.size(),
               "color: {width: " + std::to_string(width) +
                   ", height: " + std::to_string(height) +
                   ", fx: 615.0, fy: 615.0, cx: " + std::to_string(width / 2) +
                   ".0, cy: " + std::to_string(height / 2) + ".0,");
  WriteText(s / "session.yaml", yaml);
  return s;
}

// D11: a 7000x7000 RGBA16 colour image (a 60-byte file) in a session of
// that size is refused from its header as 16-bit, without decoding its
// 392 MB of pixels (before: decoded, then "damaged or truncated").
TEST(ImageLimitsTest, SessionColourImageDepthCheckedOnTheHeader) {
  TempDir tmp;
  const fs::path s = SessionOfSize(tmp.path(), 7000, 7000);
  WriteText(s / "color" / "000.png", HugeHeaderPng(7000, 7000, 16, 6));
  const Session session = LoadSession(s);
  try {
    LoadColorImage(session, 0);
    FAIL() << "a 16-bit colour image was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "views[0].color");
    EXPECT_NE(std::string(e.what()).find("'color/000.png' is 16-bit"),
              std::string::npos)
        << e.what();
  }
  // Depth: an 8-bit RGB header is refused the same way.
  WriteText(s / "depth" / "000.png", HugeHeaderPng(7000, 7000, 8, 2));
  try {
    LoadDepthImage(session, 0);
    FAIL() << "an 8-bit RGB depth image was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is 8-bit with 3 channel(s)"),
              std::string::npos)
        << e.what();
  }
}

// D11: a session that declares 16384x16384 pixels is refused on load
// (camera.color), before any image is read; the tool exits 3.
TEST(ImageLimitsTest, DeclaredImageSizeIsLimited) {
  TempDir tmp;
  const fs::path s = SessionOfSize(tmp.path(), 16384, 16384);
  WriteText(s / "color" / "000.png", HugeHeaderPng(16384, 16384, 16, 6));
  try {
    LoadSession(s);
    FAIL() << "a 16384x16384 camera was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "camera.color");
    EXPECT_NE(
        std::string(e.what()).find("16384x16384 pixels, more than the limit"),
        std::string::npos)
        << e.what();
  }
  const RunResult run =
      RunTool("refine-calibration", {"--session", s.string()}, tmp.path());
  const std::string& err = run.err;
  EXPECT_EQ(run.code, 3);
  EXPECT_NE(err.find("camera.color"), std::string::npos) << err;
  EXPECT_NE(err.find("more than the limit"), std::string::npos) << err;
}

// D11: DecodePng refuses a header above the pixel limit before allocating.
TEST(ImageLimitsTest, DecodePngRefusesHugeHeaders) {
  try {
    DecodePng(HugeHeaderPng(16384, 16384, 16, 6), "huge.png");
    FAIL() << "decoded";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "huge.png");
    EXPECT_NE(
        std::string(e.what()).find("16384x16384 PNG, more than the limit"),
        std::string::npos)
        << e.what();
  }
}

// D11: an importer's image (no size declared) is checked on its header:
// pixel limit, and 8 bits per channel, before cv::imread decodes it.
TEST(ImageLimitsTest, ImportedImageHeaderChecked) {
  TempDir tmp;
  const fs::path huge = tmp.path() / "huge.png";
  WriteText(huge, HugeHeaderPng(16384, 16384, 16, 6));
  try {
    CheckImportImage(huge, "cal_data.yaml");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), huge.string());
    EXPECT_NE(std::string(e.what()).find("16384x16384 PNG"), std::string::npos)
        << e.what();
  }
  const fs::path deep = tmp.path() / "deep.png";
  WriteText(deep, HugeHeaderPng(640, 480, 16, 6));
  EXPECT_THROW(CheckImportImage(deep), InputError);
  // A real JPEG and PNG: the header gives their size.
  cv::Mat image(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::imwrite((tmp.path() / "a.jpg").string(), image);
  cv::imwrite((tmp.path() / "a.png").string(), image);
  for (const char* name : {"a.jpg", "a.png"}) {
    const ImageHeader h = CheckImportImage(tmp.path() / name);
    EXPECT_EQ(h.width, 64u) << name;
    EXPECT_EQ(h.height, 48u) << name;
    EXPECT_EQ(h.bit_depth, 8) << name;
  }
}

// A ViSP folder of two 64x48 images, poses, camera XML and chessboard.
void MakeVispFolder(const fs::path& dir) {
  for (int i = 1; i <= 2; ++i) {
    cv::Mat image(48, 64, CV_8UC3, cv::Scalar(40 * i, 80, 120));
    cv::imwrite((dir / ("franka_image-" + std::to_string(i) + ".png")).string(),
                image);
    WriteText(dir / ("franka_pose_rPe_" + std::to_string(i) + ".yaml"),
              "rows: 6\ncols: 1\ndata: \n  - [0.3]\n  - [-0.03]\n  - [0.31]\n  "
              "- [-3.0]\n"
              "  - [0.02]\n  - [-0.45]\n");
  }
  WriteText(
      dir / "franka_camera.xml",
      "<?xml version=\"1.0\"?>\n<root>\n  <camera>\n    <name>Camera</name>\n"
      "    <image_width>64</image_width>\n    <image_height>48</image_height>\n"
      "    <model>\n      <type>perspectiveProjWithoutDistortion</type>\n"
      "      <px>60.5</px>\n      <py>61.25</py>\n      <u0>31.5</u0>\n"
      "      <v0>23.75</v0>\n    </model>\n  </camera>\n</root>\n");
  WriteText(dir / "chessboard-data.txt",
            "Chessboard\n9 x 6\nsquare size: 0.0236 m\n");
}

// D11 end to end: import-session refuses the small-file huge-header PNG
// with exit 3, naming the file.
TEST(ImageLimitsTest, ImportSessionRefusesHugeHeaderPng) {
  TempDir tmp;
  const fs::path in = tmp.path() / "in";
  fs::create_directories(in);
  MakeVispFolder(in);
  const fs::path huge = in / "franka_image-2.png";
  WriteText(huge, HugeHeaderPng(16384, 16384, 16, 6));
  const RunResult run =
      RunTool("import-session",
              {"--format", "visp", "--mount", "camera-on-arm", "--input",
               in.string(), "--output", (tmp.path() / "out").string()},
              tmp.path());
  const std::string& err = run.err;
  const int code = run.code;
  EXPECT_EQ(code, 3) << err;
  EXPECT_NE(err.find("franka_image-2.png"), std::string::npos) << err;
  EXPECT_NE(err.find("16384x16384 PNG"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(tmp.path() / "out"));
}

// Writes the dataset's session.yaml with text appended (or replacing it).
fs::path SessionWithYaml(const fs::path& dir, const std::string& yaml) {
  const fs::path s = dir / "s";
  fs::copy(kDatasets / "paper-fixed-camera", s, fs::copy_options::recursive);
  WriteText(s / "session.yaml", yaml);
  return s;
}

std::string DatasetYaml() {
  return ReadText(kDatasets / "paper-fixed-camera" / "session.yaml");
}

std::string LoadError(const fs::path& s) {
  try {
    LoadSession(s);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// D10: a long string field is refused from the text with a short message
// (before: parsed, then echoed whole in the error line).
TEST(YamlLimitsTest, LongStringRefusedWithShortMessage) {
  TempDir tmp;
  std::string yaml = DatasetYaml();
  yaml.replace(yaml.find("name: paper-fixed-camera"), 24,
               "name: " + std::string(200000, '7'));
  const std::string err = LoadError(SessionWithYaml(tmp.path(), yaml));
  EXPECT_NE(err.find("line 2: a value longer than 4096 bytes"),
            std::string::npos)
      << err.substr(0, 300);
  EXPECT_LT(err.size(), 400u);
}

// D10: the file size is checked before the file is read.
TEST(YamlLimitsTest, FileSizeLimited) {
  TempDir tmp;
  std::string yaml = DatasetYaml();
  yaml += "# " + std::string(limits::kMaxTextFileBytes, 'x') + "\n";
  const std::string err = LoadError(SessionWithYaml(tmp.path(), yaml));
  EXPECT_NE(err.find("more than the limit of 16777216 bytes"),
            std::string::npos)
      << err.substr(0, 300);
}

// D10: many aliases (each could stand for a whole entry) and deep nesting
// are refused before parsing.
TEST(YamlLimitsTest, AliasesAndNestingLimited) {
  TempDir tmp;
  std::string yaml = DatasetYaml();
  std::string views =
      "views:\n  - &v {color: color/000.png, depth: depth/000.png}\n";
  for (int i = 0; i < 3000; ++i) views += "  - *v\n";
  yaml.replace(yaml.find("views:"), std::string::npos, views);
  std::string err = LoadError(SessionWithYaml(tmp.path(), yaml));
  EXPECT_NE(err.find("more than 100 YAML aliases"), std::string::npos) << err;

  TempDir tmp2;
  yaml = DatasetYaml() + "extra: " + std::string(100, '[') +
         std::string(100, ']') + "\n";
  err = LoadError(SessionWithYaml(tmp2.path(), yaml));
  EXPECT_NE(err.find("nesting deeper than 64 levels"), std::string::npos)
      << err;
  TempDir tmp3;
  yaml = DatasetYaml() + "extra:\n";
  for (int i = 0; i < 300; ++i) yaml += std::string(2 * i + 2, ' ') + "- \n";
  err = LoadError(SessionWithYaml(tmp3.path(), yaml));
  EXPECT_NE(err.find("nesting deeper than 64 levels"), std::string::npos)
      << err;
}

// D10: the number of views is limited before any view is parsed.
TEST(YamlLimitsTest, ViewCountLimited) {
  TempDir tmp;
  std::string yaml = DatasetYaml();
  std::string views = "views:\n";
  for (size_t i = 0; i <= limits::kMaxViews; ++i)
    views += "  - {color: color/000.png, depth: depth/000.png}\n";
  yaml.replace(yaml.find("views:"), std::string::npos, views);
  const std::string err = LoadError(SessionWithYaml(tmp.path(), yaml));
  EXPECT_NE(err.find("has 10001 entries, more than the limit of 10000 views"),
            std::string::npos)
      << err;
}

// Issue 25, R9: no error message is longer than kMaxErrorMessageBytes (a
// plan of 10^6 touches gave a 35 MB message). A board of 5000 dots listed
// every id when a touch named another.
TEST(YamlLimitsTest, ErrorMessagesAreCapped) {
  std::string plan =
      "format: touchcal-plan/1\n"
      "board:\n  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}\n"
      "  dots:\n";
  for (int i = 0; i < 5000; ++i)
    plan += "    - {id: " + std::to_string(i) + ", xyz: [0.01, 0.02, 0]}\n";
  plan += "arms:\n  - {name: PSM1, dots: [0, 1, 2, 123456789]}\n";
  std::string err;
  try {
    PlanFromYaml(plan, "plan.yaml");
  } catch (const InputError& e) {
    err = e.what();
  }
  EXPECT_EQ(err.rfind("plan.yaml: arms[0].dots[3]: dot 123456789 is not on "
                      "the board (its dots: 0, 1, 2, ",
                      0),
            0u)
      << err.substr(0, 200);
  EXPECT_LE(err.size(), kMaxErrorMessageBytes + 60);
  EXPECT_NE(err.find("... (message cut: "), std::string::npos)
      << err.substr(err.size() > 100 ? err.size() - 100 : 0);
  // Every message, wherever it comes from, as a tool prints it; a cut
  // never splits a UTF-8 character.
  std::string utf8;
  for (int i = 0; i < 2000; ++i) utf8 += "\xc3\xa9";  // e-acute
  const std::string printed =
      ToolErrorMessage("refine-calibration", CalibrationError("x" + utf8));
  EXPECT_LE(printed.size(), kMaxErrorMessageBytes + 100);  // + the prefix
  const size_t cut = printed.find("... (message cut");
  ASSERT_NE(cut, std::string::npos);
  EXPECT_EQ(static_cast<unsigned char>(printed[cut - 1]), 0xa9);
  EXPECT_EQ(CapMessageLength("short"), "short");
}

// R9: a list of 10^6 entries is refused on the text, before the parser
// builds a node for each (1 GB), in flow and block style.
TEST(YamlLimitsTest, ListEntriesLimitedBeforeParsing) {
  std::string flow = "format: touchcal-plan/1\narms:\n  - {name: A, dots: [0";
  for (size_t i = 0; i < limits::kMaxYamlEntries; ++i) flow += ", 1";
  flow += "]}\n";
  std::string err;
  try {
    limits::CheckYamlText(flow, "plan.yaml");
  } catch (const InputError& e) {
    err = e.what();
  }
  EXPECT_EQ(err,
            "plan.yaml: line 3: a list or map of more than 100000 entries "
            "(docs/session-format.md, \"Limits\")");
  std::string block = "views:\n";
  for (size_t i = 0; i <= limits::kMaxYamlEntries; ++i)
    block += "  - {color: c.png}\n    # a comment\n";
  err.clear();
  try {
    limits::CheckYamlText(block, "s.yaml");
  } catch (const InputError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find("s.yaml: line 2: a list or map of more than 100000"),
            std::string::npos)
      << err;
  // As many entries in separate lists, and nested lists, are fine.
  std::string many = "arms:\n";
  for (int a = 0; a < 3; ++a) {
    many += "  - name: A\n    touches:\n";
    for (size_t i = 0; i < limits::kMaxYamlEntries / 2; ++i)
      many += "      - {dot: 1, xyz: [0, 0, 0]}\n";
  }
  EXPECT_NO_THROW(limits::CheckYamlText(many, "ok.yaml"));
}

TEST(YamlLimitsTest, QuotePrefix) {
  EXPECT_EQ(limits::QuotePrefix("short"), "short");
  EXPECT_EQ(limits::QuotePrefix(std::string("a\nb\0c", 5)), "a\\x0Ab\\x00c");
  const std::string q = limits::QuotePrefix(std::string(1000000, 'z'));
  EXPECT_EQ(q, std::string(60, 'z') + "... (1000000 bytes)");
}

// D10: a view keeps at most kMaxDepthPointsPerView depth points (before:
// every board pixel, ~35k per 640x480 view, 1.9 MB per view).
TEST(DepthLimitsTest, DepthPointsPerViewBounded) {
  const Session s = LoadSession(kDatasets / "paper-fixed-camera");
  const Observations obs = Observe(s, ObserveOptions());
  ASSERT_EQ(obs.views.size(), 3u);
  for (const auto& v : obs.views) {
    EXPECT_LE(v.depth_points.size(), limits::kMaxDepthPointsPerView);
    EXPECT_GE(v.depth_points.size(), limits::kMaxDepthPointsPerView / 2);
    EXPECT_EQ(v.depth_points.capacity(), v.depth_points.size());
  }
}

}  // namespace
}  // namespace touchcal
