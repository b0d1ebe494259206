// Divot boards: board.divot in the board spec (v1 boards read and write as
// before) and the OpenSCAD model of make-board.
#include <gtest/gtest.h>

#include <regex>

#include "touchcal/board_print.h"
#include "touchcal/errors.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

const char* kDivotBoard = R"(name: divots
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
    - {id: 1, xyz: [0.05, 0, -0.0015]}
    - {id: 2, xyz: [0, 0.05, -0.0015]}
    - {id: 3, xyz: [-0.05, 0, -0.0015]}
  divot: {cone_angle_deg: 90, depth_m: 0.0015}
)";

std::string ErrorOf(const std::string& yaml) {
  try {
    BoardFromYaml(yaml, "b.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DivotBoard, FlatBoardsWriteAsBefore) {
  const Board flat = BuiltinScenario("paper-fixed-camera").board;
  EXPECT_FALSE(flat.divot.has_value());
  const std::string yaml = BoardToYaml(flat);
  EXPECT_EQ(yaml.find("divot"), std::string::npos);
  const Board back = BoardFromYaml("name: x\n" + yaml, "b.yaml").board;
  EXPECT_FALSE(back.divot.has_value());
  EXPECT_EQ(BoardToYaml(back), yaml);
}

TEST(DivotBoard, ParsesAndRoundTrips) {
  const Board b = BoardFromYaml(kDivotBoard, "b.yaml").board;
  ASSERT_TRUE(b.divot.has_value());
  EXPECT_DOUBLE_EQ(b.divot->cone_angle_deg, 90.0);
  EXPECT_DOUBLE_EQ(b.divot->depth_m, 0.0015);
  EXPECT_NEAR(b.divot->MouthRadius(), 0.0015, 1e-12);  // tan 45 deg = 1
  const std::string yaml = BoardToYaml(b);
  EXPECT_NE(yaml.find("divot: {cone_angle_deg: 90.0, depth_m: 0.0015}"),
            std::string::npos)
      << yaml;
  const Board back = BoardFromYaml("name: x\n" + yaml, "b.yaml").board;
  ASSERT_TRUE(back.divot.has_value());
  EXPECT_EQ(BoardToYaml(back), yaml);
}

// Unknown keys of a board file and its divot block (issue 25, U2, R13).
TEST(DivotBoard, UnknownKeysNameTheClosestKnownKey) {
  std::string typo = kDivotBoard;
  typo.replace(typo.find("depth_m"), 7, "depth");
  std::string e = ErrorOf(typo);
  EXPECT_NE(e.find("b.yaml: board.divot.depth: unknown key; did you mean "
                   "depth_m? (board.divot has cone_angle_deg and depth_m) "
                   "(line 8)"),
            std::string::npos)
      << e;
  e = ErrorOf(std::string(kDivotBoard) + "bord_notes: x\n");
  EXPECT_NE(e.find("b.yaml: bord_notes: unknown key (a board file has name "
                   "and board)"),
            std::string::npos)
      << e;
  typo = kDivotBoard;
  typo.replace(typo.find("  divot"), 7, "  divots");
  e = ErrorOf(typo);
  EXPECT_NE(e.find("board.divots: unknown key; did you mean divot?"),
            std::string::npos)
      << e;
}

TEST(DivotBoard, RejectsDotsOffTheApexAndBadCones) {
  std::string off = kDivotBoard;
  off.replace(off.find("[0.05, 0, -0.0015]"), 18, "[0.05, 0, 0]");
  const std::string e1 = ErrorOf(off);
  EXPECT_NE(e1.find("board.dots[0].xyz"), std::string::npos) << e1;
  EXPECT_NE(e1.find("apex"), std::string::npos) << e1;
  std::string angle = kDivotBoard;
  angle.replace(angle.find("cone_angle_deg: 90"), 18, "cone_angle_deg: 1.5");
  const std::string e2 = ErrorOf(angle);
  EXPECT_NE(e2.find("board.divot.cone_angle_deg"), std::string::npos) << e2;
  std::string mm = kDivotBoard;
  mm.replace(mm.find("depth_m: 0.0015"), 15, "depth_m: 1.5");
  const std::string e3 = ErrorOf(mm);
  EXPECT_NE(e3.find("board.divot.depth_m"), std::string::npos) << e3;
  EXPECT_NE(e3.find("millimetres"), std::string::npos) << e3;
}

double Var(const std::string& scad, const std::string& name) {
  std::smatch m;
  const std::regex re(name + " = ([-0-9.e]+);");
  EXPECT_TRUE(std::regex_search(scad, m, re)) << name;
  return std::stod(m[1]);
}

TEST(DivotBoard, ScadModelReadsBackTheBoard) {
  const Board flat = BuiltinScenario("paper-fixed-camera").board;
  const Board b = WithDivots(flat, Divot{90.0, 0.0015}, "flat.yaml");
  for (const Dot& d : b.dots) EXPECT_DOUBLE_EQ(d.xyz.z(), -0.0015);
  DivotPrintOptions options;
  options.name = "paper";
  const std::string scad = BoardToScad(b, options, "flat.yaml");
  EXPECT_DOUBLE_EQ(Var(scad, "cone_angle_deg"), 90.0);
  EXPECT_DOUBLE_EQ(Var(scad, "depth_mm"), 1.5);
  EXPECT_DOUBLE_EQ(Var(scad, "thickness_mm"), 5.0);
  EXPECT_DOUBLE_EQ(Var(scad, "marker_mm"), 30.0);
  // Every dot, in order, at its board position in mm.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(scad, m, std::regex("dots_mm = \\[(.*)\\];")));
  const std::string list = m[1];
  const std::regex entry("\\[(-?\\d+), ([-0-9.e]+), ([-0-9.e]+)\\]");
  size_t i = 0;
  for (auto it = std::sregex_iterator(list.begin(), list.end(), entry);
       it != std::sregex_iterator(); ++it, ++i) {
    ASSERT_LT(i, b.dots.size());
    EXPECT_EQ(std::stoi((*it)[1]), b.dots[i].id);
    EXPECT_NEAR(std::stod((*it)[2]), 1000 * b.dots[i].xyz.x(), 1e-4);
    EXPECT_NEAR(std::stod((*it)[3]), 1000 * b.dots[i].xyz.y(), 1e-4);
  }
  EXPECT_EQ(i, b.dots.size());
  // The cone's apex sits at the dot: translated to -depth, r1 = 0.
  EXPECT_NE(scad.find("translate([d[1], d[2], -depth_mm])"), std::string::npos);
  EXPECT_NE(scad.find("r1 = 0"), std::string::npos);
  // The plate holds every mouth: 2 * (50 + 1.5 + 10) mm.
  std::smatch p;
  ASSERT_TRUE(std::regex_search(
      scad, p, std::regex("plate_mm = \\[([-0-9.e]+), ([-0-9.e]+)\\];")));
  EXPECT_NEAR(std::stod(p[1]), 123.0, 1e-6);
}

TEST(DivotBoard, ScadRefusesFlatBoardsAndOverlappingMouths) {
  const Board flat = BuiltinScenario("paper-fixed-camera").board;
  EXPECT_THROW(BoardToScad(flat, {}, "flat.yaml"), InputError);
  // 8 dots on a 50 mm circle are 38 mm apart: 6 mm deep 150-degree cones
  // (22 mm mouth radius) overlap.
  EXPECT_THROW(WithDivots(flat, Divot{150.0, 0.006}, "flat.yaml"), InputError);
  Board near_marker = flat;
  near_marker.dots[0].xyz = Eigen::Vector3d(0.021, 0.0, 0.0);
  EXPECT_THROW(WithDivots(near_marker, Divot{90.0, 0.0015}, "flat.yaml"),
               InputError);
}

}  // namespace
}  // namespace touchcal
