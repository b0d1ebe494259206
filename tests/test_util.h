// Helpers shared by the tests.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/messages.h"

namespace touchcal {

// A fresh folder under the system temp dir, removed with its contents at
// the end of the scope. Unique per process and per instance.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("touchcal-test-" + std::to_string(::getpid()) + "-" +
             std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The library's warnings (touchcal::Warn) while in scope, instead of on
// stderr.
class WarningCollector {
 public:
  WarningCollector()
      : previous_(SetWarningHandler(
            [this](const std::string& w) { warnings.push_back(w); })) {}
  ~WarningCollector() { SetWarningHandler(previous_); }
  WarningCollector(const WarningCollector&) = delete;
  WarningCollector& operator=(const WarningCollector&) = delete;
  std::vector<std::string> warnings;

 private:
  WarningHandler previous_;
};

// The whole content of a file ("" when it cannot be read).
inline std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes text to file, replacing it (and creating its folder).
inline void WriteText(const std::filesystem::path& file,
                      const std::string& text) {
  if (file.has_parent_path())
    std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

struct RunResult {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs argv (argv[0] a path; no shell) with stdout and stderr redirected to
// files in scratch; the exit code, or 128 + signal when it was killed.
inline RunResult RunCommand(std::vector<std::string> argv_s,
                            const std::filesystem::path& scratch) {
  const std::filesystem::path out_file = scratch / ".stdout.txt";
  const std::filesystem::path err_file = scratch / ".stderr.txt";
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int out =
        ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err =
        ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out < 0 || err < 0) ::_exit(126);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  RunResult r;
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadText(out_file);
  r.err = ReadText(err_file);
  std::filesystem::remove(out_file);
  std::filesystem::remove(err_file);
  return r;
}

// AddressSanitizer reserves and quarantines memory of its own (freed blocks
// are kept, up to 256 MB), so an address-space limit measures it rather
// than the code: under ASan, RunBounded bounds the time only (the Release
// suite checks the memory).
#if defined(__SANITIZE_ADDRESS__)
#define TOUCHCAL_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TOUCHCAL_TEST_ASAN 1
#endif
#endif

// Runs f in a child process whose address space may grow by at most
// extra_bytes over what it has at the start, for at most timeout_s: f's
// return value, 128 + signal when it died (an allocation past the limit
// that was not caught), or -1 when it ran out of time (then killed). A
// regression that allocates without bound or runs away fails the test
// instead of exhausting the machine.
inline int RunBounded(const std::function<int()>& f, std::size_t extra_bytes,
                      double timeout_s) {
  const pid_t pid = ::fork();
  if (pid == 0) {
#ifndef TOUCHCAL_TEST_ASAN
    long pages = 0;
    std::ifstream statm("/proc/self/statm");
    statm >> pages;
    const rlim_t limit =
        static_cast<rlim_t>(pages) * ::sysconf(_SC_PAGESIZE) + extra_bytes;
    const rlimit r{limit, limit};
    ::setrlimit(RLIMIT_AS, &r);
#else
    (void)extra_bytes;
#endif
    int code = 125;
    try {
      code = f();
    } catch (...) {
      code = 124;  // anything f let through (std::bad_alloc, ...)
    }
    std::fflush(nullptr);
    ::_exit(code);
  }
  if (pid < 0) return -2;
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    ::usleep(10000);
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

// For RunBounded: 0 when f throws an InputError whose message holds every
// one of expect, 1 otherwise (the message, or "no InputError", on stderr).
template <typename Error>
int ThrowsWith(const std::function<void()>& f,
               const std::vector<std::string>& expect) {
  try {
    f();
  } catch (const Error& e) {
    for (const auto& x : expect)
      if (std::string(e.what()).find(x) == std::string::npos) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
      }
    return 0;
  }
  std::fprintf(stderr, "no error\n");
  return 1;
}

// Runs bin/<tool> args... (RunCommand).
inline RunResult RunTool(const std::string& tool,
                         const std::vector<std::string>& args,
                         const std::filesystem::path& scratch) {
  std::vector<std::string> argv = {
      (std::filesystem::path(TOUCHCAL_BINARY_DIR) / "bin" / tool).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, scratch);
}

// NEES e^T C^-1 e of an estimate's error against the truth (6 dof; e =
// BoxMinus(truth, estimate), the covariance convention of geometry.h), with
// the error, the sigmas (mm, mrad) and the per-axis errors in sigmas
// printed.
inline double PrintedNees(const TransformEstimate& est,
                          const TransformEstimate& truth) {
  const Vector6d e = BoxMinus(truth.T_parent_child, est.T_parent_child);
  const Matrix6d& C = *est.covariance;
  std::cout << est.parent << " <- " << est.child << ": error "
            << e.head<3>().norm() * 1e3 << " mm, "
            << e.tail<3>().norm() * 180 / M_PI << " deg; sigma (mm, mrad)";
  for (int k = 0; k < 6; ++k) std::cout << " " << std::sqrt(C(k, k)) * 1e3;
  std::cout << "; error / sigma";
  for (int k = 0; k < 6; ++k) std::cout << " " << e[k] / std::sqrt(C(k, k));
  const double nees = e.dot(C.ldlt().solve(e));
  std::cout << "; NEES " << nees << "\n";
  return nees;
}

}  // namespace touchcal
