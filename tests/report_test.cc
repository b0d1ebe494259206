// uncertainty-report: the page and the overlay on every bundled dataset
// (sections, plots, numbers from the calibration, self-contained), weak
// directions on constructed covariances, the advice against a full
// re-solve, and the tool's command line.
#include "touchcal/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <regex>
#include <sstream>

#include "tests/test_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/compare.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"
#include "touchcal/version.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kDatasets = {"paper-fixed-camera", "ecm-mounted",
                                            "hard"};

fs::path DatasetDir(const std::string& name) {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name;
}

std::string Fix(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

struct ReportRun {
  Session session;
  Observations obs;
  Calibration cal;  // refined
  UncertaintyReport report;
};

const ReportRun& Report(const std::string& name) {
  static std::map<std::string, std::unique_ptr<ReportRun>> cache;
  auto& slot = cache[name];
  if (!slot) {
    slot = std::make_unique<ReportRun>();
    slot->session = LoadSession(DatasetDir(name));
    slot->obs = Observe(slot->session);
    slot->cal = CalibrateObservations(slot->obs);
    ReportOptions options;
    options.calibration_label = "refined.yaml";
    slot->report =
        BuildUncertaintyReport(slot->session, slot->obs, slot->cal, options);
  }
  return *slot;
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t k = text.find(what); k != std::string::npos;
       k = text.find(what, k + 1))
    ++n;
  return n;
}

// The text of the section with this id, up to the next section.
std::string Section(const std::string& html, const std::string& id) {
  const size_t start = html.find("<h2 id=\"" + id + "\"");
  if (start == std::string::npos) return "";
  const size_t end = html.find("<h2 id=", start + 1);
  return html.substr(
      start, end == std::string::npos ? std::string::npos : end - start);
}

class ReportDatasets : public ::testing::TestWithParam<std::string> {};

TEST_P(ReportDatasets, EverySectionAndPlotIsThere) {
  const ReportRun& run = Report(GetParam());
  const std::string& html = run.report.html;
  for (const char* id : {"verdict", "transforms", "relative", "residuals",
                         "outliers", "weak", "advice", "heatmap", "histograms",
                         "touch-vectors", "depth-maps", "overlay", "notes"}) {
    EXPECT_NE(
        std::find(run.report.sections.begin(), run.report.sections.end(), id),
        run.report.sections.end())
        << id;
    EXPECT_NE(html.find("<h2 id=\"" + std::string(id) + "\""),
              std::string::npos)
        << id;
  }
  // One heat map per tool pair with a covariance (+ the hand-eye of a
  // carried camera), one histogram per residual kind, one touch panel per
  // arm, one depth map per view with depth points.
  size_t pairs = 0;
  for (const auto& r : run.cal.relative_transforms) pairs += r.parent < r.child;
  const bool carried = !run.obs.camera->IsFixed();
  EXPECT_EQ(Count(html, "<svg class=\"plot heatmap\""),
            pairs + (carried ? 1 : 0));
  bool dots = false;
  for (const auto& v : run.obs.views) dots |= !v.dots_px.empty();
  EXPECT_EQ(Count(html, "<svg class=\"plot histogram\""), dots ? 4u : 3u);
  EXPECT_EQ(Count(html, "<svg class=\"plot touch\""), run.obs.arms.size());
  size_t depth_views = 0;
  for (const auto& v : run.obs.views) depth_views += v.depth_points.size() >= 3;
  EXPECT_EQ(Count(html, "<svg class=\"plot depth\""), depth_views);
  EXPECT_EQ(Count(html, "<svg"), Count(html, "</svg>"));
  // Plots have content: cells, bars, arrows.
  EXPECT_GT(Count(Section(html, "heatmap"), "<rect"), 500u * pairs);
  EXPECT_GT(Count(Section(html, "histograms"), "<polyline"), 2u);
  EXPECT_GE(Count(Section(html, "touch-vectors"), "<line"),
            run.obs.arms.size() * 8);
  EXPECT_EQ(Count(html, "src=\"data:image/png;base64,"), 1u);
}

TEST_P(ReportDatasets, SelfContainedWithoutAnyExternalReference) {
  const std::string& html = Report(GetParam()).report.html;
  EXPECT_EQ(html.find("http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("url("), std::string::npos);
  EXPECT_EQ(html.find("@import"), std::string::npos);
  EXPECT_EQ(html.find("file://"), std::string::npos);
  EXPECT_EQ(html.find("xmlns"), std::string::npos);
  // Every src is an inline data URI.
  EXPECT_EQ(Count(html, "src=\""), Count(html, "src=\"data:"));
  EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
}

TEST_P(ReportDatasets, NumbersMatchTheCalibration) {
  const ReportRun& run = Report(GetParam());
  const std::string transforms = Section(run.report.html, "transforms");
  for (const auto& t : run.cal.transforms) {
    ASSERT_TRUE(t.covariance.has_value());
    const size_t row =
        transforms.find(">" + t.parent + " \u2190 " + t.child + "</td>");
    ASSERT_NE(row, std::string::npos) << t.parent << "<-" << t.child;
    const std::string line =
        transforms.substr(row, transforms.find("</tr>", row) - row);
    const Matrix6d& C = *t.covariance;
    EXPECT_NE(
        line.find(Fix(std::sqrt(C.topLeftCorner<3, 3>().trace()) * 1e3, 3)),
        std::string::npos)
        << line;
    EXPECT_NE(
        line.find(Fix(
            std::sqrt(C.bottomRightCorner<3, 3>().trace()) * 180 / M_PI, 4)),
        std::string::npos)
        << line;
    EXPECT_NE(line.find(Fix(t.T_parent_child.t.x() * 1e3, 2)),
              std::string::npos)
        << line;
  }
  // chi2/dof of the file, as written.
  const std::string residuals = Section(run.report.html, "residuals");
  for (const auto& g : run.cal.residuals)
    EXPECT_NE(residuals.find(Fix(g.variance_factor, 3)), std::string::npos)
        << g.name;
  // The PSM1<->PSM2 verdict quotes the workspace transfer RMS of the file's
  // relative covariance.
  const TransformEstimate* rel = nullptr;
  for (const auto& r : run.cal.relative_transforms)
    if (r.parent == "PSM1" && r.child == "PSM2") rel = &r;
  ASSERT_NE(rel, nullptr);
  const double rms = PredictedTransferRms(
      rel->T_parent_child, *rel->covariance,
      RelativeTransform(run.cal, "PSM2", "board"), WorkspacePoints());
  bool found = false;
  for (const auto& v : run.report.verdicts)
    found |= v.find("PSM1\u2194PSM2 points agree to " + Fix(rms * 1e3, 2) +
                    " mm (95%: ") == 0;
  EXPECT_TRUE(found);
  // A camera on an arm: the hand-eye's verdict quotes its transfer RMS for
  // the workspace seen from the first view.
  if (!run.obs.camera->IsFixed()) {
    const std::string mount = run.obs.camera->mount;
    const auto* eye = run.cal.Find(mount + "_tip", "camera");
    ASSERT_NE(eye, nullptr);
    const auto T_camera_board = FrameFromBoard(run.obs, run.cal, "camera");
    ASSERT_TRUE(T_camera_board.has_value());
    const double eye_rms =
        PredictedTransferRms(eye->T_parent_child, *eye->covariance,
                             *T_camera_board, WorkspacePoints());
    bool eye_found = false;
    for (const auto& v : run.report.verdicts)
      eye_found |=
          v.find("Points seen by the camera are placed in " + mount +
                 "_tip's frame to " + Fix(eye_rms * 1e3, 2) + " mm") == 0;
    EXPECT_TRUE(eye_found);
  }
}

TEST_P(ReportDatasets, OverlayHasTheImageSizeAndShowsTheReprojections) {
  const ReportRun& run = Report(GetParam());
  const cv::Mat& overlay = run.report.overlay;
  const cv::Mat raw =
      cv::imread((DatasetDir(GetParam()) / run.session.views[0].color).string(),
                 cv::IMREAD_COLOR);
  ASSERT_FALSE(raw.empty());
  ASSERT_EQ(overlay.size(), raw.size());
  ASSERT_EQ(overlay.type(), CV_8UC3);
  cv::Mat diff;
  cv::absdiff(overlay, raw, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  // The legend alone is ~250 x 80 px; the drawings add more.
  EXPECT_GT(cv::countNonZero(diff > 30), 250 * 60);
  // A marker corner's reprojection is a red cross: 4 px below its centre
  // the pixel is red.
  const Rigid3 T_camera_board =
      Rig::Of(run.obs).CameraPose(run.cal, run.obs.views[0])->inverse();
  const auto corners = MarkerCornersInBoard(run.obs.board.marker.size);
  const Eigen::Vector2d u =
      ProjectPoints({T_camera_board * corners[2]}, run.obs.camera->color)[0];
  const cv::Vec3b px =
      overlay.at<cv::Vec3b>(static_cast<int>(std::lround(u.y())) + 4,
                            static_cast<int>(std::lround(u.x())));
  EXPECT_GT(px[2], 150) << "red";
  EXPECT_LT(px[1], 120) << "not green";
}

TEST_P(ReportDatasets, AdviceAgreesWithAFullResolve) {
  const ReportRun& run = Report(GetParam());
  const auto& advice = run.report.advice;
  ASSERT_GE(advice.size(), 5u);
  for (const auto& a : advice) {
    // Information only adds: no candidate may increase a sigma (tolerance:
    // Refine restarts the depth nuisance from zero in both).
    EXPECT_LE(a.target_after, a.before * (1 + 1e-6)) << a.what;
    EXPECT_EQ(a.largest_before, advice[0].largest_before);
  }
  EXPECT_LT(advice[0].after, advice[0].before) << advice[0].what;
  // The advice's baseline (Refine at the calibration, 0 iterations) is the
  // file's covariance: within 10 % (the depth nuisance restarts from zero,
  // and a carried camera's noise estimate is not re-run).
  for (const auto& [name, sigma] : advice[0].sigma_before) {
    const size_t k = name.find("<-");
    const auto* t = run.cal.Find(name.substr(0, k), name.substr(k + 2));
    ASSERT_NE(t, nullptr) << name;
    const double file = WorkspaceSigma(run.obs, run.cal, *t);
    // Fixed camera: the same problem at its optimum (2 %: the nuisance
    // restart). Carried camera: re-settled per-view pose errors (10 %).
    const double tolerance = run.obs.camera->IsFixed() ? 0.02 : 0.10;
    EXPECT_NEAR(sigma / file, 1.0, tolerance) << name;
  }
  // The best touch candidate, added for real and solved with iterations,
  // gives the predicted sigma (zero residual: the optimum does not move).
  std::string note;
  const RefineOptions model = AdviceModel(run.obs, run.cal, {}, &note);
  EXPECT_EQ(model.max_iterations, run.obs.camera->IsFixed() ? 0 : 100) << note;
  if (!run.obs.camera->IsFixed())
    EXPECT_NE(note.find("the calibration's estimate"), std::string::npos)
        << note;
  const std::regex touch("touch dot ([0-9]+) (again )?with (\\w+).*");
  for (const auto& a : advice) {
    std::smatch m;
    if (!std::regex_match(a.what, m, touch)) continue;
    const int id = std::stoi(m[1]);
    const std::string arm = m[3];
    Observations o = run.obs;
    const int k = o.board.DotIndex(id);
    TouchObservation t;
    t.dot_index = k;
    Eigen::Vector3d x = o.board.dots[k].xyz;
    if (run.cal.dot_corrections.count(id)) x += run.cal.dot_corrections.at(id);
    t.p_in_arm = run.cal.Find("board", arm)->T_parent_child.inverse() * x;
    for (auto& arm_obs : o.arms)
      if (arm_obs.name == arm) arm_obs.touches.push_back(t);
    RefineOptions options = model;  // the advice's noise model, solved
    options.max_iterations = 100;
    const Calibration re = Refine(o, run.cal, options);
    const size_t s = a.largest_before.find("<-");
    const auto* target =
        re.Find(a.largest_before.substr(0, s), a.largest_before.substr(s + 2));
    ASSERT_NE(target, nullptr);
    EXPECT_NEAR(WorkspaceSigma(o, re, *target) / a.target_after, 1.0, 0.05)
        << a.what;
    break;
  }
}

INSTANTIATE_TEST_SUITE_P(AllDatasets, ReportDatasets,
                         ::testing::ValuesIn(kDatasets));

TEST(Report, HardDatasetNamesItsMisTouch) {
  const ReportRun& run = Report("hard");
  const std::string outliers = Section(run.report.html, "outliers");
  EXPECT_NE(outliers.find("PSM1 dot 3"), std::string::npos);
  bool verdict = false;
  for (const auto& v : run.report.verdicts)
    verdict |= v.find("outlier") != std::string::npos &&
               v.find("PSM1 dot 3") != std::string::npos;
  EXPECT_TRUE(verdict);
  // No outlier on the clean paper bench.
  EXPECT_NE(Section(Report("paper-fixed-camera").report.html, "outliers")
                .find("None above"),
            std::string::npos);
}

TEST(Report, WithoutCovarianceSaysSoAndStillShowsResiduals) {
  const ReportRun& run = Report("paper-fixed-camera");
  const Calibration closed = SolveSeedMethod(run.obs, "closed-form");
  ReportOptions options;
  const UncertaintyReport r =
      BuildUncertaintyReport(run.session, run.obs, closed, options);
  ASSERT_FALSE(r.verdicts.empty());
  EXPECT_NE(r.verdicts[0].find("has no covariance"), std::string::npos);
  EXPECT_EQ(Count(r.html, "<svg class=\"plot heatmap\""), 0u);
  EXPECT_GE(Count(r.html, "<svg class=\"plot histogram\""), 3u);
  EXPECT_TRUE(r.advice.empty());
  EXPECT_EQ(r.html.find("http"), std::string::npos);
}

// Weak directions on constructed covariances, where the answer is known.
TEST(WeakDirections, NamedInWordsAndCentredOnTheWorkspace) {
  TransformEstimate t;
  t.parent = "board";
  t.child = "ECM";
  // A tool 300 mm above the board whose only uncertainty is a rotation
  // about the board normal (1 mrad): about its own origin that is a 0.3 mm
  // translation, but at the board it is a rotation (50 mm lever: 0.05 mm).
  t.T_parent_child =
      Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0, 0.3));
  Matrix6d C = Matrix6d::Identity() * 1e-16;
  C(5, 5) = 1e-6;
  // The perturbation's translation part follows the rotation about the
  // board origin: u = dt + r x (0 - t) = 0, i.e. dt = r x t.
  Eigen::Matrix<double, 6, 1> J;
  J.setZero();
  J.head<3>() = Eigen::Vector3d::UnitZ().cross(t.T_parent_child.t);
  J[5] = 1;
  C = J * J.transpose() * 1e-6 + Matrix6d::Identity() * 1e-16;
  t.covariance = C;
  auto w = WeakDirections(t);
  ASSERT_EQ(w.size(), 6u);
  EXPECT_EQ(w[0].name, "rotation about the board normal (z)");
  EXPECT_NEAR(w[0].sigma, 0.05 * 1e-3, 1e-8);  // lever 50 mm x 1 mrad
  EXPECT_GT(w[0].rotation_share, 0.99);

  // Tilt about board x.
  J.setZero();
  J.head<3>() = Eigen::Vector3d::UnitX().cross(t.T_parent_child.t);
  J[3] = 1;
  t.covariance = J * J.transpose() * 4e-6 + Matrix6d::Identity() * 1e-16;
  w = WeakDirections(t);
  EXPECT_EQ(w[0].name, "tilt: rotation about the board x axis (in the plane)");
  EXPECT_NEAR(w[0].sigma, 0.05 * 2e-3, 1e-8);

  // Pure translation along board y (0.2 mm).
  Matrix6d T = Matrix6d::Identity() * 1e-16;
  T(1, 1) = 4e-8;
  t.covariance = T;
  w = WeakDirections(t);
  EXPECT_EQ(w[0].name, "translation along the board y axis (in the plane)");
  EXPECT_NEAR(w[0].sigma, 2e-4, 1e-9);
  EXPECT_LT(w[0].rotation_share, 0.01);
  // Sorted, largest sigma first.
  for (size_t k = 1; k < w.size(); ++k) EXPECT_LE(w[k].sigma, w[k - 1].sigma);
}

// ---- The tool
// ------------------------------------------------------------------

fs::path Tool(const std::string& name) {
  return fs::path(TOUCHCAL_BINARY_DIR) / "bin" / name;
}

int Shell(const std::string& command) {
  const int status = std::system((command + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The tool on every bundled dataset, from a calibration file: the page has
// every section and plot, quotes the file's numbers, is self-contained,
// and the overlay PNG has the colour image's size.
TEST_P(ReportDatasets, ToolWritesThePageAndOverlayFromTheFile) {
  if (!fs::exists(Tool("uncertainty-report")))
    GTEST_SKIP() << "build uncertainty-report first";
  const ReportRun& run = Report(GetParam());
  TempDir dir;
  SaveCalibration(run.cal, dir.path() / "cal.yaml");
  const Calibration file = LoadCalibration(dir.path() / "cal.yaml");
  const fs::path html_path = dir.path() / "report.html";
  // --advice=false: the advice re-solves the problem once per candidate
  // (AdviceAgreesWithAFullResolve checks it through the library).
  const std::string command =
      Tool("uncertainty-report").string() + " --session " +
      DatasetDir(GetParam()).string() + " --calibration " +
      (dir.path() / "cal.yaml").string() + " --output " + html_path.string() +
      " --advice=false";
  ASSERT_EQ(Shell(command), 0) << command;
  const std::string html = ReadFile(html_path);
  for (const char* id : {"verdict", "transforms", "relative", "residuals",
                         "outliers", "weak", "advice", "heatmap", "histograms",
                         "touch-vectors", "depth-maps", "overlay", "notes"})
    EXPECT_NE(html.find("<h2 id=\"" + std::string(id) + "\""),
              std::string::npos)
        << id;
  EXPECT_NE(Section(html, "advice").find("Not computed"), std::string::npos);
  EXPECT_GT(Count(html, "<svg class=\"plot heatmap\""), 0u);
  EXPECT_EQ(Count(html, "<svg class=\"plot touch\""), run.obs.arms.size());
  EXPECT_EQ(html.find("http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(Count(html, "src=\""), Count(html, "src=\"data:"));
  const std::string transforms = Section(html, "transforms");
  for (const auto& t : file.transforms) {
    const size_t row =
        transforms.find(">" + t.parent + " \u2190 " + t.child + "</td>");
    ASSERT_NE(row, std::string::npos) << t.parent << "<-" << t.child;
    const std::string line =
        transforms.substr(row, transforms.find("</tr>", row) - row);
    EXPECT_NE(
        line.find(Fix(
            std::sqrt(t.covariance->topLeftCorner<3, 3>().trace()) * 1e3, 3)),
        std::string::npos)
        << line;
  }
  const cv::Mat png =
      cv::imread((dir.path() / "report.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, run.obs.camera->color.width);
  EXPECT_EQ(png.rows, run.obs.camera->color.height);
}

// A stereo camera and a second camera: one more PNG per camera and eye
// beside the main overlay, named <stem>-<camera>[-right].png, each of its
// image's size; an existing one is refused like the page.
TEST(ReportTool, WritesOneOverlayPerCameraAndEye) {
  if (!fs::exists(Tool("uncertainty-report")))
    GTEST_SKIP() << "build uncertainty-report first";
  Scenario sc = BuiltinScenario("d435-plus-endoscope");
  sc.num_views = 3;
  sc.supersample = 1;
  for (auto& x : sc.more_cameras) x.supersample = 1;
  std::mt19937 rng(1414);
  const SimulatedSession sim = SimulateSession(sc, rng);
  TempDir dir;
  const fs::path session = dir.path() / "rig";
  WriteSimulatedSession(sim, session, false);
  fs::create_directory(dir.path() / "out");
  const std::string endo = sim.session.camera->name;
  const std::string d435 = sim.session.more_cameras[0].name;
  const std::string cmd =
      Tool("uncertainty-report").string() + " --session " + session.string() +
      " --calibration " + (session / "ground_truth.yaml").string() +
      " --advice=false --output " + (dir.path() / "out" / "r.html").string();
  ASSERT_EQ(Shell(cmd), 0);
  const std::vector<std::pair<std::string, const ColorIntrinsics*>> files = {
      {"r.png", &sim.session.camera->color},
      {"r-" + endo + "-right.png", &sim.session.camera->right->color},
      {"r-" + d435 + ".png", &sim.session.more_cameras[0].color}};
  for (const auto& [name, K] : files) {
    const cv::Mat png = cv::imread((dir.path() / "out" / name).string());
    ASSERT_FALSE(png.empty()) << name;
    EXPECT_EQ(png.cols, K->width) << name;
    EXPECT_EQ(png.rows, K->height) << name;
  }
  // Only the page and those three.
  size_t count = 0;
  for (const auto& e : fs::directory_iterator(dir.path() / "out")) {
    (void)e;
    ++count;
  }
  EXPECT_EQ(count, 4u);
  // An existing further overlay is refused before any work, as the page is.
  fs::remove(dir.path() / "out" / "r.html");
  fs::remove(dir.path() / "out" / "r.png");
  EXPECT_EQ(Shell(cmd), 2);
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "r.html"));
}

TEST(ReportTool, WritesHtmlAndOverlayAtomicallyAndRefusesOverwrites) {
  if (!fs::exists(Tool("uncertainty-report")))
    GTEST_SKIP() << "build uncertainty-report first";
  const ReportRun& run = Report("paper-fixed-camera");
  TempDir dir;
  SaveCalibration(run.cal, dir.path() / "cal.yaml");
  const std::string session = DatasetDir("paper-fixed-camera").string();
  const std::string base = Tool("uncertainty-report").string() + " --session " +
                           session + " --calibration " +
                           (dir.path() / "cal.yaml").string() +
                           " --advice=false";
  const fs::path html = dir.path() / "out" / "report.html";
  // The output folder must exist: touchcal creates none.
  EXPECT_EQ(Shell(base + " --output " + html.string()), 2);
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
  fs::create_directory(dir.path() / "out");
  EXPECT_EQ(Shell(base + " --output " + html.string()), 0);
  ASSERT_TRUE(fs::exists(html));
  ASSERT_TRUE(fs::exists(dir.path() / "out" / "report.png"));  // default name
  const cv::Mat png = cv::imread((dir.path() / "out" / "report.png").string());
  EXPECT_EQ(png.cols, run.obs.camera->color.width);
  EXPECT_EQ(png.rows, run.obs.camera->color.height);
  EXPECT_EQ(Shell(base + " --output " + html.string()), 2);  // exists
  EXPECT_EQ(Shell(base + " --output " + html.string() + " --force --overlay " +
                  (dir.path() / "o.png").string()),
            0);
  EXPECT_TRUE(fs::exists(dir.path() / "o.png"));
  // Never inside the session, neither the page nor the overlay.
  EXPECT_EQ(Shell(base + " --output " + session + "/r.html"), 2);
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "x.html").string() +
                  " --overlay " + session + "/o.png"),
            2);
  EXPECT_FALSE(fs::exists(DatasetDir("paper-fixed-camera") / "r.html"));
  EXPECT_FALSE(fs::exists(DatasetDir("paper-fixed-camera") / "o.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "x.html"))
      << "nothing written on refusal";
  EXPECT_EQ(Shell(base), 2);  // no --output
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --calibration " + (dir.path() / "missing.yaml").string()),
            3);
  // Usage errors (RunToolMain / ParseToolFlags).
  EXPECT_EQ(
      Shell(base + " --output " + (dir.path() / "y.html").string() + " stray"),
      2);
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --overlay " + (dir.path() / "y.html").string()),
            2);
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --overlay_view 99"),
            2);
  EXPECT_FALSE(fs::exists(dir.path() / "y.html"));
  const std::string err = (dir.path() / "err.txt").string();
  std::system((base + " 2>" + err).c_str());
  EXPECT_EQ(
      ReadFile(err).rfind("uncertainty-report: error: --output is required", 0),
      0u)
      << ReadFile(err);
  // The calibration file is an input: never overwritten, even with --force.
  const std::string cal_text = ReadFile(dir.path() / "cal.yaml");
  EXPECT_EQ(
      Shell(base + " --output " + (dir.path() / "z.html").string() +
            " --overlay " + (dir.path() / "cal.yaml").string() + " --force"),
      2);
  EXPECT_EQ(ReadFile(dir.path() / "cal.yaml"), cal_text);

  // Inside a session only with --allow_output_in_session (a copy of it:
  // the source tree stays as is).
  const fs::path copy = dir.path() / "session";
  fs::copy(DatasetDir("paper-fixed-camera"), copy, fs::copy_options::recursive);
  const std::string in_copy =
      Tool("uncertainty-report").string() + " --session " + copy.string() +
      " --calibration " + (dir.path() / "cal.yaml").string() +
      " --advice=false";
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "r.html").string()), 2);
  EXPECT_FALSE(fs::exists(copy / "r.html"));
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "r.html").string() +
                  " --allow_output_in_session"),
            0);
  EXPECT_TRUE(fs::exists(copy / "r.html"));
  EXPECT_TRUE(fs::exists(copy / "r.png"));
  // Never over the session's own images, even when both are allowed.
  const std::string color = copy.string() + "/" + run.session.views[0].color;
  const std::string image = ReadFile(color);
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "s.html").string() +
                  " --overlay " + color + " --allow_output_in_session --force"),
            2);
  EXPECT_EQ(ReadFile(color), image);
  EXPECT_FALSE(fs::exists(copy / "s.html"));
}

// ---- "Can I use it?": the verdict box, the header, the figures
// ---------------

TEST(ReportTolerance, GoodCalibrationPassesAt2mmAndFailsBelowItsBound) {
  const ReportRun& run = Report("paper-fixed-camera");
  const auto& tv = run.report.tolerance;
  // Every tool pair with a covariance (three arms and the fixed camera: 6).
  size_t pairs = 0;
  for (const auto& r : run.cal.relative_transforms) pairs += r.parent < r.child;
  ASSERT_EQ(tv.size(), pairs);
  double largest = 0, smallest = INFINITY;
  bool psm = false;
  for (const auto& t : tv) {
    EXPECT_DOUBLE_EQ(t.tolerance_m, 0.002) << t.pair;
    EXPECT_GT(t.bound_m, t.rms_m) << t.pair;  // a 95% bound above the RMS
    EXPECT_TRUE(t.pass) << t.pair << " " << t.bound_m;
    largest = std::max(largest, t.bound_m);
    smallest = std::min(smallest, t.bound_m);
    psm |= t.pair == "PSM1<->PSM2";
    // The bound is the one the verdict line quotes as "95%".
    const std::string name = t.pair.substr(0, t.pair.find("<->"));
    bool quoted = false;
    for (const auto& v : run.report.verdicts)
      quoted |= v.find("(95%: " + Fix(t.bound_m * 1e3, 2) + " mm)") !=
                    std::string::npos &&
                v.find(name) != std::string::npos;
    EXPECT_TRUE(quoted) << t.pair;
  }
  EXPECT_TRUE(psm);
  const std::string box = Section(run.report.html, "tolerance");
  EXPECT_NE(box.find("<b>PASS</b>: every pair"), std::string::npos);
  EXPECT_EQ(box.find("FAIL"), std::string::npos);
  // The box is the first section, and states the deciding number per pair.
  EXPECT_EQ(run.report.sections.front(), "tolerance");
  for (const auto& t : tv)
    EXPECT_NE(box.find("95% bound " + Fix(t.bound_m * 1e3, 2) +
                       " mm &le; 2.00 mm: <b>PASS</b>"),
              std::string::npos)
        << t.pair;

  // A tolerance between the smallest and the largest bound splits them; one
  // below the smallest fails every pair.
  ReportOptions options;
  options.include_advice = false;
  options.tolerance_m = 0.5 * (smallest + largest);
  const UncertaintyReport mixed =
      BuildUncertaintyReport(run.session, run.obs, run.cal, options);
  ASSERT_EQ(mixed.tolerance.size(), tv.size());
  size_t failed = 0;
  for (size_t k = 0; k < tv.size(); ++k) {
    EXPECT_DOUBLE_EQ(mixed.tolerance[k].bound_m,
                     tv[k].bound_m);  // seeded draws
    EXPECT_EQ(mixed.tolerance[k].pass, tv[k].bound_m <= options.tolerance_m);
    failed += !mixed.tolerance[k].pass;
  }
  EXPECT_GT(failed, 0u);
  EXPECT_LT(failed, tv.size());
  const std::string mixed_box = Section(mixed.html, "tolerance");
  EXPECT_NE(mixed_box.find("<b>FAIL</b>: " + std::to_string(failed) + " of " +
                           std::to_string(tv.size())),
            std::string::npos);
  EXPECT_NE(mixed_box.find("&gt; " + Fix(options.tolerance_m * 1e3, 2) +
                           " mm: <b>FAIL</b>"),
            std::string::npos);
  EXPECT_NE(mixed_box.find("&le; " + Fix(options.tolerance_m * 1e3, 2) +
                           " mm: <b>PASS</b>"),
            std::string::npos);
  options.tolerance_m = 0.9 * smallest;
  const UncertaintyReport tight =
      BuildUncertaintyReport(run.session, run.obs, run.cal, options);
  for (const auto& t : tight.tolerance) EXPECT_FALSE(t.pass) << t.pair;
  EXPECT_EQ(Section(tight.html, "tolerance").find("PASS"), std::string::npos);
}

TEST(ReportTolerance, CarriedCameraHasTheHandEyeAndNoCovarianceNoDecision) {
  const ReportRun& run = Report("ecm-mounted");
  bool eye = false;
  for (const auto& t : run.report.tolerance)
    eye |= t.pair == "ECM_tip<->camera";
  EXPECT_TRUE(eye);
  const ReportRun& fixed = Report("paper-fixed-camera");
  const Calibration closed = SolveSeedMethod(fixed.obs, "closed-form");
  ReportOptions options;
  options.include_advice = false;
  const UncertaintyReport r =
      BuildUncertaintyReport(fixed.session, fixed.obs, closed, options);
  EXPECT_TRUE(r.tolerance.empty());
  EXPECT_NE(Section(r.html, "tolerance").find("NO DECISION"),
            std::string::npos);
}

TEST(ReportHeader, DateVersionSessionFingerprintAndMethod) {
  const ReportRun& run = Report("paper-fixed-camera");
  const std::string& html = run.report.html;
  const std::string head = html.substr(0, html.find("<h2"));
  EXPECT_NE(head.find("touchcal <b>" + VersionString() + "</b>"),
            std::string::npos);
  EXPECT_TRUE(std::regex_search(VersionString(),
                                std::regex("^\\d+\\.\\d+\\.\\d+ \\(\\S+\\)$")))
      << VersionString();
  EXPECT_TRUE(std::regex_search(
      head,
      std::regex("Date <b>\\d{4}-\\d\\d-\\d\\dT\\d\\d:\\d\\d:\\d\\dZ</b>")));
  EXPECT_NE(head.find(run.session.dir.string()), std::string::npos);
  EXPECT_NE(head.find("method <b>" + run.cal.method + "</b>"),
            std::string::npos);
  EXPECT_EQ(head.find("fingerprint"), std::string::npos);  // none given
  ReportOptions options;
  options.include_advice = false;
  options.session_fingerprint = "sha256:0123abcd";
  options.date = "2026-01-02T03:04:05Z";
  const UncertaintyReport r =
      BuildUncertaintyReport(run.session, run.obs, run.cal, options);
  EXPECT_NE(r.html.find("session fingerprint <b>sha256:0123abcd</b>"),
            std::string::npos);
  EXPECT_NE(r.html.find("Date <b>2026-01-02T03:04:05Z</b>"), std::string::npos);
}

TEST(ReportFigures, AxesColourBarsAndLegendsOfWhatIsPresent) {
  const ReportRun& run = Report("paper-fixed-camera");
  const std::string& html = run.report.html;
  const size_t heatmaps = Count(html, "<svg class=\"plot heatmap\"");
  ASSERT_GT(heatmaps, 0u);
  // Two maps per figure, each with board axes; one colour bar per figure.
  EXPECT_EQ(Count(html, ">board x (mm)</text>"), 2 * heatmaps);
  EXPECT_EQ(Count(html, ">board y (mm)</text>"), 2 * heatmaps);
  EXPECT_EQ(Count(html, ">point 1-sigma (mm), one scale for both maps</text>"),
            heatmaps);
  // Tick labels at -50 ... 50 mm.
  const std::string heat = Section(html, "heatmap");
  EXPECT_GE(Count(heat, ">-50</text>"), 4 * heatmaps);
  const size_t histograms = Count(html, "<svg class=\"plot histogram\"");
  EXPECT_EQ(Count(html, ">residual / declared sigma (dimensionless)</text>"),
            histograms);
  EXPECT_EQ(Count(html, ">count per 0.25-sigma bin</text>"), histograms);
  const size_t depth = Count(html, "<svg class=\"plot depth\"");
  EXPECT_EQ(Count(html, ">image u (px)</text>"), depth);
  EXPECT_EQ(Count(html, ">image v (px)</text>"), depth);
  EXPECT_EQ(Count(html, ">residual, mean per cell (mm)</text>"), depth);
  // Legends: the marker square only with a marker target; the top point
  // only in the panels of arms that touched it; "above 4 sigma" only with
  // such a touch (none on this bench).
  EXPECT_EQ(Count(heat, ">marker</text>"),
            run.obs.board.target.IsMarker() ? heatmaps : 0u);
  size_t top_arms = 0;
  for (const auto& arm : run.obs.arms) {
    bool top = false;
    for (const auto& t : arm.touches) top |= t.is_top;
    top_arms += top;
  }
  EXPECT_EQ(Count(Section(html, "touch-vectors"), ">top point</text>"),
            top_arms);
  EXPECT_EQ(Count(Section(html, "touch-vectors"), ">above 4 sigma</text>"), 0u);
  EXPECT_GT(Count(Section(Report("hard").report.html, "touch-vectors"),
                  ">above 4 sigma</text>"),
            0u);
}

TEST(ReportOutliers, LongListsShowTheWorst20AndCountTheRest) {
  const ReportRun& run = Report("paper-fixed-camera");
  ReportOptions options;
  options.include_advice = false;
  options.outlier_threshold_sigmas = 0.5;  // most residuals: a long list
  const UncertaintyReport r =
      BuildUncertaintyReport(run.session, run.obs, run.cal, options);
  const std::string section = Section(r.html, "outliers");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      section, m,
      std::regex("The worst (\\d+) of (\\d+) are listed; (\\d+) more")))
      << section.substr(0, 400);
  EXPECT_EQ(m[1], "20");
  const int total = std::stoi(m[2]);
  EXPECT_GT(total, 20);
  EXPECT_EQ(std::stoi(m[3]), total - 20);
  EXPECT_EQ(Count(section, "<tr>") - 1, 20u);  // header row + 20
  // The listed ones are the worst: sorted by their normalised size.
  std::vector<double> listed;
  const std::regex cell("</td><td>([0-9.]+)</td><td>[0-9.]+ (mm|px)</td></tr>");
  for (auto it = std::sregex_iterator(section.begin(), section.end(), cell);
       it != std::sregex_iterator(); ++it)
    listed.push_back(std::stod((*it)[1]));
  ASSERT_EQ(listed.size(), 20u);
  EXPECT_TRUE(std::is_sorted(listed.rbegin(), listed.rend()));
}

// ---- Depth residual pattern test (TestDepthPattern)
// ---------------------------

// Depth residuals on a pixel grid: value(u, v) + N(0, sigma) noise, sigma
// varying over the image like a stereo model.
DepthResiduals GridResiduals(uint32_t seed,
                             const std::function<double(double, double)>& value,
                             double noise_scale = 1.0, int step = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  DepthResiduals d;
  for (int v = 100; v < 180; v += step)
    for (int u = 200; u < 300; u += step) {
      const double sigma = 0.4e-3 * (1 + 0.5 * (u - 200) / 100.0);
      d.pixel.push_back({u + 0.5, v + 0.5});
      d.sigma.push_back(sigma);
      d.residual.push_back(value(u, v) + noise_scale * sigma * normal(rng));
    }
  return d;
}

TEST(DepthPattern, WhiteGaussianResidualsPass) {
  for (uint32_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const auto t = TestDepthPattern(
        GridResiduals(seed, [](double, double) { return 0.0; }));
    EXPECT_TRUE(t.tested);
    EXPECT_TRUE(t.pass) << seed << ": " << t.finding;
    EXPECT_EQ(t.points, 8000u);
    EXPECT_LT(std::abs(t.morans_i), 0.03) << seed;
    EXPECT_NE(t.finding.find("no spatial structure"), std::string::npos);
  }
}

TEST(DepthPattern, ZIsStandardNormalUnderIndependence) {
  // The variance formula: over many independent draws z has mean 0 and
  // standard deviation 1 (sparser points, irregular neighbourhoods).
  std::vector<double> z;
  for (uint32_t seed = 100; seed < 160; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> uni(0, 60);
    std::normal_distribution<double> normal;
    DepthResiduals d;
    for (int k = 0; k < 1500; ++k) {
      d.pixel.push_back({uni(rng), uni(rng)});
      d.sigma.push_back(1e-3);
      d.residual.push_back(1e-3 * normal(rng));
    }
    const auto t = TestDepthPattern(d);
    ASSERT_TRUE(t.tested);
    EXPECT_NEAR(t.expected, -1.0 / 1499, 1e-12);
    z.push_back(t.z);
  }
  double mean = 0, var = 0;
  for (double v : z) mean += v / z.size();
  for (double v : z) var += (v - mean) * (v - mean) / (z.size() - 1);
  EXPECT_NEAR(mean, 0, 0.4);
  EXPECT_NEAR(std::sqrt(var), 1, 0.3);
}

TEST(DepthPattern, SinusoidalWavesFail) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    // A 0.3 mm wave of 40 px wavelength under 0.4-0.6 mm white noise.
    const auto t = TestDepthPattern(GridResiduals(seed, [](double u, double v) {
      return 0.3e-3 * std::sin(2 * M_PI * (u + 0.5 * v) / 40);
    }));
    EXPECT_TRUE(t.tested);
    EXPECT_FALSE(t.pass) << t.finding;
    EXPECT_GT(t.z, 10);
    EXPECT_NE(t.finding.find("spatially correlated (Moran's I = "),
              std::string::npos)
        << t.finding;
    EXPECT_NE(t.finding.find("waves or quantisation"), std::string::npos);
  }
}

// Issue 25, U7: correlation the depth cap allows for is "expected", not a
// fail; the same correlation without the cap's allowance, or a stronger
// one than the cap allows, still fails.
TEST(DepthPattern, CorrelationWithinTheDepthCapIsExpected) {
  // A mild 40 px wave: Moran's I about 0.1-0.2 within 2 px (k = 12 pairs).
  auto mild = [](double u, double v) {
    return 0.15e-3 * std::sin(2 * M_PI * (u + 0.5 * v) / 40);
  };
  DepthResiduals d = GridResiduals(4, mild);
  const auto uncapped = TestDepthPattern(d);
  ASSERT_TRUE(uncapped.tested);
  EXPECT_FALSE(uncapped.pass);
  EXPECT_FALSE(uncapped.accounted) << uncapped.finding;
  EXPECT_NE(uncapped.finding.find("beyond what the noise model includes"),
            std::string::npos)
      << uncapped.finding;
  ASSERT_GT(uncapped.design_effect, 1.5);
  // 8000 points capped at 500: the model allows a design effect of 16.
  d.inflation = std::sqrt(8000.0 / 500.0);
  const auto capped = TestDepthPattern(d);
  EXPECT_FALSE(capped.pass);
  EXPECT_TRUE(capped.accounted) << capped.finding;
  EXPECT_NE(capped.finding.find("expected; accounted for by the depth "
                                "model's cap, which weighs the view as 500 "
                                "independent points"),
            std::string::npos)
      << capped.finding;
  EXPECT_DOUBLE_EQ(capped.design_effect, uncapped.design_effect);
  // A cap barely below the point count allows too little.
  d.inflation = std::sqrt(uncapped.design_effect * 0.9);
  EXPECT_FALSE(TestDepthPattern(d).accounted);
  // Noise-free terraces (design effect about 10) are correlated beyond a
  // cap of 1000 points in 8000 (which allows 8).
  DepthResiduals steps = GridResiduals(
      7,
      [](double u, double v) {
        const double slope = 3e-3 * ((u - 250) / 100 + (v - 140) / 160);
        return 1e-3 * std::round(slope / 1e-3) - slope;
      },
      0.0);
  steps.inflation = std::sqrt(8000.0 / 1000.0);
  const auto t = TestDepthPattern(steps);
  EXPECT_GT(t.design_effect, 8) << t.finding;
  EXPECT_FALSE(t.accounted) << t.finding;
  EXPECT_FALSE(t.pass);
}

TEST(DepthPattern, QuantisedStepsFail) {
  // A gentle slope quantised to 1 mm steps (a depth unit), whitened by a
  // 0.4-0.6 mm sigma: flat terraces with jumps between them, no noise.
  const auto t = TestDepthPattern(GridResiduals(
      7,
      [](double u, double v) {
        const double slope = 3e-3 * ((u - 250) / 100 + (v - 140) / 160);
        return 1e-3 * std::round(slope / 1e-3) - slope;
      },
      0.0));
  EXPECT_TRUE(t.tested);
  EXPECT_FALSE(t.pass) << t.finding;
  EXPECT_GT(t.z, 10);
  EXPECT_NE(t.finding.find("spatially correlated"), std::string::npos);
  // The same steps under the noise they would hide in still fail.
  const auto noisy = TestDepthPattern(GridResiduals(
      8,
      [](double u, double v) {
        const double slope = 3e-3 * ((u - 250) / 100 + (v - 140) / 160);
        return 1e-3 * std::round(slope / 1e-3) - slope;
      },
      1.0));
  EXPECT_FALSE(noisy.pass) << noisy.finding;
}

TEST(DepthPattern, CheckerboardIsAntiCorrelatedAndTooFewPointsAreNotTested) {
  // Within 1 px only the 4 edge neighbours count, all of the other sign
  // (within 2 px the diagonals and the second ring would be of the same).
  const auto t = TestDepthPattern(
      GridResiduals(
          3,
          [](double u, double v) {
            return ((static_cast<int>(u) + static_cast<int>(v)) % 2 ? 1 : -1) *
                   0.5e-3;
          }),
      1.0);
  EXPECT_FALSE(t.pass);
  EXPECT_LT(t.z, -10);
  EXPECT_NE(t.finding.find("anti-correlated"), std::string::npos);
  DepthResiduals few;
  for (int k = 0; k < 5; ++k) {
    few.pixel.push_back({k * 1.0, 0});
    few.residual.push_back(1e-4);
    few.sigma.push_back(1e-3);
  }
  const auto n = TestDepthPattern(few);
  EXPECT_FALSE(n.tested);
  EXPECT_FALSE(n.pass);
}

// The bundled datasets' D435 depth (the correlated field, the depth units)
// is correlated between neighbours, as a real D435's is; the depth cap of
// effective points is the model's allowance for it, and the correlation
// seen stays within it: "expected", not a red fail (issue 25, U7).
TEST(DepthPattern, BundledDatasetsShowTheirWavesWithinTheDepthCap) {
  for (const auto& name : kDatasets) {
    const ReportRun& run = Report(name);
    size_t depth_views = 0;
    for (const auto& v : run.obs.views)
      depth_views += v.depth_points.size() >= 3;
    ASSERT_EQ(run.report.depth_patterns.size(), depth_views) << name;
    for (const auto& t : run.report.depth_patterns) {
      std::printf(
          "%s view %zu: n %zu, pairs %.0f, I %.3f, z %.1f, design effect "
          "%.2f\n",
          name.c_str(), t.view, t.points, t.neighbour_pairs, t.morans_i, t.z,
          t.design_effect);
      EXPECT_TRUE(t.tested) << name;
      EXPECT_FALSE(t.pass) << name << " view " << t.view << ": " << t.finding;
      EXPECT_TRUE(t.accounted)
          << name << " view " << t.view << ": " << t.finding;
    }
    bool said = false;
    for (const auto& v : run.report.verdicts)
      said |= v.find(
                  "within what the depth model's cap of effective points "
                  "accounts for") != std::string::npos;
    EXPECT_TRUE(said) << name;
    const std::string maps = Section(run.report.html, "depth-maps");
    EXPECT_NE(maps.find("<b>expected</b>: spatially correlated"),
              std::string::npos);
    EXPECT_EQ(maps.find("<b>fail</b>"), std::string::npos);
  }
}

TEST(DepthPattern, WhiteDepthNoiseSessionSaysItMatches) {
  // Fast mode with the stereo noise only: no correlated field, no
  // quantisation. The report then says the depth matches the noise. (The
  // fast mode's depth chi2/dof is ~0.4 at the declared noise, so the noise
  // is scaled by 1.6 to make its size fit as well.)
  Scenario scenario = BuiltinScenario("paper-fixed-camera");
  scenario.correlated_depth = false;
  scenario.fast_quantize_depth = false;
  scenario.fast_depth_points = 20000;
  scenario.depth_noise_factor = 1.6;
  std::mt19937 rng(11);
  SimTruth truth;
  const Observations obs = SimulateObservations(scenario, rng, &truth);
  const Calibration cal = CalibrateObservations(obs);
  ReportOptions options;
  options.include_advice = false;
  const UncertaintyReport r =
      BuildUncertaintyReport(Session{}, obs, cal, options);
  ASSERT_FALSE(r.depth_patterns.empty());
  for (const auto& t : r.depth_patterns) EXPECT_TRUE(t.pass) << t.finding;
  bool said = false;
  for (const auto& v : r.verdicts)
    said |= v.find("Depth residuals match the declared noise") == 0;
  EXPECT_TRUE(said);
  for (const auto& v : r.verdicts)
    if (!said) std::printf("%s\n", v.c_str());
  // Smaller than declared: the size is reported, the structure still
  // tested, and "match" not said.
  scenario.depth_noise_factor = 1.0;
  std::mt19937 rng1(11);
  const Observations obs1 = SimulateObservations(scenario, rng1, &truth);
  const UncertaintyReport r1 = BuildUncertaintyReport(
      Session{}, obs1, CalibrateObservations(obs1), options);
  bool small = false;
  for (const auto& v : r1.verdicts) {
    EXPECT_EQ(v.find("Depth residuals match"), std::string::npos) << v;
    small |=
        v.find("Depth residuals are smaller than the declared noise") == 0 &&
        v.find("no spatial structure in") != std::string::npos;
  }
  EXPECT_TRUE(small);
  // The same session with the correlated field and quantisation is
  // spatially correlated, within what the depth cap allows for (20000
  // points weighed as 200): "expected", not independent.
  scenario.correlated_depth = true;
  scenario.fast_quantize_depth = true;
  std::mt19937 rng2(11);
  const Observations obs2 = SimulateObservations(scenario, rng2, &truth);
  const UncertaintyReport r2 = BuildUncertaintyReport(
      Session{}, obs2, CalibrateObservations(obs2), options);
  size_t correlated = 0;
  for (const auto& t : r2.depth_patterns) {
    correlated += !t.pass;
    EXPECT_TRUE(t.pass || t.accounted) << t.finding;
  }
  EXPECT_GT(correlated, 0u);
}

TEST(ReportTool, ToleranceFlagDecidesTheBoxAndRejectsNonPositive) {
  if (!fs::exists(Tool("uncertainty-report")))
    GTEST_SKIP() << "build uncertainty-report first";
  const ReportRun& run = Report("paper-fixed-camera");
  TempDir dir;
  SaveCalibration(run.cal, dir.path() / "cal.yaml");
  const std::string base =
      Tool("uncertainty-report").string() + " --session " +
      DatasetDir("paper-fixed-camera").string() + " --calibration " +
      (dir.path() / "cal.yaml").string() + " --advice=false --force";
  const fs::path html = dir.path() / "report.html";
  const fs::path log = dir.path() / "stderr.txt";
  // Shell() discards the output; the group keeps stderr in the log.
  auto run_logged = [&](const std::string& flags) {
    return Shell("{ " + base + " --output " + html.string() + " " + flags +
                 " 2>" + log.string() + "; }");
  };
  // A FAIL verdict writes the report and exits 6, so that a script can
  // gate on it (issue 25, U7).
  ASSERT_EQ(run_logged("--tolerance-mm 0.1"), 6);
  EXPECT_NE(ReadFile(log).find("uncertainty-report: FAIL"), std::string::npos);
  const std::string box = Section(ReadFile(html), "tolerance");
  EXPECT_NE(box.find("Tolerance 0.10 mm"), std::string::npos);
  EXPECT_NE(box.find("<b>FAIL</b>"), std::string::npos);
  EXPECT_EQ(box.find("<b>PASS</b>"), std::string::npos);
  EXPECT_NE(ReadFile(log).find("FAIL PSM1<->PSM2 (point transfer): 95% bound "),
            std::string::npos);
  ASSERT_EQ(run_logged(""), 0);
  EXPECT_NE(Section(ReadFile(html), "tolerance").find("Tolerance 2.00 mm"),
            std::string::npos);
  const std::string fingerprint =
      SessionFingerprint(LoadSession(DatasetDir("paper-fixed-camera")));
  EXPECT_NE(
      ReadFile(html).find("session fingerprint <b>" + fingerprint + "</b>"),
      std::string::npos);
  EXPECT_NE(ReadFile(log).find("PASS PSM1<->PSM2"), std::string::npos);
  EXPECT_EQ(run_logged("--tolerance-mm 0"), 2);
  EXPECT_NE(ReadFile(log).find("--tolerance-mm"), std::string::npos);
}

// A calibration of another session is refused (exit 3, naming both), by
// the report and by compare-calibrations, unless --force, which warns.
TEST(ReportTool, AnotherSessionsCalibrationIsRefusedUnlessForced) {
  if (!fs::exists(Tool("uncertainty-report")) ||
      !fs::exists(Tool("compare-calibrations")))
    GTEST_SKIP() << "build uncertainty-report and compare-calibrations first";
  const ReportRun& run = Report("paper-fixed-camera");
  TempDir dir;
  Calibration other = run.cal;
  other.session_fingerprint =
      SessionFingerprint(LoadSession(DatasetDir("ecm-mounted")));
  const fs::path file = dir.path() / "other.yaml";
  SaveCalibration(other, file);
  Calibration mine = run.cal;
  mine.session_fingerprint =
      SessionFingerprint(LoadSession(DatasetDir("paper-fixed-camera")));
  const fs::path mine_file = dir.path() / "mine.yaml";
  SaveCalibration(mine, mine_file);
  const fs::path log = dir.path() / "stderr.txt";
  const std::string session = DatasetDir("paper-fixed-camera").string();
  auto report = [&](const fs::path& cal, const std::string& flags) {
    return Shell("{ " + Tool("uncertainty-report").string() + " --session " +
                 session + " --calibration " + cal.string() +
                 " --advice=false --output " +
                 (dir.path() / "r.html").string() + " " + flags + " 2>" +
                 log.string() + "; }");
  };
  EXPECT_EQ(report(file, ""), 3);
  const std::string refused = ReadFile(log);
  EXPECT_NE(refused.find(file.string()), std::string::npos) << refused;
  EXPECT_NE(refused.find("another session"), std::string::npos) << refused;
  EXPECT_NE(refused.find(session), std::string::npos) << refused;
  EXPECT_NE(refused.find(other.session_fingerprint), std::string::npos)
      << refused;
  EXPECT_FALSE(fs::exists(dir.path() / "r.html"));
  EXPECT_EQ(report(file, "--force"), 0);
  EXPECT_NE(ReadFile(log).find("compared anyway"), std::string::npos);
  EXPECT_EQ(report(mine_file, "--force"), 0);
  EXPECT_EQ(ReadFile(log).find("another session"), std::string::npos);
  auto compare = [&](const std::string& flags) {
    return Shell(
        "{ " + Tool("compare-calibrations").string() + " --session " + session +
        " --calibrations " + file.string() +
        " --methods none --cross_validation=false --draws 50 --format csv " +
        flags + " >/dev/null 2>" + log.string() + "; }");
  };
  EXPECT_EQ(compare(""), 3);
  EXPECT_NE(ReadFile(log).find("another session"), std::string::npos)
      << ReadFile(log);
  EXPECT_EQ(compare("--force"), 0) << ReadFile(log);
}

}  // namespace
}  // namespace touchcal
