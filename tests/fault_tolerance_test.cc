// Fault tolerance of the whole pipeline on damaged copies of the bundled
// datasets (docs/robustness.md): a mis-touch is down-weighted and reported,
// a view whose marker is covered, partly occluded or blurred is skipped with
// a warning, depth holes over half the board are tolerated, and a solve
// that does not converge keeps the closed-form result, labelled. Every
// damage is deterministic (fixed geometry, fixed seeds), and accuracy is
// checked against the datasets' ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/geometry.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/refine.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kDatasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool HasWarning(const Calibration& cal, const std::string& a,
                const std::string& b) {
  for (const std::string& w : cal.warnings) {
    if (w.find(a) != std::string::npos && w.find(b) != std::string::npos) {
      return true;
    }
  }
  return false;
}

std::string AllWarnings(const Calibration& cal) {
  std::string s;
  for (const std::string& w : cal.warnings) s += "  " + w + "\n";
  return s;
}

// A copy of a dataset that the test may damage, with its ground truth and
// the observations of the undamaged copy (marker corners, poses).
class DamagedDataset : public ::testing::Test {
 protected:
  void Use(const std::string& name) {
    fs::copy(kDatasets / name, dir_, fs::copy_options::recursive);
    truth_ = LoadCalibration(dir_ / "ground_truth.yaml");
    clean_session_ = LoadSession(dir_);
    clean_obs_ = Observe(clean_session_);
  }

  Calibration Calibrate(const PipelineOptions& options = {}) const {
    return CalibrateSession(LoadSession(dir_), options);
  }

  // The camera transform that a calibration of this dataset determines:
  // board -> camera (fixed) or <arm>_tip -> camera (arm-mounted).
  std::pair<std::string, std::string> CameraLink() const {
    const Camera& c = *clean_session_.camera;
    return c.IsFixed() ? std::make_pair(std::string("board"),
                                        std::string("camera"))
                       : std::make_pair(c.mount + "_tip", std::string("camera"));
  }

  double CameraError(const Calibration& cal) const {
    const auto [parent, child] = CameraLink();
    const TransformEstimate* est = cal.Find(parent, child);
    const TransformEstimate* ref = truth_.Find(parent, child);
    EXPECT_NE(est, nullptr);
    EXPECT_NE(ref, nullptr);
    if (!est || !ref) return INFINITY;
    return TranslationError(est->T_parent_child, ref->T_parent_child);
  }

  double ArmError(const Calibration& cal, const std::string& arm) const {
    const TransformEstimate* est = cal.Find("board", arm);
    const TransformEstimate* ref = truth_.Find("board", arm);
    EXPECT_NE(est, nullptr);
    EXPECT_NE(ref, nullptr);
    if (!est || !ref) return INFINITY;
    return TranslationError(est->T_parent_child, ref->T_parent_child);
  }

  fs::path ColorPath(size_t view) const {
    return dir_ / clean_session_.views[view].color;
  }
  fs::path DepthPath(size_t view) const {
    return dir_ / clean_session_.views[view].depth;
  }
  cv::Mat ReadColor(size_t view) const {
    return cv::imread(ColorPath(view).string(), cv::IMREAD_UNCHANGED);
  }
  void WriteColor(size_t view, const cv::Mat& image) const {
    ASSERT_TRUE(cv::imwrite(ColorPath(view).string(), image));
  }

  // The marker outline of a view in the undamaged copy, grown about its
  // centre by scale.
  std::vector<cv::Point> MarkerPolygon(size_t view, double scale) const {
    const ViewObservations& v = clean_obs_.views.at(view);
    EXPECT_TRUE(v.marker_found);
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const auto& c : v.corners_px) centre += c / 4.0;
    std::vector<cv::Point> polygon;
    for (const auto& c : v.corners_px) {
      const Eigen::Vector2d p = centre + scale * (c - centre);
      polygon.emplace_back(static_cast<int>(std::lround(p.x())),
                           static_cast<int>(std::lround(p.y())));
    }
    return polygon;
  }

  TempDir tmp_;
  fs::path dir_ = tmp_.path() / "session";
  Calibration truth_;
  Session clean_session_;
  Observations clean_obs_;
};

// ---------------------------------------------------------------------------
// One mis-touch among many.

// PSM1's reading of dot 3 moved by 8 mm (a slip of the tool tip). With the
// robust loss the mis-touch is reported as an outlier and hardly moves the
// arm's base; plain least squares is pulled by it.
TEST_F(DamagedDataset, MisTouchIsDownWeightedAndReported) {
  Use("paper-fixed-camera");
  const std::string before = ReadText(dir_ / "session.yaml");
  const std::string reading = "{dot: 3, xyz: [0.157006553, 0.132010115,";
  std::string text = before;
  const size_t at = text.find(reading);
  ASSERT_NE(at, std::string::npos);
  // 8 mm along x and y of the arm frame: 5.66 mm each.
  text.replace(at, reading.size(), "{dot: 3, xyz: [0.162663, 0.137667,");
  std::ofstream(dir_ / "session.yaml", std::ios::trunc) << text;

  const Calibration robust = Calibrate();
  PipelineOptions plain_options;
  plain_options.refine.loss = Loss::kNone;
  const Calibration plain = Calibrate(plain_options);

  bool reported = false;
  for (const OutlierReport& o : robust.outliers) {
    if (o.group == "touch" && o.what == "PSM1 dot 3") {
      reported = true;
      // 8 mm against a 0.5 mm touch sigma is ~16 sigmas before the fit
      // absorbs part of it; more than the 4-sigma threshold in any case.
      EXPECT_GT(o.normalized_residual, 6.0);
    }
  }
  EXPECT_TRUE(reported) << "no outlier 'PSM1 dot 3' in the result";
  const double robust_error = ArmError(robust, "PSM1");
  const double plain_error = ArmError(plain, "PSM1");
  // Down-weighted: the robust estimate is clearly closer to the truth than
  // least squares, and within the undamaged dataset's accuracy (1.5 mm:
  // about 3 sigma of T_board_PSM1 with 9 touches of 0.5 mm).
  EXPECT_LT(robust_error, 0.7 * plain_error)
      << "robust " << robust_error * 1e3 << " mm, plain " << plain_error * 1e3
      << " mm";
  EXPECT_LT(robust_error, 1.5e-3);
}

// ---------------------------------------------------------------------------
// Views that must be skipped.

// Marker painted over (white, like the board) in view 1 of the arm-mounted
// dataset: the view is skipped with a warning and the camera is still
// calibrated from the other seven.
TEST_F(DamagedDataset, ViewWithMarkerNotFoundIsSkipped) {
  Use("ecm-mounted");
  cv::Mat image = ReadColor(1);
  cv::fillConvexPoly(image, MarkerPolygon(1, 1.3), cv::Scalar(225, 225, 225));
  WriteColor(1, image);
  const Calibration cal = Calibrate();
  EXPECT_TRUE(HasWarning(cal, "view 1", "not found")) << AllWarnings(cal);
  EXPECT_EQ(cal.status, SolveStatus::kConverged);
  // 3 mm: the undamaged dataset's camera error is ~1 mm and its 1-sigma
  // about 3.8 mm along the poorly observed direction (docs/accuracy.md).
  EXPECT_LT(CameraError(cal), 3e-3);
}

// A tool shaft (dark grey band) across one corner of the marker in view 3.
TEST_F(DamagedDataset, ViewWithPartlyOccludedMarkerIsSkipped) {
  Use("ecm-mounted");
  cv::Mat image = ReadColor(3);
  const std::vector<cv::Point> m = MarkerPolygon(3, 1.0);
  // A band from outside the marker over corner 0, covering about a third of
  // the marker.
  const cv::Point c0 = m[0], c1 = m[1], c3 = m[3];
  const std::vector<cv::Point> band = {
      c0 + (c0 - c1) * 0.3 + (c0 - c3) * 0.3, c0 + (c1 - c0) * 0.7,
      c0 + (c3 - c0) * 0.7};
  cv::fillConvexPoly(image, band, cv::Scalar(45, 45, 50));
  WriteColor(3, image);
  const Calibration cal = Calibrate();
  EXPECT_TRUE(HasWarning(cal, "view 3", "not found")) << AllWarnings(cal);
  EXPECT_EQ(cal.status, SolveStatus::kConverged);
  EXPECT_LT(CameraError(cal), 3e-3);  // as above
}

// View 5 heavily out of focus (Gaussian blur, sigma 8 px: the marker's
// cells are ~8 px wide).
TEST_F(DamagedDataset, BlurredViewIsSkipped) {
  Use("ecm-mounted");
  cv::Mat image = ReadColor(5);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 8.0);
  WriteColor(5, image);
  const Calibration cal = Calibrate();
  EXPECT_TRUE(HasWarning(cal, "view 5", "not found")) << AllWarnings(cal);
  EXPECT_EQ(cal.status, SolveStatus::kConverged);
  EXPECT_LT(CameraError(cal), 3e-3);  // as above
}

// ---------------------------------------------------------------------------
// Depth holes.

// Half of the board's depth pixels (those with board x < 0, inside the depth
// region of the board) zeroed in every view of the fixed-camera dataset.
TEST_F(DamagedDataset, DepthHolesOverHalfTheBoardAreTolerated) {
  Use("paper-fixed-camera");
  const Calibration clean = Calibrate();
  // The share of depth pixels kept is counted without the per-view cap on
  // depth points (limits::kMaxDepthPointsPerView), which both runs reach.
  PipelineOptions uncapped;
  uncapped.observe.max_depth_points = 0;
  const Calibration clean_uncapped = Calibrate(uncapped);
  const Camera& camera = *clean_session_.camera;
  const double radius = BoardRegionRadius(clean_session_.board, {});
  for (size_t i = 0; i < clean_session_.views.size(); ++i) {
    const ViewObservations& v = clean_obs_.views[i];
    ASSERT_TRUE(v.marker_found);
    // Half disk x <= 0 of the board region, projected into the image.
    std::vector<cv::Point3d> half;
    for (int k = 0; k <= 32; ++k) {
      const double a = M_PI / 2 + M_PI * k / 32.0;
      half.emplace_back(radius * 1.2 * std::cos(a), radius * 1.2 * std::sin(a),
                        0.0);
    }
    const Rigid3& T = v.T_camera_board_aligned;
    const Eigen::Matrix3d R = T.rotation();
    cv::Mat rvec, tvec = (cv::Mat_<double>(3, 1) << T.t.x(), T.t.y(), T.t.z());
    cv::Mat Rcv(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rcv.at<double>(r, c) = R(r, c);
    cv::Rodrigues(Rcv, rvec);
    std::vector<cv::Point2d> px;
    cv::projectPoints(half, rvec, tvec, camera.color.CameraMatrix(),
                      camera.color.DistortionCoeffs(), px);
    std::vector<cv::Point> polygon;
    for (const auto& p : px) polygon.emplace_back(std::lround(p.x), std::lround(p.y));
    cv::Mat depth = cv::imread(DepthPath(i).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_16UC1);
    cv::fillConvexPoly(depth, polygon, cv::Scalar(0));
    ASSERT_TRUE(cv::imwrite(DepthPath(i).string(), depth));
  }
  const Calibration holed = Calibrate();
  EXPECT_EQ(holed.status, SolveStatus::kConverged);
  const Calibration holed_uncapped = Calibrate(uncapped);
  auto depth_count = [](const Calibration& cal) {
    for (const ResidualGroup& g : cal.residuals) {
      if (g.name == "depth") return g.count;
    }
    return 0;
  };
  // About half of the depth points are gone (the marker's own area and the
  // edge margins are not used in either case).
  const double kept = static_cast<double>(depth_count(holed_uncapped)) /
                      std::max(1, depth_count(clean_uncapped));
  EXPECT_GT(kept, 0.35);
  EXPECT_LT(kept, 0.65);
  // Accuracy: within 1 mm of the undamaged result's error (the plane is
  // fitted to half as many points; its error grows by ~sqrt(2)).
  EXPECT_LT(CameraError(holed), CameraError(clean) + 1e-3);
  EXPECT_LT(CameraError(holed), 3e-3);
}

// ---------------------------------------------------------------------------
// A solve that does not converge.

// The fast simulator's observations, for the solver tests.
Observations SimulatedObservations(SimTruth* truth) {
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  std::mt19937 rng(20240607);
  return SimulateObservations(scenario, rng, truth);
}

TEST(NonConvergence, PipelineKeepsClosedFormLabelled) {
  SimTruth truth;
  const Observations obs = SimulatedObservations(&truth);
  PipelineOptions options;
  options.refine.max_iterations = 1;  // stops before convergence
  const Calibration cal = CalibrateObservations(obs, options);
  const Calibration seed = SolveSeedMethod(obs, "closed-form");
  EXPECT_EQ(cal.status, SolveStatus::kSeedFallback);
  EXPECT_EQ(cal.method, "closed-form");
  EXPECT_NE(cal.status_detail.find("did not converge"), std::string::npos)
      << cal.status_detail;
  EXPECT_TRUE(HasWarning(cal, "did not converge", "closed-form"))
      << AllWarnings(cal);
  ASSERT_EQ(cal.transforms.size(), seed.transforms.size());
  for (const TransformEstimate& e : seed.transforms) {
    const TransformEstimate* got = cal.Find(e.parent, e.child);
    ASSERT_NE(got, nullptr) << e.parent << " -> " << e.child;
    EXPECT_EQ(got->T_parent_child.t, e.T_parent_child.t);
    EXPECT_EQ(got->T_parent_child.q.coeffs(), e.T_parent_child.q.coeffs());
  }
  // The label survives the file.
  EXPECT_EQ(CalibrationFromYaml(CalibrationToYaml(cal)).status, cal.status);
  EXPECT_EQ(CalibrationFromYaml(CalibrationToYaml(cal)).status_detail, cal.status_detail);
}

TEST(NonConvergence, PerturbedSeedWithOneIteration) {
  SimTruth truth;
  const Observations obs = SimulatedObservations(&truth);
  Calibration seed = SolveSeedMethod(obs, "closed-form");
  // 5 mm and 3 degrees off: one iteration cannot reach the optimum.
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (TransformEstimate& e : seed.transforms) {
    Vector6d delta;
    for (int k = 0; k < 3; ++k) delta(k) = 5e-3 * n(rng) / std::sqrt(3.0);
    for (int k = 3; k < 6; ++k) delta(k) = 0.052 * n(rng) / std::sqrt(3.0);
    e.T_parent_child = Perturb(e.T_parent_child, delta);
  }
  RefineOptions options;
  options.max_iterations = 1;
  const Calibration cal = Refine(obs, seed, options);
  EXPECT_EQ(cal.status, SolveStatus::kSeedFallback);
  EXPECT_NE(cal.status_detail.find("did not converge"), std::string::npos)
      << cal.status_detail;
  for (const TransformEstimate& e : seed.transforms) {
    const TransformEstimate* got = cal.Find(e.parent, e.child);
    ASSERT_NE(got, nullptr);
    EXPECT_EQ(got->T_parent_child.t, e.T_parent_child.t);
  }
  // With the default iterations the same seed converges.
  const Calibration converged = Refine(obs, seed, RefineOptions{});
  EXPECT_EQ(converged.status, SolveStatus::kConverged);
}

}  // namespace
}  // namespace touchcal
