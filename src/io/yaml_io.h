// Private helpers of the YAML readers and writers (session, calibration):
// typed access that throws InputError with file, field path and line, and
// exact, readable number formatting for output.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "touchcal/geometry.h"

namespace touchcal::yaml_io {

// What a path that is not a regular file is, for messages: "does not
// exist", "is a directory", "is a FIFO (named pipe)", "is a character
// device", "is a block device", "is a socket", "is a symbolic link to a
// missing file"; empty for a regular file (or a link to one).
std::string NonRegularFileKind(const std::filesystem::path& file);

// The whole file; a missing, non-regular or unreadable file is an
// InputError whose message ends with how_to_fix.
std::string ReadTextFile(const std::filesystem::path& file,
                         const std::string& how_to_fix);

// "a.b", "a[3]": field paths as they appear in error messages.
std::string Join(const std::string& path, const std::string& key);
std::string Index(const std::string& path, size_t i);

// Edit distance: insertions, deletions, substitutions and swaps of two
// neighbouring characters ("xzy" is 1 from "xyz").
size_t EditDistance(const std::string& a, const std::string& b);

// "; did you mean touch_sigma?" for the known key closest to key (edit
// distance at most a third of the longer name, at least 1; a key that
// differs only by case always matches); empty when none is close.
std::string DidYouMean(const std::string& key,
                       const std::vector<std::string>& known);

// "a, b and c"
std::string JoinAnd(const std::vector<std::string>& names);

// The minor version of a format line "<name>/1" (0) or "<name>/1.N" (N);
// -1 for anything else (another name, another major version).
int FormatMinorVersion(const std::string& format, const std::string& name);

// Reads typed values out of a parsed document; every failure is an
// InputError naming file_, the field path and the line of the node.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  // Unknown keys are warnings (touchcal::Warn) instead of errors: set for a
  // file of a newer minor version of its format, whose new keys this
  // reader does not know (docs/session-format.md, "Versions").
  void WarnOnUnknownKeys(const std::string& why) { lenient_why_ = why; }

  // Every key of map (checked with ExpectMap) is one of known; what names
  // the map for the message ("an arm"). An unknown key is an InputError
  // naming the key, its line and the closest known key (did you mean ...?).
  void CheckKeys(const YAML::Node& map, const std::string& path,
                 const std::vector<std::string>& known,
                 const std::string& what) const;

  // Parses text; malformed YAML is an InputError with the line number.
  YAML::Node Parse(const std::string& text) const;

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& field,
                         const std::string& message) const;
  // The same message as a warning (touchcal::Warn), and the work goes on.
  void Warn(const YAML::Node& node, const std::string& field,
            const std::string& message) const;

  // A map with unique scalar keys (a repeated key is an error: YAML readers
  // disagree on which one wins).
  void ExpectMap(const YAML::Node& node, const std::string& field) const;
  void ExpectSequence(const YAML::Node& node, const std::string& field) const;
  // A sequence of at most max entries (what: "touches per arm"), checked
  // before any is parsed (touchcal/limits.h).
  void AtMost(const YAML::Node& seq, const std::string& field, size_t max,
              const std::string& what) const;

  // map[key], which must be present and not null; expected describes the
  // value for the error message.
  YAML::Node Required(const YAML::Node& map, const std::string& path,
                      const std::string& key,
                      const std::string& expected) const;
  // map[key], or an undefined node when absent or null.
  static YAML::Node Optional(const YAML::Node& map, const std::string& key);
  static bool Has(const YAML::Node& map, const std::string& key);

  double Double(const YAML::Node& node, const std::string& field) const;
  // Non-finite values allowed (result statistics may be undefined).
  double DoubleOrNan(const YAML::Node& node, const std::string& field) const;
  int Int(const YAML::Node& node, const std::string& field) const;
  bool Bool(const YAML::Node& node, const std::string& field) const;
  std::string String(const YAML::Node& node, const std::string& field) const;
  // A flow sequence of exactly n finite numbers.
  std::vector<double> Doubles(const YAML::Node& node, const std::string& field,
                              size_t n) const;
  Eigen::Vector3d Vector3(const YAML::Node& node,
                          const std::string& field) const;
  // {xyz: [..], quat_xyzw: [..]} inside map (fields xyz and quat_xyzw).
  // The quaternion must be unit within 1e-3; tiny deviations are normalised
  // and the sign is chosen with w >= 0.
  Rigid3 Pose(const YAML::Node& map, const std::string& path) const;

 private:
  std::string file_;
  std::string lenient_why_;
};

// A number read as 0 whose text has a non-zero digit (1e-400 underflows to
// 0): for messages that would otherwise say "is 0".
bool Underflowed(const YAML::Node& node, double value);

// Shortest text that reads back to exactly the same double, always with a
// '.' or exponent so that every YAML reader sees a float; .nan / .inf for
// non-finite values.
std::string FormatDouble(double value);
// A plain scalar when that is unambiguous, else a double-quoted string.
std::string FormatString(const std::string& value);
std::string FormatVector3(const Eigen::Vector3d& v);
// [x, y, z, w]
std::string FormatQuaternion(const Eigen::Quaterniond& q);

}  // namespace touchcal::yaml_io
