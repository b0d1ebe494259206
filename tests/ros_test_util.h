// The ROS 1 tests' shared plumbing: a real rosmaster on a free loopback
// port for the whole test binary, and child processes that die with the
// test (ros_recorder_test, ros_autotouch_test).
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <ros/ros.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "tests/test_util.h"

namespace touchcal {

inline int FreePort() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n);
  const int port = ntohs(a.sin_port);
  ::close(s);
  return port;
}

// Starts argv in the background (stdin /dev/null, stdout and stderr to
// log); the child dies with the test process.
inline pid_t Spawn(std::vector<std::string> argv_s,
                   const std::filesystem::path& log) {
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::setpgid(0, 0);
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(out, 2);
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// Exit code (128 + signal when killed), or -1 after timeout_s (then killed).
inline int WaitFor(pid_t pid, double timeout_s) {
  using Clock = std::chrono::steady_clock;
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (Clock::now() < end) {
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(-pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

inline bool WaitUntil(const std::function<bool()>& ok, double timeout_s,
                      double poll_s = 0.05) {
  using Clock = std::chrono::steady_clock;
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
  return ok();
}

// The test process as a node of the master (once, after the master is up),
// publishing and subscribing itself; ros::shutdown() in TearDownTestSuite.
inline void StartTestNode(const std::string& name) {
  ros::init(
      ros::M_string(), name,
      ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  ros::start();
}

// A real rosmaster on 127.0.0.1, for the whole test binary
// (ROS_MASTER_URI, ROS_HOSTNAME, ROS_LOG_DIR and ROS_HOME set for the
// children).
class RosMasterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scratch_ = new TempDir;
    const int port = FreePort();
    const std::string uri = "http://127.0.0.1:" + std::to_string(port);
    ::setenv("ROS_MASTER_URI", uri.c_str(), 1);
    ::setenv("ROS_HOSTNAME", "127.0.0.1", 1);
    ::setenv("ROS_LOG_DIR", scratch_->path().c_str(), 1);
    ::setenv("ROS_HOME", scratch_->path().c_str(), 1);
    master_ = Spawn({"rosmaster", "--core", "-p", std::to_string(port)},
                    scratch_->path() / "master.log");
    master_up_ = WaitUntil(
        [&] {
          return RunCommand({"/usr/bin/rostopic", "list"}, scratch_->path())
                     .code == 0;
        },
        20);
  }
  static void TearDownTestSuite() {
    if (master_ > 0) {
      ::kill(-master_, SIGTERM);
      if (WaitFor(master_, 5) < 0) ::kill(-master_, SIGKILL);
    }
    delete scratch_;
  }
  void SetUp() override {
    ASSERT_TRUE(master_up_) << "rosmaster did not answer";
  }

  static inline TempDir* scratch_ = nullptr;
  static inline pid_t master_ = -1;
  static inline bool master_up_ = false;
};

}  // namespace touchcal
