// Input limits (include/touchcal/limits.h): checks made before a file is
// parsed or decoded, so that their cost is bounded by the limits and not by
// what the file claims.
#include <cstdio>
#include <system_error>
#include <vector>

#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"

namespace touchcal::limits {

std::string QuotePrefix(const std::string& value, std::size_t max_bytes) {
  std::string out;
  const std::size_t n = std::min(value.size(), max_bytes);
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (value.size() > n)
    out += "... (" + std::to_string(value.size()) + " bytes)";
  return out;
}

void CheckFileSize(const std::filesystem::path& file, std::uintmax_t max_bytes,
                   const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    return;  // the reader says why
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec || size <= max_bytes) return;
  throw InputError(
      file.string(), "",
      "is a " + what + " of " + std::to_string(size) +
          " bytes, more than the limit of " + std::to_string(max_bytes) +
          " bytes (docs/session-format.md, \"Limits\"); check the path");
}

namespace {

[[noreturn]] void Refuse(const std::string& file, std::size_t line,
                         const std::string& why) {
  throw InputError(file, "",
                   "line " + std::to_string(line) + ": " + why +
                       " (docs/session-format.md, \"Limits\")");
}

bool Space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

// Counts the entries of the open collections: flow ones by their commas,
// block lists by their "- " at one column; refuses more than
// kMaxYamlEntries in any one.
class EntryCounter {
 public:
  explicit EntryCounter(const std::string& file) : file_(file) {}

  void FlowOpen(std::size_t line) { flow_.push_back({line, 1}); }
  void FlowClose() {
    if (!flow_.empty()) flow_.pop_back();
  }
  void FlowComma() {
    if (!flow_.empty()) Count(&flow_.back());
  }
  // A line whose content starts at column; dash: it is a "- " entry.
  void BlockLine(std::size_t column, bool dash, std::size_t line) {
    while (!block_.empty() && (block_.back().column > column ||
                               (!dash && block_.back().column == column)))
      block_.pop_back();
    if (!dash) return;
    if (!block_.empty() && block_.back().column == column) {
      Count(&block_.back());
    } else {
      block_.push_back({line, 1, column});
    }
  }

 private:
  struct Open {
    std::size_t line;
    std::size_t entries;
    std::size_t column = 0;
  };
  void Count(Open* open) {
    if (++open->entries > kMaxYamlEntries)
      Refuse(file_, open->line,
             "a list or map of more than " + std::to_string(kMaxYamlEntries) +
                 " entries");
  }
  const std::string& file_;
  std::vector<Open> flow_;
  std::vector<Open> block_;
};

}  // namespace

void CheckYamlText(const std::string& text, const std::string& file) {
  // A small lexer: quotes, comments, flow brackets, aliases and the run of
  // one scalar. It accepts more than YAML does (the parser decides what is
  // valid); it only bounds what the parser will be asked to build.
  const std::size_t max_indent = 8 * static_cast<std::size_t>(kMaxYamlDepth);
  std::size_t line = 1;
  std::size_t aliases = 0;
  int flow_depth = 0;
  char quote = 0;            // ' or " while inside a quoted scalar
  std::size_t run = 0;       // bytes of the current scalar
  std::size_t run_line = 1;  // where it started
  bool at_line_start = true;
  std::size_t indent = 0;
  std::size_t column = 0;  // of the line's content
  bool dash = false;       // the line's content starts with "- "
  EntryCounter entries(file);
  auto grow = [&](std::size_t n) {
    if (run == 0) run_line = line;
    run += n;
    if (run > kMaxStringBytes)
      Refuse(file, run_line,
             "a value longer than " + std::to_string(kMaxStringBytes) +
                 " bytes; values are names, paths and numbers");
  };
  const std::size_t size = text.size();
  for (std::size_t i = 0; i < size; ++i) {
    const char c = text[i];
    if (c == '\n') ++line;
    if (quote) {
      if (c == '\\' && quote == '"' && i + 1 < size) {
        grow(2);
        if (text[i + 1] == '\n') ++line;
        ++i;
      } else if (c == quote) {
        if (quote == '\'' && i + 1 < size && text[i + 1] == '\'') {
          grow(2);
          ++i;
        } else {
          quote = 0;
          run = 0;
        }
      } else {
        grow(1);
      }
      continue;
    }
    if (at_line_start) {
      // Indentation, counting block sequence entries ("- ") and explicit
      // keys ("? ") on the same line as levels.
      const bool entry = c == '-' && i + 1 < size && Space(text[i + 1]);
      if (c == ' ' || entry ||
          (c == '?' && i + 1 < size && Space(text[i + 1]))) {
        if (entry && !dash) {
          dash = true;
          entries.BlockLine(column, true, line);
        }
        if (!dash) ++column;
        ++indent;
        if (indent > max_indent)
          Refuse(file, line,
                 "nesting deeper than " + std::to_string(kMaxYamlDepth) +
                     " levels");
        continue;
      }
      at_line_start = false;
      // Blank and comment lines end nothing; flow continuation lines are
      // inside a flow collection, not block entries.
      if (!dash && c != '\n' && c != '\r' && c != '#' && flow_depth == 0)
        entries.BlockLine(column, false, line);
    }
    if (c == '\n') {
      at_line_start = true;
      indent = 0;
      column = 0;
      dash = false;
      run = 0;
      continue;
    }
    const bool after_space = i == 0 || Space(text[i - 1]) ||
                             text[i - 1] == '[' || text[i - 1] == '{' ||
                             text[i - 1] == ',';
    if (c == '#' && after_space) {  // comment to the end of the line
      while (i + 1 < size && text[i + 1] != '\n') ++i;
      run = 0;
      continue;
    }
    if ((c == '"' || c == '\'') && (after_space || run == 0)) {
      quote = c;
      run = 0;
      grow(1);
      continue;
    }
    if (c == '[' || c == '{') {
      if (++flow_depth > kMaxYamlDepth)
        Refuse(
            file, line,
            "nesting deeper than " + std::to_string(kMaxYamlDepth) + " levels");
      entries.FlowOpen(line);
      run = 0;
      continue;
    }
    if (c == ']' || c == '}') {
      if (flow_depth > 0) --flow_depth;
      entries.FlowClose();
      run = 0;
      continue;
    }
    if (c == ',' && flow_depth > 0) entries.FlowComma();
    if (c == '*' && after_space && i + 1 < size && !Space(text[i + 1])) {
      if (++aliases > kMaxYamlAliases)
        Refuse(file, line,
               "more than " + std::to_string(kMaxYamlAliases) +
                   " YAML aliases (*name); write the entries out");
    }
    if (Space(c) || c == ',') {
      run = 0;
      continue;
    }
    grow(1);
  }
}

std::string ReadTextFile(const std::filesystem::path& file,
                         const std::string& how_to_fix) {
  return yaml_io::ReadTextFile(file, how_to_fix);
}

}  // namespace touchcal::limits
