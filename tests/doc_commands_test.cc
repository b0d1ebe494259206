// The shell commands of the docs run: every ```sh block of
// docs/importers.md, docs/exports.md and docs/recording.md is run from the repository root with
// build/bin first on the PATH, each block as one `bash -e -o pipefail`
// script, with "/tmp/" replaced by a fresh temporary folder. A block fails
// the test when any command in it exits non-zero. Blocks that read
// ../shared/ (the real recordings beside the checkout) are skipped, with a
// message, only when that folder is missing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

struct ShellBlock {
  int line = 0;  // of the opening fence
  std::string text;
};

// The ```sh (or ```bash, ```shell) fenced blocks of a markdown file.
std::vector<ShellBlock> ShellBlocks(const fs::path& file) {
  std::ifstream in(file);
  std::vector<ShellBlock> blocks;
  std::string line;
  int number = 0;
  bool in_shell = false, in_other = false;
  while (std::getline(in, line)) {
    ++number;
    const bool fence = line.rfind("```", 0) == 0;
    if (in_shell) {
      if (fence) {
        in_shell = false;
      } else {
        blocks.back().text += line + "\n";
      }
    } else if (in_other) {
      if (fence) in_other = false;
    } else if (fence) {
      const std::string info = line.substr(3);
      if (info == "sh" || info == "bash" || info == "shell") {
        in_shell = true;
        blocks.push_back({number, ""});
      } else {
        in_other = true;
      }
    }
  }
  return blocks;
}

std::string ReplaceAll(std::string s, const std::string& from,
                       const std::string& to) {
  for (size_t at = 0; (at = s.find(from, at)) != std::string::npos;
       at += to.size()) {
    s.replace(at, from.size(), to);
  }
  return s;
}

std::string ReadAll(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(DocCommandsTest, ExtractsTheShellBlocks) {
  TempDir dir;
  const fs::path md = dir.path() / "a.md";
  std::ofstream(md) << "text\n```\nsynopsis --not-run\n```\n```sh\necho a \\\n"
                       "  b\n```\n```json\n{}\n```\n```bash\ntrue\n```\n";
  const std::vector<ShellBlock> blocks = ShellBlocks(md);
  ASSERT_EQ(blocks.size(), 2u);
  EXPECT_EQ(blocks[0].line, 5);
  EXPECT_EQ(blocks[0].text, "echo a \\\n  b\n");
  EXPECT_EQ(blocks[1].text, "true\n");
}

void RunBlocksOf(const std::string& doc, int expected_at_least) {
  const fs::path root = TOUCHCAL_SOURCE_DIR;
  const fs::path bin = fs::path(TOUCHCAL_BINARY_DIR) / "bin";
  const std::vector<ShellBlock> blocks = ShellBlocks(root / doc);
  // The docs keep their runnable examples as sh blocks.
  ASSERT_GE(static_cast<int>(blocks.size()), expected_at_least) << doc;
  const bool have_shared = fs::exists(root / "../shared/realdata");
  for (const ShellBlock& block : blocks) {
    const std::string where = doc + ":" + std::to_string(block.line);
    if (block.text.find("../shared/") != std::string::npos && !have_shared) {
      std::printf(
          "[  SKIPPED ] %s: needs ../shared/realdata, which is "
          "missing beside the checkout\n",
          where.c_str());
      continue;
    }
    TempDir dir;
    const fs::path script = dir.path() / "block.sh";
    const fs::path log = dir.path() / "log.txt";
    const fs::path out = dir.path() / "out";
    fs::create_directories(out);
    std::ofstream(script) << "cd '" << root.string() << "'\nexport PATH='"
                          << bin.string() << "':\"$PATH\"\n"
                          << ReplaceAll(block.text, "/tmp/",
                                        out.string() + "/");
    const int status = std::system(("bash -e -o pipefail " + script.string() +
                                    " >" + log.string() + " 2>&1 </dev/null")
                                       .c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    EXPECT_EQ(code, 0) << where << ": the block exits " << code << ":\n"
                       << block.text << "--- output:\n"
                       << ReadAll(log);
  }
}

TEST(DocCommandsTest, ImportersMd) { RunBlocksOf("docs/importers.md", 2); }

TEST(DocCommandsTest, ExportsMd) { RunBlocksOf("docs/exports.md", 1); }

TEST(DocCommandsTest, RecordingMd) {
#ifndef TOUCHCAL_HAVE_ROS
  GTEST_SKIP() << "built without ROS 1: no --format rosbag";
#endif
  RunBlocksOf("docs/recording.md", 1);
}

}  // namespace
}  // namespace touchcal
