// FormatSummary (the summary refine-calibration prints on stderr), and the
// residual groups the seed methods report for it.
#include "touchcal/summary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The line of the summary that contains what (empty when none does).
std::string LineWith(const std::string& text, const std::string& what) {
  for (const auto& line : Lines(text)) {
    if (line.find(what) != std::string::npos) return line;
  }
  return "";
}

ResidualGroup Group(const std::string& name, double variance_factor) {
  ResidualGroup g;
  g.name = name;
  g.unit = "mm";
  g.count = 27;
  g.rms = 0.5;
  g.chi2 = variance_factor * g.count;
  g.variance_factor = variance_factor;
  return g;
}

Calibration ClosedForm() {
  Calibration cal;
  cal.method = "closed-form";
  cal.status = SolveStatus::kDirect;
  cal.Set({"board", "PSM1", Rigid3::Identity(), std::nullopt});
  cal.residuals = {Group("touch PSM1", 1.25), Group("touch PSM2", 0.71)};
  return cal;
}

TEST(FormatSummary, StatusEqualToTheMethodIsNotRepeated) {
  const std::string text = FormatSummary(ClosedForm());
  EXPECT_EQ(Lines(text).at(0), "method: closed-form");
}

TEST(FormatSummary, StatusStartingWithTheMethodDropsTheRepeat) {
  Calibration cal = ClosedForm();
  cal.method = "opencv-park";
  cal.status = SolveStatus::kDirect;
  cal.status_detail = "T_ECM_tip_camera by OpenCV (park)";
  EXPECT_EQ(Lines(FormatSummary(cal)).at(0),
            "method: opencv-park (T_ECM_tip_camera by OpenCV (park))");
  cal.method = "refined";
  cal.status = SolveStatus::kConverged;
  cal.status_detail.clear();
  EXPECT_EQ(Lines(FormatSummary(cal)).at(0), "method: refined (converged)");
}

TEST(FormatSummary, OverallChi2OnlyWhenComputed) {
  Calibration cal = ClosedForm();
  std::string text = FormatSummary(cal);
  EXPECT_EQ(text.find("overall"), std::string::npos) << text;
  EXPECT_NE(LineWith(text, "touch PSM1").find("chi2/dof = 1.25"),
            std::string::npos)
      << text;
  cal.variance_factor = 1.074;
  text = FormatSummary(cal);
  EXPECT_NE(text.find("  overall chi2/dof = 1.074\n"), std::string::npos)
      << text;
}

TEST(FormatSummary, RotationIsNamedRotvecAndRpyInDegrees) {
  Calibration cal = ClosedForm();
  // 30 deg about z, then 90 deg about x (fixed axes): R = Rz(30) Rx(90).
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  cal.Set(
      {"board", "PSM1", Rigid3(R, Eigen::Vector3d(0.1, 0, 0)), std::nullopt});
  const std::string text = FormatSummary(cal);
  const std::string line = LineWith(text, "<- PSM1");
  EXPECT_NE(line.find("t = [  100.00     0.00     0.00] mm"), std::string::npos)
      << line;
  EXPECT_NE(line.find("rpy = [  90.000    0.000   30.000] deg"),
            std::string::npos)
      << line;
  const Eigen::Vector3d r =
      Rigid3(R, Eigen::Vector3d::Zero()).rotation_vector() * 180 / M_PI;
  char expected[128];
  std::snprintf(expected, sizeof(expected), "rotvec = [%7.3f %7.3f %7.3f] deg",
                r.x(), r.y(), r.z());
  EXPECT_NE(line.find(expected), std::string::npos) << line;
  EXPECT_EQ(line.find(" r = ["), std::string::npos) << line;
  // The header explains both.
  EXPECT_NE(text.find("rotvec: rotation vector"), std::string::npos) << text;
  EXPECT_NE(text.find("rpy: fixed-axis roll, pitch, yaw"), std::string::npos)
      << text;
}

TEST(FormatSummary, ColumnsAlignForLongArmNames) {
  Calibration cal;
  cal.method = "closed-form";
  cal.Set({"board", "PSM1", Rigid3::Identity(), std::nullopt});
  cal.Set({"board", "a_very_long_arm_name", Rigid3::Identity(), std::nullopt});
  cal.Set({"a_long_parent_frame", "camera", Rigid3::Identity(), std::nullopt});
  cal.residuals = {Group("touch PSM1", 1),
                   Group("touch a_very_long_arm_name", 1)};
  const std::string text = FormatSummary(cal);
  std::vector<size_t> t_at, n_at;
  for (const auto& line : Lines(text)) {
    if (line.find(" <- ") != std::string::npos)
      t_at.push_back(line.find("t = ["));
    if (line.find(" n = ") != std::string::npos)
      n_at.push_back(line.find(" n = "));
  }
  ASSERT_EQ(t_at.size(), 3u) << text;
  EXPECT_EQ(t_at[0], t_at[1]) << text;
  EXPECT_EQ(t_at[0], t_at[2]) << text;
  ASSERT_EQ(n_at.size(), 2u) << text;
  EXPECT_EQ(n_at[0], n_at[1]) << text;
}

// opencv-park on a camera carried by the ECM: the ECM's board pose comes
// from the hand-eye, and its touches are residuals like every other arm's.
TEST(SeedResiduals, HandEyeMethodsReportTheCarryingArmsTouches) {
  const Session session =
      LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / "ecm-mounted");
  const Observations obs = Observe(session);
  for (const char* method : {"opencv-park", "opencv-tsai", "closed-form"}) {
    PipelineOptions options;
    options.method = ParseMethod(method);
    const Calibration cal = CalibrateObservations(obs, options);
    // The one residual model: every touch of every arm with a board pose,
    // the carrying arm's included, in the touch group.
    int expected = 0;
    for (const auto& arm : obs.arms) {
      if (arm.touches.empty() || !cal.Find("board", arm.name)) continue;
      for (const auto& t : arm.touches)
        expected += (t.is_top && !(obs.board.top && obs.board.top->xyz)) ? 0 : 3;
    }
    EXPECT_GT(expected, 0);
    bool found = false;
    for (const auto& g : cal.residuals) {
      if (g.name != "touch") continue;
      found = true;
      EXPECT_EQ(g.count, expected) << method;
      EXPECT_GT(g.rms, 0);
    }
    EXPECT_TRUE(found) << method;
    EXPECT_GT(cal.variance_factor, 0) << method;
    EXPECT_NE(FormatSummary(cal).find("overall chi2/dof"), std::string::npos) << method;
  }
}

}  // namespace
}  // namespace touchcal
