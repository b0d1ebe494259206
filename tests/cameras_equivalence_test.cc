// Issue 14, "Done when": a v1 single-camera session gives the same result
// through the multi-camera path as through the single-camera path, to 1e-9.
// There is one path: a v1 camera is camera 0 of the cameras: list. This
// test calibrates every bundled dataset twice, from its v1 session.yaml and
// from the same session written in the cameras: form and read back, and
// compares every transform and covariance. Slow (every dataset is refined
// twice): in TOUCHCAL_SLOW_TESTS.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "touchcal/calibration.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

TEST(CamerasEquivalence, EveryBundledDatasetGivesTheSameCalibration) {
  const fs::path datasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";
  std::vector<std::string> tested;
  double max_t = 0, max_r = 0, max_cov = 0;
  for (const auto& entry : fs::directory_iterator(datasets)) {
    if (!fs::is_regular_file(entry.path() / "session.yaml")) continue;
    SCOPED_TRACE(entry.path().string());
    const Session v1 = LoadSession(entry.path());
    if (!v1.camera) continue;
    // A v1 file (a stereo dataset has no v1 form).
    if (v1.NeedsCamerasList()) continue;
    ASSERT_FALSE(v1.cameras_list);
    Session list = v1;
    list.cameras_list = true;
    const std::string text = SessionToYaml(list);
    ASSERT_NE(text.find("\ncameras:\n"), std::string::npos);
    ASSERT_EQ(text.find("\ncamera:\n"), std::string::npos);
    const Session from_list =
        SessionFromYaml(text, entry.path(), /*check_files=*/true);
    ASSERT_TRUE(from_list.cameras_list);

    const Calibration a = CalibrateSession(v1);
    const Calibration b = CalibrateSession(from_list);
    EXPECT_EQ(a.session_fingerprint, b.session_fingerprint);
    ASSERT_EQ(a.transforms.size(), b.transforms.size());
    ASSERT_FALSE(a.transforms.empty());
    for (size_t i = 0; i < a.transforms.size(); ++i) {
      const TransformEstimate& x = a.transforms[i];
      const TransformEstimate& y = b.transforms[i];
      EXPECT_EQ(x.parent, y.parent);
      EXPECT_EQ(x.child, y.child);
      const double dt = (x.T_parent_child.t - y.T_parent_child.t).norm();
      const double dr = x.T_parent_child.q.angularDistance(y.T_parent_child.q);
      EXPECT_LE(dt, 1e-9) << x.parent << " -> " << x.child;
      EXPECT_LE(dr, 1e-9) << x.parent << " -> " << x.child;
      max_t = std::max(max_t, dt);
      max_r = std::max(max_r, dr);
      ASSERT_EQ(x.covariance.has_value(), y.covariance.has_value());
      if (x.covariance) {
        const double dc = (*x.covariance - *y.covariance).cwiseAbs().maxCoeff();
        EXPECT_LE(dc, 1e-9 * std::max(1.0, x.covariance->cwiseAbs().maxCoeff()))
            << x.parent << " -> " << x.child;
        max_cov = std::max(max_cov, dc);
      }
    }
    tested.push_back(entry.path().filename().string());
  }
  // At least the fixed-camera and the ECM-mounted datasets.
  EXPECT_NE(std::find(tested.begin(), tested.end(), "paper-fixed-camera"),
            tested.end());
  EXPECT_NE(std::find(tested.begin(), tested.end(), "ecm-mounted"),
            tested.end());
  std::cout << "cameras: form vs v1 on " << tested.size()
            << " dataset(s): max |dt| " << max_t << " m, max angle " << max_r
            << " rad, max |dcov| " << max_cov << "\n";
}

}  // namespace
}  // namespace touchcal
