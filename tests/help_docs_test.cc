// Issue 25, U11: every tool's --help agrees with docs/tools.md. Each tool
// has a section there; every flag of the tool is named in it (or in a doc
// that section links to); the usage line spells each flag as the flag list
// does; and every docs/ file the help cites exists.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kSource = TOUCHCAL_SOURCE_DIR;

std::vector<std::string> Tools() {
  std::vector<std::string> tools;
  for (const auto& e :
       fs::directory_iterator(fs::path(TOUCHCAL_BINARY_DIR) / "bin"))
    if (e.is_regular_file()) tools.push_back(e.path().filename().string());
  std::sort(tools.begin(), tools.end());
  return tools;
}

// The "## ..." section of docs/tools.md whose heading names the tool.
std::string ToolSection(const std::string& docs, const std::string& tool) {
  const std::regex heading("^## (.*)$", std::regex::multiline);
  for (auto it = std::sregex_iterator(docs.begin(), docs.end(), heading);
       it != std::sregex_iterator(); ++it) {
    const std::string title = (*it)[1];
    const std::regex word("(^|[ ,`])" + tool + "($|[ ,`])");
    if (!std::regex_search(title, word)) continue;
    const size_t begin = it->position(0);
    const size_t end = docs.find("\n## ", begin + 1);
    return docs.substr(
        begin, end == std::string::npos ? std::string::npos : end - begin);
  }
  return "";
}

// The docs/*.md files a text links to or names.
std::set<std::string> DocsNamed(const std::string& text) {
  std::set<std::string> out;
  const std::regex doc("(?:docs/)?([a-z0-9-]+\\.md)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), doc);
       it != std::sregex_iterator(); ++it)
    out.insert((*it)[1]);
  return out;
}

bool NamesFlag(const std::string& text, const std::string& flag) {
  std::string dashed = flag;
  std::replace(dashed.begin(), dashed.end(), '_', '-');
  for (const std::string& f : {flag, dashed}) {
    const std::regex named("--" + f + "([^a-z0-9_-]|$)");
    if (std::regex_search(text, named)) return true;
  }
  return false;
}

TEST(HelpDocs, EveryToolsHelpAgreesWithDocsTools) {
  const std::string docs = ReadText(kSource / "docs" / "tools.md");
  ASSERT_FALSE(docs.empty());
  const std::vector<std::string> tools = Tools();
  ASSERT_GE(tools.size(), 9u);
  for (const std::string& tool : tools) {
    SCOPED_TRACE(tool);
    TempDir dir;
    const RunResult r = RunTool(tool, {"--help"}, dir.path());
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string& help = r.out;
    // The flags the tool lists: "  --name (type, default ...)".
    std::set<std::string> flags;
    const std::regex listed("^  --([a-z0-9_]+) \\(", std::regex::multiline);
    for (auto it = std::sregex_iterator(help.begin(), help.end(), listed);
         it != std::sregex_iterator(); ++it)
      flags.insert((*it)[1]);
    ASSERT_FALSE(flags.empty()) << help;
    // The usage line spells each flag as the list does.
    const size_t usage_end = help.find("\n\n");
    const std::string usage = help.substr(0, usage_end);
    const std::regex used("--([a-zA-Z0-9_-]+)");
    for (auto it = std::sregex_iterator(usage.begin(), usage.end(), used);
         it != std::sregex_iterator(); ++it) {
      const std::string f = (*it)[1];
      EXPECT_TRUE(flags.count(f) || f == "help" || f == "version")
          << "usage spells --" << f << ", the flag list has no such flag";
    }
    // The tool's section, and every flag named there or in a doc it links.
    const std::string section = ToolSection(docs, tool);
    ASSERT_FALSE(section.empty())
        << "docs/tools.md has no \"## " << tool << "\" section";
    std::string linked = section;
    for (const std::string& d : DocsNamed(section))
      if (fs::exists(kSource / "docs" / d))
        linked += ReadText(kSource / "docs" / d);
    for (const std::string& f : flags)
      EXPECT_TRUE(NamesFlag(linked, f))
          << "--" << f << " is named neither in docs/tools.md's section nor "
          << "in the docs it links to";
    // Every doc the help cites exists.
    for (const std::string& d : DocsNamed(help))
      EXPECT_TRUE(fs::exists(kSource / "docs" / d)) << "help cites docs/" << d;
  }
}

}  // namespace
}  // namespace touchcal
