// uncertainty-report: the page and the overlay on every bundled dataset
// (sections, plots, numbers from the calibration, self-contained), weak
// directions on constructed covariances, the advice against a full
// re-solve, and the tool's command line.
#include "touchcal/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "tests/test_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/compare.h"
#include "touchcal/marker_detection.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"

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
    slot->report = BuildUncertaintyReport(slot->session, slot->obs, slot->cal, options);
  }
  return *slot;
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t k = text.find(what); k != std::string::npos; k = text.find(what, k + 1)) ++n;
  return n;
}

// The text of the section with this id, up to the next section.
std::string Section(const std::string& html, const std::string& id) {
  const size_t start = html.find("<h2 id=\"" + id + "\"");
  if (start == std::string::npos) return "";
  const size_t end = html.find("<h2 id=", start + 1);
  return html.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

class ReportDatasets : public ::testing::TestWithParam<std::string> {};

TEST_P(ReportDatasets, EverySectionAndPlotIsThere) {
  const ReportRun& run = Report(GetParam());
  const std::string& html = run.report.html;
  for (const char* id : {"verdict", "transforms", "relative", "residuals", "outliers",
                         "weak", "advice", "heatmap", "histograms", "touch-vectors",
                         "depth-maps", "overlay", "notes"}) {
    EXPECT_NE(std::find(run.report.sections.begin(), run.report.sections.end(), id),
              run.report.sections.end())
        << id;
    EXPECT_NE(html.find("<h2 id=\"" + std::string(id) + "\""), std::string::npos) << id;
  }
  // One heat map per tool pair with a covariance (+ the hand-eye of a
  // carried camera), one histogram per residual kind, one touch panel per
  // arm, one depth map per view with depth points.
  size_t pairs = 0;
  for (const auto& r : run.cal.relative_transforms) pairs += r.parent < r.child;
  const bool carried = !run.obs.camera->IsFixed();
  EXPECT_EQ(Count(html, "<svg class=\"plot heatmap\""), pairs + (carried ? 1 : 0));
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
  EXPECT_GE(Count(Section(html, "touch-vectors"), "<line"), run.obs.arms.size() * 8);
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
    const size_t row = transforms.find(">" + t.parent + " \u2190 " + t.child + "</td>");
    ASSERT_NE(row, std::string::npos) << t.parent << "<-" << t.child;
    const std::string line = transforms.substr(row, transforms.find("</tr>", row) - row);
    const Matrix6d& C = *t.covariance;
    EXPECT_NE(line.find(Fix(std::sqrt(C.topLeftCorner<3, 3>().trace()) * 1e3, 3)),
              std::string::npos)
        << line;
    EXPECT_NE(line.find(Fix(std::sqrt(C.bottomRightCorner<3, 3>().trace()) * 180 / M_PI, 4)),
              std::string::npos)
        << line;
    EXPECT_NE(line.find(Fix(t.T_parent_child.t.x() * 1e3, 2)), std::string::npos) << line;
  }
  // chi2/dof of the file, as written.
  const std::string residuals = Section(run.report.html, "residuals");
  for (const auto& g : run.cal.residuals)
    EXPECT_NE(residuals.find(Fix(g.variance_factor, 3)), std::string::npos) << g.name;
  // The PSM1<->PSM2 verdict quotes the workspace transfer RMS of the file's
  // relative covariance.
  const TransformEstimate* rel = nullptr;
  for (const auto& r : run.cal.relative_transforms)
    if (r.parent == "PSM1" && r.child == "PSM2") rel = &r;
  ASSERT_NE(rel, nullptr);
  const double rms = PredictedTransferRms(rel->T_parent_child, *rel->covariance,
                                          RelativeTransform(run.cal, "PSM2", "board"),
                                          WorkspacePoints());
  bool found = false;
  for (const auto& v : run.report.verdicts)
    found |= v.find("PSM1\u2194PSM2 points agree to " + Fix(rms * 1e3, 2) + " mm (95%: ") == 0;
  EXPECT_TRUE(found);
  // A camera on an arm: the hand-eye's verdict quotes its transfer RMS for
  // the workspace seen from the first view.
  if (!run.obs.camera->IsFixed()) {
    const std::string mount = run.obs.camera->mount;
    const auto* eye = run.cal.Find(mount + "_tip", "camera");
    ASSERT_NE(eye, nullptr);
    const auto T_camera_board = FrameFromBoard(run.obs, run.cal, "camera");
    ASSERT_TRUE(T_camera_board.has_value());
    const double eye_rms = PredictedTransferRms(eye->T_parent_child, *eye->covariance,
                                                *T_camera_board, WorkspacePoints());
    bool eye_found = false;
    for (const auto& v : run.report.verdicts)
      eye_found |= v.find("Points seen by the camera are placed in " + mount +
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
  const Rigid3 T_camera_board = Rig::Of(run.obs).CameraPose(run.cal, run.obs.views[0])->inverse();
  const auto corners = MarkerCornersInBoard(run.obs.board.marker.size);
  const Eigen::Vector2d u =
      ProjectPoints({T_camera_board * corners[2]}, run.obs.camera->color)[0];
  const cv::Vec3b px = overlay.at<cv::Vec3b>(static_cast<int>(std::lround(u.y())) + 4,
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
    EXPECT_NE(note.find("the calibration's estimate"), std::string::npos) << note;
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
    const auto* target = re.Find(a.largest_before.substr(0, s), a.largest_before.substr(s + 2));
    ASSERT_NE(target, nullptr);
    EXPECT_NEAR(WorkspaceSigma(o, re, *target) / a.target_after, 1.0, 0.05) << a.what;
    break;
  }
}

INSTANTIATE_TEST_SUITE_P(AllDatasets, ReportDatasets, ::testing::ValuesIn(kDatasets));

TEST(Report, HardDatasetNamesItsMisTouch) {
  const ReportRun& run = Report("hard");
  const std::string outliers = Section(run.report.html, "outliers");
  EXPECT_NE(outliers.find("PSM1 dot 3"), std::string::npos);
  bool verdict = false;
  for (const auto& v : run.report.verdicts)
    verdict |= v.find("outlier") != std::string::npos && v.find("PSM1 dot 3") != std::string::npos;
  EXPECT_TRUE(verdict);
  // No outlier on the clean paper bench.
  EXPECT_NE(Section(Report("paper-fixed-camera").report.html, "outliers").find("None above"),
            std::string::npos);
}

TEST(Report, WithoutCovarianceSaysSoAndStillShowsResiduals) {
  const ReportRun& run = Report("paper-fixed-camera");
  const Calibration closed = SolveSeedMethod(run.obs, "closed-form");
  ReportOptions options;
  const UncertaintyReport r = BuildUncertaintyReport(run.session, run.obs, closed, options);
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
  t.T_parent_child = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0, 0.3));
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

// ---- The tool ------------------------------------------------------------------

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
  const std::string command = Tool("uncertainty-report").string() + " --session " +
                              DatasetDir(GetParam()).string() + " --calibration " +
                              (dir.path() / "cal.yaml").string() + " --output " +
                              html_path.string() + " --advice=false";
  ASSERT_EQ(Shell(command), 0) << command;
  const std::string html = ReadFile(html_path);
  for (const char* id : {"verdict", "transforms", "relative", "residuals", "outliers",
                         "weak", "advice", "heatmap", "histograms", "touch-vectors",
                         "depth-maps", "overlay", "notes"})
    EXPECT_NE(html.find("<h2 id=\"" + std::string(id) + "\""), std::string::npos) << id;
  EXPECT_NE(Section(html, "advice").find("Not computed"), std::string::npos);
  EXPECT_GT(Count(html, "<svg class=\"plot heatmap\""), 0u);
  EXPECT_EQ(Count(html, "<svg class=\"plot touch\""), run.obs.arms.size());
  EXPECT_EQ(html.find("http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(Count(html, "src=\""), Count(html, "src=\"data:"));
  const std::string transforms = Section(html, "transforms");
  for (const auto& t : file.transforms) {
    const size_t row = transforms.find(">" + t.parent + " \u2190 " + t.child + "</td>");
    ASSERT_NE(row, std::string::npos) << t.parent << "<-" << t.child;
    const std::string line = transforms.substr(row, transforms.find("</tr>", row) - row);
    EXPECT_NE(line.find(Fix(std::sqrt(t.covariance->topLeftCorner<3, 3>().trace()) * 1e3, 3)),
              std::string::npos)
        << line;
  }
  const cv::Mat png = cv::imread((dir.path() / "report.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, run.obs.camera->color.width);
  EXPECT_EQ(png.rows, run.obs.camera->color.height);
}

TEST(ReportTool, WritesHtmlAndOverlayAtomicallyAndRefusesOverwrites) {
  if (!fs::exists(Tool("uncertainty-report")))
    GTEST_SKIP() << "build uncertainty-report first";
  const ReportRun& run = Report("paper-fixed-camera");
  TempDir dir;
  SaveCalibration(run.cal, dir.path() / "cal.yaml");
  const std::string session = DatasetDir("paper-fixed-camera").string();
  const std::string base = Tool("uncertainty-report").string() + " --session " + session +
                           " --calibration " + (dir.path() / "cal.yaml").string() +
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
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "x.html").string() + " --overlay " +
                  session + "/o.png"),
            2);
  EXPECT_FALSE(fs::exists(DatasetDir("paper-fixed-camera") / "r.html"));
  EXPECT_FALSE(fs::exists(DatasetDir("paper-fixed-camera") / "o.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "x.html")) << "nothing written on refusal";
  EXPECT_EQ(Shell(base), 2);  // no --output
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --calibration " + (dir.path() / "missing.yaml").string()),
            3);
  // Usage errors (RunToolMain / ParseToolFlags).
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() + " stray"), 2);
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --overlay " + (dir.path() / "y.html").string()),
            2);
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "y.html").string() +
                  " --overlay_view 99"),
            2);
  EXPECT_FALSE(fs::exists(dir.path() / "y.html"));
  const std::string err = (dir.path() / "err.txt").string();
  std::system((base + " 2>" + err).c_str());
  EXPECT_EQ(ReadFile(err).rfind("uncertainty-report: error: --output is required", 0), 0u)
      << ReadFile(err);
  // The calibration file is an input: never overwritten, even with --force.
  const std::string cal_text = ReadFile(dir.path() / "cal.yaml");
  EXPECT_EQ(Shell(base + " --output " + (dir.path() / "z.html").string() + " --overlay " +
                  (dir.path() / "cal.yaml").string() + " --force"),
            2);
  EXPECT_EQ(ReadFile(dir.path() / "cal.yaml"), cal_text);

  // Inside a session only with --allow_output_in_session (a copy of it:
  // the source tree stays as is).
  const fs::path copy = dir.path() / "session";
  fs::copy(DatasetDir("paper-fixed-camera"), copy, fs::copy_options::recursive);
  const std::string in_copy = Tool("uncertainty-report").string() + " --session " +
                              copy.string() + " --calibration " +
                              (dir.path() / "cal.yaml").string() + " --advice=false";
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
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "s.html").string() + " --overlay " +
                  color + " --allow_output_in_session --force"),
            2);
  EXPECT_EQ(ReadFile(color), image);
  EXPECT_FALSE(fs::exists(copy / "s.html"));
}

}  // namespace
}  // namespace touchcal
