// docs/accuracy.md is up to date: scripts/update-accuracy-docs regenerates
// the bundled-dataset tables (compare-calibrations --truth on every
// bundled dataset) into a temporary copy of the doc, which must equal the
// committed doc byte for byte. A stale doc fails with the diff; rerun
// scripts/update-accuracy-docs and commit docs/accuracy.md.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/test_util.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs the script on doc; returns its exit status, its output in *log.
int Regenerate(const fs::path& doc, const fs::path& log) {
  const std::string command =
      std::string("DOC='") + doc.string() +
      "' BUILD_DIR='" TOUCHCAL_BINARY_DIR "' '" + TOUCHCAL_SOURCE_DIR +
      "/scripts/update-accuracy-docs' >'" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(AccuracyDocsTest, GeneratedTablesAreUpToDate) {
  const fs::path compare = TOUCHCAL_BINARY_DIR "/bin/compare-calibrations";
  if (!fs::exists(compare)) GTEST_SKIP() << compare << " not built";
  const fs::path doc = fs::path(TOUCHCAL_SOURCE_DIR) / "docs/accuracy.md";
  const std::string committed = ReadAll(doc);
  TempDir dir;
  // A copy whose generated tables are emptied: the script must fill them
  // in again, so equality below cannot come from an untouched copy.
  std::string emptied = committed;
  const std::string open = "<!-- generated: ", close = "<!-- end generated -->";
  int blocks = 0;
  for (size_t at = 0; (at = emptied.find(open, at)) != std::string::npos;) {
    const size_t body = emptied.find("-->\n", at) + 4;
    const size_t end = emptied.find(close, body);
    ASSERT_NE(end, std::string::npos);
    emptied.erase(body, end - body);
    at = body;
    ++blocks;
  }
  EXPECT_GE(blocks, 3) << "docs/accuracy.md lost its generated markers";
  const fs::path copy = dir.path() / "accuracy.md";
  std::ofstream(copy) << emptied;
  const fs::path log = dir.path() / "log.txt";
  ASSERT_EQ(Regenerate(copy, log), 0) << ReadAll(log);
  const std::string regenerated = ReadAll(copy);
  if (regenerated != committed) {
    const std::string diff_log = (dir.path() / "diff.txt").string();
    std::system(("diff -u '" + doc.string() + "' '" + copy.string() + "' >'" +
                 diff_log + "'")
                    .c_str());
    ADD_FAILURE() << "docs/accuracy.md is stale: run "
                     "scripts/update-accuracy-docs and commit it. Diff:\n"
                  << ReadAll(diff_log);
  }
  // Markers of a dataset that does not exist are refused.
  std::ofstream(copy) << "<!-- generated: no-such-dataset -->\n"
                      << close << "\n"
                      << committed;
  EXPECT_NE(Regenerate(copy, log), 0);
  EXPECT_NE(ReadAll(log).find("no-such-dataset"), std::string::npos)
      << ReadAll(log);
}

}  // namespace
}  // namespace touchcal
