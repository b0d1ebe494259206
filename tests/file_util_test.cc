// Atomic output, refusal to overwrite, paths that must stay inside a session
// folder, and outputs that must stay outside it.
#include "tests/test_util.h"
#include "touchcal/file_util.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "touchcal/errors.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;


std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> Names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(WriteFileAtomic, WritesAndLeavesNoTemporary) {
  TempDir dir;
  fs::create_directories(dir.path() / "a" / "b");
  const fs::path file = dir.path() / "a" / "b" / "out.yaml";
  const std::string content = std::string("x: 1\n") + std::string(100000, 'z');
  WriteFileAtomic(file, content, /*overwrite=*/false);
  EXPECT_EQ(ReadText(file), content);
  EXPECT_EQ(Names(file.parent_path()), std::vector<std::string>{"out.yaml"});
}

// A missing folder is refused, naming it, and nothing is created: a
// mistyped --output must not silently become a new tree of folders.
TEST(WriteFileAtomic, RefusesAMissingFolder) {
  TempDir dir;
  const fs::path file = dir.path() / "a" / "b" / "out.yaml";
  try {
    WriteFileAtomic(file, "x", /*overwrite=*/true);
    ADD_FAILURE() << "no error";
  } catch (const OutputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'" + (dir.path() / "a" / "b").string() + "'"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("does not exist"), std::string::npos) << what;
  }
  EXPECT_TRUE(Names(dir.path()).empty());
  EXPECT_THROW(CheckOutputFolderExists(file), OutputError);
  EXPECT_NO_THROW(CheckOutputFolderExists(dir.path() / "new-session"));
  EXPECT_NO_THROW(CheckOutputFolderExists("bare-name.yaml"));
}

TEST(WriteFileAtomic, OverwriteReplaces) {
  TempDir dir;
  const fs::path file = dir.path() / "out.yaml";
  WriteFileAtomic(file, "old", false);
  WriteFileAtomic(file, "new", true);
  EXPECT_EQ(ReadText(file), "new");
  EXPECT_EQ(Names(dir.path()), std::vector<std::string>{"out.yaml"});
}

TEST(WriteFileAtomic, RefusesExistingFileWithoutOverwrite) {
  TempDir dir;
  const fs::path file = dir.path() / "out.yaml";
  WriteFileAtomic(file, "old", false);
  try {
    WriteFileAtomic(file, "new", false);
    ADD_FAILURE() << "no error";
  } catch (const OutputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find("--force"), std::string::npos) << message;
  }
  EXPECT_EQ(ReadText(file), "old");
  EXPECT_EQ(Names(dir.path()), std::vector<std::string>{"out.yaml"});
}

TEST(WriteFileAtomic, RefusesDanglingSymlinkWithoutOverwrite) {
  // An existing name is an existing output, even if it points nowhere.
  TempDir dir;
  const fs::path link = dir.path() / "out.yaml";
  fs::create_symlink(dir.path() / "nowhere", link);
  EXPECT_THROW(WriteFileAtomic(link, "x", false), OutputError);
  EXPECT_FALSE(fs::exists(dir.path() / "nowhere"));
}

TEST(WriteFileAtomic, FolderOrImpossiblePathIsAnOutputError) {
  TempDir dir;
  EXPECT_THROW(WriteFileAtomic(dir.path(), "x", true), OutputError);
  const fs::path file = dir.path() / "plain";
  WriteFileAtomic(file, "x", false);
  // A parent that is a regular file cannot be created.
  try {
    WriteFileAtomic(file / "out.yaml", "y", true);
    ADD_FAILURE() << "no error";
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find("plain"), std::string::npos);
  }
  EXPECT_EQ(Names(dir.path()), std::vector<std::string>{"plain"});
  EXPECT_THROW(WriteFileAtomic("", "x", true), OutputError);
}

TEST(ResolveInsideSession, AcceptsPathsInsideTheFolder) {
  TempDir dir;
  EXPECT_EQ(ResolveInsideSession(dir.path(), "color/000.png", "s.yaml", "f"),
            dir.path() / "color/000.png");
  EXPECT_EQ(ResolveInsideSession(dir.path(), "./a/../b.png", "s.yaml", "f"),
            dir.path() / "b.png");
  // A symbolic link that stays inside is fine.
  fs::create_directories(dir.path() / "real");
  fs::create_directory_symlink(dir.path() / "real", dir.path() / "alias");
  EXPECT_NO_THROW(
      ResolveInsideSession(dir.path(), "alias/x.png", "s.yaml", "f"));
}

void ExpectRejected(const fs::path& dir, const std::string& relative,
                    const std::string& part) {
  try {
    ResolveInsideSession(dir, relative, "session.yaml", "views[2].color");
    ADD_FAILURE() << "accepted '" << relative << "'";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "session.yaml");
    EXPECT_EQ(e.field(), "views[2].color");
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
        << "'" << part << "' not in: " << e.what();
  }
}

TEST(ResolveInsideSession, RejectsPathsLeavingTheFolder) {
  TempDir dir;
  ExpectRejected(dir.path(), "", "empty");
  ExpectRejected(dir.path(), "/etc/passwd", "absolute");
  ExpectRejected(dir.path(), "../x.png", "leaves the session folder");
  ExpectRejected(dir.path(), "a/../../x.png", "leaves the session folder");
  ExpectRejected(dir.path(), ".", "folder itself");
  ExpectRejected(dir.path(), std::string("a\0b", 3), "NUL");
  TempDir outside;
  fs::create_directory_symlink(outside.path(), dir.path() / "out");
  ExpectRejected(dir.path(), "out/x.png", "symbolic link");
  fs::create_symlink("../../etc/passwd", dir.path() / "evil.png");
  ExpectRejected(dir.path(), "evil.png", "symbolic link");
}

TEST(CheckOutputOutsideSession, InsideIsRefused) {
  TempDir root;
  const fs::path session = root.path() / "session";
  fs::create_directories(session / "color");
  for (const fs::path& inside :
       {session / "result.yaml", session / "color" / "r.yaml",
        session / "new" / "deeper" / "r.yaml", session,
        session / ".." / "session" / "r.yaml"}) {
    EXPECT_THROW(CheckOutputOutsideSession(inside, session), OutputError)
        << inside;
  }
  // Through a symbolic link into the session.
  fs::create_directory_symlink(session, root.path() / "link");
  EXPECT_THROW(
      CheckOutputOutsideSession(root.path() / "link" / "r.yaml", session),
      OutputError);
}

TEST(CheckOutputOutsideSession, OutsideIsAllowed) {
  TempDir root;
  const fs::path session = root.path() / "session";
  fs::create_directories(session);
  // "session2" shares a prefix of characters but not of path components.
  EXPECT_NO_THROW(
      CheckOutputOutsideSession(root.path() / "session2" / "r.yaml", session));
  EXPECT_NO_THROW(CheckOutputOutsideSession(root.path() / "r.yaml", session));
  EXPECT_FALSE(IsInsideFolder(root.path(), session));
  EXPECT_TRUE(IsInsideFolder(session / "x", session));
}

TEST(CheckOutputOutsideSession, RelativePathsAreResolved) {
  TempDir root;
  const fs::path session = root.path() / "session";
  fs::create_directories(session);
  const fs::path cwd = fs::current_path();
  fs::current_path(session);
  EXPECT_THROW(CheckOutputOutsideSession("r.yaml", "."), OutputError);
  EXPECT_THROW(CheckOutputOutsideSession("r.yaml", session), OutputError);
  EXPECT_NO_THROW(CheckOutputOutsideSession("../r.yaml", "."));
  fs::current_path(cwd);
}

}  // namespace
}  // namespace touchcal
