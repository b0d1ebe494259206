#include "touchcal/file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <system_error>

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

void WriteFileAtomic(const fs::path& path, const std::string& content,
                     bool overwrite) {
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
  const fs::path parent =
      path.has_parent_path() ? path.parent_path() : fs::path(".");
  CheckOutputFolderExists(path);

  // Temporary file beside the target, so that rename() stays on one file
  // system and is atomic. O_EXCL: never reuse someone else's file.
  static std::atomic<unsigned> counter{0};
  fs::path tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    tmp =
        parent / ("." + path.filename().string() + ".tmp." +
                  std::to_string(::getpid()) + "." + std::to_string(counter++));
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

  if (overwrite) {
    if (::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename", errno);
  } else {
    // link() fails if the target appeared since the check above, which
    // rename() would silently replace.
    if (::link(tmp.c_str(), path.c_str()) == 0) {
      ::unlink(tmp.c_str());
    } else if (errno == EEXIST) {
      fail("already exists; use --force to overwrite it", 0);
    } else {
      // File systems without hard links: check, then rename.
      if (fs::exists(fs::symlink_status(path, ec))) {
        fail("already exists; use --force to overwrite it", 0);
      }
      if (::rename(tmp.c_str(), path.c_str()) != 0) {
        fail("cannot rename", errno);
      }
    }
  }
  // Make the rename itself durable (best effort).
  const int dir_fd = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace touchcal
