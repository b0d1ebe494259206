// A plain CSV of tip poses (t,x,y,z,qx,qy,qz,qw) with a folder of images,
// the intrinsics in a small YAML file and the target as a spec or a YAML
// file. docs/importers.md gives the matching rule between rows and images.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <system_error>

#include "src/core/text_util.h"
#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"
#include "touchcal/limits.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

using text::Lower;
using text::ParseDouble;
using text::Trim;

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : line) {
    if (c == ',') {
      out.push_back(Trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(Trim(cur));
  return out;
}

// A decimal number in canonical text: no sign, no leading zeros in the
// integer part, no trailing zeros in the fraction ("007" -> "7",
// "12.50" -> "12.5", "3.0" -> "3"). Empty if the text is not a plain
// non-negative decimal.
std::string CanonicalDecimal(const std::string& text) {
  const std::string s = Trim(text);
  if (s.empty()) return "";
  const size_t dot = s.find('.');
  std::string ip = s.substr(0, dot);
  std::string fp = dot == std::string::npos ? "" : s.substr(dot + 1);
  if (ip.empty() && fp.empty()) return "";
  for (const char c : ip + fp) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return "";
  }
  while (ip.size() > 1 && ip[0] == '0') ip.erase(0, 1);
  if (ip.empty()) ip = "0";
  while (!fp.empty() && fp.back() == '0') fp.pop_back();
  return fp.empty() ? ip : ip + "." + fp;
}

// Every maximal number token of a file stem ("frame_0007" -> {"7"},
// "1694012345.250" -> {"1694012345.25"}), canonical.
std::set<std::string> NumberTokens(const std::string& stem) {
  std::set<std::string> tokens;
  size_t i = 0;
  while (i < stem.size()) {
    if (!std::isdigit(static_cast<unsigned char>(stem[i]))) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < stem.size() && std::isdigit(static_cast<unsigned char>(stem[j])))
      ++j;
    if (j + 1 < stem.size() && stem[j] == '.' &&
        std::isdigit(static_cast<unsigned char>(stem[j + 1]))) {
      ++j;
      while (j < stem.size() &&
             std::isdigit(static_cast<unsigned char>(stem[j])))
        ++j;
    }
    tokens.insert(CanonicalDecimal(stem.substr(i, j - i)));
    i = j;
  }
  return tokens;
}

// Natural order: digit runs compare as numbers ("img2" < "img10").
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie])))
        ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je])))
        ++je;
      std::string na = a.substr(i, ie - i), nb = b.substr(j, je - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

bool IsImageFile(const fs::path& p) {
  const std::string ext = Lower(p.extension().string());
  for (const char* e :
       {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"}) {
    if (ext == e) return true;
  }
  return false;
}

struct Row {
  int line = 0;
  std::string t_text;
  double t = 0;
  Rigid3 T_arm_tip;
};

std::vector<Row> ReadPoses(const fs::path& file) {
  const std::string name = file.string();
  const std::string text = yaml_io::ReadTextFile(
      file,
      "--poses names a CSV file with the header t,x,y,z,qx,qy,qz,qw "
      "(default DIR/poses.csv)");
  std::vector<std::string> lines;
  {
    std::string cur;
    for (const char c : text + "\n") {
      if (c == '\n') {
        if (!cur.empty() && cur.back() == '\r') cur.pop_back();
        lines.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
  }
  const char* kColumns[] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  const std::string header_help =
      "expected the header line t,x,y,z,qx,qy,qz,qw (t: timestamp or image "
      "index; x, y, z in metres; a unit quaternion)";
  std::map<std::string, size_t> col;
  size_t n_cols = 0;
  std::vector<Row> rows;
  for (size_t l = 0; l < lines.size(); ++l) {
    const std::string line = Trim(lines[l]);
    const std::string where = "line " + std::to_string(l + 1);
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells = SplitCsv(line);
    if (col.empty()) {
      // The header: the named columns, in any order.
      double first_number = 0;
      if (!cells.empty() && ParseDouble(cells[0], &first_number)) {
        throw InputError(
            name, where,
            "is a data row but the file has no header line; " + header_help);
      }
      for (size_t c = 0; c < cells.size(); ++c) {
        const std::string h = Lower(cells[c]);
        if (col.count(h)) {
          throw InputError(name, where,
                           "column '" + limits::QuotePrefix(cells[c]) +
                               "' appears twice; " + header_help);
        }
        col[h] = c;
      }
      for (const char* k : kColumns) {
        if (!col.count(k)) {
          throw InputError(name, where,
                           "the header has no column '" + std::string(k) +
                               "'; " + header_help);
        }
      }
      n_cols = cells.size();
      continue;
    }
    if (cells.size() != n_cols) {
      throw InputError(name, where,
                       "has " + std::to_string(cells.size()) +
                           " values but the header has " +
                           std::to_string(n_cols) +
                           " columns; every row is t,x,y,z,qx,qy,qz,qw");
    }
    double v[8];
    for (int k = 0; k < 8; ++k) {
      const std::string& cell = cells[col.at(kColumns[k])];
      if (!ParseDouble(cell, &v[k])) {
        throw InputError(
            name, where + ", column " + kColumns[k],
            "'" + limits::QuotePrefix(cell) + "' is not a finite number");
      }
    }
    Row row;
    row.line = static_cast<int>(l + 1);
    row.t_text = cells[col.at("t")];
    row.t = v[0];
    const Eigen::Vector3d t(v[1], v[2], v[3]);
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw InputError(name, where,
                       "the quaternion (qx, qy, qz, qw) has norm " +
                           std::to_string(q.norm()) +
                           ", not 1; check the column order (qx,qy,qz,qw, w "
                           "last) and that no digit is missing");
    }
    if (t.norm() > 10.0) {
      throw InputError(name, where,
                       "the translation is " + std::to_string(t.norm()) +
                           " m from the base; looks like millimetres: x, y, "
                           "z are metres (divide by 1000)");
    }
    q.normalize();
    row.T_arm_tip = Rigid3(q, t);
    rows.push_back(row);
  }
  if (col.empty()) {
    throw InputError(name, "", "is empty; " + header_help);
  }
  if (rows.empty()) {
    throw InputError(name, "", "has a header but no data rows");
  }
  std::map<std::string, int> seen;
  for (const Row& r : rows) {
    const std::string key = CanonicalDecimal(r.t_text).empty()
                                ? r.t_text
                                : CanonicalDecimal(r.t_text);
    const auto [it, inserted] = seen.emplace(key, r.line);
    if (!inserted) {
      throw InputError(name, "line " + std::to_string(r.line),
                       "t = " + limits::QuotePrefix(r.t_text) +
                           " is also on line " + std::to_string(it->second) +
                           "; every row is one view with its own t");
    }
  }
  return rows;
}

}  // namespace

RecordingParts ReadCsvParts(const ImportOptions& options) {
  const fs::path& dir = options.input;
  std::error_code ec;
  const fs::path poses_file =
      options.poses.empty() ? dir / "poses.csv" : options.poses;
  fs::path image_dir = options.images;
  if (image_dir.empty()) {
    image_dir = fs::is_directory(dir / "images", ec) ? dir / "images" : dir;
  }
  if (!fs::is_directory(image_dir, ec)) {
    throw InputError(image_dir.string(), "",
                     "is not a folder; --images names the folder of the "
                     "images");
  }
  // The files taken from the input folder by default stay inside it
  // (symbolic links resolved); files and folders given explicitly are read
  // where they are, but the images of --images stay inside that folder.
  auto check_default = [&](const fs::path& file, const std::string& option) {
    const std::string problem = OutsideInputProblem(options, dir, file);
    if (!problem.empty()) {
      throw InputError(file.string(), "",
                       problem + " (or give it with " + option + ")");
    }
  };
  if (options.poses.empty()) check_default(poses_file, "--poses");
  if (options.images.empty()) check_default(image_dir, "--images");
  RecordingParts parts;
  parts.mount = options.mount;
  if (parts.mount.empty()) {
    throw InputError("--mount", "",
                     "missing; pass --mount camera-on-arm (the camera is on "
                     "the tip) or --mount target-on-arm (the target is on "
                     "the tip, the camera is fixed)");
  }
  std::vector<Row> rows = ReadPoses(poses_file);
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(image_dir)) {
    if (e.is_regular_file() && IsImageFile(e.path())) {
      const std::string problem =
          OutsideInputProblem(options, image_dir, e.path());
      if (!problem.empty()) throw InputError(e.path().string(), "", problem);
      images.push_back(e.path());
    }
  }
  std::sort(images.begin(), images.end(),
            [](const fs::path& a, const fs::path& b) {
              return NaturalLess(a.filename().string(), b.filename().string());
            });
  if (images.empty()) {
    throw InputError(image_dir.string(), "",
                     "has no images (.png, .jpg, .bmp, .tif, .pgm, .ppm)");
  }
  // Rows in time (or index) order.
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.t < b.t; });

  // Matching by name: a row's t equals a number in exactly one image name,
  // and no image is claimed twice.
  std::vector<std::set<std::string>> tokens;
  for (const fs::path& p : images)
    tokens.push_back(NumberTokens(p.stem().string()));
  std::vector<int> match(rows.size(), -1);
  size_t matched = 0;
  std::string problem;
  std::map<int, size_t> claimed;
  for (size_t r = 0; r < rows.size(); ++r) {
    const std::string t = CanonicalDecimal(rows[r].t_text);
    std::vector<int> hits;
    if (!t.empty()) {
      for (size_t i = 0; i < images.size(); ++i) {
        if (tokens[i].count(t)) hits.push_back(static_cast<int>(i));
      }
    }
    const std::string where = poses_file.filename().string() + " line " +
                              std::to_string(rows[r].line) +
                              " (t = " + limits::QuotePrefix(rows[r].t_text) +
                              ")";
    if (hits.size() == 1) {
      const auto [it, inserted] = claimed.emplace(hits[0], r);
      if (!inserted && problem.empty()) {
        problem = images[hits[0]].filename().string() +
                  " matches two rows (line " +
                  std::to_string(rows[it->second].line) + " and " + where + ")";
      }
      match[r] = hits[0];
      ++matched;
    } else if (problem.empty()) {
      problem = hits.empty()
                    ? where + " matches no image name"
                    : where + " matches " + std::to_string(hits.size()) +
                          " image names (e.g. " +
                          images[hits[0]].filename().string() + ")";
    }
  }
  std::string mode = options.match;
  if (mode != "auto" && mode != "name" && mode != "order") {
    throw InputError("--match", "",
                     "'" + limits::QuotePrefix(mode) +
                         "' is not a rule; expected auto, name or "
                         "order");
  }
  const bool by_name_ok = problem.empty() && matched == rows.size();
  if (mode == "auto") {
    if (by_name_ok) {
      mode = "name";
    } else if (matched == 0) {
      mode = "order";
    } else {
      throw InputError(
          poses_file.string(), "t",
          "some rows match image names and some do not: " + problem +
              "; name every image after its row's t, or pass "
              "--match order to pair rows (sorted by t) with "
              "the images (in natural name order)");
    }
  }
  if (mode == "name" && !by_name_ok) {
    throw InputError(poses_file.string(), "t",
                     "cannot match rows to images by name: " + problem +
                         "; fix the names or pass --match order");
  }
  if (mode == "order" && rows.size() != images.size()) {
    throw InputError(poses_file.string(), "",
                     "has " + std::to_string(rows.size()) + " rows but " +
                         image_dir.string() + " has " +
                         std::to_string(images.size()) +
                         " images; without names that contain t, rows and "
                         "images are paired in order, so their numbers must "
                         "be equal");
  }
  for (size_t r = 0; r < rows.size(); ++r) {
    ImportedView v;
    v.image = images[mode == "name" ? static_cast<size_t>(match[r]) : r];
    v.T_arm_tip = rows[r].T_arm_tip;
    parts.views.push_back(v);
  }
  if (mode == "name" && images.size() > rows.size()) {
    parts.notes.push_back(std::to_string(images.size() - rows.size()) +
                          " image(s) without a row were left out");
  }
  parts.notes.push_back(
      "rows paired with images by " +
      std::string(mode == "name" ? "the t in their names" : "order"));

  // Intrinsics and target.
  const fs::path intrinsics =
      options.intrinsics.empty() ? dir / "intrinsics.yaml" : options.intrinsics;
  if (options.intrinsics.empty()) check_default(intrinsics, "--intrinsics");
  parts.intrinsics = ReadIntrinsicsYaml(intrinsics);
  parts.intrinsics_source = intrinsics.string();
  if (!options.target.empty()) {
    parts.target = ParseTargetSpec(options.target);
  } else if (fs::exists(dir / "target.yaml", ec)) {
    check_default(dir / "target.yaml", "--target");
    parts.target = ParseTargetSpec((dir / "target.yaml").string());
  } else {
    throw InputError("--target", "",
                     "missing; a CSV recording needs the target: pass "
                     "--target chessboard:9x6:0.0236 (or charuco:..., "
                     "aruco-grid:..., marker:...) or put target.yaml in the "
                     "input folder");
  }
  return parts;
}

}  // namespace touchcal
