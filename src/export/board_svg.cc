// The printable board (touchcal/board_print.h): layout, SVG, the board block
// beside it and the conversion to PDF through rsvg-convert.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "src/core/text_util.h"
#include "touchcal/board_print.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

constexpr double kMargin = 10.0;     // mm, page edge to content
constexpr double kTitleFont = 6.0;   // mm
constexpr double kInfoFont = 3.2;    // mm
constexpr double kLabelFont = 3.0;   // mm, dot ids
constexpr double kNoteFont = 3.0;    // mm
constexpr double kHairline = 0.15;   // mm, cross-hair stroke
constexpr double kArmFactor = 1.5;   // cross-hair half-length / diameter
constexpr double kLabelGap = 1.5;    // mm, cross-hair end to label box
constexpr double kScaleBar = 100.0;  // mm
constexpr double kScaleBarHeight = 1.0;
constexpr double kTickWidth = 0.3;   // mm
constexpr double kCharWidth = 0.65;  // of the font size, a generous guess

std::string Mm(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4f", v);
  // Trim trailing zeros (and a trailing point): shorter, still exact to 0.1 um.
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

double TextWidth(const std::string& text, double font) {
  return kCharWidth * font * static_cast<double>(text.size());
}

std::string DotsField(size_t i) {
  return "board.dots[" + std::to_string(i) + "].xyz";
}

struct Box {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  void Add(double x, double y) {
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  }
};

struct Label {
  Eigen::Vector2d centre;  // board mm, y up
  std::string text;
};

struct Page {
  BoardLayout layout;
  std::string title, info;
  std::vector<std::string> notes;
  std::vector<Label> labels;
  double centre_x = 0;                          // of the page, mm
  double title_y = 0, info_y = 0, notes_y = 0;  // text baselines
  cv::Mat bits;                                 // marker bits, 1 = white
};

const char* kPageNames = "fit, a4 or letter";

Page Compose(const Board& board, const BoardPrintOptions& options,
             const std::string& file) {
  if (!board.target.IsMarker()) {
    throw InputError(file, "board.target",
                     "make-board draws the single-marker board of the "
                     "touchcal method (board.marker); a " +
                         board.target.type +
                         " target is printed with OpenCV's own board tools");
  }
  if (!(options.dot_diameter > 0) || options.dot_diameter > 0.05) {
    throw std::invalid_argument("dot diameter " +
                                text::Num(options.dot_diameter) +
                                " m: expected a value in (0, 0.05] m");
  }
  double page_w = 0, page_h = 0;
  if (options.page == "a4") {
    page_w = 210.0;
    page_h = 297.0;
  } else if (options.page == "letter") {
    page_w = 215.9;
    page_h = 279.4;
  } else if (options.page != "fit") {
    throw std::invalid_argument("page '" + options.page + "': expected " +
                                kPageNames);
  }
  const cv::Ptr<cv::aruco::Dictionary> dict =
      ArucoDictionary(board.marker.dictionary, file, "board.marker.dictionary");
  if (board.marker.id < 0 || board.marker.id >= dict->bytesList.rows) {
    throw InputError(file, "board.marker.id",
                     "is " + std::to_string(board.marker.id) + "; " +
                         board.marker.dictionary + " has ids 0 to " +
                         std::to_string(dict->bytesList.rows - 1));
  }
  Page p;
  p.bits = cv::aruco::Dictionary::getBitsFromByteList(
      dict->bytesList.rowRange(board.marker.id, board.marker.id + 1),
      dict->markerSize);
  BoardLayout& L = p.layout;
  const double size = 1000.0 * board.marker.size;
  L.cell_mm = size / (dict->markerSize + 2);
  L.quiet_zone_mm = L.cell_mm;
  L.dot_diameter_mm = 1000.0 * options.dot_diameter;
  L.scale_bar_length_mm = kScaleBar;
  L.scale_bar_height_mm = kScaleBarHeight;
  const double d = L.dot_diameter_mm;
  const double arm = kArmFactor * d;  // cross-hair half-length
  const double quiet = 0.5 * size + L.quiet_zone_mm;

  // Checks, and the extent of the board (board mm, y up).
  Box box;
  box.Add(-quiet, -quiet);
  box.Add(quiet, quiet);
  for (size_t i = 0; i < board.dots.size(); ++i) {
    const Dot& dot = board.dots[i];
    const Eigen::Vector2d c = 1000.0 * dot.xyz.head<2>();
    if (std::abs(dot.xyz.z()) > 1e-6) {
      throw InputError(file, DotsField(i),
                       "dot " + std::to_string(dot.id) +
                           " has z = " + text::Num(dot.xyz.z()) +
                           " m; a printed board is flat: every dot needs "
                           "z = 0");
    }
    if (std::abs(c.x()) < quiet + arm && std::abs(c.y()) < quiet + arm) {
      throw InputError(
          file, DotsField(i),
          "dot " + std::to_string(dot.id) + " at [" + text::Num(c.x()) + ", " +
              text::Num(c.y()) +
              "] mm lies on the marker or its white quiet zone (within " +
              text::Num(quiet) + " mm of the centre in x and y, plus " +
              text::Num(arm) + " mm for the dot and its cross-hairs)");
    }
    for (size_t j = 0; j < i; ++j) {
      const double dist = (1000.0 * board.dots[j].xyz.head<2>() - c).norm();
      if (dist < d) {
        throw InputError(file, DotsField(i),
                         "dot " + std::to_string(dot.id) + " is " +
                             text::Num(dist) + " mm from dot " +
                             std::to_string(board.dots[j].id) + ": their " +
                             text::Num(d) +
                             " mm discs overlap (use a smaller "
                             "--dot_diameter)");
      }
    }
    box.Add(c.x() - arm, c.y() - arm);
    box.Add(c.x() + arm, c.y() + arm);
    // The id outside the dot, away from the marker.
    const Eigen::Vector2d u = c.norm() > 1e-9
                                  ? Eigen::Vector2d(c.normalized())
                                  : Eigen::Vector2d(1, 1).normalized();
    const std::string text = std::to_string(dot.id);
    const double half_w = 0.5 * TextWidth(text, kLabelFont);
    const double half_h = 0.5 * kLabelFont;
    // Far enough along u that the label box clears the cross-hairs.
    const double reach = std::abs(u.x()) * half_w + std::abs(u.y()) * half_h;
    const Eigen::Vector2d at = c + u * (arm + kLabelGap + reach);
    p.labels.push_back({at, text});
    box.Add(at.x() - half_w, at.y() - half_h);
    box.Add(at.x() + half_w, at.y() + half_h);
  }

  // Texts.
  p.title = options.name.empty() ? "touchcal board" : options.name;
  p.info = board.marker.dictionary + " id " + std::to_string(board.marker.id) +
           ", marker " + text::Num(size) + " mm, " +
           std::to_string(board.dots.size()) + " dots of " + text::Num(d) +
           " mm";
  p.notes = {
      "Print at 100 % / actual size (no \"fit to page\").",
      "Check: the scale bar measures 100 mm, the marker " + text::Num(size) +
          " mm.",
      "Board frame: origin at the marker centre, x right, y up, z out of "
      "the paper.",
  };
  if (board.top) {
    p.notes.push_back(
        board.top->xyz
            ? "Top point (not printed): [" +
                  text::Num(1000 * board.top->xyz->x()) + ", " +
                  text::Num(1000 * board.top->xyz->y()) + ", " +
                  text::Num(1000 * board.top->xyz->z()) + "] mm."
            : std::string("Top point (not printed): above the board."));
  }

  // The content, top to bottom, from its top-left corner.
  double width =
      std::max({box.x1 - box.x0, kScaleBar + 12.0,
                TextWidth(p.title, kTitleFont), TextWidth(p.info, kInfoFont)});
  for (const std::string& n : p.notes) {
    width = std::max(width, TextWidth(n, kNoteFont));
  }
  const double title_y = kTitleFont;
  const double info_y = title_y + 1.6 * kInfoFont;
  const double board_top = info_y + 6.0;
  const double board_bottom = board_top + (box.y1 - box.y0);
  const double bar_y = board_bottom + 8.0;  // centre line of the bar
  const double notes_y = bar_y + 0.5 * kScaleBarHeight + 4.0 + 4.0 +
                         1.4 * kNoteFont;  // ticks, tick labels, gap
  const double height =
      notes_y + 1.4 * kNoteFont * static_cast<double>(p.notes.size() - 1) + 1.0;
  double x0 = kMargin, y0 = kMargin;
  if (options.page == "fit") {
    page_w = width + 2 * kMargin;
    page_h = height + 2 * kMargin;
  } else {
    if (width + 2 * kMargin > page_w || height + 2 * kMargin > page_h) {
      throw InputError(file, "board",
                       "the board needs " + text::Num(width + 2 * kMargin) +
                           " x " + text::Num(height + 2 * kMargin) +
                           " mm with its margins and does not fit on " +
                           options.page + " (" + text::Num(page_w) + " x " +
                           text::Num(page_h) + " mm); use --page fit");
    }
    x0 = 0.5 * (page_w - width);
    y0 = 0.5 * (page_h - height);
  }
  L.page_width_mm = page_w;
  L.page_height_mm = page_h;
  p.centre_x = x0 + 0.5 * width;
  L.origin_mm = Eigen::Vector2d(p.centre_x - 0.5 * (box.x0 + box.x1),
                                y0 + board_top + box.y1);
  L.scale_bar_start_mm =
      Eigen::Vector2d(p.centre_x - 0.5 * kScaleBar, y0 + bar_y);
  p.title_y = y0 + title_y;
  p.info_y = y0 + info_y;
  p.notes_y = y0 + notes_y;
  return p;
}

std::string Text(double x, double y, double font, const std::string& text,
                 const char* anchor = "middle", const char* weight = nullptr) {
  std::ostringstream s;
  s << "<text x=\"" << Mm(x) << "\" y=\"" << Mm(y) << "\" font-size=\""
    << Mm(font) << "\" text-anchor=\"" << anchor << "\"";
  if (weight) s << " font-weight=\"" << weight << "\"";
  s << ">" << text::XmlEscape(text) << "</text>\n";
  return s.str();
}

std::string Rect(double x, double y, double w, double h, const char* fill) {
  return "<rect x=\"" + Mm(x) + "\" y=\"" + Mm(y) + "\" width=\"" + Mm(w) +
         "\" height=\"" + Mm(h) + "\" fill=\"" + fill + "\"/>\n";
}

}  // namespace

BoardLayout LayoutBoard(const Board& board, const BoardPrintOptions& options,
                        const std::string& file_for_errors) {
  return Compose(board, options, file_for_errors).layout;
}

std::string BoardToSvg(const Board& board, const BoardPrintOptions& options,
                       const std::string& file_for_errors) {
  const Page p = Compose(board, options, file_for_errors);
  const BoardLayout& L = p.layout;
  std::ostringstream s;
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- touchcal make-board: print at 100 % (actual size). Units: mm. "
       "Board frame: origin at the marker centre, x right, y up. -->\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\""
    << Mm(L.page_width_mm) << "mm\" height=\"" << Mm(L.page_height_mm)
    << "mm\" viewBox=\"0 0 " << Mm(L.page_width_mm) << " "
    << Mm(L.page_height_mm) << "\" font-family=\"DejaVu Sans, sans-serif\">\n"
    << "<title>" << text::XmlEscape(p.title) << "</title>\n"
    << Rect(0, 0, L.page_width_mm, L.page_height_mm, "#ffffff");

  // The marker: quiet zone, the black square (its border cells included),
  // then every white bit as one path (no seams between cells).
  const double size = 1000.0 * board.marker.size;
  const double left = L.origin_mm.x() - 0.5 * size;
  const double top = L.origin_mm.y() - 0.5 * size;
  const double quiet = L.quiet_zone_mm;
  s << "<g id=\"marker\">\n"
    << Rect(left - quiet, top - quiet, size + 2 * quiet, size + 2 * quiet,
            "#ffffff")
    << Rect(left, top, size, size, "#000000");
  std::string d;
  for (int r = 0; r < p.bits.rows; ++r) {
    for (int c = 0; c < p.bits.cols;) {
      if (!p.bits.at<uint8_t>(r, c)) {
        ++c;
        continue;
      }
      int end = c;
      while (end < p.bits.cols && p.bits.at<uint8_t>(r, end)) ++end;
      const double x = left + (c + 1) * L.cell_mm;
      const double y = top + (r + 1) * L.cell_mm;
      const double w = (end - c) * L.cell_mm;
      d += "M" + Mm(x) + " " + Mm(y) + "H" + Mm(x + w) + "V" +
           Mm(y + L.cell_mm) + "H" + Mm(x) + "Z";
      c = end;
    }
  }
  if (!d.empty()) s << "<path fill=\"#ffffff\" d=\"" << d << "\"/>\n";
  s << "</g>\n";

  // The dots: disc, cross-hairs through the centre, id.
  const double r = 0.5 * L.dot_diameter_mm;
  const double arm = kArmFactor * L.dot_diameter_mm;
  s << "<g id=\"dots\">\n";
  for (size_t i = 0; i < board.dots.size(); ++i) {
    const Eigen::Vector2d c = L.OnPage(board.dots[i].xyz);
    s << "<circle cx=\"" << Mm(c.x()) << "\" cy=\"" << Mm(c.y()) << "\" r=\""
      << Mm(r) << "\" fill=\"#000000\"/>\n"
      << "<path stroke=\"#000000\" stroke-width=\"" << Mm(kHairline)
      << "\" fill=\"none\" d=\"M" << Mm(c.x() - arm) << " " << Mm(c.y()) << "H"
      << Mm(c.x() + arm) << "M" << Mm(c.x()) << " " << Mm(c.y() - arm) << "V"
      << Mm(c.y() + arm) << "\"/>\n";
    const Label& label = p.labels[i];
    const Eigen::Vector2d at =
        L.origin_mm + Eigen::Vector2d(label.centre.x(), -label.centre.y());
    // Baseline about 0.35 em below the centre: the digits are centred.
    s << Text(at.x(), at.y() + 0.35 * kLabelFont, kLabelFont, label.text);
  }
  s << "</g>\n";

  // The scale bar: exactly 100 mm from its left to its right end; ticks
  // below it every 10 mm, the end ticks inside the 100 mm.
  const Eigen::Vector2d b = L.scale_bar_start_mm;
  const double bar_bottom = b.y() + 0.5 * L.scale_bar_height_mm;
  s << "<g id=\"scale-bar\">\n"
    << Rect(b.x(), b.y() - 0.5 * L.scale_bar_height_mm, L.scale_bar_length_mm,
            L.scale_bar_height_mm, "#000000");
  for (int k = 0; k <= 10; ++k) {
    const double x = b.x() + 10.0 * k;
    const double tick_x = k == 0    ? x
                          : k == 10 ? x - kTickWidth
                                    : x - 0.5 * kTickWidth;
    const double length = (k % 5 == 0) ? 3.0 : 1.8;
    s << Rect(tick_x, bar_bottom, kTickWidth, length, "#000000");
  }
  const double label_y = bar_bottom + 3.0 + 3.2;
  s << Text(b.x(), label_y, kNoteFont, "0")
    << Text(b.x() + 50, label_y, kNoteFont, "50")
    << Text(b.x() + 100, label_y, kNoteFont, "100 mm") << "</g>\n";

  // Title, marker and notes.
  s << Text(p.centre_x, p.title_y, kTitleFont, p.title, "middle", "bold")
    << Text(p.centre_x, p.info_y, kInfoFont, p.info);
  for (size_t k = 0; k < p.notes.size(); ++k) {
    s << Text(p.centre_x, p.notes_y + 1.4 * kNoteFont * k, kNoteFont,
              p.notes[k]);
  }
  s << "</svg>\n";
  return s.str();
}

std::string PrintedBoardBlock(const Board& board,
                              const BoardPrintOptions& options,
                              const std::string& drawing_name) {
  std::string out = "# The board printed by make-board";
  if (!drawing_name.empty()) out += " (" + drawing_name + ")";
  out += ":\n# " +
         (options.name.empty() ? std::string("touchcal board") : options.name);
  out += ", " + board.marker.dictionary + " id " +
         std::to_string(board.marker.id) + ", dots printed as " +
         text::Num(1000.0 * options.dot_diameter) +
         " mm discs.\n# Paste the board block into a plan (touchcal-plan/1) "
         "or a session.\n";
  return out + BoardToYaml(board);
}

bool HaveSvgConverter() {
  const char* path = std::getenv("PATH");
  std::string paths = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= paths.size()) {
    size_t end = paths.find(':', start);
    if (end == std::string::npos) end = paths.size();
    const std::string dir = paths.substr(start, end - start);
    const fs::path exe = fs::path(dir.empty() ? "." : dir) / "rsvg-convert";
    if (::access(exe.c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

std::string ConvertSvg(const std::string& svg, const std::string& format,
                       double dpi) {
  if (format != "pdf" && format != "png") {
    throw std::invalid_argument("ConvertSvg: format '" + format +
                                "': expected pdf or png");
  }
  if (!HaveSvgConverter()) {
    throw OutputError(
        "cannot write " + format +
        ": rsvg-convert is not installed (Debian package librsvg2-bin, "
        "scripts/install-deps); write an .svg instead");
  }
  std::error_code ec;
  const fs::path tmp_dir = fs::temp_directory_path(ec);
  std::string pattern =
      (tmp_dir.empty() ? fs::path("/tmp") : tmp_dir).string() +
      "/touchcal-board-XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) {
    throw OutputError(std::string("cannot create a temporary folder: ") +
                      std::strerror(errno));
  }
  const fs::path work = buf.data();
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{work};
  const fs::path in = work / "board.svg";
  const fs::path out = work / ("board." + format);
  {
    std::ofstream f(in, std::ios::binary);
    f << svg;
    if (!f.flush()) throw OutputError("cannot write " + in.string());
  }
  const std::string dpi_text = text::Num(dpi);
  std::vector<std::string> args = {"rsvg-convert", "-f", format};
  if (format == "png") {
    args.insert(args.end(), {"-d", dpi_text, "-p", dpi_text, "-b", "white"});
  }
  args.insert(args.end(), {"-o", out.string(), in.string()});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const fs::path log = work / "stderr.txt";
  const pid_t pid = ::fork();
  if (pid < 0) {
    throw OutputError(std::string("cannot run rsvg-convert: ") +
                      std::strerror(errno));
  }
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      throw OutputError(std::string("rsvg-convert: ") + std::strerror(errno));
    }
  }
  std::ifstream result(out, std::ios::binary);
  std::ostringstream bytes;
  bytes << result.rdbuf();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || bytes.str().empty()) {
    std::ifstream err(log);
    std::string message((std::istreambuf_iterator<char>(err)),
                        std::istreambuf_iterator<char>());
    while (!message.empty() && (message.back() == '\n')) message.pop_back();
    throw OutputError("rsvg-convert failed to write the " + format +
                      (message.empty() ? std::string() : ": " + message));
  }
  return bytes.str();
}

}  // namespace touchcal
