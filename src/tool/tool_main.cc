#include "touchcal/tool_main.h"

#include <gflags/gflags.h>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <set>
#include <sstream>
#include <system_error>

#include "src/core/text_util.h"
#include "touchcal/file_util.h"
#include "touchcal/messages.h"
#include "touchcal/version.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

// InputError's text is "file: field: message"; an error raised without a
// file (e.g. a bad option value checked by the library) would print a
// leading ": ".
std::string WithoutEmptyFile(const std::string& what) {
  if (what.rfind(": ", 0) == 0) return what.substr(2);
  return what;
}

// Flags that gflags handles itself (help, reading other flags from files or
// the environment): not validated here.
bool IsGflagsSpecial(const std::string& name) {
  static const std::set<std::string> kSpecial = {
      "help",      "helpfull",    "helpshort",  "helpon",
      "helpmatch", "helppackage", "helpxml",    "version",
      "flagfile",  "fromenv",     "tryfromenv", "undefok"};
  return kSpecial.count(name) > 0;
}

// Absolute, symbolic links resolved as far as the path exists.
fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) return fs::absolute(p, ec).lexically_normal();
  return c.lexically_normal();
}

// The tool's name: the first word of its usage line.
std::string ToolNameOf(const std::string& usage) {
  return usage.substr(0, usage.find(' '));
}

// A flag defined in the tool's own source, tools/<name with _>.cc, rather
// than in gflags, glog or a library.
bool IsOwnFlag(const gflags::CommandLineFlagInfo& info,
               const std::string& tool) {
  std::string source = tool;
  std::replace(source.begin(), source.end(), '-', '_');
  source += ".cc";
  const fs::path file = info.filename;
  return file.filename() == source;
}

std::string FlagHelpLines(const gflags::CommandLineFlagInfo& info) {
  std::string def = info.default_value;
  if (info.type == "string") def = "\"" + def + "\"";
  // gflags prints a double's shortest exact decimal (0.003 as
  // 0.0030000000000000001); show what was written.
  double value = 0;
  if (info.type == "double" && text::ParseDouble(def, &value))
    def = text::Num(value);
  std::string text =
      "  --" + info.name + " (" + info.type + ", default " + def + ")\n";
  if (!info.description.empty()) text += "      " + info.description + "\n";
  return text;
}

}  // namespace

bool PrintToolHelpOrVersion(const std::string& usage, int argc, char** argv,
                            std::ostream& out) {
  const std::string tool = ToolNameOf(usage);
  bool help = false, full = false, version = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") break;
    std::string name = arg;
    name.erase(0, name.find_first_not_of('-'));
    name = name.substr(0, name.find('='));
    if (arg[0] != '-' || name.empty()) continue;
    if (name == "help" || name == "helpshort" || name == "h") help = true;
    if (name == "helpfull") full = true;
    if (name == "version") version = true;
  }
  if (!help && !full && !version) return false;
  if (version && !help && !full) {
    out << tool << " " << VersionString() << "\n";
    return true;
  }
  std::vector<gflags::CommandLineFlagInfo> flags;
  gflags::GetAllFlags(&flags);
  std::string own, other;
  int num_other = 0;
  for (const auto& info : flags) {
    if (IsOwnFlag(info, tool)) {
      own += FlagHelpLines(info);
    } else {
      other += FlagHelpLines(info);
      ++num_other;
    }
  }
  out << "Usage: " << usage << "\n\n";
  out << "Flags of " << tool << " (docs/tools.md, section " << tool << "):\n"
      << own << "\n";
  if (full) {
    out << "Flags of gflags, glog and the libraries:\n" << other;
  } else {
    out << "Also --help, --version, and " << num_other
        << " flags of gflags, glog and the libraries (--helpfull lists "
           "them).\n";
  }
  return true;
}

int ExitCodeFor(const std::exception& error) {
  if (dynamic_cast<const InputError*>(&error)) return kExitInvalidInput;
  if (dynamic_cast<const CalibrationError*>(&error)) {
    return kExitCalibrationFailed;
  }
  if (dynamic_cast<const OutputError*>(&error)) return kExitUsage;
  if (dynamic_cast<const UsageError*>(&error)) return kExitUsage;
  return kExitFailure;
}

std::string ToolErrorMessage(const std::string& tool,
                             const std::exception& error) {
  std::string what = error.what();
  switch (ExitCodeFor(error)) {
    case kExitInvalidInput:
      what = WithoutEmptyFile(what);
      break;
    case kExitCalibrationFailed:
      what = "calibration failed: " + what;
      break;
    case kExitUsage:
      if (dynamic_cast<const UsageError*>(&error)) {
        what += " (see " + tool + " --help)";
      }
      break;
    case kExitFailure:
      what = "internal error (please report it): " + what;
      break;
    default:
      break;
  }
  return tool + ": error: " + CapMessageLength(what);
}

int RunToolMain(const std::string& tool, const std::function<int()>& body) {
  // Ceres logs through glog, which without InitGoogleLogging writes every
  // WARNING and ERROR to stderr (a 57-line residual-block dump when a cost
  // is not finite). The tools report through their own messages: glog keeps
  // only FATAL unless --minloglevel is given explicitly (this sets the
  // default only, so the flag still wins).
  gflags::SetCommandLineOptionWithMode("minloglevel", "3",
                                       gflags::SET_FLAGS_DEFAULT);
  try {
    return body();
  } catch (const std::exception& e) {
    std::cerr << ToolErrorMessage(tool, e) << "\n";
    return ExitCodeFor(e);
  } catch (...) {
    std::cerr << tool << ": error: internal error (please report it): "
              << "unknown exception\n";
    return kExitFailure;
  }
}

std::vector<std::string> TakeRepeatedFlag(const std::string& name, int* argc,
                                          char*** argv) {
  std::vector<std::string> values;
  char** args = *argv;
  int kept = 1;
  int i = 1;
  for (; i < *argc; ++i) {
    const std::string arg = args[i];
    if (arg == "--") break;
    std::string rest;
    if (arg.rfind("--" + name, 0) == 0) {
      rest = arg.substr(2 + name.size());
    } else if (arg.rfind("-" + name, 0) == 0) {
      rest = arg.substr(1 + name.size());
    } else {
      args[kept++] = args[i];
      continue;
    }
    if (!rest.empty() && rest[0] != '=') {  // another flag, e.g. --exclude_x
      args[kept++] = args[i];
      continue;
    }
    if (!rest.empty()) {
      values.push_back(rest.substr(1));
    } else if (i + 1 < *argc) {
      values.push_back(args[++i]);
    } else {
      throw UsageError("--" + name + ": missing value");
    }
  }
  for (; i < *argc; ++i) args[kept++] = args[i];
  args[kept] = nullptr;  // as argv[argc]
  *argc = kept;
  return values;
}

void ParseToolFlags(const std::string& usage, int* argc, char*** argv) {
  gflags::SetUsageMessage(usage);
  if (PrintToolHelpOrVersion(usage, *argc, *argv, std::cout)) {
    std::cout.flush();
    std::exit(std::cout ? kExitOk : kExitFailure);
  }
  // Validate what gflags would otherwise reject with exit(1): every flag
  // must exist and its value must parse. SetCommandLineOption parses the
  // value exactly as gflags will, and reports failure instead of exiting.
  for (int i = 1; i < *argc; ++i) {
    const std::string arg = (*argv)[i];
    if (arg == "--") break;
    if (arg.size() < 2 || arg[0] != '-') continue;  // positional
    const size_t dashes = arg[1] == '-' ? 2 : 1;
    std::string name = arg.substr(dashes);
    std::string value;
    const size_t eq = name.find('=');
    const bool has_value = eq != std::string::npos;
    if (has_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (name.empty()) throw UsageError("'" + arg + "' is not a flag");
    if (IsGflagsSpecial(name)) {
      // gflags' --flagfile and friends take their value from the next
      // argument when it has no '='; skip it.
      if (!has_value && name != "help" && name != "helpfull" &&
          name != "helpshort" && name != "version" && name != "helpxml" &&
          name != "helppackage") {
        ++i;
      }
      continue;
    }
    gflags::CommandLineFlagInfo info;
    if (!gflags::GetCommandLineFlagInfo(name.c_str(), &info)) {
      // --nofoo for a boolean foo.
      if (!has_value && name.rfind("no", 0) == 0 &&
          gflags::GetCommandLineFlagInfo(name.substr(2).c_str(), &info) &&
          info.type == "bool") {
        continue;
      }
      throw UsageError("unknown flag --" + name);
    }
    if (!has_value) {
      if (info.type == "bool") continue;
      if (i + 1 >= *argc) {
        throw UsageError("flag --" + name + " is missing its value (" +
                         info.type + ")");
      }
      value = (*argv)[++i];
    }
    if (gflags::SetCommandLineOption(name.c_str(), value.c_str()).empty()) {
      throw UsageError("flag --" + name + ": '" + value + "' is not a valid " +
                       info.type + " value");
    }
  }
  gflags::ParseCommandLineFlags(argc, argv, /*remove_flags=*/true);
  if (*argc > 1) {
    std::string extra;
    for (int i = 1; i < *argc; ++i) {
      extra += std::string(extra.empty() ? "" : " ") + (*argv)[i];
    }
    throw UsageError("unexpected argument(s) '" + extra +
                     "'; every option is a --flag. Usage: " + usage);
  }
}

fs::path SessionFolderOf(const fs::path& session) {
  std::error_code ec;
  if (fs::is_directory(session, ec)) return session;
  // A path that does not exist names no folder yet: LoadSession will say
  // "not found"; taking its parent here would wrongly refuse an output
  // beside it as "inside the session folder" before that clearer error.
  if (!fs::exists(session, ec) && session.filename() != "session.yaml") {
    return session;
  }
  fs::path dir = session.parent_path();
  return dir.empty() ? fs::path(".") : dir;
}

std::vector<fs::path> SessionInputFiles(const Session& session) {
  const fs::path dir = session.dir.empty() ? fs::path(".") : session.dir;
  std::vector<fs::path> files = {dir / "session.yaml"};
  for (const View& v : session.views) {
    if (!v.color.empty()) files.push_back(dir / v.color);
    if (!v.depth.empty()) files.push_back(dir / v.depth);
  }
  return files;
}

void CheckToolOutput(const fs::path& output, const fs::path& session_dir,
                     bool force, bool allow_in_session,
                     const std::vector<fs::path>& inputs) {
  const std::string quoted = "'" + output.string() + "'";
  if (output.empty()) throw OutputError("the output path is empty");
  if (output == "-") {
    throw OutputError(
        "'-' (stdout) is not an output of this tool; name a file to write");
  }
  std::error_code ec;
  if (fs::is_directory(output, ec)) {
    throw OutputError(quoted +
                      ": is a folder; expected the name of the file to write");
  }
  const fs::path target = Canonical(output);
  for (const fs::path& input : inputs) {
    if (Canonical(input) == target) {
      throw OutputError(quoted +
                        ": is an input of this run; touchcal never replaces "
                        "the files it reads. Choose another output path.");
    }
  }
  if (!session_dir.empty() && !allow_in_session &&
      IsInsideFolder(output, session_dir)) {
    throw OutputError(quoted + ": is inside the session folder '" +
                      session_dir.string() +
                      "'; touchcal does not write into a recording. Choose "
                      "an output path outside it, or pass "
                      "--allow_output_in_session.");
  }
  // Touchcal creates no output folder: a mistyped path is refused.
  CheckOutputFolderExists(output);
  // A symbolic link, FIFO or device is never replaced, even with --force.
  CheckRegularFileOrAbsent(output);
  // Temporaries of killed earlier runs into this folder are removed.
  CleanStaleTemporaries(output.has_parent_path() ? output.parent_path()
                                                 : fs::path("."));
  if (fs::exists(fs::symlink_status(output, ec)) && !force) {
    throw OutputError(quoted +
                      ": already exists; it was left untouched. Use --force "
                      "to overwrite it, or choose another output path.");
  }
}

std::vector<std::string> SplitFlagList(const std::string& value) {
  std::vector<std::string> out;
  std::string item;
  for (char c : value + ",") {
    if (c != ',') {
      item += c;
    } else if (!item.empty()) {
      out.push_back(item);
      item.clear();
    }
  }
  return out;
}

}  // namespace touchcal
