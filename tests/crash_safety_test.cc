// Outputs under kill -9, a full disk and --force (issue 18, D3-D8): every
// output path is the complete new output or exactly the old one, --force
// replaces only what touchcal wrote and only regular files, and temporaries
// of killed runs are cleaned by the next run.
//
// Kills: strace injects SIGKILL at the N-th rename-family system call
// (skipped with a message when strace is missing). Full disks: a small tmpfs
// (needs root; skipped otherwise), unmounted in TearDown.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(TOUCHCAL_BINARY_DIR) / "bin";
const fs::path kSource = TOUCHCAL_SOURCE_DIR;
const fs::path kDataset = kSource / "datasets" / "paper-fixed-camera";
const fs::path kVisp =
    kSource / ".." / "shared" / "realdata" / "visp-eye-in-hand";

// Every entry under dir (relative path -> content; "dir" for folders,
// "link:" + target for symbolic links).
using Tree = std::map<std::string, std::string>;
Tree ReadTree(const fs::path& dir) {
  Tree tree;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dir, ec))) return tree;
  if (!fs::is_directory(fs::symlink_status(dir, ec))) {
    tree[""] = ReadText(dir);
    return tree;
  }
  tree["."] = "dir";
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_symlink()) {
      tree[rel] = "link:" + fs::read_symlink(e.path()).string();
    } else if (e.is_regular_file()) {
      tree[rel] = ReadText(e.path());
    } else {
      tree[rel] = "dir";
    }
  }
  return tree;
}

// Hidden entries of touchcal's temporaries in dir.
std::vector<std::string> Temporaries(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (IsTouchcalTemporaryName(name)) found.push_back(name);
  }
  return found;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

RunResult Tool(const std::string& tool, std::vector<std::string> args,
               const fs::path& scratch) {
  args.insert(args.begin(), (kBin / tool).string());
  return RunCommand(args, scratch);
}

const char* kStrace = "/usr/bin/strace";

// The tool, killed by strace at its n-th rename/renameat/renameat2 call
// (before the call runs).
RunResult ToolKilledAtRename(const std::string& tool,
                             std::vector<std::string> args, int n,
                             const fs::path& scratch) {
  const std::string calls = "rename,renameat,renameat2";
  std::vector<std::string> argv = {
      kStrace, "-f", "-qq", "-o", "/dev/null", "-e", "trace=" + calls, "-e",
      "inject=" + calls + ":signal=SIGKILL:when=" + std::to_string(n),
      // LeakSanitizer needs ptrace, which strace holds: no leak check in
      // the traced tool (the sanitizer build; ignored otherwise).
      "-E", "ASAN_OPTIONS=detect_leaks=0", (kBin / tool).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, scratch);
}

// Replaces dir by the tree (as ReadTree gave it).
void RestoreTree(const fs::path& dir, const Tree& tree) {
  fs::remove_all(dir);
  if (tree.empty()) return;
  for (const auto& [rel, content] : tree) {
    const fs::path p = rel == "." ? dir : dir / rel;
    if (content == "dir") {
      fs::create_directories(p);
    } else {
      fs::create_directories(p.parent_path());
      WriteText(p, content);
    }
  }
}

class CrashSafetyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = tmp_.path();
    scratch_ = root_ / "scratch";
    out_ = root_ / "out";
    fs::create_directories(scratch_);
    fs::create_directories(out_);
  }
  void TearDown() override {
    for (const fs::path& m : mounts_) ::umount2(m.c_str(), MNT_DETACH);
  }
  // A tmpfs of the given size at a new folder; false (and the reason in
  // *why) when it cannot be mounted.
  bool MountTmpfs(const fs::path& dir, size_t bytes, std::string* why) {
    if (::geteuid() != 0) {
      *why = "not root: cannot mount a small tmpfs for the full-disk test";
      return false;
    }
    fs::create_directories(dir);
    const std::string opts = "size=" + std::to_string(bytes);
    if (::mount("none", dir.c_str(), "tmpfs", 0, opts.c_str()) != 0) {
      *why = std::string("mount -t tmpfs failed: ") + std::strerror(errno);
      return false;
    }
    mounts_.push_back(dir);
    return true;
  }
  std::vector<std::string> ImportArgs(const fs::path& output,
                                      const std::string& name) {
    return {"--format", "visp",         "--mount",  "camera-on-arm",
            "--input",  kVisp.string(), "--output", output.string(),
            "--name",   name,           "--quiet"};
  }
  std::vector<std::string> SimArgs(const fs::path& output, int views,
                                   int seed) {
    return {"--scenario",    "paper-fixed-camera",
            "--seed",        std::to_string(seed),
            "--num_views",   std::to_string(views),
            "--supersample", "1",
            "--output",      output.string()};
  }

  TempDir tmp_;
  fs::path root_, scratch_, out_;
  std::vector<fs::path> mounts_;
};

// D3 (import) and D7 (simulate): killed at every rename of a --force run,
// the output is the old folder or the complete new one; the next run leaves
// no temporary.
void CheckKilledAtEveryRename(const std::string& tool,
                              const std::vector<std::string>& args,
                              const fs::path& output, const Tree& old_tree,
                              const Tree& new_tree, const fs::path& scratch) {
  int kills = 0;
  for (int n = 1; n <= 200; ++n) {
    RestoreTree(output, old_tree);
    const RunResult r = ToolKilledAtRename(tool, args, n, scratch);
    if (r.code == 0) break;  // fewer than n renames: nothing left to kill
    ASSERT_EQ(r.code, 128 + SIGKILL) << "rename " << n << ": " << r.err;
    ++kills;
    const Tree now = ReadTree(output);
    ASSERT_TRUE(now == old_tree || now == new_tree)
        << tool << " killed at rename " << n << " left " << output
        << (now.empty() ? " missing" : " neither old nor new") << " ("
        << now.size() << " entries; old " << old_tree.size() << ", new "
        << new_tree.size() << ")";
    const RunResult again = Tool(tool, args, scratch);
    ASSERT_EQ(again.code, 0) << again.err;
    EXPECT_TRUE(ReadTree(output) == new_tree) << "changed: " << output;
    EXPECT_EQ(Join(Temporaries(output.parent_path())), "")
        << "after the run that followed a kill at rename " << n;
  }
  EXPECT_GE(kills, 1);
}

TEST_F(CrashSafetyTest, ImportForceKilledAtEveryRenameKeepsASession) {
  if (!fs::exists(kStrace)) GTEST_SKIP() << "strace not installed";
  ASSERT_TRUE(fs::is_directory(kVisp)) << kVisp;
  const fs::path sess = out_ / "sess";
  ASSERT_EQ(Tool("import-session", ImportArgs(sess, "new"), scratch_).code, 0);
  const Tree new_tree = ReadTree(sess);
  fs::remove_all(sess);
  ASSERT_EQ(Tool("import-session", ImportArgs(sess, "old"), scratch_).code, 0);
  const Tree old_tree = ReadTree(sess);
  ASSERT_NE(old_tree, new_tree);
  std::vector<std::string> args = ImportArgs(sess, "new");
  args.push_back("--force");
  CheckKilledAtEveryRename("import-session", args, sess, old_tree, new_tree,
                           scratch_);
}

TEST_F(CrashSafetyTest, SimulateForceKilledAtEveryRenameKeepsASession) {
  if (!fs::exists(kStrace)) GTEST_SKIP() << "strace not installed";
  const fs::path sim = out_ / "sim";
  ASSERT_EQ(Tool("simulate-session", SimArgs(sim, 1, 2), scratch_).code, 0);
  const Tree new_tree = ReadTree(sim);
  fs::remove_all(sim);
  ASSERT_EQ(Tool("simulate-session", SimArgs(sim, 1, 1), scratch_).code, 0);
  const Tree old_tree = ReadTree(sim);
  ASSERT_NE(old_tree, new_tree);
  std::vector<std::string> args = SimArgs(sim, 1, 2);
  args.push_back("--force");
  CheckKilledAtEveryRename("simulate-session", args, sim, old_tree, new_tree,
                           scratch_);
}

// D4: --force replaces only a folder that touchcal wrote.
TEST_F(CrashSafetyTest, ForceReplacesOnlyAFolderTouchcalWrote) {
  // Not a session: a session.yaml of someone else's, and a thesis.
  const fs::path precious = out_ / "precious";
  fs::create_directories(precious / "thesis");
  WriteText(precious / "session.yaml", "title: my thesis\n");
  WriteText(precious / "thesis" / "chapter1.tex", "\\chapter{One}\n");
  const Tree precious_tree = ReadTree(precious);
  std::vector<std::string> args = ImportArgs(precious, "x");
  args.push_back("--force");
  RunResult r = Tool("import-session", args, scratch_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("session.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not a touchcal session"), std::string::npos) << r.err;
  EXPECT_TRUE(ReadTree(precious) == precious_tree) << "changed: " << precious;
  std::vector<std::string> sim_args = SimArgs(precious, 1, 1);
  sim_args.push_back("--force");
  r = Tool("simulate-session", sim_args, scratch_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_TRUE(ReadTree(precious) == precious_tree) << "changed: " << precious;

  // A real session with something else in it: refused, naming it.
  const fs::path sess = out_ / "sess";
  ASSERT_EQ(Tool("import-session", ImportArgs(sess, "a"), scratch_).code, 0);
  fs::create_directories(sess / "thesis");
  WriteText(sess / "thesis" / "chapter1.tex", "\\chapter{One}\n");
  WriteText(sess / "color" / "notes.txt", "lab notes\n");
  const Tree sess_tree = ReadTree(sess);
  args = ImportArgs(sess, "b");
  args.push_back("--force");
  r = Tool("import-session", args, scratch_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("thesis/"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("color/notes.txt"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("would be lost"), std::string::npos) << r.err;
  EXPECT_TRUE(ReadTree(sess) == sess_tree) << "changed: " << sess;

  // What touchcal wrote is replaced.
  fs::remove_all(sess / "thesis");
  fs::remove(sess / "color" / "notes.txt");
  WriteText(sess / "ground_truth.yaml", "format: x\n");
  r = Tool("import-session", args, scratch_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(ReadText(sess / "session.yaml").find("name: b"), std::string::npos);
  EXPECT_FALSE(fs::exists(sess / "ground_truth.yaml"));
}

// D5: a symbolic link, FIFO or device is never replaced; "-" is stdout.
TEST_F(CrashSafetyTest, ForceNeverReplacesANonRegularTarget) {
  const fs::path real = out_ / "real.yaml";
  WriteText(real, "keep\n");
  const fs::path link = out_ / "link.yaml";
  fs::create_symlink("real.yaml", link);
  const fs::path fifo = out_ / "fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  std::vector<std::pair<fs::path, fs::file_type>> targets = {
      {link, fs::file_type::symlink}, {fifo, fs::file_type::fifo}};
  const fs::path dev = out_ / "null.yaml";
  if (::geteuid() == 0 &&
      ::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    targets.emplace_back(dev, fs::file_type::character);
  } else {
    std::cerr << "[ NOTE ] not root: the device-node case is not tested\n";
  }
  for (const auto& [target, type] : targets) {
    const RunResult r = Tool("refine-calibration",
                             {"--session", kDataset.string(), "--output",
                              target.string(), "--force", "--quiet"},
                             scratch_);
    EXPECT_EQ(r.code, 2) << target << ": " << r.err;
    EXPECT_NE(r.err.find("replaces only regular files"), std::string::npos)
        << r.err;
    EXPECT_EQ(fs::symlink_status(target).type(), type) << target;
    // The library refuses it too.
    EXPECT_THROW(WriteFileAtomic(target, "x\n", true), OutputError) << target;
    EXPECT_EQ(fs::symlink_status(target).type(), type) << target;
  }
  EXPECT_EQ(ReadText(real), "keep\n");
  EXPECT_EQ(Join(Temporaries(out_)), "");

  // "-" is stdout.
  const RunResult r =
      Tool("refine-calibration",
           {"--session", kDataset.string(), "--output", "-", "--quiet"}, out_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("touchcal-calibration/1"), std::string::npos);
  EXPECT_FALSE(fs::exists(out_ / "-"));
}

// D6: on a full disk, neither the page nor the PNG lands.
TEST_F(CrashSafetyTest, ReportOnAFullDiskLeavesNeitherFile) {
  const fs::path cal = root_ / "cal.yaml";
  ASSERT_EQ(Tool("refine-calibration",
                 {"--session", kDataset.string(), "--output", cal.string(),
                  "--quiet"},
                 scratch_)
                .code,
            0);
  auto report = [&](const fs::path& html) {
    return Tool("uncertainty-report",
                {"--session", kDataset.string(), "--calibration", cal.string(),
                 "--output", html.string(), "--advice=false"},
                scratch_);
  };
  const fs::path sized = out_ / "report.html";
  ASSERT_EQ(report(sized).code, 0);
  const size_t png = fs::file_size(out_ / "report.png");
  const size_t html = fs::file_size(sized);
  ASSERT_GT(html, 3 * 4096u);
  // Room for the PNG and half the page.
  const size_t page = 4096;
  const size_t size = ((png + html / 2) / page + 1) * page;
  const fs::path full = root_ / "full";
  std::string why;
  if (!MountTmpfs(full, size, &why)) GTEST_SKIP() << why;
  const RunResult r = report(full / "report.html");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("No space left"), std::string::npos) << r.err;
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(full)) {
    left.push_back(e.path().filename().string());
  }
  EXPECT_EQ(Join(left), "");
  // A rerun (with room now) is not refused.
  ASSERT_EQ(::umount2(full.c_str(), MNT_DETACH), 0);
  mounts_.clear();
  ASSERT_TRUE(MountTmpfs(full, 4 * (png + html), &why)) << why;
  const RunResult again = report(full / "report.html");
  EXPECT_EQ(again.code, 0) << again.err;
  // (The page holds the time it was made.)
  EXPECT_NE(ReadText(full / "report.html").find("</html>"), std::string::npos);
  EXPECT_TRUE(ReadText(full / "report.png") == ReadText(out_ / "report.png"));
}

// D7: on a full disk, simulate-session --force keeps the old session.
TEST_F(CrashSafetyTest, SimulateForceOnAFullDiskKeepsTheOldSession) {
  const fs::path probe = out_ / "probe";
  ASSERT_EQ(Tool("simulate-session", SimArgs(probe, 1, 1), scratch_).code, 0);
  size_t one_view = 0;
  for (const auto& e : fs::recursive_directory_iterator(probe)) {
    if (e.is_regular_file()) one_view += ((e.file_size() + 4095) / 4096) * 4096;
  }
  // Room for the old one-view session and a little more: not for three
  // views, even with the old session deleted.
  const fs::path full = root_ / "full";
  std::string why;
  if (!MountTmpfs(full, one_view * 2, &why)) GTEST_SKIP() << why;
  const fs::path sim = full / "sim";
  fs::copy(probe, sim, fs::copy_options::recursive);
  const Tree old_tree = ReadTree(sim);
  std::vector<std::string> args = SimArgs(sim, 3, 2);
  args.push_back("--force");
  const RunResult r = Tool("simulate-session", args, scratch_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("No space left"), std::string::npos) << r.err;
  EXPECT_TRUE(ReadTree(sim) == old_tree) << "the old session was changed";
  EXPECT_EQ(Join(Temporaries(full)), "");
}

// D8: temporaries of dead processes are removed by the next run into the
// folder; those of live processes and other hidden files are kept; an old
// folder moved aside by a killed swap is put back.
TEST_F(CrashSafetyTest, StaleTemporariesOfDeadProcessesAreCleaned) {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const std::string dead = std::to_string(child);
  const std::string live = std::to_string(::getpid());
  WriteText(out_ / (".cal.yaml.tmp." + dead + ".0"), "");
  WriteText(out_ / (".report.png.tmp." + dead + ".7"), "half a png");
  fs::create_directories(out_ / (".sess.import-tmp." + dead + ".0") / "color");
  WriteText(out_ / (".sess.import-tmp." + dead + ".0") / "color" / "000.png",
            "x");
  fs::create_directories(out_ / (".sim.sim-tmp." + dead + ".1"));
  // The old session of a swap that died half-way: "kept" is missing.
  fs::create_directories(out_ / (".kept.import-old." + dead + ".0"));
  WriteText(out_ / (".kept.import-old." + dead + ".0") / "session.yaml", "k");
  // Kept: a live process's, a user's hidden files.
  WriteText(out_ / (".cal.yaml.tmp." + live + ".0"), "mine");
  WriteText(out_ / ".notes", "user");
  WriteText(out_ / (".x.tmp.abc.0"), "user");
  const RunResult r = Tool("refine-calibration",
                           {"--session", kDataset.string(), "--output",
                            (out_ / "cal.yaml").string(), "--quiet"},
                           scratch_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Join(Temporaries(out_)), ".cal.yaml.tmp." + live + ".0");
  EXPECT_TRUE(fs::exists(out_ / ".notes"));
  EXPECT_TRUE(fs::exists(out_ / ".x.tmp.abc.0"));
  EXPECT_EQ(ReadText(out_ / "kept" / "session.yaml"), "k");
  EXPECT_TRUE(fs::exists(out_ / "cal.yaml"));
}

}  // namespace
}  // namespace touchcal
