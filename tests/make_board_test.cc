// make-board (touchcal/board_print.h): the printout is checked by detection.
// The SVG that the tool writes is rendered to PNG at 600 dpi by rsvg-convert
// (Debian librsvg2-bin; the rendering tests are skipped without it), the
// marker is found by OpenCV's ArUco detector and the dots as dark blobs, and
// every position is compared with the board block, in mm on the page, to
// within 0.1 mm; so are the marker side and the 100 mm scale bar.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/board_print.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

constexpr double kDpi = 600.0;
constexpr double kPxPerMm = kDpi / 25.4;  // 23.622
constexpr double kToleranceMm = 0.1;

const char kAsymmetricBoard[] =
    "name: lab-bench & co <2>\n"
    "board:\n"
    "  marker: {dictionary: DICT_6X6_250, id: 17, size: 0.04}\n"
    "  dots:\n"
    "    - {id: 3, xyz: [0.06, 0.01, 0.0]}\n"
    "    - {id: 11, xyz: [0.02, 0.055, 0.0]}\n"
    "    - {id: 5, xyz: [-0.045, 0.03, 0.0]}\n"
    "    - {id: 0, xyz: [-0.03, -0.05, 0.0]}\n"
    "    - {id: 42, xyz: [0.04, -0.04, 0.0]}\n"
    "  top: {}\n"
    "  tolerance: {in_plane: 2.0e-04, flatness: 5.0e-05}\n";

fs::path PaperSession() {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets/paper-fixed-camera" /
         "session.yaml";
}

// Page mm (x right, y down from the top-left corner) of a pixel position in
// OpenCV's convention (pixel (0, 0) is centred at (0, 0)).
Eigen::Vector2d PxToMm(double u, double v) {
  return Eigen::Vector2d(u + 0.5, v + 0.5) / kPxPerMm;
}

struct Measured {
  double max_corner_mm = 0;           // marker corners vs the layout
  double max_dot_mm = 0;              // dots vs the layout
  double max_dot_from_marker_mm = 0;  // dots vs the detected marker centre
  double marker_side_error_mm = 0;
  double scale_bar_mm = 0;
};

// Renders the SVG at 600 dpi and measures it against board and layout.
Measured MeasurePrintout(const std::string& svg, const Board& board,
                         const BoardLayout& layout) {
  Measured m;
  const std::string png = ConvertSvg(svg, "png", kDpi);
  const std::vector<uchar> bytes(png.begin(), png.end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(image.empty());
  if (image.empty()) return m;
  EXPECT_NEAR(image.cols, layout.page_width_mm * kPxPerMm, 1.0);
  EXPECT_NEAR(image.rows, layout.page_height_mm * kPxPerMm, 1.0);

  // The marker, by OpenCV's own detector (4.6 API).
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(
          ArucoDictionaryId(board.marker.dictionary));
  cv::Ptr<cv::aruco::DetectorParameters> params =
      cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  params->cornerRefinementWinSize = 9;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(image, dict, corners, ids, params);
  EXPECT_EQ(ids, std::vector<int>{board.marker.id});
  if (ids.size() != 1) return m;
  const auto ideal = MarkerCornersInBoard(board.marker.size);
  std::array<Eigen::Vector2d, 4> found;
  for (int k = 0; k < 4; ++k) {
    found[k] = PxToMm(corners[0][k].x, corners[0][k].y);
    m.max_corner_mm =
        std::max(m.max_corner_mm, (found[k] - layout.OnPage(ideal[k])).norm());
  }
  for (int k = 0; k < 4; ++k) {
    const double side = (found[(k + 1) % 4] - found[k]).norm();
    m.marker_side_error_mm = std::max(
        m.marker_side_error_mm, std::abs(side - 1000 * board.marker.size));
  }
  // The detected marker centre and axes: board x along corner 0 -> 1, board
  // y along corner 3 -> 0 (page y points down).
  const Eigen::Vector2d centre =
      0.25 * (found[0] + found[1] + found[2] + found[3]);
  const Eigen::Vector2d ex =
      (found[1] - found[0] + found[2] - found[3]).normalized();
  const Eigen::Vector2d ey =
      (found[0] - found[3] + found[1] - found[2]).normalized();

  // The dots: dark connected components of a dot's size (the disc and its
  // cross-hairs, symmetric about the true centre), their centroids; each dot
  // of the board is matched to the nearest one.
  cv::Mat dark;
  cv::threshold(image, dark, 128, 255, cv::THRESH_BINARY_INV);
  cv::Mat labels, stats, centroids;
  cv::connectedComponentsWithStats(dark, labels, stats, centroids, 8, CV_32S);
  std::vector<Eigen::Vector2d> blobs;
  const double span_mm = 3.0 * layout.dot_diameter_mm;  // cross-hair length
  for (int k = 1; k < stats.rows; ++k) {
    const double w = stats.at<int>(k, cv::CC_STAT_WIDTH) / kPxPerMm;
    const double h = stats.at<int>(k, cv::CC_STAT_HEIGHT) / kPxPerMm;
    if (std::abs(w - span_mm) < 0.3 && std::abs(h - span_mm) < 0.3) {
      blobs.push_back(
          PxToMm(centroids.at<double>(k, 0), centroids.at<double>(k, 1)));
    }
  }
  EXPECT_EQ(blobs.size(), board.dots.size());
  for (const Dot& dot : board.dots) {
    const Eigen::Vector2d expected = layout.OnPage(dot.xyz);
    if (blobs.empty()) {
      m.max_dot_mm = m.max_dot_from_marker_mm = HUGE_VAL;
      break;
    }
    const Eigen::Vector2d c = *std::min_element(
        blobs.begin(), blobs.end(),
        [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
          return (a - expected).norm() < (b - expected).norm();
        });
    m.max_dot_mm = std::max(m.max_dot_mm, (c - expected).norm());
    const Eigen::Vector2d in_board((c - centre).dot(ex), (c - centre).dot(ey));
    m.max_dot_from_marker_mm =
        std::max(m.max_dot_from_marker_mm,
                 (in_board - 1000.0 * dot.xyz.head<2>()).norm());
  }

  // The scale bar: the ink along the row through the bar's middle, summed
  // with sub-pixel coverage (antialiased ends).
  const Eigen::Vector2d s = layout.scale_bar_start_mm;
  const int row = static_cast<int>(std::lround(s.y() * kPxPerMm - 0.5));
  const int from = static_cast<int>((s.x() - 3) * kPxPerMm);
  const int to =
      static_cast<int>((s.x() + layout.scale_bar_length_mm + 3) * kPxPerMm);
  double ink = 0;
  for (int x = std::max(0, from); x < std::min(image.cols, to); ++x) {
    ink += (255.0 - image.at<uchar>(row, x)) / 255.0;
  }
  m.scale_bar_mm = ink / kPxPerMm;
  return m;
}

void Report(const char* what, const Measured& m) {
  std::printf(
      "[ measured ] %s: marker corners %.4f mm, marker side %.4f mm, dots "
      "%.4f mm (from the detected marker %.4f mm), scale bar %.4f mm\n",
      what, m.max_corner_mm, m.marker_side_error_mm, m.max_dot_mm,
      m.max_dot_from_marker_mm, m.scale_bar_mm);
}

void ExpectWithinTolerance(const Measured& m) {
  EXPECT_LT(m.max_corner_mm, kToleranceMm);
  EXPECT_LT(m.marker_side_error_mm, kToleranceMm);
  EXPECT_LT(m.max_dot_mm, kToleranceMm);
  EXPECT_LT(m.max_dot_from_marker_mm, kToleranceMm);
  EXPECT_NEAR(m.scale_bar_mm, 100.0, kToleranceMm);
}

#define SKIP_WITHOUT_RSVG()                                              \
  if (!HaveSvgConverter())                                               \
  GTEST_SKIP() << "rsvg-convert is not installed (Debian librsvg2-bin, " \
                  "scripts/install-deps): the printout cannot be rendered"

TEST(MakeBoardTest, PaperBoardPrintsAtScale) {
  SKIP_WITHOUT_RSVG();
  TempDir dir;
  const fs::path svg = dir.path() / "board.svg";
  const RunResult r =
      RunTool("make-board",
              {"--board", PaperSession().string(), "--output", svg.string()},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  // The whole session.yaml is accepted; its name is the title.
  const std::string text = ReadText(svg);
  EXPECT_NE(text.find("<title>paper-fixed-camera</title>"), std::string::npos);
  EXPECT_NE(text.find("width=\""), std::string::npos);
  EXPECT_NE(text.find("mm\" height=\""), std::string::npos);
  EXPECT_NE(text.find("actual size"), std::string::npos);
  EXPECT_NE(text.find("DICT_4X4_50 id 0"), std::string::npos);
  const BoardBlock block = LoadBoardBlock(PaperSession());
  BoardPrintOptions options;
  options.name = block.name;
  EXPECT_EQ(text, BoardToSvg(block.board, options, "x"));
  const Measured m = MeasurePrintout(text, block.board,
                                     LayoutBoard(block.board, options, "x"));
  Report("paper board, 600 dpi", m);
  ExpectWithinTolerance(m);
}

TEST(MakeBoardTest, AsymmetricBoardOnA4PrintsAtScale) {
  SKIP_WITHOUT_RSVG();
  TempDir dir;
  const fs::path input = dir.path() / "board.in.yaml";
  std::ofstream(input) << kAsymmetricBoard;
  const fs::path svg = dir.path() / "bench.svg";
  const RunResult r =
      RunTool("make-board",
              {"--board", input.string(), "--output", svg.string(), "--page",
               "a4", "--dot_diameter", "0.004"},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string text = ReadText(svg);
  EXPECT_NE(
      text.find("width=\"210mm\" height=\"297mm\" viewBox=\"0 0 210 297\""),
      std::string::npos);
  // The name is escaped for XML.
  EXPECT_NE(text.find("lab-bench &amp; co &lt;2&gt;"), std::string::npos);
  const BoardBlock block = BoardFromYaml(kAsymmetricBoard, "x");
  BoardPrintOptions options;
  options.name = block.name;
  options.page = "a4";
  options.dot_diameter = 0.004;
  const BoardLayout layout = LayoutBoard(block.board, options, "x");
  EXPECT_DOUBLE_EQ(layout.dot_diameter_mm, 4.0);
  const Measured m = MeasurePrintout(text, block.board, layout);
  Report("asymmetric board, A4, 600 dpi", m);
  ExpectWithinTolerance(m);
}

// The drawing is checked against the layout: a board drawn with its y axis
// flipped is caught (dots and corners off by centimetres).
TEST(MakeBoardTest, MeasurementCatchesAFlippedBoard) {
  SKIP_WITHOUT_RSVG();
  Board board = BoardFromYaml(kAsymmetricBoard, "x").board;
  Board flipped = board;
  for (Dot& d : flipped.dots) d.xyz.y() = -d.xyz.y();
  const BoardPrintOptions options;
  const Measured m = MeasurePrintout(BoardToSvg(flipped, options, "x"), board,
                                     LayoutBoard(board, options, "x"));
  EXPECT_GT(m.max_dot_from_marker_mm, 10.0);
}

TEST(MakeBoardTest, WritesTheBoardBlockBesideTheDrawing) {
  TempDir dir;
  const fs::path input = dir.path() / "in.yaml";
  std::ofstream(input) << kAsymmetricBoard;
  const fs::path svg = dir.path() / "bench.svg";
  const RunResult r = RunTool(
      "make-board", {"--board", input.string(), "--output", svg.string()},
      dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string yaml = ReadText(dir.path() / "bench.board.yaml");
  EXPECT_EQ(yaml.rfind("# The board printed by make-board (bench)", 0), 0u)
      << yaml;
  // The session writer's own board block, and it reads back as the board.
  const Board in = BoardFromYaml(kAsymmetricBoard, "x").board;
  EXPECT_NE(yaml.find(BoardToYaml(in)), std::string::npos);
  const Board back = BoardFromYaml(yaml, "bench.board.yaml").board;
  EXPECT_EQ(BoardToYaml(back), BoardToYaml(in));
  // --board_block puts it elsewhere.
  const fs::path other = dir.path() / "plan-board.yaml";
  const RunResult r2 = RunTool(
      "make-board",
      {"--board", input.string(), "--output", (dir.path() / "b2.svg").string(),
       "--board_block", other.string()},
      dir.path());
  ASSERT_EQ(r2.code, 0) << r2.err;
  EXPECT_TRUE(fs::exists(other));
  EXPECT_FALSE(fs::exists(dir.path() / "b2.board.yaml"));
}

TEST(MakeBoardTest, WritesADivotBoardForPrinting) {
  TempDir dir;
  const fs::path input = dir.path() / "in.yaml";
  std::ofstream(input) << kAsymmetricBoard;
  const fs::path scad = dir.path() / "bench.scad";
  const RunResult r = RunTool("make-board",
                              {"--board", input.string(), "--output",
                               scad.string(), "--divot_depth", "0.002"},
                              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  // The block beside it is the divot board: apexes 2 mm down.
  const Board in = BoardFromYaml(kAsymmetricBoard, "x").board;
  const Board back = BoardFromYaml(ReadText(dir.path() / "bench.board.yaml"),
                                   "bench.board.yaml")
                         .board;
  ASSERT_TRUE(back.divot.has_value());
  EXPECT_DOUBLE_EQ(back.divot->depth_m, 0.002);
  EXPECT_DOUBLE_EQ(back.divot->cone_angle_deg, 90.0);
  ASSERT_EQ(back.dots.size(), in.dots.size());
  for (size_t i = 0; i < in.dots.size(); ++i) {
    EXPECT_EQ(back.dots[i].id, in.dots[i].id);
    EXPECT_NEAR((back.dots[i].xyz - in.dots[i].xyz).norm(), 0.002, 1e-9);
  }
  const std::string model = ReadText(scad);
  EXPECT_NE(model.find("depth_mm = 2;"), std::string::npos) << model;
  EXPECT_NE(model.find("difference()"), std::string::npos);
  // A bad divot is a usage error.
  const RunResult bad =
      RunTool("make-board",
              {"--board", input.string(), "--output",
               (dir.path() / "b.scad").string(), "--divot_depth", "2.5"},
              dir.path());
  EXPECT_EQ(bad.code, 2) << bad.err;
}

TEST(MakeBoardTest, SessionToYamlKeepsItsBoardBlock) {
  // SessionToYaml now writes the board through BoardToYaml: the paper
  // session still round-trips, and its board block is BoardToYaml's.
  const Session s = LoadSession(PaperSession());
  const std::string yaml = SessionToYaml(s);
  EXPECT_NE(yaml.find(BoardToYaml(s.board)), std::string::npos);
  EXPECT_EQ(SessionToYaml(SessionFromYaml(yaml)), yaml);
  EXPECT_EQ(yaml.find("board:\n  marker: {dictionary: DICT_4X4_50, id: 0, "
                      "size: 0.03}\n  dots:\n    - {id: 0, xyz: [0.05, "),
            yaml.find("board:\n"));
}

TEST(MakeBoardTest, WritesAPdf) {
  SKIP_WITHOUT_RSVG();
  TempDir dir;
  const fs::path pdf = dir.path() / "board.pdf";
  const RunResult r =
      RunTool("make-board",
              {"--board", PaperSession().string(), "--output", pdf.string()},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string bytes = ReadText(pdf);
  EXPECT_EQ(bytes.rfind("%PDF-", 0), 0u);
  // The page is the SVG's, 1:1: mm -> PostScript points (1/72 in).
  const size_t at = bytes.find("/MediaBox");
  ASSERT_NE(at, std::string::npos);
  double x0 = -1, y0 = -1, w = 0, h = 0;
  ASSERT_EQ(std::sscanf(bytes.c_str() + at, "/MediaBox [ %lf %lf %lf %lf", &x0,
                        &y0, &w, &h),
            4);
  const BoardBlock block = LoadBoardBlock(PaperSession());
  BoardPrintOptions options;
  const BoardLayout layout = LayoutBoard(block.board, options, "x");
  EXPECT_NEAR(w, layout.page_width_mm * 72 / 25.4, 0.01);
  EXPECT_NEAR(h, layout.page_height_mm * 72 / 25.4, 0.01);
  EXPECT_TRUE(fs::exists(dir.path() / "board.board.yaml"));
}

TEST(MakeBoardTest, PdfWithoutRsvgConvertIsAClearError) {
  TempDir dir;
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  ::setenv("PATH", dir.path().c_str(), 1);  // no rsvg-convert there
  const RunResult r = RunTool("make-board",
                              {"--board", PaperSession().string(), "--output",
                               (dir.path() / "board.pdf").string()},
                              dir.path());
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("rsvg-convert is not installed"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("librsvg2-bin"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "board.pdf"));
  EXPECT_FALSE(fs::exists(dir.path() / "board.board.yaml"));
}

RunResult MakeBoard(const TempDir& dir, const std::string& board_yaml,
                    std::vector<std::string> extra = {}) {
  const fs::path input = dir.path() / "in.yaml";
  std::ofstream(input) << board_yaml;
  std::vector<std::string> args = {"--board", input.string(), "--output",
                                   (dir.path() / "out.svg").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunTool("make-board", args, dir.path());
}

TEST(MakeBoardTest, UnknownDictionaryIsInvalidInput) {
  TempDir dir;
  const RunResult r = MakeBoard(
      dir, "board:\n  marker: {dictionary: DICT_9X9_7, id: 0, size: 0.03}\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("in.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("board.marker.dictionary"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("DICT_9X9_7"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out.svg"));
  EXPECT_FALSE(fs::exists(dir.path() / "out.board.yaml"));
}

TEST(MakeBoardTest, MissingBoardIsInvalidInput) {
  TempDir dir;
  const RunResult r = MakeBoard(dir, "name: no-board\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("in.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("board"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out.svg"));
  // A calibration file is not a board file.
  const RunResult r2 =
      MakeBoard(dir, "format: touchcal-calibration/1\nboard: {}\n");
  EXPECT_EQ(r2.code, 3) << r2.err;
  EXPECT_NE(r2.err.find("format"), std::string::npos) << r2.err;
}

TEST(MakeBoardTest, UnprintableBoardsAreInvalidInput) {
  TempDir dir;
  const std::string marker =
      "board:\n  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}\n";
  // On the marker's quiet zone (15 mm half side + 5 mm zone).
  RunResult r =
      MakeBoard(dir, marker + "  dots: [{id: 0, xyz: [0.021, 0, 0]}]\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("board.dots[0].xyz"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("quiet zone"), std::string::npos) << r.err;
  // Off the plane.
  r = MakeBoard(dir, marker + "  dots: [{id: 0, xyz: [0.05, 0, 0.002]}]\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("flat"), std::string::npos) << r.err;
  // Overlapping discs.
  r = MakeBoard(dir, marker +
                         "  dots: [{id: 0, xyz: [0.05, 0, 0]}, {id: 1, xyz: "
                         "[0.051, 0, 0]}]\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("board.dots[1].xyz"), std::string::npos) << r.err;
  // Not the single-marker board.
  r = MakeBoard(dir,
                "board:\n  target: {type: chessboard, inner_corners: [6, 5], "
                "square: 0.02}\n");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("board.target"), std::string::npos) << r.err;
  // Too large for A4.
  r = MakeBoard(dir, marker + "  dots: [{id: 0, xyz: [0.2, 0, 0]}]\n",
                {"--page", "a4"});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("does not fit on a4"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out.svg"));
}

TEST(MakeBoardTest, RefusesToOverwriteWithoutForce) {
  TempDir dir;
  const fs::path out = dir.path() / "out.svg";
  std::ofstream(out) << "keep";
  RunResult r = MakeBoard(dir, kAsymmetricBoard);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(out), "keep");
  EXPECT_FALSE(fs::exists(dir.path() / "out.board.yaml"));
  // An existing board block is refused too, before anything is written.
  fs::remove(out);
  std::ofstream(dir.path() / "out.board.yaml") << "keep";
  r = MakeBoard(dir, kAsymmetricBoard);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(ReadText(dir.path() / "out.board.yaml"), "keep");
  r = MakeBoard(dir, kAsymmetricBoard, {"--force"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(ReadText(out).find("<svg"), std::string::npos);
  // The input is never replaced, even with --force.
  r = MakeBoard(
      dir, kAsymmetricBoard,
      {"--force", "--board_block", (dir.path() / "in.yaml").string()});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(ReadText(dir.path() / "in.yaml"), kAsymmetricBoard);
  // Nor by the default board block beside the output (in.svg ->
  // in.board.yaml).
  std::ofstream(dir.path() / "in.board.yaml") << kAsymmetricBoard;
  r = RunTool("make-board",
              {"--board", (dir.path() / "in.board.yaml").string(), "--output",
               (dir.path() / "in.svg").string(), "--force"},
              dir.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--board_block"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(dir.path() / "in.board.yaml"), kAsymmetricBoard);
  EXPECT_FALSE(fs::exists(dir.path() / "in.svg"));
}

// Issue 25, U9: the block is <drawing stem>.board.yaml, so a board file
// named board.yaml can be drawn beside itself, and the PDF and the SVG of
// one board share their block; another board's block is still refused.
TEST(MakeBoardTest, BlockNamesDoNotCollide) {
  TempDir dir;
  const fs::path board = dir.path() / "board.yaml";
  std::ofstream(board) << kAsymmetricBoard;
  RunResult r = RunTool("make-board",
                        {"--board", board.string(), "--output",
                         (dir.path() / "board.svg").string()},
                        dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadText(board), kAsymmetricBoard);
  const fs::path block = dir.path() / "board.board.yaml";
  const std::string text = ReadText(block);
  EXPECT_NE(text.find("make-board (board)"), std::string::npos) << text;
  r = RunTool("make-board",
              {"--board", board.string(), "--output",
               (dir.path() / "board.pdf").string()},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadText(dir.path() / "board.pdf").rfind("%PDF-", 0), 0u);
  EXPECT_EQ(ReadText(block), text);
  // Another board drawn under the same stem would replace a different
  // block: refused, nothing written.
  const fs::path other = dir.path() / "other.yaml";
  std::ofstream(other) << "board:\n  marker: {dictionary: DICT_4X4_50, id: 3, "
                          "size: 0.03}\n  dots: [{id: 0, xyz: [0.05, 0, 0]}, "
                          "{id: 1, xyz: [0, 0.05, 0]}, {id: 2, xyz: [-0.05, 0, "
                          "0]}]\n";
  fs::remove(dir.path() / "board.pdf");
  r = RunTool("make-board",
              {"--board", other.string(), "--output",
               (dir.path() / "board.pdf").string()},
              dir.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("holds another board"), std::string::npos) << r.err;
  EXPECT_EQ(ReadText(block), text);
  EXPECT_FALSE(fs::exists(dir.path() / "board.pdf"));
}

TEST(MakeBoardTest, BadCommandLinesAreUsageErrors) {
  TempDir dir;
  EXPECT_EQ(MakeBoard(dir, kAsymmetricBoard,
                      {"--output", (dir.path() / "x.png").string()})
                .code,
            2);
  EXPECT_EQ(MakeBoard(dir, kAsymmetricBoard, {"--page", "a3"}).code, 2);
  EXPECT_EQ(MakeBoard(dir, kAsymmetricBoard, {"--dot_diameter", "3"}).code, 2);
  EXPECT_EQ(RunTool("make-board", {}, dir.path()).code, 2);
  const RunResult help = RunTool("make-board", {"--help"}, dir.path());
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--dot_diameter"), std::string::npos) << help.out;
}

}  // namespace
}  // namespace touchcal
