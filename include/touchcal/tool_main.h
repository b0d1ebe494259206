// The shared frame of every command-line tool: flag parsing that reports bad
// usage instead of exiting, the mapping of the library's typed errors to the
// documented exit codes (docs/tools.md), and the output checks that keep a
// tool from overwriting files or writing into a recording.
//
//   int main(int argc, char** argv) {
//     return touchcal::RunToolMain("my-tool", [&] {
//       touchcal::ParseToolFlags("my-tool --in FILE", &argc, &argv);
//       ...                      // throw InputError, OutputError, ...
//       return touchcal::kExitOk;
//     });
//   }
//
// Exit codes: InputError 3, CalibrationError 4, OutputError and UsageError 2,
// anything else 1 (an internal error). The message goes to stderr as
// "my-tool: error: <what>".
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "touchcal/errors.h"
#include "touchcal/session.h"

namespace touchcal {

// A bad command line: unknown flag, bad flag value, missing argument
// (exit code kExitUsage).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The exit code of an exception thrown by a tool's body (see above).
int ExitCodeFor(const std::exception& error);

// The one-line message printed for error: "<tool>: error: <what>", with the
// kind of failure spelled out for calibration failures and internal errors.
std::string ToolErrorMessage(const std::string& tool,
                             const std::exception& error);

// Runs body and returns its exit code; an exception thrown by body is
// printed to stderr (ToolErrorMessage) and mapped to its exit code
// (ExitCodeFor). Never lets an exception escape.
int RunToolMain(const std::string& tool, const std::function<int()>& body);

// gflags parsing without gflags' own exit(1) on a bad command line: unknown
// flags, bad values (--seed=abc) and missing values are a UsageError that
// names the flag; positional arguments left over are a UsageError too.
// usage is the one-line synopsis shown by --help and in the error; its
// first word is the tool's name. --help, -h, --helpshort, --helpfull and
// --version print (PrintToolHelpOrVersion) to stdout and exit 0.
void ParseToolFlags(const std::string& usage, int* argc, char*** argv);

// A flag that may be given several times (gflags keeps only the last):
// removes every --name VALUE, --name=VALUE, -name VALUE and -name=VALUE
// from argv (up to a "--") and returns the values in order. Call before
// ParseToolFlags; DEFINE the flag too so that --help lists it. A missing
// value is a UsageError.
std::vector<std::string> TakeRepeatedFlag(const std::string& name, int* argc,
                                          char*** argv);
// When argv holds --help, -h or --helpshort: prints the usage line and the
// tool's own flags (those defined in tools/<tool>.cc; tool = first word of
// usage), each with its type, default and one-line doc, and one line about
// the flags of gflags and glog; --helpfull lists those too. --version
// prints "<tool> <version> (<git commit>)" (VersionString()). Returns true
// when it printed something (the caller then exits 0), false otherwise.
bool PrintToolHelpOrVersion(const std::string& usage, int argc, char** argv,
                            std::ostream& out);

// The items of a comma-separated flag value ("a,b,,c" -> a, b, c).
std::vector<std::string> SplitFlagList(const std::string& value);
// True for the outputs that mean stdout: no --output, or "-".
inline bool IsStdoutOutput(const std::string& output) {
  return output.empty() || output == "-";
}

// Checks an output path before any work is done, so that a refused output
// costs nothing and leaves everything as it was. Throws OutputError when
// - output is empty or a folder,
// - output exists and force is false ("use --force"),
// - output lies inside session_dir and allow_in_session is false
//   ("use --allow_output_in_session"),
// - output is one of inputs (e.g. SessionInputFiles()): even with --force
//   and --allow_output_in_session a tool never replaces what it reads.
// - output exists and is not a regular file (a symbolic link, FIFO, device,
//   socket): never replaced, even with --force,
// - output is "-": tools that can write to stdout treat "-" (like no
//   --output) as stdout before calling this (IsStdoutOutput).
// It also removes stale temporaries of killed runs in the output's folder
// (CleanStaleTemporaries).
// session_dir may be empty (the tool reads no session).
void CheckToolOutput(const std::filesystem::path& output,
                     const std::filesystem::path& session_dir, bool force,
                     bool allow_in_session,
                     const std::vector<std::filesystem::path>& inputs = {});

// Every file a session reads: its session.yaml and each view's images.
std::vector<std::filesystem::path> SessionInputFiles(const Session& session);

// The folder of a session given as a folder or as its session.yaml (the
// same rule as LoadSession), without reading anything.
std::filesystem::path SessionFolderOf(const std::filesystem::path& session);

}  // namespace touchcal
