// make-board: a printable board at 1:1 for the touchcal method (the ArUco
// marker of a board block at the centre of its dots), as SVG or PDF, and the
// matching board block to paste into a plan (docs/tools.md).
//
//   make-board --board BOARD.yaml --output board.svg|board.pdf [--force]
//              [--name NAME] [--page fit|a4|letter] [--dot_diameter 0.003]
//              [--board_block PATH]
//   make-board --board BOARD.yaml --output board.scad [--cone_angle_deg 90]
//              [--divot_depth 0.0025] [--thickness 0.005]
//
// A .scad output is the 3D-printable divot board (OpenSCAD): the board's
// own board.divot, or, for a flat board, divots of --cone_angle_deg and
// --divot_depth; its board block then has the divot and the apexes as dots.
//
// BOARD.yaml: a file with a top-level board: map (a board file or a plan)
// or a whole session.yaml. The board block goes beside the output
// (board.svg -> board.board.yaml) unless --board_block names it. Exit codes:
// docs/tools.md (0 ok, 2 usage or refused output, 3 invalid input), via
// RunToolMain.
#include <gflags/gflags.h>

#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "touchcal/board_print.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/limits.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

DEFINE_string(board, "",
              "a board file (top-level board: map, as in a session), a plan "
              "or a session.yaml");
DEFINE_string(output, "", "the drawing to write: FILE.svg or FILE.pdf");
DEFINE_bool(force, false, "overwrite existing outputs");
DEFINE_string(name, "",
              "the title printed on the board (default: the file's name)");
DEFINE_string(page, "fit",
              "page size: fit (the board plus margins), a4 or letter");
DEFINE_double(dot_diameter, 0.003, "diameter of the printed dots, m");
DEFINE_double(cone_angle_deg, 90.0,
              ".scad: full cone angle of the divots of a flat board, deg");
DEFINE_double(divot_depth, 0.0025,
              ".scad: apex depth below the surface of a flat board's divots, "
              "m");
DEFINE_double(thickness, 0.005, ".scad: plate thickness, m");
DEFINE_string(board_block, "",
              "where to write the board block (default: beside the output, "
              "<output stem>.board.yaml)");

namespace {

using namespace touchcal;
namespace fs = std::filesystem;

// Writes the drawing and its board block together (WriteFilesAtomic). An
// existing default block (<stem>.board.yaml, not refused up front) that
// already holds this text is kept as it is, so that the SVG and the PDF of
// one board share it; one that holds another board needs --force.
void WriteDrawingAndBlock(const fs::path& output, const std::string& drawing,
                          const fs::path& block, const std::string& yaml) {
  std::error_code ec;
  if (!FLAGS_force && FLAGS_board_block.empty() && fs::exists(block, ec)) {
    if (limits::ReadTextFile(block) != yaml)
      throw OutputError("the board block beside the output, '" +
                        block.string() +
                        "', exists and holds another board; use --force to "
                        "replace it, or name another with --board_block PATH");
    WriteFileAtomic(output, drawing, false);
    return;
  }
  WriteFilesAtomic({{output, drawing}, {block, yaml}}, FLAGS_force);
}

int Run(int argc, char** argv) {
  ParseToolFlags(
      "make-board --board BOARD.yaml --output board.svg|board.pdf "
      "[--force] [--name NAME] [--page fit|a4|letter] [--dot_diameter M] "
      "[--board_block PATH] | --output board.scad [--cone_angle_deg 90] "
      "[--divot_depth 0.0025] [--thickness 0.005]",
      &argc, &argv);
  if (FLAGS_board.empty() || FLAGS_output.empty()) {
    throw UsageError(
        "--board and --output are required: make-board --board BOARD.yaml "
        "--output board.svg|board.pdf");
  }
  const fs::path output = FLAGS_output;
  const std::string ext = output.extension().string();
  if (ext != ".svg" && ext != ".pdf" && ext != ".scad") {
    throw UsageError("--output: '" + FLAGS_output +
                     "' must end in .svg, .pdf or .scad");
  }
  if (FLAGS_page != "fit" && FLAGS_page != "a4" && FLAGS_page != "letter") {
    throw UsageError("--page: '" + FLAGS_page +
                     "': expected fit, a4 or letter");
  }
  if (!(FLAGS_dot_diameter > 0) || FLAGS_dot_diameter > 0.05) {
    throw UsageError(
        "--dot_diameter: expected a diameter in metres in (0, 0.05], e.g. "
        "0.003 for 3 mm");
  }
  // The default block is <drawing stem>.board.yaml, the same for the SVG,
  // the PDF and the SCAD of one board, so that they can share a folder.
  const bool default_block = FLAGS_board_block.empty();
  const fs::path block_path =
      default_block
          ? output.parent_path() / (output.stem().string() + ".board.yaml")
          : fs::path(FLAGS_board_block);
  if (block_path.lexically_normal() == output.lexically_normal()) {
    throw UsageError("--board_block is the --output itself");
  }
  std::error_code ec;
  if (FLAGS_board_block.empty() && fs::weakly_canonical(block_path, ec) ==
                                       fs::weakly_canonical(FLAGS_board, ec)) {
    throw UsageError("the board block beside the output, '" +
                     block_path.string() +
                     "', is the input --board; name "
                     "another with --board_block PATH");
  }
  // Refuse bad outputs before reading anything; never replace the input.
  CheckToolOutput(output, {}, FLAGS_force, false, {FLAGS_board});
  // An existing default block is checked once its text is known
  // (WriteDrawingAndBlock): the same text is kept, another is refused.
  CheckToolOutput(block_path, {}, FLAGS_force || default_block, false,
                  {FLAGS_board});
  if (ext == ".pdf" && !HaveSvgConverter()) {
    throw OutputError(
        "cannot write a PDF: rsvg-convert is not installed (Debian package "
        "librsvg2-bin, scripts/install-deps); write an .svg instead");
  }

  const BoardBlock block = LoadBoardBlock(FLAGS_board);
  if (ext == ".scad") {
    if (!(FLAGS_divot_depth > 0) || FLAGS_divot_depth > 0.01 ||
        !(FLAGS_cone_angle_deg >= 30) || FLAGS_cone_angle_deg > 150 ||
        !(FLAGS_thickness > 0) || FLAGS_thickness > 0.05) {
      throw UsageError(
          "--divot_depth in (0, 0.01] m, --cone_angle_deg in [30, 150], "
          "--thickness in (0, 0.05] m");
    }
    const Board board =
        block.board.divot
            ? block.board
            : WithDivots(block.board,
                         Divot{FLAGS_cone_angle_deg, FLAGS_divot_depth},
                         FLAGS_board);
    DivotPrintOptions options;
    options.name = FLAGS_name.empty() ? block.name : FLAGS_name;
    options.thickness = FLAGS_thickness;
    const std::string scad = BoardToScad(board, options, FLAGS_board);
    const std::string yaml =
        "# The divot board of make-board (" + output.stem().string() +
        "): every dot's xyz is its divot's apex.\n# Paste the board block "
        "into a plan (touchcal-plan/1) or a session.\n" +
        BoardToYaml(board);
    WriteDrawingAndBlock(output, scad, block_path, yaml);
    std::cerr << "make-board: wrote " << output.string()
              << " (OpenSCAD, mm; render and export an STL to print) and "
              << block_path.string() << "\n";
    return kExitOk;
  }
  BoardPrintOptions options;
  options.name = FLAGS_name.empty() ? block.name : FLAGS_name;
  options.page = FLAGS_page;
  options.dot_diameter = FLAGS_dot_diameter;
  const BoardLayout layout = LayoutBoard(block.board, options, FLAGS_board);
  const std::string svg = BoardToSvg(block.board, options, FLAGS_board);
  const std::string drawing = ext == ".pdf" ? ConvertSvg(svg, "pdf") : svg;
  const std::string yaml =
      PrintedBoardBlock(block.board, options, output.stem().string());
  WriteDrawingAndBlock(output, drawing, block_path, yaml);
  std::cerr << "make-board: wrote " << output.string() << " ("
            << layout.page_width_mm << " x " << layout.page_height_mm
            << " mm; print at 100 %, check the 100 mm scale bar) and "
            << block_path.string() << "\n";
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("make-board", [&] { return Run(argc, argv); });
}
