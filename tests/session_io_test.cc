// Session files: exact round trips (in-test sessions and every bundled
// dataset), one test per validation error (message names the field, nothing
// is written), image checks, and the small members of session.h and
// observations.h.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <iterator>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <string>

#include "tests/test_util.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

// Every file under dir with its size and modification time: "nothing was
// written" means this does not change.
std::map<std::string, std::pair<uintmax_t, fs::file_time_type>> Snapshot(
    const fs::path& dir) {
  std::map<std::string, std::pair<uintmax_t, fs::file_time_type>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_regular_file()) {
      files[rel] = {e.file_size(), e.last_write_time()};
    } else {
      files[rel] = {0, fs::file_time_type()};
    }
  }
  return files;
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

constexpr int kWidth = 64;
constexpr int kHeight = 48;

// A valid session with three arms, a top point, repeated samples and a
// fixed camera with two views. Numbers have full mantissas so that the round
// trip tests exercise exact double formatting.
Session MakeSession(std::mt19937& rng) {
  std::uniform_real_distribution<double> noise(-1e-3, 1e-3);
  Session s;
  s.name = "unit-test";
  s.board.marker = {"DICT_4X4_50", 7, 0.030};
  for (int i = 0; i < 8; ++i) {
    const double a = 2 * M_PI * i / 8;
    s.board.dots.push_back(
        {i, Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), 0)});
  }
  s.board.top = TopPoint{Eigen::Vector3d(0, 0, 0.05)};
  s.board.tolerance = {1.0e-4, 5.0e-5};
  const std::vector<std::pair<std::string, std::vector<int>>> arms = {
      {"PSM1", {0, 1, 2, 3, 4, 5, 6, 7}},
      {"PSM2", {0, 1, 2, 3, 4}},
      {"ECM", {0, 2, 4, 6}}};
  for (size_t a = 0; a < arms.size(); ++a) {
    Arm arm;
    arm.name = arms[a].first;
    arm.touch_sigma = 1.0e-3 * (1 + 0.5 * a);
    const Eigen::Vector3d base(0.1 * a, -0.03, -0.14);
    for (const int id : arms[a].second) {
      Touch t;
      t.dot = id;
      const int n = (id == 1) ? 3 : 1;  // one repeated contact per arm
      for (int k = 0; k < n; ++k) {
        t.samples.push_back(
            base + s.board.dots[id].xyz +
            Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      }
      arm.touches.push_back(t);
    }
    Touch top;
    top.is_top = true;
    top.samples.push_back(base + Eigen::Vector3d(noise(rng), noise(rng), 0.05));
    arm.touches.push_back(top);
    s.arms.push_back(arm);
  }
  Camera cam;
  cam.name = "d435";
  cam.color.width = kWidth;
  cam.color.height = kHeight;
  cam.color.fx = 60.0 + noise(rng);
  cam.color.fy = 60.0 + noise(rng);
  cam.color.cx = 32.0 + noise(rng);
  cam.color.cy = 24.0 + noise(rng);
  cam.color.distortion = {0.01 + noise(rng), -0.02, noise(rng), 0, 0.001};
  cam.depth.scale = 1.0e-4;
  s.camera = cam;
  s.views = {{"color/000.png", "depth/000.png", std::nullopt},
             {"color/001.png", "depth/001.png", std::nullopt}};
  return s;
}

void WriteImages(const Session& s, const fs::path& dir) {
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
  const cv::Mat color(kHeight, kWidth, CV_8UC3, cv::Scalar(90, 120, 200));
  const cv::Mat depth(kHeight, kWidth, CV_16UC1, cv::Scalar(3000));
  for (const View& v : s.views) {
    cv::imwrite((dir / v.color).string(), color);
    if (!v.depth.empty()) cv::imwrite((dir / v.depth).string(), depth);
  }
}

void ExpectVectorEq(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    const std::string& what) {
  // Exact: the format must round-trip every bit.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a[i], b[i]) << what << "[" << i << "]";
}

void ExpectSessionsEqual(const Session& a, const Session& b) {
  EXPECT_EQ(a.format, b.format);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.board.marker.dictionary, b.board.marker.dictionary);
  EXPECT_EQ(a.board.marker.id, b.board.marker.id);
  EXPECT_EQ(a.board.marker.size, b.board.marker.size);
  ASSERT_EQ(a.board.dots.size(), b.board.dots.size());
  for (size_t i = 0; i < a.board.dots.size(); ++i) {
    EXPECT_EQ(a.board.dots[i].id, b.board.dots[i].id);
    ExpectVectorEq(a.board.dots[i].xyz, b.board.dots[i].xyz, "dot");
  }
  ASSERT_EQ(a.board.top.has_value(), b.board.top.has_value());
  if (a.board.top) {
    ASSERT_EQ(a.board.top->xyz.has_value(), b.board.top->xyz.has_value());
    if (a.board.top->xyz)
      ExpectVectorEq(*a.board.top->xyz, *b.board.top->xyz, "top");
  }
  EXPECT_EQ(a.board.tolerance.in_plane, b.board.tolerance.in_plane);
  EXPECT_EQ(a.board.tolerance.flatness, b.board.tolerance.flatness);
  ASSERT_EQ(a.arms.size(), b.arms.size());
  for (size_t i = 0; i < a.arms.size(); ++i) {
    const Arm& x = a.arms[i];
    const Arm& y = b.arms[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.touch_sigma, y.touch_sigma);
    ASSERT_EQ(x.touches.size(), y.touches.size());
    for (size_t k = 0; k < x.touches.size(); ++k) {
      EXPECT_EQ(x.touches[k].is_top, y.touches[k].is_top);
      if (!x.touches[k].is_top) EXPECT_EQ(x.touches[k].dot, y.touches[k].dot);
      ASSERT_EQ(x.touches[k].samples.size(), y.touches[k].samples.size());
      for (size_t j = 0; j < x.touches[k].samples.size(); ++j) {
        ExpectVectorEq(x.touches[k].samples[j], y.touches[k].samples[j],
                       "sample");
      }
    }
  }
  ASSERT_EQ(a.camera.has_value(), b.camera.has_value());
  if (a.camera) {
    const Camera& c = *a.camera;
    const Camera& d = *b.camera;
    EXPECT_EQ(c.name, d.name);
    EXPECT_EQ(c.mount, d.mount);
    EXPECT_EQ(c.color.width, d.color.width);
    EXPECT_EQ(c.color.height, d.color.height);
    EXPECT_EQ(c.color.fx, d.color.fx);
    EXPECT_EQ(c.color.fy, d.color.fy);
    EXPECT_EQ(c.color.cx, d.color.cx);
    EXPECT_EQ(c.color.cy, d.color.cy);
    EXPECT_EQ(c.color.distortion, d.color.distortion);
    EXPECT_EQ(c.depth.scale, d.depth.scale);
    EXPECT_EQ(c.depth.aligned_to_color, d.depth.aligned_to_color);
    EXPECT_EQ(c.depth.subpixel, d.depth.subpixel);
    EXPECT_EQ(c.depth.baseline, d.depth.baseline);
    EXPECT_EQ(c.corner_sigma_px, d.corner_sigma_px);
  }
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].color, b.views[i].color);
    EXPECT_EQ(a.views[i].depth, b.views[i].depth);
    ASSERT_EQ(a.views[i].arm_pose.has_value(), b.views[i].arm_pose.has_value());
    if (a.views[i].arm_pose) {
      ExpectVectorEq(a.views[i].arm_pose->t, b.views[i].arm_pose->t, "pose t");
      EXPECT_EQ(a.views[i].arm_pose->q.coeffs(),
                b.views[i].arm_pose->q.coeffs());
    }
  }
}

// ---------------------------------------------------------------------------
// Round trips.

TEST(SessionRoundTrip, InTestSessionIsExact) {
  std::mt19937 rng(11);
  const Session original = MakeSession(rng);
  TempDir dir;
  WriteImages(original, dir.path());
  SaveSession(original, dir.path());
  const Session loaded = LoadSession(dir.path());
  ExpectSessionsEqual(original, loaded);
  EXPECT_EQ(loaded.dir, dir.path());
  // Writing what was read gives the same text, and reading it again the
  // same structure.
  EXPECT_EQ(SessionToYaml(loaded), SessionToYaml(original));
  SaveSession(loaded, dir.path());
  ExpectSessionsEqual(original, LoadSession(dir.path() / "session.yaml"));
}

TEST(SessionRoundTrip, ArmMountedCameraQuotedNamesAndBareTop) {
  std::mt19937 rng(12);
  Session s = MakeSession(rng);
  s.name = "a name: with 'quotes', \"double\" and # hash";
  s.arms[1].name = "yes";  // would be a boolean if written plain
  s.board.top = TopPoint{};
  s.camera->mount = "ECM";
  std::uniform_real_distribution<double> u(-1, 1);
  for (View& v : s.views) {
    Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    Rigid3 pose;
    pose.q = q;
    pose.t = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.2;
    v.arm_pose = pose;
  }
  s.views[1].depth.clear();  // a view without depth is allowed
  TempDir dir;
  WriteImages(s, dir.path());
  SaveSession(s, dir.path());
  const Session loaded = LoadSession(dir.path());
  ExpectSessionsEqual(s, loaded);
  EXPECT_EQ(SessionToYaml(loaded), SessionToYaml(s));
}

TEST(SessionRoundTrip, ArmsOnlySession) {
  std::mt19937 rng(13);
  Session s = MakeSession(rng);
  s.camera.reset();
  s.views.clear();
  TempDir dir;
  SaveSession(s, dir.path());
  const std::string text = SessionToYaml(s);
  EXPECT_EQ(text.find("views"), std::string::npos);
  ExpectSessionsEqual(s, LoadSession(dir.path()));
}

TEST(SessionRoundTrip, OutputIsTheSpecLayout) {
  std::mt19937 rng(14);
  const std::string text = SessionToYaml(MakeSession(rng));
  EXPECT_EQ(text.rfind("format: touchcal-session/1\n", 0), 0u);
  EXPECT_NE(text.find("  marker: {dictionary: DICT_4X4_50, id: 7, size: 0.03}"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("    - {id: 0, xyz: [0.05, 0.0, 0.0]}"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("      - {dot: top, xyz: ["), std::string::npos) << text;
  EXPECT_NE(text.find("      - {dot: 1, samples: [["), std::string::npos)
      << text;
  EXPECT_NE(text.find("tolerance: {in_plane: 1.0e-04, flatness: 5.0e-05}"),
            std::string::npos)
      << text;
}

TEST(SessionRoundTrip, EveryBundledDataset) {
  const fs::path datasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";
  int tested = 0;
  if (fs::is_directory(datasets)) {
    for (const auto& entry : fs::directory_iterator(datasets)) {
      const fs::path yaml = entry.path() / "session.yaml";
      if (!fs::is_regular_file(yaml)) continue;
      SCOPED_TRACE(yaml.string());
      const Session original = LoadSession(entry.path());
      EXPECT_NO_THROW(ValidateSessionImages(original));
      // Write the copy elsewhere (never into the dataset), with its images.
      TempDir dir;
      for (const auto& sub : fs::directory_iterator(entry.path())) {
        if (sub.is_directory()) {
          fs::copy(sub.path(), dir.path() / sub.path().filename(),
                   fs::copy_options::recursive);
        }
      }
      SaveSession(original, dir.path());
      const Session again = LoadSession(dir.path());
      ExpectSessionsEqual(original, again);
      EXPECT_EQ(SessionToYaml(again), SessionToYaml(original));
      ++tested;
    }
  }
  std::cout << "round-tripped " << tested << " bundled session(s)\n";
}

TEST(SessionSave, RefusesToOverwriteWithoutPermission) {
  std::mt19937 rng(15);
  const Session s = MakeSession(rng);
  TempDir dir;
  SaveSession(s, dir.path());
  const auto before = Snapshot(dir.path());
  EXPECT_THROW(SaveSession(s, dir.path(), /*overwrite=*/false), OutputError);
  EXPECT_EQ(Snapshot(dir.path()), before);
}

// ---------------------------------------------------------------------------
// Validation errors: each case mutates a valid session.yaml.

struct BadCase {
  std::string name;
  std::function<void(YAML::Node&)> mutate;
  std::vector<std::string> expected;  // all must appear in the message
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

void MakeArmMounted(YAML::Node& root) {
  root["camera"]["mount"] = "ECM";
  for (size_t i = 0; i < root["views"].size(); ++i) {
    YAML::Node pose;
    pose["xyz"] = std::vector<double>{0.01, 0.02, 0.3};
    pose["quat_xyzw"] = std::vector<double>{0, 0, 0, 1};
    root["views"][i]["arm_pose"] = pose;
  }
}

YAML::Node Vec(double x, double y, double z) {
  YAML::Node n;
  n.push_back(x);
  n.push_back(y);
  n.push_back(z);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

std::vector<BadCase> BadCases() {
  using N = YAML::Node;
  std::vector<BadCase> c;
  // format
  c.push_back({"MissingFormat",
               [](N& r) { r.remove("format"); },
               {"format", "missing", "touchcal-session/1"}});
  c.push_back({"WrongFormatVersion",
               [](N& r) { r["format"] = "touchcal-session/2"; },
               {"format", "not supported"}});
  c.push_back({"CalibrationGivenAsSession",
               [](N& r) { r["format"] = "touchcal-calibration/1"; },
               {"format", "calibration file, not a session"}});
  c.push_back({"UnknownFormat",
               [](N& r) { r["format"] = "something"; },
               {"format", "expected 'touchcal-session/1'"}});
  // types
  c.push_back({"MarkerSizeNotANumber",
               [](N& r) { r["board"]["marker"]["size"] = "thirty"; },
               {"board.marker.size", "expected a number", "'thirty'"}});
  c.push_back({"DotsNotAList",
               [](N& r) { r["board"]["dots"] = 5; },
               {"board.dots", "expected a list"}});
  c.push_back({"ArmNameIsAMap",
               [](N& r) {
                 N name;
                 name["first"] = "PSM";
                 r["arms"][0]["name"] = name;
               },
               {"arms[0].name", "expected a text value"}});
  c.push_back({"WidthNotAnInteger",
               [](N& r) { r["camera"]["color"]["width"] = 64.5; },
               {"camera.color.width", "expected an integer"}});
  c.push_back({"DotIdNotAnInteger",
               [](N& r) { r["board"]["dots"][2]["id"] = "two"; },
               {"board.dots[2].id", "expected an integer"}});
  c.push_back({"XyzWrongLength",
               [](N& r) { r["board"]["dots"][1]["xyz"].push_back(0.0); },
               {"board.dots[1].xyz", "list of 3 numbers", "4 entries"}});
  c.push_back({"AlignedNotABool",
               [](N& r) { r["camera"]["depth"]["aligned_to_color"] = "maybe"; },
               {"camera.depth.aligned_to_color", "true or false"}});
  // missing required fields
  c.push_back({"MissingBoard",
               [](N& r) { r.remove("board"); },
               {"board", "missing required field"}});
  c.push_back({"MissingMarker",
               [](N& r) { r["board"].remove("marker"); },
               {"board.marker", "missing required field"}});
  c.push_back({"MissingMarkerSize",
               [](N& r) { r["board"]["marker"].remove("size"); },
               {"board.marker.size", "missing required field", "metres"}});
  c.push_back({"MissingDots",
               [](N& r) { r["board"].remove("dots"); },
               {"arms[0].touches[0].dot", "board.dots is empty"}});
  c.push_back({"EmptyDots",
               [](N& r) { r["board"]["dots"] = N(YAML::NodeType::Sequence); },
               {"arms[0].touches[0].dot", "board.dots is empty"}});
  c.push_back({"MissingArms",
               [](N& r) { r.remove("arms"); },
               {"arms", "missing required field"}});
  c.push_back({"MissingArmName",
               [](N& r) { r["arms"][1].remove("name"); },
               {"arms[1].name", "missing required field"}});
  c.push_back({"MissingTouches",
               [](N& r) { r["arms"][0].remove("touches"); },
               {"arms[0].touches", "missing required field"}});
  c.push_back({"MissingTouchDot",
               [](N& r) { r["arms"][0]["touches"][2].remove("dot"); },
               {"arms[0].touches[2].dot", "missing required field"}});
  c.push_back({"TouchWithNeitherXyzNorSamples",
               [](N& r) { r["arms"][1]["touches"][0].remove("xyz"); },
               {"arms[1].touches[0]", "neither xyz nor samples"}});
  c.push_back({"TouchWithBothXyzAndSamples",
               [](N& r) {
                 N samples;
                 samples.push_back(Vec(0.1, 0.0, -0.1));
                 r["arms"][1]["touches"][0]["samples"] = samples;
               },
               {"arms[1].touches[0]", "both xyz and samples"}});
  c.push_back({"EmptySamples",
               [](N& r) {
                 r["arms"][1]["touches"][1]["samples"] =
                     N(YAML::NodeType::Sequence);
               },
               {"arms[1].touches[1].samples", "is empty"}});
  c.push_back({"MissingColorIntrinsics",
               [](N& r) { r["camera"].remove("color"); },
               {"camera.color", "missing required field"}});
  c.push_back({"MissingFx",
               [](N& r) { r["camera"]["color"].remove("fx"); },
               {"camera.color.fx", "missing required field"}});
  c.push_back({"MissingViewColor",
               [](N& r) { r["views"][1].remove("color"); },
               {"views[1].color", "missing required field"}});
  // marker dictionary and id
  c.push_back({"UnknownDictionary",
               [](N& r) { r["board"]["marker"]["dictionary"] = "DICT_4X4_51"; },
               {"board.marker.dictionary", "DICT_4X4_51",
                "not an OpenCV predefined dictionary", "DICT_APRILTAG_36h11"}});
  c.push_back({"MarkerIdOutsideDictionary",
               [](N& r) { r["board"]["marker"]["id"] = 50; },
               {"board.marker.id", "ids 0 to 49"}});
  // references
  c.push_back({"DuplicateDotId",
               [](N& r) { r["board"]["dots"][5]["id"] = 2; },
               {"board.dots[5].id", "dot id 2", "board.dots[2]", "own id"}});
  c.push_back({"DuplicateArmName",
               [](N& r) { r["arms"][2]["name"] = "PSM1"; },
               {"arms[2].name", "PSM1", "arms[0]", "own name"}});
  c.push_back(
      {"TouchOfUnknownDot",
       [](N& r) { r["arms"][1]["touches"][3]["dot"] = 42; },
       {"arms[1].touches[3].dot", "dot id 42", "not on the board", "0, 1, 2"}});
  c.push_back({"TouchOfTopWithoutTop",
               [](N& r) { r["board"].remove("top"); },
               {"arms[0].touches[8].dot", "the board has none"}});
  c.push_back({"TopBelowBoard",
               [](N& r) { r["board"]["top"]["xyz"] = Vec(0, 0, -0.05); },
               {"board.top.xyz", "+z side"}});
  c.push_back({"ReservedArmName",
               [](N& r) { r["arms"][0]["name"] = "camera"; },
               {"arms[0].name", "reserved"}});
  c.push_back({"FewerThanThreeDistinctDots",
               [](N& r) {
                 N touches = r["arms"][2]["touches"];
                 N kept(YAML::NodeType::Sequence);
                 kept.push_back(YAML::Clone(touches[0]));
                 kept.push_back(YAML::Clone(touches[1]));
                 // A repeated contact is not a new dot.
                 kept.push_back(YAML::Clone(touches[0]));
                 r["arms"][2]["touches"] = kept;
               },
               {"arms[2].touches", "2 distinct", "needs at least 3"}});
  c.push_back({"CameraMountUnknownArm",
               [](N& r) { r["camera"]["mount"] = "ECM2"; },
               {"camera.mount", "ECM2", "PSM1, PSM2, ECM"}});
  c.push_back({"ArmMountedViewWithoutArmPose",
               [](N& r) {
                 MakeArmMounted(r);
                 r["views"][1].remove("arm_pose");
               },
               {"views[1].arm_pose", "missing", "T_ECM_ECM_tip"}});
  c.push_back({"FixedCameraViewWithArmPose",
               [](N& r) {
                 MakeArmMounted(r);
                 r["camera"]["mount"] = "fixed";
               },
               {"views[0].arm_pose", "the board are fixed"}});
  c.push_back({"ViewsWithoutCamera",
               [](N& r) { r.remove("camera"); },
               {"views", "no camera"}});
  c.push_back({"CameraWithoutViews",
               [](N& r) { r.remove("views"); },
               {"views", "no views"}});
  // numbers
  c.push_back({"NanInDot",
               [](N& r) { r["board"]["dots"][3]["xyz"][1] = ".nan"; },
               {"board.dots[3].xyz[1]", "finite"}});
  c.push_back({"PlainNanInTouch",
               [](N& r) { r["arms"][0]["touches"][0]["xyz"][2] = "nan"; },
               {"arms[0].touches[0].xyz[2]", "finite"}});
  c.push_back(
      {"InfInSample",
       [](N& r) { r["arms"][1]["touches"][1]["samples"][2][0] = "-.inf"; },
       {"arms[1].touches[1].samples[2][0]", "finite"}});
  c.push_back({"HugeNumberInFx",
               [](N& r) { r["camera"]["color"]["fx"] = "1e999"; },
               {"camera.color.fx", "finite"}});
  c.push_back({"DotInMillimetres",
               [](N& r) { r["board"]["dots"][0]["xyz"] = Vec(50.0, 0, 0); },
               {"board.dots[0].xyz", "looks like millimetres",
                "the format uses metres"}});
  c.push_back({"TouchInMillimetres",
               [](N& r) {
                 r["arms"][0]["touches"][4]["xyz"] = Vec(102.1, -33.0, -142.2);
               },
               {"arms[0].touches[4].xyz", "looks like millimetres"}});
  c.push_back({"MarkerSizeInMillimetres",
               [](N& r) { r["board"]["marker"]["size"] = 30; },
               {"board.marker.size", "looks like millimetres"}});
  c.push_back({"TouchSigmaInMillimetres",
               [](N& r) { r["arms"][0]["touch_sigma"] = 1.0; },
               {"arms[0].touch_sigma", "looks like millimetres"}});
  c.push_back({"ArmPoseInMillimetres",
               [](N& r) {
                 MakeArmMounted(r);
                 r["views"][0]["arm_pose"]["xyz"] = Vec(10, 20, 300);
               },
               {"views[0].arm_pose.xyz", "looks like millimetres"}});
  c.push_back({"ZeroTouchSigma",
               [](N& r) { r["arms"][1]["touch_sigma"] = 0.0; },
               {"arms[1].touch_sigma", "must be > 0"}});
  c.push_back({"NegativeTouchSigma",
               [](N& r) { r["arms"][1]["touch_sigma"] = -1e-3; },
               {"arms[1].touch_sigma", "must be > 0"}});
  c.push_back({"NegativeTolerance",
               [](N& r) { r["board"]["tolerance"]["flatness"] = -1e-4; },
               {"board.tolerance.flatness", "must be > 0"}});
  c.push_back({"NonUnitQuaternion",
               [](N& r) {
                 MakeArmMounted(r);
                 N q;
                 for (double v : {0.0, 0.0, 0.0, 2.0}) q.push_back(v);
                 r["views"][1]["arm_pose"]["quat_xyzw"] = q;
               },
               {"views[1].arm_pose.quat_xyzw", "norm 2", "[x, y, z, w]"}});
  c.push_back({"QuaternionWrongLength",
               [](N& r) {
                 MakeArmMounted(r);
                 r["views"][0]["arm_pose"]["quat_xyzw"] = Vec(0, 0, 1);
               },
               {"views[0].arm_pose.quat_xyzw", "list of 4 numbers"}});
  c.push_back({"ZeroFocalLength",
               [](N& r) { r["camera"]["color"]["fy"] = 0.0; },
               {"camera.color.fy", "must be > 0"}});
  c.push_back({"NegativeWidth",
               [](N& r) { r["camera"]["color"]["width"] = -64; },
               {"camera.color.width", "image size"}});
  c.push_back({"PrincipalPointOutside",
               [](N& r) { r["camera"]["color"]["cx"] = 640.0; },
               {"camera.color.cx", "inside the image"}});
  c.push_back({"DistortionThreeNumbers",
               [](N& r) { r["camera"]["color"]["distortion"] = Vec(0, 0, 0); },
               {"camera.color.distortion", "5 numbers"}});
  c.push_back({"ZeroDepthScale",
               [](N& r) { r["camera"]["depth"]["scale"] = 0.0; },
               {"camera.depth.scale", "must be > 0"}});
  c.push_back({"DepthNotAligned",
               [](N& r) { r["camera"]["depth"]["aligned_to_color"] = false; },
               {"camera.depth.aligned_to_color", "aligned to the colour"}});
  // paths and files
  c.push_back({"AbsoluteImagePath",
               [](N& r) { r["views"][0]["color"] = "/etc/hostname"; },
               {"views[0].color", "absolute path"}});
  c.push_back({"ImagePathLeavesFolder",
               [](N& r) { r["views"][1]["depth"] = "../depth/001.png"; },
               {"views[1].depth", "leaves the session folder"}});
  c.push_back({"ImagePathLeavesFolderInside",
               [](N& r) { r["views"][1]["color"] = "color/../../x.png"; },
               {"views[1].color", "leaves the session folder"}});
  // targets and a board carried by an arm
  auto chessboard = [](N& r) {
    r["board"].remove("marker");
    r["board"]["target"] =
        YAML::Load("{type: chessboard, inner_corners: [9, 6], square: 0.0236}");
  };
  c.push_back({"MarkerAndTarget",
               [](N& r) {
                 r["board"]["target"] = YAML::Load(
                     "{type: chessboard, inner_corners: [9, 6], square: 0.02}");
               },
               {"board.target", "both marker and target"}});
  c.push_back({"UnknownTargetType",
               [&](N& r) {
                 chessboard(r);
                 r["board"]["target"]["type"] = "circles";
               },
               {"board.target.type", "'circles'", "chessboard, charuco"}});
  c.push_back({"ChessboardOneCount",
               [&](N& r) {
                 chessboard(r);
                 r["board"]["target"]["inner_corners"] = YAML::Load("[9]");
               },
               {"board.target.inner_corners", "two integers"}});
  c.push_back({"ChessboardSquareInMillimetres",
               [&](N& r) {
                 chessboard(r);
                 r["board"]["target"]["square"] = 23.6;
               },
               {"board.target.square", "looks like millimetres"}});
  c.push_back({"CharucoMarkerLargerThanSquare",
               [](N& r) {
                 r["board"].remove("marker");
                 r["board"]["target"] = YAML::Load(
                     "{type: charuco, squares: [5, 7], square: 0.03, "
                     "marker: 0.04, dictionary: DICT_6X6_250}");
               },
               {"board.target.marker", "not smaller than the square"}});
  c.push_back({"GridNeedsMoreIdsThanTheDictionary",
               [](N& r) {
                 r["board"].remove("marker");
                 r["board"]["target"] = YAML::Load(
                     "{type: aruco-grid, markers: [8, 8], marker: 0.02, "
                     "separation: 0.005, dictionary: DICT_4X4_50}");
               },
               {"board.target", "ids 0 to 63", "DICT_4X4_50 has ids 0 to 49"}});
  c.push_back({"BoardMountUnknownArm",
               [](N& r) { r["board"]["mount"] = "ABB"; },
               {"board.mount", "'ABB'", "PSM1"}});
  c.push_back({"BoardOnArmWithTouches",
               [](N& r) { r["board"]["mount"] = "PSM1"; },
               {"board.mount", "has touches"}});
  c.push_back({"BoardAndCameraBothOnArms",
               [](N& r) {
                 MakeArmMounted(r);
                 for (auto a : r["arms"]) a.remove("touches");
                 r["board"]["mount"] = "PSM1";
               },
               {"camera.mount", "not both moving"}});
  c.push_back({"MissingImageFile",
               [](N& r) { r["views"][1]["color"] = "color/009.png"; },
               {"views[1].color", "color/009.png", "not found"}});
  // Unknown keys (issue 25, U2): every map, with the closest known key.
  const auto unknown = [&](const std::string& name, std::function<N(N&)> map,
                           const std::string& key, const std::string& field,
                           const std::string& meant) {
    c.push_back(
        {name,
         [=](N& r) { map(r)[key] = 1; },
         {field, "unknown key", "did you mean " + meant + "?", "(line "}});
  };
  unknown(
      "UnknownArmKey", [](N& r) { return r["arms"][0]; }, "touch_sigam",
      "arms[0].touch_sigam", "touch_sigma");
  unknown(
      "UnknownTopLevelKey", [](N& r) { return r; }, "viewz", "viewz", "views");
  unknown(
      "UnknownBoardKey", [](N& r) { return r["board"]; }, "tolerence",
      "board.tolerence", "tolerance");
  unknown(
      "UnknownMarkerKey", [](N& r) { return r["board"]["marker"]; }, "ID",
      "board.marker.ID", "id");
  unknown(
      "UnknownDotKey", [](N& r) { return r["board"]["dots"][2]; }, "xzy",
      "board.dots[2].xzy", "xyz");
  unknown(
      "UnknownTopKey", [](N& r) { return r["board"]["top"]; }, "xyzz",
      "board.top.xyzz", "xyz");
  unknown(
      "UnknownToleranceKey", [](N& r) { return r["board"]["tolerance"]; },
      "inplane", "board.tolerance.inplane", "in_plane");
  unknown(
      "UnknownTouchKey", [](N& r) { return r["arms"][1]["touches"][0]; },
      "smaples", "arms[1].touches[0].smaples", "samples");
  unknown(
      "UnknownCameraKey", [](N& r) { return r["camera"]; }, "corner_sigma",
      "camera.corner_sigma", "corner_sigma_px");
  unknown(
      "UnknownIntrinsicsKey", [](N& r) { return r["camera"]["color"]; },
      "distorsion", "camera.color.distorsion", "distortion");
  unknown(
      "UnknownDepthKey", [](N& r) { return r["camera"]["depth"]; }, "subpixels",
      "camera.depth.subpixels", "subpixel");
  unknown(
      "UnknownViewKey", [](N& r) { return r["views"][1]; }, "colour",
      "views[1].colour", "color");
  c.push_back(
      {"UnknownDivotKey",
       [](N& r) {
         r["board"]["divot"] =
             YAML::Load("{cone_angle_deg: 90, depht_m: 0.0025}");
       },
       {"board.divot.depht_m", "unknown key", "did you mean depth_m?"}});
  c.push_back({"UnknownKeyFarFromAll",
               [](N& r) { r["arms"][0]["colour_of_the_arm"] = "red"; },
               {"arms[0].colour_of_the_arm", "unknown key",
                "an arm has name, touch_sigma, touches"}});
  // Sigmas outside their plausible range (R10): 1e-300 weighs a touch
  // 1e600 and the result is NaN.
  c.push_back({"TouchSigmaTiny",
               [](N& r) { r["arms"][0]["touch_sigma"] = 1e-300; },
               {"arms[0].touch_sigma", "plausible range of a 1-sigma",
                "1e-06 to 0.1 m"}});
  c.push_back({"SubpixelHuge",
               [](N& r) { r["camera"]["depth"]["subpixel"] = 1e300; },
               {"camera.depth.subpixel", "plausible range", "px"}});
  c.push_back({"CornerSigmaTiny",
               [](N& r) { r["camera"]["corner_sigma_px"] = 1e-12; },
               {"camera.corner_sigma_px", "plausible range"}});
  c.push_back({"ToleranceTiny",
               [](N& r) { r["board"]["tolerance"]["flatness"] = 1e-200; },
               {"board.tolerance.flatness", "plausible range"}});
  return c;
}

class InvalidSessionTest : public ::testing::TestWithParam<BadCase> {};

// The in-test session (seed 21) with its images in dir, as a YAML tree.
YAML::Node ValidSessionIn(const fs::path& dir) {
  std::mt19937 rng(21);
  const Session valid = MakeSession(rng);
  WriteImages(valid, dir);
  return YAML::Load(SessionToYaml(valid));
}

TEST_P(InvalidSessionTest, ThrowsInputErrorNamingTheFieldAndWritesNothing) {
  TempDir dir;
  YAML::Node root = ValidSessionIn(dir.path());
  GetParam().mutate(root);
  YAML::Emitter emitter;
  emitter << root;
  WriteText(dir.path() / "session.yaml", emitter.c_str());
  const auto before = Snapshot(dir.path());
  try {
    LoadSession(dir.path());
    ADD_FAILURE() << "no error for:\n" << emitter.c_str();
  } catch (const InputError& e) {
    const std::string message = e.what();
    if (std::getenv("TOUCHCAL_PRINT_ERRORS")) std::cout << message << "\n";
    EXPECT_EQ(e.file(), (dir.path() / "session.yaml").string());
    for (const std::string& part : GetParam().expected) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "'" << part << "' not in: " << message;
    }
  }
  EXPECT_EQ(Snapshot(dir.path()), before);
}

INSTANTIATE_TEST_SUITE_P(Session, InvalidSessionTest,
                         ::testing::ValuesIn(BadCases()),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           return info.param.name;
                         });

// Cases written as text (they cannot be built through yaml-cpp).
struct TextCase {
  std::string name;
  std::string text;
  std::vector<std::string> expected;
};

void PrintTo(const TextCase& c, std::ostream* os) { *os << c.name; }

class InvalidSessionTextTest : public ::testing::TestWithParam<TextCase> {};

TEST_P(InvalidSessionTextTest, ThrowsInputErrorAndWritesNothing) {
  TempDir dir;
  WriteText(dir.path() / "session.yaml", GetParam().text);
  const auto before = Snapshot(dir.path());
  try {
    LoadSession(dir.path() / "session.yaml");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string message = e.what();
    if (std::getenv("TOUCHCAL_PRINT_ERRORS")) std::cout << message << "\n";
    EXPECT_NE(message.find("session.yaml"), std::string::npos) << message;
    for (const std::string& part : GetParam().expected) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "'" << part << "' not in: " << message;
    }
  }
  EXPECT_EQ(Snapshot(dir.path()), before);
}

INSTANTIATE_TEST_SUITE_P(
    Session, InvalidSessionTextTest,
    ::testing::Values(
        TextCase{
            "MalformedYaml",
            "format: touchcal-session/1\nboard:\n  dots: [1, 2\narms: []\n",
            {"malformed YAML", "line 4"}},
        TextCase{"Empty", "", {"empty"}},
        TextCase{"NotAMap", "- 1\n- 2\n", {"expected a map"}},
        TextCase{"DuplicateKey",
                 "format: touchcal-session/1\nname: a\nname: b\n",
                 {"name", "appears twice", "line 3"}},
        TextCase{"LineOfTheBadField",
                 "format: touchcal-session/1\n"
                 "board:\n"
                 "  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}\n"
                 "  dots:\n"
                 "    - {id: 0, xyz: [0.05, 0, 0]}\n"
                 "    - {id: 1, xyz: [0, 0.05, bad]}\n"
                 "arms: []\n",
                 {"board.dots[1].xyz[2]", "line 6"}},
        TextCase{"SecondYamlDocument",
                 "format: touchcal-session/1\n"
                 "board:\n"
                 "  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}\n"
                 "arms: []\n"
                 "---\n"
                 "format: touchcal-session/1\n",
                 {"second YAML document", "line 6"}},
        TextCase{"NothingToCalibrate",
                 "format: touchcal-session/1\n"
                 "board:\n"
                 "  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}\n"
                 "  dots: [{id: 0, xyz: [0.05, 0, 0]}]\n"
                 "arms: []\n",
                 {"arms", "nothing to calibrate"}}),
    [](const ::testing::TestParamInfo<TextCase>& info) {
      return info.param.name;
    });

// A newer minor version of the format (touchcal-session/1.N) may hold keys
// this reader does not know: they are warnings, and the session is the
// same as without them. Version 1 and 1.0 refuse them (the cases above).
TEST(SessionLoad, NewerMinorVersionWarnsAboutUnknownKeys) {
  TempDir dir;
  YAML::Node root = ValidSessionIn(dir.path());
  root["format"] = "touchcal-session/1.3";
  root["arms"][0]["kinematcs_v2"] = 1;
  root["recorded_by"] = "rig 2";
  YAML::Emitter emitter;
  emitter << root;
  WriteText(dir.path() / "session.yaml", emitter.c_str());
  WarningCollector collect;
  const std::vector<std::string>& warnings = collect.warnings;
  Session loaded;
  EXPECT_NO_THROW(loaded = LoadSession(dir.path()));
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("recorded_by: unknown key"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[0].find("touchcal-session/1.3"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("arms[0].kinematcs_v2: unknown key; did you "
                             "mean kinematics?"),
            std::string::npos)
      << warnings[1];
  EXPECT_EQ(loaded.format, "touchcal-session/1");
  std::mt19937 rng(21);
  ExpectSessionsEqual(loaded, MakeSession(rng));
  // 1.0 is version 1: the same keys are refused.
  root["format"] = "touchcal-session/1.0";
  YAML::Emitter v10;
  v10 << root;
  EXPECT_THROW(SessionFromYaml(v10.c_str(), dir.path(), false), InputError);
  root.remove("recorded_by");
  root["arms"][0].remove("kinematcs_v2");
  YAML::Emitter clean;
  clean << root;
  EXPECT_NO_THROW(SessionFromYaml(clean.c_str(), dir.path(), false));
}

// The dVRK kinematics keys of the format's design (arms[i].kinematics, a
// touch's quat_xyzw and joints) keep loading: accepted, with one warning
// each that they are not used yet.
TEST(SessionLoad, DesignedKinematicsKeysLoadWithAWarning) {
  TempDir dir;
  YAML::Node root = ValidSessionIn(dir.path());
  root["arms"][0]["kinematics"] =
      YAML::Load("{rcm: [0, 0, 0], insertion_offset_sigma: 0.005}");
  for (int k = 0; k < 2; ++k) {
    root["arms"][0]["touches"][k]["quat_xyzw"] = YAML::Load("[0, 0, 0, 1]");
    root["arms"][0]["touches"][k]["joints"] = YAML::Load("[0.1, 0.2]");
  }
  YAML::Emitter emitter;
  emitter << root;
  WriteText(dir.path() / "session.yaml", emitter.c_str());
  WarningCollector collect;
  Session loaded;
  EXPECT_NO_THROW(loaded = LoadSession(dir.path()));
  ASSERT_EQ(collect.warnings.size(), 3u);
  EXPECT_NE(collect.warnings[0].find("arms[0].kinematics: the dVRK "
                                     "kinematics model is not used"),
            std::string::npos)
      << collect.warnings[0];
  EXPECT_NE(collect.warnings[1].find("arms[0].touches[0].quat_xyzw"),
            std::string::npos);
  EXPECT_NE(collect.warnings[2].find("arms[0].touches[0].joints"),
            std::string::npos);
  std::mt19937 rng(21);
  ExpectSessionsEqual(loaded, MakeSession(rng));
}

// A ROS bag passed where a session goes is named as one (issue 25, U10),
// not parsed as YAML ("line 339: nesting deeper than 64 levels").
TEST(SessionLoad, RosBagIsNamedAsABag) {
  TempDir dir;
  const auto message = [](const fs::path& path) {
    try {
      LoadSession(path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  WriteText(dir.path() / "x.bag",
            "#ROSBAG V2.0\n" + std::string(400, '[') + "\x01\x02");
  std::string m = message(dir.path() / "x.bag");
  EXPECT_NE(m.find("not a session; it looks like a ROS 1 bag (#ROSBAG V2.0)"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("import-session --format rosbag "), std::string::npos) << m;
  WriteText(dir.path() / "y.mcap", std::string("\x89MCAP0\r\n", 8) + "[[[[");
  m = message(dir.path() / "y.mcap");
  EXPECT_NE(m.find("an MCAP bag"), std::string::npos) << m;
  EXPECT_NE(m.find("--format rosbag2"), std::string::npos) << m;
  WriteText(dir.path() / "z.db3", std::string("SQLite format 3\0", 16));
  EXPECT_NE(message(dir.path() / "z.db3").find(".db3"), std::string::npos);
  fs::create_directories(dir.path() / "bag2");
  WriteText(dir.path() / "bag2" / "metadata.yaml",
            "rosbag2_bagfile_information: {}\n");
  m = message(dir.path() / "bag2");
  EXPECT_NE(m.find("a rosbag2 folder"), std::string::npos) << m;
}

TEST(SessionLoad, MissingFileAndFolderWithoutSession) {
  TempDir dir;
  try {
    LoadSession(dir.path() / "nope" / "session.yaml");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos);
  }
  try {
    LoadSession(dir.path());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no session.yaml"), std::string::npos);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(SessionLoad, SymlinkLeavingTheFolderIsRejected) {
  std::mt19937 rng(22);
  Session s = MakeSession(rng);
  TempDir outside;
  TempDir dir;
  WriteImages(s, dir.path());
  WriteImages(s, outside.path());
  fs::create_directory_symlink(outside.path() / "color", dir.path() / "linked");
  s.views[0].color = "linked/000.png";
  SaveSession(s, dir.path());
  try {
    LoadSession(dir.path());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "views[0].color");
    EXPECT_NE(std::string(e.what()).find("symbolic link"), std::string::npos);
  }
}

TEST(SessionLoad, TinyQuaternionDeviationIsNormalised) {
  std::mt19937 rng(23);
  Session s = MakeSession(rng);
  s.camera->mount = "ECM";
  for (View& v : s.views) v.arm_pose = Rigid3::Identity();
  TempDir dir;
  WriteImages(s, dir.path());
  YAML::Node root = YAML::Load(SessionToYaml(s));
  YAML::Node q;
  for (double v : {0.0, 0.6, 0.0, -0.8004}) q.push_back(v);  // norm 1.0003
  root["views"][0]["arm_pose"]["quat_xyzw"] = q;
  YAML::Emitter e;
  e << root;
  WriteText(dir.path() / "session.yaml", e.c_str());
  const Session loaded = LoadSession(dir.path());
  const Eigen::Quaterniond& lq = loaded.views[0].arm_pose->q;
  EXPECT_NEAR(lq.norm(), 1.0, 1e-15);  // rounding of one division
  EXPECT_GE(lq.w(), 0.0);              // sign convention of Rigid3
  EXPECT_NEAR(lq.y(), -0.6 / 1.0003, 1e-4);
}

TEST(SessionLoad, FourDistortionNumbersPadK3) {
  std::mt19937 rng(24);
  const Session s = MakeSession(rng);
  TempDir dir;
  WriteImages(s, dir.path());
  YAML::Node root = YAML::Load(SessionToYaml(s));
  YAML::Node d;
  for (double v : {0.1, -0.2, 0.001, 0.002}) d.push_back(v);
  root["camera"]["color"]["distortion"] = d;
  YAML::Emitter e;
  e << root;
  WriteText(dir.path() / "session.yaml", e.c_str());
  const Session loaded = LoadSession(dir.path());
  const std::array<double, 5> expected{0.1, -0.2, 0.001, 0.002, 0.0};
  EXPECT_EQ(loaded.camera->color.distortion, expected);
}

TEST(SessionLoad, CarrierArmMayHaveNoTouches) {
  std::mt19937 rng(25);
  Session s = MakeSession(rng);
  s.camera->mount = "ECM";
  s.arms[2].touches.clear();
  for (View& v : s.views) v.arm_pose = Rigid3::Identity();
  TempDir dir;
  WriteImages(s, dir.path());
  SaveSession(s, dir.path());
  EXPECT_TRUE(LoadSession(dir.path()).arms[2].touches.empty());
  // Any other arm without touches is still an error.
  s.camera->mount = "fixed";
  for (View& v : s.views) v.arm_pose.reset();
  SaveSession(s, dir.path());
  EXPECT_THROW(LoadSession(dir.path()), InputError);
}

TEST(SessionRoundTrip, TargetsAndBoardOnArm) {
  std::mt19937 rng(29);
  for (const char* target :
       {"{type: chessboard, inner_corners: [9, 6], square: 0.0236}",
        "{type: charuco, squares: [5, 7], square: 0.036195, marker: 0.018256, "
        "dictionary: DICT_6X6_250, first_id: 3}",
        "{type: aruco-grid, markers: [4, 3], marker: 0.0256, separation: "
        "0.0066, dictionary: DICT_4X4_250}"}) {
    SCOPED_TRACE(target);
    Session s = MakeSession(rng);
    YAML::Node root = YAML::Load(SessionToYaml(s));
    root["board"].remove("marker");
    root["board"]["target"] = YAML::Load(target);
    root["board"]["mount"] = "PSM2";
    root["board"]["dots"] = YAML::Node(YAML::NodeType::Sequence);
    // Only the carrier: without touches, and without even the key.
    YAML::Node carrier = YAML::Load("{name: PSM2, touch_sigma: 0.001}");
    root["arms"] = YAML::Node(YAML::NodeType::Sequence);
    root["arms"].push_back(carrier);
    for (auto v : root["views"])
      v["arm_pose"] =
          YAML::Load("{xyz: [0.1, 0.2, 0.3], quat_xyzw: [0, 0, 0, 1]}");
    YAML::Emitter emitter;
    emitter << root;
    const Session parsed = SessionFromYaml(emitter.c_str());
    EXPECT_EQ(parsed.board.mount, "PSM2");
    EXPECT_EQ(parsed.CarrierArm(), "PSM2");
    EXPECT_TRUE(parsed.TargetOnArm());
    EXPECT_FALSE(parsed.board.target.IsMarker());
    EXPECT_TRUE(parsed.board.dots.empty());
    const std::string yaml = SessionToYaml(parsed);
    const Session again = SessionFromYaml(yaml);
    EXPECT_EQ(SessionToYaml(again), yaml);
    EXPECT_EQ(again.board.target.type, parsed.board.target.type);
    EXPECT_EQ(again.board.target.nx, parsed.board.target.nx);
    EXPECT_EQ(again.board.target.ny, parsed.board.target.ny);
    EXPECT_EQ(again.board.target.square, parsed.board.target.square);
    EXPECT_EQ(again.board.target.marker, parsed.board.target.marker);
    EXPECT_EQ(again.board.target.separation, parsed.board.target.separation);
    EXPECT_EQ(again.board.target.dictionary, parsed.board.target.dictionary);
    EXPECT_EQ(again.board.target.first_id, parsed.board.target.first_id);
  }
}

TEST(SessionValidate, FromYamlInMemory) {
  std::mt19937 rng(27);
  const Session s = MakeSession(rng);
  // No image checks by default: the images do not exist anywhere.
  ExpectSessionsEqual(s, SessionFromYaml(SessionToYaml(s)));
  try {
    SessionFromYaml(SessionToYaml(s), "/nonexistent-folder", true, "x.yaml");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "x.yaml");
    EXPECT_EQ(e.field(), "views[0].color");
  }
}

TEST(SessionValidate, InMemorySessionGetsTheSameChecks) {
  std::mt19937 rng(26);
  Session s = MakeSession(rng);
  EXPECT_NO_THROW(ValidateSession(s));
  s.arms[0].touches[2].samples[0].x() = std::nan("");
  try {
    ValidateSession(s);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "arms[0].touches[2].xyz[0]");
  }
}

// ---------------------------------------------------------------------------
// Images.

class SessionImagesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937 rng(31);
    session_ = MakeSession(rng);
    WriteImages(session_, dir_.path());
    SaveSession(session_, dir_.path());
    session_ = LoadSession(dir_.path());
  }
  void ExpectError(const std::function<void()>& load, const std::string& field,
                   const std::string& part) {
    const auto before = Snapshot(dir_.path());
    try {
      load();
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << e.what();
    }
    EXPECT_EQ(Snapshot(dir_.path()), before);
  }
  fs::path File(const std::string& rel) const { return dir_.path() / rel; }

  TempDir dir_;
  Session session_;
};

TEST_F(SessionImagesTest, ValidImagesLoad) {
  const cv::Mat grey = LoadColorImage(session_, 0);
  EXPECT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(grey.cols, kWidth);
  EXPECT_EQ(grey.rows, kHeight);
  // BGR (90, 120, 200) -> 0.114 B + 0.587 G + 0.299 R = 140.5.
  EXPECT_NEAR(grey.at<uint8_t>(5, 5), 140.5, 1.0);
  const cv::Mat depth = LoadDepthImage(session_, 1);
  EXPECT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.at<uint16_t>(3, 4), 3000);
  EXPECT_NO_THROW(ValidateSessionImages(session_));
  // A grey colour image is fine too.
  cv::imwrite(File("color/001.png").string(),
              cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(77)));
  EXPECT_EQ(LoadColorImage(session_, 1).at<uint8_t>(0, 0), 77);
}

TEST_F(SessionImagesTest, WrongColorSize) {
  cv::imwrite(File("color/001.png").string(),
              cv::Mat(kHeight + 2, kWidth, CV_8UC3, cv::Scalar(1, 2, 3)));
  ExpectError([&] { LoadColorImage(session_, 1); }, "views[1].color", "64x50");
  ExpectError([&] { ValidateSessionImages(session_); }, "views[1].color",
              "camera.color says 64x48");
}

TEST_F(SessionImagesTest, SixteenBitColor) {
  cv::imwrite(File("color/000.png").string(),
              cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(1000)));
  ExpectError([&] { LoadColorImage(session_, 0); }, "views[0].color",
              "must be 8-bit");
}

TEST_F(SessionImagesTest, ColorWithAlpha) {
  cv::imwrite(File("color/000.png").string(),
              cv::Mat(kHeight, kWidth, CV_8UC4, cv::Scalar(1, 2, 3, 255)));
  ExpectError([&] { LoadColorImage(session_, 0); }, "views[0].color",
              "4 channels");
}

TEST_F(SessionImagesTest, EightBitDepth) {
  cv::imwrite(File("depth/000.png").string(),
              cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(10)));
  ExpectError([&] { LoadDepthImage(session_, 0); }, "views[0].depth",
              "16-bit single-channel");
}

TEST_F(SessionImagesTest, WrongDepthSize) {
  cv::imwrite(File("depth/001.png").string(),
              cv::Mat(kHeight, kWidth / 2, CV_16UC1, cv::Scalar(10)));
  ExpectError([&] { LoadDepthImage(session_, 1); }, "views[1].depth", "32x48");
}

TEST_F(SessionImagesTest, NotAnImage) {
  WriteText(File("color/000.png"), "this is not a png");
  ExpectError([&] { LoadColorImage(session_, 0); }, "views[0].color",
              "cannot be decoded");
}

TEST_F(SessionImagesTest, ImageRemovedAfterLoading) {
  fs::remove(File("depth/001.png"));
  ExpectError([&] { LoadDepthImage(session_, 1); }, "views[1].depth",
              "not found");
}

TEST_F(SessionImagesTest, ViewIndexOutOfRangeAndNotAligned) {
  ExpectError([&] { LoadColorImage(session_, 5); }, "views[5]", "2 view(s)");
  session_.camera->depth.aligned_to_color = false;
  ExpectError([&] { LoadDepthImage(session_, 0); },
              "camera.depth.aligned_to_color", "aligned to the colour");
}

// ---------------------------------------------------------------------------
// Small members.

TEST(SessionMembers, DotIndexMeanFindArmIntrinsics) {
  std::mt19937 rng(41);
  Session s = MakeSession(rng);
  std::swap(s.board.dots[0], s.board.dots[3]);
  EXPECT_EQ(s.board.DotIndex(3), 0);
  EXPECT_EQ(s.board.DotIndex(0), 3);
  EXPECT_EQ(s.board.DotIndex(99), -1);

  Touch t;
  t.samples = {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(3, 2, 1),
               Eigen::Vector3d(2, 5, 2)};
  EXPECT_TRUE(t.Mean().isApprox(Eigen::Vector3d(2, 3, 2), 1e-15));
  EXPECT_FALSE(Touch().Mean().allFinite());

  ASSERT_NE(s.FindArm("PSM2"), nullptr);
  EXPECT_EQ(s.FindArm("PSM2")->name, "PSM2");
  EXPECT_EQ(s.FindArm("PSM3"), nullptr);

  const ColorIntrinsics& k = s.camera->color;
  const cv::Mat K = k.CameraMatrix();
  EXPECT_EQ(K.type(), CV_64F);
  EXPECT_EQ(K.at<double>(0, 0), k.fx);
  EXPECT_EQ(K.at<double>(1, 1), k.fy);
  EXPECT_EQ(K.at<double>(0, 2), k.cx);
  EXPECT_EQ(K.at<double>(1, 2), k.cy);
  EXPECT_EQ(K.at<double>(2, 2), 1.0);
  EXPECT_EQ(K.at<double>(1, 0), 0.0);
  const cv::Mat D = k.DistortionCoeffs();
  ASSERT_EQ(D.cols, 5);
  EXPECT_EQ(D.at<double>(0, 4), k.distortion[4]);
  EXPECT_TRUE(k.HasDistortion());
  EXPECT_FALSE(ColorIntrinsics().HasDistortion());
  EXPECT_EQ(ArucoDictionaryId("DICT_APRILTAG_36h11"),
            static_cast<int>(cv::aruco::DICT_APRILTAG_36h11));
  EXPECT_EQ(ArucoDictionaryId("DICT_4X4_50"), 0);
  EXPECT_EQ(ArucoDictionaryId("dict_4x4_50"), -1);
}

TEST(ObserveArms, MeansIndicesAndTop) {
  std::mt19937 rng(42);
  Session s = MakeSession(rng);
  std::reverse(s.board.dots.begin(), s.board.dots.end());  // ids != indices
  const std::vector<ArmObservations> arms = ObserveArms(s);
  ASSERT_EQ(arms.size(), 3u);
  for (size_t a = 0; a < arms.size(); ++a) {
    EXPECT_EQ(arms[a].name, s.arms[a].name);
    EXPECT_EQ(arms[a].touch_sigma, s.arms[a].touch_sigma);
    ASSERT_EQ(arms[a].touches.size(), s.arms[a].touches.size());
    for (size_t k = 0; k < arms[a].touches.size(); ++k) {
      const Touch& touch = s.arms[a].touches[k];
      const TouchObservation& obs = arms[a].touches[k];
      EXPECT_EQ(obs.is_top, touch.is_top);
      EXPECT_EQ(obs.num_samples, static_cast<int>(touch.samples.size()));
      EXPECT_TRUE(obs.p_in_arm.isApprox(touch.Mean(), 1e-15));
      if (touch.is_top) {
        EXPECT_EQ(obs.dot_index, -1);
      } else {
        ASSERT_GE(obs.dot_index, 0);
        EXPECT_EQ(s.board.dots[obs.dot_index].id, touch.dot);
      }
    }
  }
  EXPECT_EQ(arms[0].touches[1].num_samples, 3);

  Observations o;
  o.arms = arms;
  EXPECT_EQ(o.FindArm("ECM"), &o.arms[2]);
  EXPECT_EQ(o.FindArm("nope"), nullptr);
  o.views.resize(4);
  o.views[1].marker_found = true;
  o.views[3].marker_found = true;
  EXPECT_EQ(o.NumViewsWithMarker(), 2);

  s.arms[1].touches[0].dot = 99;
  EXPECT_THROW(ObserveArms(s), InputError);
}

// The fingerprint of a session: what the observations are made of, not its
// name or folder.
TEST(SessionFingerprint, ChangesWithTheDataNotWithTheName) {
  const fs::path src =
      fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / "paper-fixed-camera";
  TempDir dir;
  fs::copy(src, dir.path() / "s", fs::copy_options::recursive);
  const Session a = LoadSession(dir.path() / "s");
  const std::string fa = SessionFingerprint(a);
  EXPECT_EQ(fa.rfind("fnv1a64:", 0), 0u) << fa;
  EXPECT_EQ(fa.size(), 8u + 16u);
  EXPECT_EQ(SessionFingerprint(LoadSession(src)),
            fa);  // the folder does not matter
  Session renamed = a;
  renamed.name = "another name";
  EXPECT_EQ(SessionFingerprint(renamed), fa);
  Session touched = a;
  touched.arms[0].touches[0].samples[0].x() += 1e-6;
  EXPECT_NE(SessionFingerprint(touched), fa);
  // One byte of one image.
  const fs::path image = dir.path() / "s" / a.views[0].color;
  std::string bytes;
  {
    std::ifstream in(image, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[bytes.size() / 2] ^= 1;
  {
    std::ofstream out(image, std::ios::binary | std::ios::trunc);
    out << bytes;
  }
  EXPECT_NE(SessionFingerprint(a), fa);
}

}  // namespace
}  // namespace touchcal
