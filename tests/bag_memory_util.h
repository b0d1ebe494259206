// The import's memory ceiling (docs/robustness.md, "Input limits"): a bag
// of a simulated session's views plus thousands of extra frames imports
// with import-session in a child process whose peak resident memory
// (getrusage, RUSAGE_CHILDREN) stays under the ceiling, to the session the
// simulator writes directly (ros_bag_memory_test, rosbag2_memory_test).
#pragma once

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>

#include "tests/test_util.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {

// The import holds the views' images twice (decoded, and PNG-encoded when
// written) plus at most this much.
constexpr double kImportCeilingMB = 150;
// The extra frames: 2000 colour + depth pairs of 320x240 (768 MB of
// pixels; the views' frames are 640x480, the extra ones are never views).
constexpr int kExtraFrames = 2000;
constexpr int kExtraWidth = 320, kExtraHeight = 240;

// paper-fixed-camera: 3 views, 640x480 colour + depth.
inline SimulatedSession MemoryTestSession() {
  std::mt19937 rng(7);
  return SimulateSession(BuiltinScenario("paper-fixed-camera"), rng);
}

// Peak resident memory of the children waited for so far, MB.
inline double ChildrenPeakMB() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in kB
}

// import-session --format format of bag (with kExtraFrames colour + depth
// frames beyond sim's views) under the ceiling, to sim's session.
inline void ExpectBoundedImport(const std::string& format,
                                const std::filesystem::path& bag,
                                const std::filesystem::path& plan,
                                const SimulatedSession& sim,
                                const std::filesystem::path& dir) {
  const ColorIntrinsics& c = sim.session.camera->color;
  const double view_mb = c.width * c.height * (3 + 2) / 1048576.0;
  const double ceiling_mb =
      2 * view_mb * sim.session.views.size() + kImportCeilingMB;
  // Holding every frame would take over 4 times the ceiling.
  const double extra_mb = kExtraWidth * kExtraHeight * (3 + 2) / 1048576.0;
  ASSERT_GT(extra_mb * kExtraFrames, 4 * ceiling_mb);
#ifndef TOUCHCAL_TEST_ASAN
  ASSERT_LT(ChildrenPeakMB(), ceiling_mb);  // no child so far over it
#endif

  // An import that holds every frame fails on a bounded address
  // space (a soft limit, restored) rather than take the machine's memory.
  // Under ASan (shadow memory, quarantine) neither the limit nor the peak
  // measures the code: the Release suite checks the memory, ASan the rest.
  rlimit before{};
  getrlimit(RLIMIT_AS, &before);
#ifndef TOUCHCAL_TEST_ASAN
  rlimit bounded = before;
  bounded.rlim_cur = std::min<rlim_t>(before.rlim_cur, rlim_t{4} << 30);
  setrlimit(RLIMIT_AS, &bounded);
#endif
  const std::filesystem::path out = dir / "imported";
  const auto start = std::chrono::steady_clock::now();
  const RunResult r =
      RunTool("import-session",
              {"--format", format, "--input", bag.string(), "--plan",
               plan.string(), "--output", out.string()},
              dir);
  setrlimit(RLIMIT_AS, &before);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  const double peak_mb = ChildrenPeakMB();
  std::printf(
      "%s import of %d extra frames: %.1f s, peak RSS %.0f MB "
      "(ceiling %.0f MB)\n",
      format.c_str(), kExtraFrames, seconds, peak_mb, ceiling_mb);
  ASSERT_EQ(r.code, 0) << r.err;
#ifndef TOUCHCAL_TEST_ASAN
  EXPECT_LT(peak_mb, ceiling_mb);
#endif

  // The same YAML (but the name) and the same pixels.
  WriteSimulatedSession(sim, dir / "direct", false);
  Session direct = LoadSession(dir / "direct");
  Session imported = LoadSession(out);
  ASSERT_EQ(imported.views.size(), direct.views.size());
  for (size_t v = 0; v < imported.views.size(); ++v) {
    EXPECT_EQ(cv::norm(LoadColorImage(imported, v), LoadColorImage(direct, v),
                       cv::NORM_INF),
              0)
        << v;
    EXPECT_EQ(cv::norm(LoadDepthImage(imported, v), LoadDepthImage(direct, v),
                       cv::NORM_INF),
              0)
        << v;
  }
  imported.name = direct.name = "";
  EXPECT_EQ(SessionToYaml(imported), SessionToYaml(direct));
}

}  // namespace touchcal
