// Dense stereo depth (depth.source stereo, issue 14; docs/refinement.md
// "Dense stereo depth"): StereoSGBM on the rectified board region of the
// simulator's endoscope pair (both eyes rendered from one truth, the
// declared T_left_right drawn from its covariance), checked against the
// true board plane; the row correction from the matched corners and dots;
// the joint problem with the points; refusals and the session default.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "tests/test_util.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// Distances of points (camera frame) to the true board plane, in units of
// their modelled sigma: mean and standard deviation.
struct Scatter {
  double mean = 0, std = 0;
};
Scatter NormalisedScatter(const Camera& camera, const Rigid3& T_camera_board,
                          const std::vector<Eigen::Vector3d>& points) {
  const Rigid3 T_board_camera = T_camera_board.inverse();
  const std::vector<double> sigma =
      DepthPointSigmas(camera, T_board_camera, points);
  double m = 0, m2 = 0;
  for (size_t k = 0; k < points.size(); ++k) {
    const double e = (T_board_camera * points[k]).z() / sigma[k];
    m += e, m2 += e * e;
  }
  m /= points.size(), m2 /= points.size();
  return {m, std::sqrt(m2 - m * m)};
}

// endoscope-ecm (1280x1024 eyes 5 mm apart, 60-120 mm from a 10 mm marker)
// with stereo depth, three views, written to a folder.
struct StereoSession {
  TempDir dir;
  SimulatedSession sim;
  Session session;
  explicit StereoSession(bool exact_stereo_calibration, uint32_t seed) {
    Scenario s = BuiltinScenario("endoscope-ecm");
    s.camera.depth_source = DepthSource::kStereo;
    s.camera.depth.subpixel = kStereoDepthSubpixel;
    s.num_views = 3;
    if (exact_stereo_calibration) s.camera.right->covariance.reset();
    std::mt19937 rng(seed);
    sim = SimulateSession(s, rng);
    if (exact_stereo_calibration) {
      // A stereo calibration 0.03 mm off vertically: 0.4 px of row error
      // at 85 mm, and nothing else.
      sim.session.camera->right->T_left_right.t.y() += 3.0e-5;
    }
    WriteSimulatedSession(sim, dir.path(), true);
    session = LoadSession(dir.path());
  }
};

const StereoSession& Drawn() {
  static const StereoSession s(false, 21);
  return s;
}

TEST(StereoDepth, BoardPointsFollowTheDisparityModel) {
  const StereoSession& s = Drawn();
  const Observations obs = Observe(s.session);
  ASSERT_EQ(obs.views.size(), 3u);
  EXPECT_EQ(obs.camera->depth.baseline, s.session.camera->right->Baseline());
  for (size_t i = 0; i < obs.views.size(); ++i) {
    const ViewObservations& v = obs.views[i];
    ASSERT_TRUE(v.marker_found);
    // Thousands of points (of the 8192 kept at most) on the board region.
    EXPECT_GT(v.depth_points.size(), 4000u) << "view " << i;
    ASSERT_TRUE(v.plane_in_camera) << "view " << i;
    const Scatter sc = NormalisedScatter(
        *obs.camera, s.sim.truth.T_camera_board[i], v.depth_points);
    // The scatter about the true plane is within the disparity model at
    // the default 0.25 px (0.17 px measured: 0.7 of it); the offset is the
    // declared stereo calibration's vergence error (a few sigma, the
    // depth nuisance's), not a wrong rectification (tens of sigma).
    EXPECT_GT(sc.std, 0.4) << "view " << i;
    EXPECT_LT(sc.std, 1.0) << "view " << i;
    EXPECT_LT(std::abs(sc.mean), 6.0) << "view " << i;
  }
}

TEST(StereoDepth, RowCorrectionRemovesAStereoCalibrationsRowError) {
  const StereoSession s(true, 22);
  const Observations obs = Observe(s.session);
  const Camera camera = WithStereoDepthModel(*s.session.camera);
  for (size_t i = 0; i < obs.views.size(); ++i) {
    const ViewObservations& v = obs.views[i];
    ASSERT_TRUE(v.marker_found);
    const auto matched = MatchedStereoPixels(v);
    EXPECT_GE(matched.size(), 12u) << "view " << i;  // 4 corners + 8 dots
    const cv::Mat left = LoadColorImage(s.session, i);
    const cv::Mat right = LoadRightImage(s.session, i);
    std::vector<std::string> warnings;
    const auto corrected = StereoBoardDepthPoints(
        left, right, camera, s.session.board, v.T_camera_board_pnp, matched,
        ObserveOptions(), &warnings);
    const auto uncorrected = StereoBoardDepthPoints(
        left, right, camera, s.session.board, v.T_camera_board_pnp, {},
        ObserveOptions(), &warnings);
    EXPECT_TRUE(warnings.empty());
    const Rigid3& T = s.sim.truth.T_camera_board[i];
    const Scatter a = NormalisedScatter(camera, T, corrected);
    const Scatter b = NormalisedScatter(camera, T, uncorrected);
    // Matching slanted edges 0.4 px off their row scatters the depth; the
    // corrected pair is back at the model (0.7 of the default sigma).
    EXPECT_LT(a.std, 1.0) << "view " << i;
    EXPECT_GT(b.std, 1.3 * a.std) << "view " << i;
    // What the observed view holds is the corrected one's plane inliers.
    EXPECT_LE(v.depth_points.size(), corrected.size());
  }
}

TEST(StereoDepth, RefinedWithStereoDepthStaysWithinItsSigma) {
  const StereoSession& s = Drawn();
  const Calibration cal = CalibrateSession(s.session);
  const ResidualGroup* depth = nullptr;
  const ResidualGroup* nuisance = nullptr;
  for (const auto& g : cal.residuals) {
    if (g.name == "depth") depth = &g;
    if (g.name == "depth-nuisance") nuisance = &g;
  }
  ASSERT_NE(depth, nullptr);
  ASSERT_NE(nuisance, nullptr);
  EXPECT_GT(depth->count, 3 * 4000);
  // The points fit their model (chi^2/dof 0.5 measured: the 0.25 px
  // default over the 0.17 px measured), and the nuisance its prior.
  EXPECT_LT(depth->variance_factor, 1.0);
  EXPECT_LT(nuisance->variance_factor, 2.0);
  for (const auto& [parent, child] :
       {std::pair<std::string, std::string>{"ECM_tip", "camera"},
        {"board", "ECM"},
        {"camera", "camera_right"}}) {
    const TransformEstimate* e = cal.Find(parent, child);
    const TransformEstimate* t = s.sim.truth.truth.Find(parent, child);
    ASSERT_NE(e, nullptr) << parent << " <- " << child;
    ASSERT_NE(t, nullptr);
    ASSERT_TRUE(e->covariance);
    // chi^2 with 6 dof: P(NEES > 22.46) = 0.001.
    EXPECT_LT(Nees(t->T_parent_child, e->T_parent_child, *e->covariance), 22.46)
        << parent << " <- " << child;
  }
}

TEST(StereoDepth, AVerticalPairIsRefusedByName) {
  Camera camera;
  camera.color.width = 64;
  camera.color.height = 48;
  camera.depth_source = DepthSource::kStereo;
  StereoPartner right;
  right.color = camera.color;
  right.T_left_right.t = Eigen::Vector3d(0, 0.005, 0);  // below the left
  camera.right = right;
  Board board;
  board.marker = {"DICT_4X4_50", 0, 0.010};
  board.dots.push_back({0, Eigen::Vector3d(0.015, 0, 0)});
  Rigid3 T_camera_board;
  T_camera_board.t = Eigen::Vector3d(0, 0, 0.1);
  const cv::Mat grey(48, 64, CV_8UC1, cv::Scalar(128));
  std::vector<std::string> warnings;
  EXPECT_TRUE(StereoBoardDepthPoints(grey, grey, WithStereoDepthModel(camera),
                                     board, T_camera_board, {}, {}, &warnings)
                  .empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("not a left/right pair"), std::string::npos)
      << warnings[0];
  // The right eye on the left of the left eye: refused the same way.
  camera.right->T_left_right.t = Eigen::Vector3d(-0.005, 0, 0);
  warnings.clear();
  EXPECT_TRUE(StereoBoardDepthPoints(grey, grey, WithStereoDepthModel(camera),
                                     board, T_camera_board, {}, {}, &warnings)
                  .empty());
  ASSERT_EQ(warnings.size(), 1u);
  // Colour (3-channel) images are not a grey pair.
  camera.right->T_left_right.t = Eigen::Vector3d(0.005, 0, 0);
  warnings.clear();
  const cv::Mat colour(48, 64, CV_8UC3, cv::Scalar(128, 128, 128));
  EXPECT_TRUE(StereoBoardDepthPoints(colour, colour,
                                     WithStereoDepthModel(camera), board,
                                     T_camera_board, {}, {}, &warnings)
                  .empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("8-bit grey"), std::string::npos) << warnings[0];
}

TEST(StereoDepth, SessionDefaultsAndDepthModel) {
  // A stereo camera's subpixel defaults to kStereoDepthSubpixel; its depth
  // model takes the pair's baseline and has no depth units.
  const StereoSession& s = Drawn();
  TempDir dir;
  std::string yaml;
  {
    std::ifstream in(s.dir.path() / "session.yaml");
    yaml.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string given = "depth: {source: stereo, subpixel: 0.25}";
  const size_t at = yaml.find(given);
  ASSERT_NE(at, std::string::npos) << yaml;
  yaml.replace(at, given.size(), "depth: {source: stereo}");
  fs::copy(s.dir.path(), dir.path(), fs::copy_options::recursive);
  std::ofstream(dir.path() / "session.yaml") << yaml;
  const Session loaded = LoadSession(dir.path());
  EXPECT_EQ(loaded.camera->depth_source, DepthSource::kStereo);
  EXPECT_EQ(loaded.camera->depth.subpixel, kStereoDepthSubpixel);
  const Camera c = WithStereoDepthModel(*loaded.camera);
  EXPECT_EQ(c.depth.baseline, loaded.camera->right->Baseline());
  EXPECT_EQ(c.depth.scale, 0.0);
  // A camera without stereo depth keeps its model.
  Camera measured = *loaded.camera;
  measured.depth_source = DepthSource::kNone;
  EXPECT_EQ(WithStereoDepthModel(measured).depth.baseline,
            measured.depth.baseline);
}

}  // namespace
}  // namespace touchcal
