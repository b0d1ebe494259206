#include "touchcal/file_util.h"

#include <fcntl.h>
#include <linux/fs.h>  // RENAME_EXCHANGE, RENAME_NOREPLACE
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <set>
#include <system_error>
#include <vector>

#include "touchcal/errors.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// Absolute path with symbolic links resolved as far as the path exists.
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p.empty() ? fs::path(".") : p, ec);
  if (ec) return p.lexically_normal();
  fs::path canon = fs::weakly_canonical(abs, ec);
  if (ec) return abs.lexically_normal();
  return canon.lexically_normal();
}

// Removes a trailing empty component ("a/b/" -> "a/b") so that prefix tests
// compare real components.
fs::path StripTrailingSeparator(const fs::path& p) {
  if (!p.empty() && p.filename().empty() && p.has_parent_path() &&
      p != p.root_path()) {
    return p.parent_path();
  }
  return p;
}

// Writes all of content to fd; false with errno set on failure.
bool WriteAll(int fd, const std::string& content) {
  const char* data = content.data();
  size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  return true;
}

[[noreturn]] void ThrowOutput(const fs::path& path, const std::string& what,
                              int err) {
  throw OutputError(Quoted(path) + ": " + what +
                    (err != 0 ? std::string(": ") + std::strerror(err) : ""));
}

}  // namespace

bool IsInsideFolder(const fs::path& path, const fs::path& folder) {
  const fs::path p = StripTrailingSeparator(Resolved(path));
  const fs::path f = StripTrailingSeparator(Resolved(folder));
  auto pi = p.begin();
  for (auto fi = f.begin(); fi != f.end(); ++fi, ++pi) {
    if (pi == p.end() || *pi != *fi) return false;
  }
  return true;
}

void CheckOutputOutsideSession(const fs::path& output,
                               const fs::path& session_dir) {
  if (IsInsideFolder(output, session_dir)) {
    throw OutputError(
        Quoted(output) + ": is inside the session folder " +
        Quoted(session_dir) +
        "; touchcal never writes into a recording. Choose an output path "
        "outside the session folder.");
  }
}

fs::path ResolveInsideSession(const fs::path& session_dir,
                              const std::string& relative,
                              const std::string& file_for_errors,
                              const std::string& field) {
  const std::string how =
      "; write it relative to the folder of session.yaml, e.g. "
      "color/000.png";
  if (relative.empty()) {
    throw InputError(file_for_errors, field, "is an empty path" + how);
  }
  if (relative.find('\0') != std::string::npos) {
    throw InputError(file_for_errors, field,
                     "contains a NUL character; expected a plain path" + how);
  }
  const fs::path rel(relative);
  if (rel.is_absolute() || rel.has_root_directory() || rel.has_root_name()) {
    throw InputError(file_for_errors, field,
                     "'" + relative +
                         "' is an absolute path; paths must stay inside the "
                         "session folder so that it can be moved" +
                         how);
  }
  const fs::path normal = rel.lexically_normal();
  if (normal.empty() || normal == "." || normal == "./") {
    throw InputError(file_for_errors, field,
                     "'" + relative +
                         "' names the session folder itself; expected a "
                         "file" +
                         how);
  }
  if (*normal.begin() == "..") {
    throw InputError(file_for_errors, field,
                     "'" + relative +
                         "' leaves the session folder; every file of a "
                         "session must be inside its folder" +
                         how);
  }
  const fs::path base = session_dir.empty() ? fs::path(".") : session_dir;
  const fs::path full = base / normal;
  if (!IsInsideFolder(full, base)) {
    throw InputError(file_for_errors, field,
                     "'" + relative +
                         "' leads outside the session folder through a "
                         "symbolic link; copy the file into the session "
                         "folder instead");
  }
  return full;
}

void CheckOutputFolderExists(const fs::path& output) {
  const fs::path parent =
      output.has_parent_path() ? output.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::is_directory(parent, ec)) return;
  if (fs::exists(parent, ec)) {
    throw OutputError(Quoted(output) + ": " + Quoted(parent) +
                      " is not a folder; choose an output in an existing "
                      "folder");
  }
  throw OutputError(Quoted(output) + ": the folder " + Quoted(parent) +
                    " does not exist; touchcal does not create it (a "
                    "mistyped path would silently become a new tree). "
                    "Create it first, or choose an existing folder.");
}

namespace {

std::string KindOfNode(const fs::file_status& st) {
  switch (st.type()) {
    case fs::file_type::symlink:
      return "a symbolic link";
    case fs::file_type::directory:
      return "a folder";
    case fs::file_type::fifo:
      return "a FIFO (named pipe)";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::socket:
      return "a socket";
    default:
      return "not a regular file";
  }
}

// True when process pid may still be running (or belongs to someone else).
bool ProcessAlive(long pid) {
  if (pid <= 0) return true;  // not ours to judge
  if (pid == static_cast<long>(::getpid())) return true;
  if (::kill(static_cast<pid_t>(pid), 0) == 0) return true;
  return errno != ESRCH;
}

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(),
                                   [](char c) { return c >= '0' && c <= '9'; });
}

// Parses ".NAME.KIND.PID.N"; KIND is "tmp" or "<word>-tmp" / "<word>-old".
struct TemporaryName {
  std::string name;  // the output's file name
  std::string kind;
  long pid = 0;
};

bool ParseTemporaryName(const std::string& file, TemporaryName* out) {
  if (file.size() < 2 || file[0] != '.') return false;
  const size_t dot_n = file.rfind('.');
  if (dot_n == std::string::npos || dot_n == 0) return false;
  const size_t dot_pid = file.rfind('.', dot_n - 1);
  if (dot_pid == std::string::npos || dot_pid == 0) return false;
  const size_t dot_kind = file.rfind('.', dot_pid - 1);
  if (dot_kind == std::string::npos || dot_kind <= 1) return false;
  const std::string n = file.substr(dot_n + 1);
  const std::string pid = file.substr(dot_pid + 1, dot_n - dot_pid - 1);
  const std::string kind = file.substr(dot_kind + 1, dot_pid - dot_kind - 1);
  if (!AllDigits(n) || !AllDigits(pid) || pid.size() > 9) return false;
  const bool is_tmp = kind == "tmp";
  const bool is_folder_kind =
      kind.size() > 4 &&
      (kind.compare(kind.size() - 4, 4, "-tmp") == 0 ||
       kind.compare(kind.size() - 4, 4, "-old") == 0) &&
      std::all_of(kind.begin(), kind.end() - 4,
                  [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; });
  if (!is_tmp && !is_folder_kind) return false;
  if (out) {
    out->name = file.substr(1, dot_kind - 1);
    out->kind = kind;
    out->pid = std::stol(pid);
  }
  return true;
}

std::atomic<unsigned> g_temp_counter{0};

std::string UniqueSuffix() {
  return "." + std::to_string(::getpid()) + "." +
         std::to_string(g_temp_counter++);
}

fs::path ParentOf(const fs::path& path) {
  return path.has_parent_path() ? path.parent_path() : fs::path(".");
}

void SyncFolder(const fs::path& folder) {
  const int dir_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

// The checks of WriteFileAtomic before anything is written.
void CheckFileTarget(const fs::path& path, bool overwrite) {
  if (path.empty()) throw OutputError("output path is empty");
  if (path.filename().empty() || path.filename() == "." ||
      path.filename() == "..") {
    ThrowOutput(path, "expected a file name, not a folder", 0);
  }
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    ThrowOutput(path, "is a folder; expected a file name", 0);
  }
  const bool exists = fs::exists(fs::symlink_status(path, ec));
  if (exists && !overwrite) {
    ThrowOutput(path, "already exists; use --force to overwrite it", 0);
  }
  CheckRegularFileOrAbsent(path);
  CheckOutputFolderExists(path);
}

// Writes content to a new temporary file beside path; returns its name.
// On failure nothing is left and an OutputError names path.
fs::path WriteTemporary(const fs::path& path, const std::string& content) {
  const fs::path parent = ParentOf(path);
  // Temporary file beside the target, so that rename() stays on one file
  // system and is atomic. O_EXCL: never reuse someone else's file.
  fs::path tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    tmp = parent / ("." + path.filename().string() + ".tmp" + UniqueSuffix());
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) {
      ThrowOutput(path, "cannot create a temporary file in " + Quoted(parent),
                  errno);
    }
  }
  if (fd < 0) ThrowOutput(path, "cannot create a temporary file", EEXIST);
  auto fail = [&](const std::string& what, int err) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    ThrowOutput(path, what, err);
  };
  if (!WriteAll(fd, content)) fail("cannot write", errno);
  if (::fsync(fd) != 0 && errno != EINVAL) fail("cannot flush", errno);
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) fail("cannot close", errno);
  return tmp;
}

}  // namespace

void CheckRegularFileOrAbsent(const fs::path& path) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(path, ec);
  if (ec || !fs::exists(st) || fs::is_regular_file(st)) return;
  std::string what = "is " + KindOfNode(st) +
                     "; touchcal replaces only regular files, even with "
                     "--force";
  if (!fs::is_directory(st)) {
    what += " (to write to stdout, leave out --output or give --output -)";
  }
  ThrowOutput(path, what, 0);
}

bool IsTouchcalTemporaryName(const std::string& name) {
  return ParseTemporaryName(name, nullptr);
}

int CleanStaleTemporaries(const fs::path& folder) {
  static std::mutex mutex;
  static std::set<std::string> cleaned;
  const fs::path dir = StripTrailingSeparator(Resolved(folder));
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!cleaned.insert(dir.string()).second) return 0;
  }
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  if (ec) return 0;
  std::vector<std::pair<fs::path, TemporaryName>> stale;
  for (; it != end; it.increment(ec)) {
    if (ec) break;
    TemporaryName t;
    const std::string file = it->path().filename().string();
    if (!ParseTemporaryName(file, &t) || ProcessAlive(t.pid)) continue;
    stale.emplace_back(it->path(), t);
  }
  int count = 0;
  for (const auto& [path, t] : stale) {
    const fs::path original = dir / t.name;
    const bool is_old =
        t.kind.size() > 4 && t.kind.compare(t.kind.size() - 4, 4, "-old") == 0;
    if (is_old && fs::is_directory(fs::symlink_status(path, ec)) &&
        !fs::exists(fs::symlink_status(original, ec))) {
      // The run died between moving the old folder away and moving the new
      // one in: put the old one back.
      if (::rename(path.c_str(), original.c_str()) == 0) {
        ++count;
        continue;
      }
    }
    if (fs::is_directory(fs::symlink_status(path, ec))) {
      if (fs::remove_all(path, ec) > 0 && !ec) ++count;
    } else if (::unlink(path.c_str()) == 0) {
      ++count;
    }
  }
  if (count > 0) SyncFolder(dir);
  return count;
}

void WriteFileAtomic(const fs::path& path, const std::string& content,
                     bool overwrite) {
  WriteFilesAtomic({{path, content}}, overwrite);
}

void WriteFilesAtomic(
    const std::vector<std::pair<fs::path, std::string>>& files,
    bool overwrite) {
  for (const auto& f : files) CheckFileTarget(f.first, overwrite);
  for (const auto& f : files) CleanStaleTemporaries(ParentOf(f.first));

  struct Staged {
    fs::path path, tmp, backup;
    bool landed = false;
  };
  std::vector<Staged> staged;
  auto discard = [&] {
    for (Staged& s : staged) {
      if (!s.tmp.empty()) ::unlink(s.tmp.c_str());
      if (!s.backup.empty()) ::unlink(s.backup.c_str());
    }
  };
  // Phase 1: every file complete in its temporary.
  try {
    for (const auto& f : files) {
      staged.push_back({f.first, {}, {}, false});
      staged.back().tmp = WriteTemporary(f.first, f.second);
    }
  } catch (...) {
    discard();
    throw;
  }
  // Phase 2: rename them in; undo on failure.
  const bool several = files.size() > 1;
  std::error_code ec;
  auto undo_and_throw = [&](const fs::path& path, const std::string& what,
                            int err) {
    for (Staged& s : staged) {
      if (!s.landed) continue;
      if (!s.backup.empty()) {
        if (::rename(s.backup.c_str(), s.path.c_str()) == 0) s.backup.clear();
      } else {
        ::unlink(s.path.c_str());
      }
    }
    discard();
    ThrowOutput(path, what, err);
  };
  for (Staged& s : staged) {
    const char* target = s.path.c_str();
    if (overwrite) {
      if (several && fs::exists(fs::symlink_status(s.path, ec))) {
        // Keep the old file (a second name for it) until all have landed.
        const fs::path backup =
            ParentOf(s.path) /
            ("." + s.path.filename().string() + ".tmp" + UniqueSuffix());
        if (::link(target, backup.c_str()) == 0) s.backup = backup;
      }
      if (::rename(s.tmp.c_str(), target) != 0) {
        undo_and_throw(s.path, "cannot rename", errno);
      }
    } else {
      // link() fails if the target appeared since the check above, which
      // rename() would silently replace.
      if (::link(s.tmp.c_str(), target) == 0) {
        ::unlink(s.tmp.c_str());
      } else if (errno == EEXIST) {
        undo_and_throw(s.path, "already exists; use --force to overwrite it",
                       0);
      } else {
        // File systems without hard links: check, then rename.
        if (fs::exists(fs::symlink_status(s.path, ec))) {
          undo_and_throw(s.path, "already exists; use --force to overwrite it",
                         0);
        }
        if (::rename(s.tmp.c_str(), target) != 0) {
          undo_and_throw(s.path, "cannot rename", errno);
        }
      }
    }
    s.tmp.clear();
    s.landed = true;
  }
  for (Staged& s : staged) {
    if (!s.backup.empty()) ::unlink(s.backup.c_str());
    // Make the rename itself durable (best effort).
    SyncFolder(ParentOf(s.path));
  }
}

fs::path CreateTemporaryFolderBeside(const fs::path& target,
                                     const std::string& kind) {
  const fs::path parent = ParentOf(target);
  CleanStaleTemporaries(parent);
  const std::string stem =
      "." + target.filename().string() + "." + kind + "-tmp";
  std::error_code ec;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path tmp = parent / (stem + UniqueSuffix());
    if (::mkdir(tmp.c_str(), 0777) == 0) return tmp;
    if (errno != EEXIST) {
      ThrowOutput(tmp, "cannot create a temporary folder", errno);
    }
  }
  ThrowOutput(target, "cannot create a temporary folder", EEXIST);
}

void ReplaceFolderAtomic(const fs::path& tmp, const fs::path& target) {
  std::error_code ec;
  auto fail = [&](const std::string& what, int err) {
    fs::remove_all(tmp, ec);
    ThrowOutput(target, what, err);
  };
  const fs::path parent = ParentOf(target);
  SyncFolder(tmp);
  const bool exists = fs::exists(fs::symlink_status(target, ec));
  if (!exists) {
    if (::syscall(SYS_renameat2, AT_FDCWD, tmp.c_str(), AT_FDCWD,
                  target.c_str(), RENAME_NOREPLACE) != 0) {
      if (errno == EEXIST) {
        fail("appeared while it was being written; it was left untouched", 0);
      }
      if (errno != EINVAL && errno != ENOSYS) fail("cannot rename", errno);
      if (::rename(tmp.c_str(), target.c_str()) != 0) {
        fail("cannot rename", errno);
      }
    }
    SyncFolder(parent);
    return;
  }
  if (::syscall(SYS_renameat2, AT_FDCWD, tmp.c_str(), AT_FDCWD, target.c_str(),
                RENAME_EXCHANGE) == 0) {
    // tmp now holds the old folder.
    SyncFolder(parent);
    fs::remove_all(tmp, ec);
    return;
  }
  if (errno != EINVAL && errno != ENOSYS) fail("cannot swap in", errno);
  // No RENAME_EXCHANGE: move the old folder aside under a name that
  // CleanStaleTemporaries restores if this process dies before the end.
  std::string kind = tmp.filename().string();
  {
    TemporaryName t;
    kind = ParseTemporaryName(kind, &t) ? t.kind : "swap-tmp";
    kind = kind.substr(0, kind.size() - 4);
  }
  const fs::path old = parent / ("." + target.filename().string() + "." + kind +
                                 "-old" + UniqueSuffix());
  if (::rename(target.c_str(), old.c_str()) != 0) {
    fail("cannot move the old folder aside", errno);
  }
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    const int err = errno;
    ::rename(old.c_str(), target.c_str());
    fail("cannot rename", err);
  }
  SyncFolder(parent);
  fs::remove_all(old, ec);
}

}  // namespace touchcal
