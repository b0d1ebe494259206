// A printable board for the touchcal method (make-board, docs/tools.md): the
// single ArUco marker of the board block at the centre, every dot as a
// filled disc with cross-hairs and its id, a 100 mm scale bar to check the
// printer's scale, the board's name, dictionary and marker id, and the note
// to print at 100 % (actual size).
//
// The drawing is an SVG whose width and height are in millimetres and whose
// viewBox is in millimetres, so that it prints at 1:1. Page coordinates
// (x right, y down, mm from the page's top-left corner) and the board frame
// (origin at the marker centre, x right, y up the printed side, z out of the
// paper towards the camera) relate by
//     page = origin_mm + 1000 * (x, -y).
// The marker is drawn from OpenCV's own dictionary bits with the one-cell
// black border of cv::aruco::drawMarker: bit row 0 at the top (board
// y = +size/2), column 0 at the left (x = -size/2), so that its corners in
// OpenCV's order (top-left, top-right, bottom-right, bottom-left) are the
// board points (-h, h), (h, h), (h, -h), (-h, -h), h = size/2, as the
// detector (MarkerCornersInBoard) and the simulator's renderer use. A white
// quiet zone of one cell surrounds the marker; no dot may lie on it.
#pragma once

#include <Eigen/Core>
#include <string>

#include "touchcal/session.h"

namespace touchcal {

struct BoardPrintOptions {
  std::string name;             // the title; "" = "touchcal board"
  std::string page = "fit";     // "fit" (board plus margins), "a4", "letter"
  double dot_diameter = 0.003;  // m, the printed disc of each dot
};

// Where things are on the page, mm (page coordinates, see above).
struct BoardLayout {
  double page_width_mm = 0;
  double page_height_mm = 0;
  Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();  // the marker centre
  double cell_mm = 0;        // one marker cell (size / (bits + 2))
  double quiet_zone_mm = 0;  // white margin around the marker (one cell)
  double dot_diameter_mm = 0;
  // The scale bar: a bar from (x0, y) to (x0 + 100, y), bar_height_mm high,
  // centred on y; ticks every 10 mm above it.
  Eigen::Vector2d scale_bar_start_mm = Eigen::Vector2d::Zero();
  double scale_bar_length_mm = 100;
  double scale_bar_height_mm = 1.0;

  // The page position of a board point (its z is ignored).
  Eigen::Vector2d OnPage(const Eigen::Vector3d& xyz) const {
    return origin_mm + 1000.0 * Eigen::Vector2d(xyz.x(), -xyz.y());
  }
};

// The layout of a board; throws InputError (naming file_for_errors and the
// field) when the board cannot be printed: a target other than the single
// marker, a dot off the board plane (|z| > 1 um), a dot on the marker or
// its quiet zone, two dots whose discs overlap, a board that does not fit
// the chosen page. A bad option (page name, dot diameter) is an
// std::invalid_argument.
BoardLayout LayoutBoard(const Board& board, const BoardPrintOptions& options,
                        const std::string& file_for_errors);

// The SVG document of the board (LayoutBoard's checks first).
std::string BoardToSvg(const Board& board, const BoardPrintOptions& options,
                       const std::string& file_for_errors);

// The board block to paste into a plan, as written beside the drawing:
// comment lines naming the drawing and the dot diameter, then BoardToYaml.
std::string PrintedBoardBlock(const Board& board,
                              const BoardPrintOptions& options,
                              const std::string& drawing_name);

// True when rsvg-convert (Debian librsvg2-bin) is on the PATH.
bool HaveSvgConverter();
// A PDF (or PNG at dpi) of an SVG document, through rsvg-convert
// (-f pdf | -f png). OutputError when rsvg-convert is missing or fails.
std::string ConvertSvg(const std::string& svg, const std::string& format,
                       double dpi = 72);

// ---- Divot boards (3D printed; docs/session-format.md, "Divot boards") ----
// The board with every dot made a divot: each dot's xyz.z becomes
// -divot.depth_m (the apex) and board.divot is set. The flat board's dots
// must lie on its plane (|z| <= 1 um). InputError (naming file_for_errors
// and the field) for mouths that overlap (closer than 1 mm) or reach the
// marker's seat (the marker square plus one quiet-zone cell).
Board WithDivots(const Board& flat, const Divot& divot,
                 const std::string& file_for_errors);

struct DivotPrintOptions {
  std::string name;            // a comment in the file
  double thickness = 0.005;    // plate thickness, m (> depth + 1 mm)
  double margin = 0.010;       // plate beyond the outermost mouth, m
  double seat_depth = 3.0e-4;  // the marker's recess (a printed sticker)
};

// An OpenSCAD model of a divot board, in millimetres, in the board frame:
// the plate's top surface is z = 0 (origin at the marker centre, x right,
// y up), the plate spans z in [-thickness, 0]; every dot is a cone
// (`cylinder(r1 = 0, r2 = ...)`) with its apex at the dot's xyz; the
// marker's seat is a shallow square recess to glue the printed marker in.
// The numbers are top-level variables (`cone_angle_deg`, `depth_mm`,
// `thickness_mm`, `dots_mm = [[id, x, y], ...]`) so that the file can be
// read back. Requires board.divot and a single-marker target (InputError
// otherwise).
std::string BoardToScad(const Board& board, const DivotPrintOptions& options,
                        const std::string& file_for_errors);

}  // namespace touchcal
