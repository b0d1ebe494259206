// Typed errors. Library code throws; only tools/ mains map them to exit codes.
#pragma once

#include <stdexcept>
#include <string>

namespace touchcal {

// Exit codes of every tool (documented in docs/tools.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,            // unexpected internal error
  kExitUsage = 2,              // bad command line
  kExitInvalidInput = 3,       // invalid session / calibration / scenario file
  kExitCalibrationFailed = 4,  // degenerate data, solve failed
  // 5: autotouch's safety abort (src/ros/autotouch_node.h).
  // uncertainty-report: the report is written, and a pair's 95% bound
  // exceeds --tolerance-mm (its verdict is FAIL), so that scripts can gate.
  kExitToleranceFailed = 6,
};

// Text for one line of a message: control characters (a NUL byte, a
// newline, a tab, ...) and DEL become C escapes (\0, \n, \t, \x7f), so that
// user text echoed in an error can neither cut the line short nor split it.
std::string EscapeControlCharacters(const std::string& text);

// Bad input: names the file and the field, and says what was expected.
// The message (file, field and text) is one line: EscapeControlCharacters
// is applied to all of it; file() and field() keep the raw text.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string field, const std::string& message);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  std::string field_;
};

// The data are valid but do not determine a calibration (degenerate points,
// no marker found, ...).
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Refusal to write output (exists without --force, inside the session, ...).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace touchcal
