// uncertainty-report on a several-camera session with a stereo camera
// (issue 14): one overlay per camera and eye, the right eye's geometry,
// pixel residuals named by camera and eye, depth maps per camera. The
// d435-plus-endoscope scenario (the stereo endoscope on the ECM and a fixed
// D435 with depth) is rendered small (the endoscope at half resolution, 2
// views, no supersampling) so that the test stays fast.
#include <gtest/gtest.h>

#include <random>

#include "src/analysis/report_internal.h"
#include "tests/stereo_test_util.h"
#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/report.h"
#include "touchcal/rig.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

struct Rig3 {
  TempDir dir;
  Session session;
  Observations obs;
  Calibration cal;    // refined
  Calibration truth;  // the simulation's: every camera's pose
};

// The scenario at half resolution, written, observed and calibrated once.
const Rig3& Calibrated() {
  static const Rig3* rig = [] {
    auto* r = new Rig3;
    Scenario sc = BuiltinScenario("d435-plus-endoscope");
    sc.num_views = 2;
    sc.supersample = 1;
    Shrink(&sc.camera.color, 0.5);
    if (sc.camera.right) Shrink(&sc.camera.right->color, 0.5);
    // The D435 at its own resolution (1280 x 720; at three quarters its
    // depth plane and marker pose disagreed by 50 degrees and it dropped
    // out of the calibration), without supersampling.
    for (auto& x : sc.more_cameras) x.supersample = 1;
    std::mt19937 rng(1414);
    const SimulatedSession sim = SimulateSession(sc, rng);
    WriteSimulatedSession(sim, r->dir.path() / "rig", false);
    r->session = LoadSession(r->dir.path() / "rig");
    r->obs = Observe(r->session);
    r->cal = CalibrateObservations(r->obs);
    r->truth = sim.truth.truth;
    return r;
  }();
  return *rig;
}

ReportOptions Fast() {
  ReportOptions o;
  o.include_advice = false;
  o.date = "2026-01-01T00:00:00Z";
  return o;
}

// Pixels of the overlay that are drawn red (the reprojection crosses): red
// well above green and blue, also where a 1 px anti-aliased line is
// blended half with the white board.
int RedPixelsNear(const cv::Mat& bgr, const Eigen::Vector2d& u, int radius) {
  int n = 0;
  for (int y = static_cast<int>(u.y()) - radius;
       y <= static_cast<int>(u.y()) + radius; ++y)
    for (int x = static_cast<int>(u.x()) - radius;
         x <= static_cast<int>(u.x()) + radius; ++x) {
      if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (p[2] > 150 && p[2] - std::max(p[0], p[1]) > 60) ++n;
    }
  return n;
}

TEST(ReportCameras, OneOverlayPerCameraAndEye) {
  const Rig3& r = Calibrated();
  ASSERT_TRUE(r.session.camera);
  ASSERT_TRUE(r.session.camera->right);
  ASSERT_EQ(r.session.more_cameras.size(), 1u);
  ASSERT_EQ(r.obs.more_cameras.size(), 1u);
  int d435_found = 0;
  for (const auto& v : r.obs.more_cameras[0].views)
    d435_found += v.marker_found;
  ASSERT_GT(d435_found, 0) << "the D435 found the marker in no view";
  const std::string endo = r.session.camera->name;
  const std::string d435 = r.session.more_cameras[0].name;
  // The refined calibration holds every camera's pose.
  ASSERT_NE(r.cal.Find("board", d435), nullptr);
  const UncertaintyReport rep =
      BuildUncertaintyReport(r.session, r.obs, r.cal, Fast());
  ASSERT_EQ(rep.overlays.size(), 3u);
  const ReportOverlay& left = rep.overlays[0];
  const ReportOverlay& right = rep.overlays[1];
  const ReportOverlay& other = rep.overlays[2];
  EXPECT_EQ(left.camera, 0);
  EXPECT_FALSE(left.right_eye);
  EXPECT_EQ(left.title, endo + " (left)");
  EXPECT_EQ(left.file_suffix, "");
  EXPECT_EQ(right.camera, 0);
  EXPECT_TRUE(right.right_eye);
  EXPECT_EQ(right.title, endo + " (right)");
  EXPECT_EQ(right.file_suffix, "-" + endo + "-right");
  EXPECT_EQ(other.camera, 1);
  EXPECT_FALSE(other.right_eye);
  EXPECT_EQ(other.title, d435);
  EXPECT_EQ(other.file_suffix, "-" + d435);
  // The main overlay is the first camera's left eye.
  EXPECT_EQ(rep.overlay.data, left.image.data);
  const ColorIntrinsics& K = r.session.camera->color;
  const ColorIntrinsics& KR = r.session.camera->right->color;
  const ColorIntrinsics& KD = r.session.more_cameras[0].color;
  EXPECT_EQ(left.image.cols, K.width);
  EXPECT_EQ(left.image.rows, K.height);
  EXPECT_EQ(right.image.cols, KR.width);
  EXPECT_EQ(right.image.rows, KR.height);
  EXPECT_EQ(other.image.cols, KD.width);
  EXPECT_EQ(other.image.rows, KD.height);
  EXPECT_EQ(left.image.type(), CV_8UC3);
  EXPECT_EQ(right.image.type(), CV_8UC3);

  // The HTML names every camera and eye: the overlays' titles and the
  // per-camera-and-eye pixel table.
  for (const std::string& t : {endo + " (left)", endo + " (right)", d435}) {
    EXPECT_NE(rep.html.find("<h3 class=\"overlay-title\">" + t + "</h3>"),
              std::string::npos)
        << t;
    EXPECT_NE(rep.html.find("<tr><td class=\"l\">" + t + "</td>"),
              std::string::npos)
        << t;
  }
  // The D435's depth maps are titled with its name (the endoscope has none).
  EXPECT_NE(rep.html.find(d435 + " view 0: depth residual"), std::string::npos);
}

// The right eye's overlay puts the reprojected marker corners (red crosses)
// on the detected right-eye corners: T_right_board = T_left_right^-1 *
// T_left_board with the calibration's T_left_right. With the left eye's
// pose instead (T_left_right = I: the baseline of about 5 mm, some 27 px
// at this distance, left out) no cross is near them.
TEST(ReportCameras, RightEyeOverlayReprojectsOntoItsDetections) {
  const Rig3& r = Calibrated();
  const UncertaintyReport rep =
      BuildUncertaintyReport(r.session, r.obs, r.cal, Fast());
  ASSERT_GE(rep.overlays.size(), 2u);
  const ReportOverlay& right = rep.overlays[1];
  ASSERT_TRUE(right.right_eye);
  const ViewObservations& view = r.obs.views[right.view];
  ASSERT_EQ(view.right_points.size(), 4u);
  for (const auto& tp : view.right_points)
    EXPECT_GT(RedPixelsNear(right.image, tp.px, 3), 0)
        << "corner " << tp.id << " at " << tp.px.transpose();

  // Both sources of T_left_right set to the identity: the calibration's
  // transform (when it states one) and the session's.
  Calibration no_baseline = r.cal;
  const FramePair eye = Rig::Of(r.obs).RightEyeFrames();
  for (auto& t : no_baseline.transforms)
    if (t.parent == eye.parent && t.child == eye.child)
      t.T_parent_child = Rigid3();
  Observations no_baseline_obs = r.obs;
  no_baseline_obs.camera->right->T_left_right = Rigid3();
  const cv::Mat wrong = RenderOverlay(r.session, no_baseline_obs, no_baseline,
                                      right.view, 0, true);
  for (const auto& tp : view.right_points)
    EXPECT_EQ(RedPixelsNear(wrong, tp.px, 3), 0) << "corner " << tp.id;
}

// The single-image form is the first camera's left eye, and the residual
// names say which camera and eye a pixel is of.
TEST(ReportCameras, SingleImageFormAndPixelNames) {
  const Rig3& r = Calibrated();
  const cv::Mat a = RenderOverlay(r.session, r.obs, r.cal, 0);
  const cv::Mat b = RenderOverlay(r.session, r.obs, r.cal, 0, 0, false);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  EXPECT_THROW(RenderOverlay(r.session, r.obs, r.cal, 0, 1, true), InputError);
  EXPECT_THROW(RenderOverlay(r.session, r.obs, r.cal, 0, 2, false), InputError);

  const std::string d435 = r.session.more_cameras[0].name;
  using report_internal::PixelWhere;
  EXPECT_EQ(PixelWhere(r.obs, 0, false, 3), "view 3");
  EXPECT_EQ(PixelWhere(r.obs, 0, true, 3), "view 3 right");
  EXPECT_EQ(PixelWhere(r.obs, 1, false, 3), d435 + " view 3");
}

// A one-camera session's report: one overlay, the main one, untitled.
TEST(ReportCameras, OneCameraSessionKeepsOneOverlay) {
  Scenario sc = BuiltinScenario("paper-fixed-camera");
  sc.num_views = 1;
  sc.supersample = 1;
  Shrink(&sc.camera.color, 0.5);
  std::mt19937 rng(7);
  const SimulatedSession sim = SimulateSession(sc, rng);
  TempDir dir;
  WriteSimulatedSession(sim, dir.path() / "s", false);
  const Session session = LoadSession(dir.path() / "s");
  const Observations obs = Observe(session);
  const Calibration cal = CalibrateObservations(obs);
  const UncertaintyReport rep =
      BuildUncertaintyReport(session, obs, cal, Fast());
  ASSERT_EQ(rep.overlays.size(), 1u);
  EXPECT_EQ(rep.overlays[0].file_suffix, "");
  EXPECT_EQ(rep.overlay.data, rep.overlays[0].image.data);
  EXPECT_EQ(rep.html.find("overlay-title"), std::string::npos);
  EXPECT_NE(rep.html.find("<p><img alt=\"overlay of view 0\" width=\""),
            std::string::npos);
}

}  // namespace
}  // namespace touchcal
