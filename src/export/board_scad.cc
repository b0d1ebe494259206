// Divot boards for 3D printing (include/touchcal/board_print.h): the
// OpenSCAD model and the divot board block.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "src/core/text_util.h"
#include "touchcal/board_print.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

std::string Field(size_t i, const std::string& leaf) {
  return "board.dots[" + std::to_string(i) + "]." + leaf;
}

// The marker's seat: the square plus one quiet-zone cell each side, half
// side in m (4x4 dictionaries: 6 cells across with the border).
double SeatHalf(const Board& board) {
  const double cells = 6.0;
  return 0.5 * board.marker.size * (cells + 2) / cells;
}

void CheckDivots(const Board& board, const Divot& divot,
                 const std::string& file) {
  if (!board.target.IsMarker())
    throw InputError(file, "board.target",
                     "a divot board is printed with the single marker only");
  const double mouth = divot.MouthRadius();
  const double seat = SeatHalf(board);
  for (size_t i = 0; i < board.dots.size(); ++i) {
    const Eigen::Vector2d p = board.dots[i].xyz.head<2>();
    if (std::abs(p.x()) < seat + mouth && std::abs(p.y()) < seat + mouth)
      throw InputError(file, Field(i, "xyz"),
                       "the divot's mouth (radius " + text::Num(1000 * mouth) +
                           " mm) reaches the marker's seat");
    for (size_t j = 0; j < i; ++j) {
      const double d = (p - board.dots[j].xyz.head<2>()).norm();
      if (d < 2 * mouth + 0.001)
        throw InputError(file, Field(i, "xyz"),
                         "its divot's mouth comes within 1 mm of dot " +
                             std::to_string(board.dots[j].id) +
                             "'s; use a smaller depth or cone angle");
    }
  }
}

}  // namespace

Board WithDivots(const Board& flat, const Divot& divot,
                 const std::string& file_for_errors) {
  Board b = flat;
  for (size_t i = 0; i < b.dots.size(); ++i) {
    if (std::abs(b.dots[i].xyz.z()) > 1e-6)
      throw InputError(file_for_errors, Field(i, "xyz"),
                       "has z = " + text::Num(b.dots[i].xyz.z()) +
                           "; a flat board's dots lie on its plane (z = 0)");
    b.dots[i].xyz.z() = -divot.depth_m;
  }
  b.divot = divot;
  CheckDivots(b, divot, file_for_errors);
  return b;
}

std::string BoardToScad(const Board& board, const DivotPrintOptions& options,
                        const std::string& file_for_errors) {
  if (!board.divot)
    throw InputError(file_for_errors, "board.divot",
                     "the board has no divots (give board.divot, or "
                     "make-board's --divot_depth and --cone_angle_deg)");
  const Divot& divot = *board.divot;
  CheckDivots(board, divot, file_for_errors);
  if (!(options.thickness > divot.depth_m + 0.001))
    throw InputError(file_for_errors, "thickness",
                     "the plate must be at least 1 mm thicker than the "
                     "divots are deep");
  const double mouth = divot.MouthRadius();
  double half_x = SeatHalf(board), half_y = SeatHalf(board);
  for (const Dot& d : board.dots) {
    half_x = std::max(half_x, std::abs(d.xyz.x()) + mouth);
    half_y = std::max(half_y, std::abs(d.xyz.y()) + mouth);
  }
  half_x += options.margin;
  half_y += options.margin;
  auto mm = [](double m) { return text::Num(std::round(m * 1e7) / 1e4); };
  std::ostringstream out;
  out << "// touchcal divot board"
      << (options.name.empty() ? "" : ": " + options.name) << "\n"
      << "// Written by make-board. Millimetres, board frame: the plate's top\n"
      << "// surface is z = 0, origin at the marker centre, x right, y up.\n"
      << "// Each dot is a cone with its apex (the dot's reference point) "
         "depth_mm\n"
      << "// below the surface. Print with the top up; glue the printed "
         "marker\n"
      << "// (" << board.marker.dictionary << " id " << board.marker.id << ", "
      << mm(board.marker.size) << " mm) into its seat.\n"
      << "cone_angle_deg = " << text::Num(divot.cone_angle_deg) << ";\n"
      << "depth_mm = " << mm(divot.depth_m) << ";\n"
      << "thickness_mm = " << mm(options.thickness) << ";\n"
      << "plate_mm = [" << mm(2 * half_x) << ", " << mm(2 * half_y) << "];\n"
      << "marker_mm = " << mm(board.marker.size) << ";\n"
      << "seat_mm = " << mm(2 * SeatHalf(board)) << ";\n"
      << "seat_depth_mm = " << mm(options.seat_depth) << ";\n"
      << "dots_mm = [";
  for (size_t i = 0; i < board.dots.size(); ++i) {
    out << (i ? ", " : "") << "[" << board.dots[i].id << ", "
        << mm(board.dots[i].xyz.x()) << ", " << mm(board.dots[i].xyz.y())
        << "]";
  }
  out << "];\n"
      << "eps = 0.01;\n"
      << "mouth_mm = (depth_mm + eps) * tan(cone_angle_deg / 2);\n"
      << "difference() {\n"
      << "  translate([-plate_mm[0] / 2, -plate_mm[1] / 2, -thickness_mm])\n"
      << "    cube([plate_mm[0], plate_mm[1], thickness_mm]);\n"
      << "  for (d = dots_mm)\n"
      << "    translate([d[1], d[2], -depth_mm])\n"
      << "      cylinder(h = depth_mm + eps, r1 = 0, r2 = mouth_mm, $fn = "
         "96);\n"
      << "  translate([-seat_mm / 2, -seat_mm / 2, -seat_depth_mm])\n"
      << "    cube([seat_mm, seat_mm, seat_depth_mm + eps]);\n"
      << "}\n";
  return out.str();
}

}  // namespace touchcal
