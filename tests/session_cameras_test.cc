// The cameras: list of touchcal-session/1 (docs/session-format.md, "Several
// cameras and stereo"): exact round trips of a stereo camera and several
// cameras, a v1 session written as a one-camera list reads as the same
// session (every bundled dataset), and one test per validation error (file,
// field and line in the message).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/observations.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

ColorIntrinsics Intrinsics(double f, double k1) {
  ColorIntrinsics k;
  k.width = kWidth;
  k.height = kHeight;
  k.fx = f;
  k.fy = f * 1.0000000000000002;
  k.cx = 31.7;
  k.cy = 24.1;
  k.distortion = {k1, 0.1 / 3, 1e-4 / 7, 0, -0.01 / 3};
  return k;
}

// An endoscope (stereo, on ECM, no depth) and a fixed RealSense (measured
// depth), three views; the RealSense misses view 1.
Session MakeStereoSession() {
  Session s;
  s.name = "stereo-unit";
  s.board.marker = {"DICT_4X4_50", 3, 0.010};
  for (int i = 0; i < 6; ++i) {
    const double a = 2 * M_PI * i / 6;
    s.board.dots.push_back(
        {i, Eigen::Vector3d(0.015 * std::cos(a), 0.015 * std::sin(a), 0)});
  }
  Arm psm;
  psm.name = "PSM1";
  for (int i = 0; i < 4; ++i) {
    Touch t;
    t.dot = i;
    t.samples.push_back(s.board.dots[i].xyz + Eigen::Vector3d(0.1, 0, -0.1));
    psm.touches.push_back(t);
  }
  s.arms.push_back(psm);
  Arm ecm;
  ecm.name = "ECM";
  s.arms.push_back(ecm);

  Camera endo;
  endo.name = "endoscope";
  endo.mount = "ECM";
  endo.color = Intrinsics(60.0 / 7, -0.3 / 7);
  endo.depth_source = DepthSource::kNone;
  endo.corner_sigma_px = 0.25;
  StereoPartner right;
  right.color = Intrinsics(61.0 / 7, -0.29 / 7);
  right.T_left_right.t = Eigen::Vector3d(0.005 / 3, 1e-5 / 7, -2e-5 / 3);
  right.T_left_right.q = Eigen::Quaterniond(
      Eigen::AngleAxisd(0.01 / 3, Eigen::Vector3d(1, 2, 3).normalized()));
  Matrix6d cov = Matrix6d::Identity() * 1e-8;
  cov.bottomRightCorner<3, 3>() *= 10.0 / 3;
  cov(0, 4) = cov(4, 0) = 1e-9 / 7;
  right.covariance = cov;
  endo.right = right;
  s.camera = endo;

  Camera d435;
  d435.name = "d435";
  d435.color = Intrinsics(61.5 / 7, 0.01 / 3);
  d435.depth.scale = 1.0e-4;
  s.more_cameras.push_back(d435);
  s.cameras_list = true;

  for (int i = 0; i < 3; ++i) {
    View v;
    const std::string n = "00" + std::to_string(i) + ".png";
    v.color = "left/" + n;
    v.right = "right/" + n;
    v.more.resize(1);
    if (i != 1) v.more[0] = {"d435/color/" + n, "", "d435/depth/" + n};
    Rigid3 pose;
    pose.t = Eigen::Vector3d(0.01 * i, -0.02 / 3, 0.1 / 7);
    pose.q = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.1 * i + 0.05, Eigen::Vector3d::UnitY()));
    v.arm_pose = pose;
    s.views.push_back(v);
  }
  return s;
}

void WriteImages(const Session& s, const fs::path& dir) {
  const cv::Mat color(kHeight, kWidth, CV_8UC3, cv::Scalar(90, 120, 200));
  const cv::Mat depth(kHeight, kWidth, CV_16UC1, cv::Scalar(3000));
  auto write = [&](const std::string& rel, const cv::Mat& image) {
    if (rel.empty()) return;
    fs::create_directories((dir / rel).parent_path());
    cv::imwrite((dir / rel).string(), image);
  };
  for (const View& v : s.views) {
    write(v.color, color);
    write(v.right, color);
    write(v.depth, depth);
    for (const ViewImages& m : v.more) {
      write(m.color, color);
      write(m.right, color);
      write(m.depth, depth);
    }
  }
}

void ExpectCamerasEqual(const Camera& a, const Camera& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.mount, b.mount);
  EXPECT_EQ(a.color.fx, b.color.fx);
  EXPECT_EQ(a.color.fy, b.color.fy);
  EXPECT_EQ(a.color.cx, b.color.cx);
  EXPECT_EQ(a.color.distortion, b.color.distortion);
  EXPECT_EQ(a.depth_source, b.depth_source);
  EXPECT_EQ(a.depth.scale, b.depth.scale);
  EXPECT_EQ(a.corner_sigma_px, b.corner_sigma_px);
  ASSERT_EQ(a.right.has_value(), b.right.has_value());
  if (!a.right) return;
  EXPECT_EQ(a.right->color.fx, b.right->color.fx);
  EXPECT_EQ(a.right->color.distortion, b.right->color.distortion);
  EXPECT_EQ(a.right->T_left_right.t, b.right->T_left_right.t);
  EXPECT_EQ(a.right->T_left_right.q.coeffs(), b.right->T_left_right.q.coeffs());
  ASSERT_EQ(a.right->covariance.has_value(), b.right->covariance.has_value());
  if (a.right->covariance)
    EXPECT_EQ(*a.right->covariance, *b.right->covariance);
}

TEST(SessionCameras, StereoAndSeveralCamerasRoundTripExactly) {
  const Session s = MakeStereoSession();
  TempDir dir;
  WriteImages(s, dir.path());
  SaveSession(s, dir.path());
  const Session loaded = LoadSession(dir.path());
  EXPECT_TRUE(loaded.cameras_list);
  ASSERT_TRUE(loaded.camera);
  ExpectCamerasEqual(*s.camera, *loaded.camera);
  ASSERT_EQ(loaded.more_cameras.size(), 1u);
  ExpectCamerasEqual(s.more_cameras[0], loaded.more_cameras[0]);
  ASSERT_EQ(loaded.views.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(loaded.views[i].color, s.views[i].color);
    EXPECT_EQ(loaded.views[i].right, s.views[i].right);
    ASSERT_EQ(loaded.views[i].more.size(), 1u);
    EXPECT_EQ(loaded.views[i].more[0].color, s.views[i].more[0].color);
    EXPECT_EQ(loaded.views[i].more[0].depth, s.views[i].more[0].depth);
    EXPECT_EQ(loaded.views[i].arm_pose->t, s.views[i].arm_pose->t);
  }
  EXPECT_TRUE(loaded.views[1].more[0].Empty());
  EXPECT_EQ(SessionToYaml(loaded), SessionToYaml(s));
  // The fingerprint covers the right eye's and the other camera's images.
  const std::string before = SessionFingerprint(loaded);
  WriteText(dir.path() / "right/002.png", "not the same bytes");
  EXPECT_NE(SessionFingerprint(loaded), before);
  WriteText(dir.path() / "d435/color/002.png", "other bytes");
  const std::string after = SessionFingerprint(loaded);
  WriteText(dir.path() / "d435/color/002.png", "yet other bytes");
  EXPECT_NE(SessionFingerprint(loaded), after);
}

TEST(SessionCameras, ListFormIsWrittenWhenNeeded) {
  Session s = MakeStereoSession();
  s.cameras_list = false;  // a right eye and depth none need the list
  const std::string text = SessionToYaml(s);
  EXPECT_NE(text.find("\ncameras:\n  - name: endoscope\n    mount: ECM\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("    depth: {source: none}\n"), std::string::npos)
      << text;
  EXPECT_NE(
      text.find(
          "\n  - images:\n      endoscope: {color: left/000.png, right: "
          "right/000.png}\n      d435: {color: d435/color/000.png, depth: "
          "d435/depth/000.png}\n    arm_pose: {xyz: "),
      std::string::npos)
      << text;
  EXPECT_EQ(text.find("\ncamera:"), std::string::npos);
}

// Observe observes every camera of the list: the further ones in
// Observations::more_cameras, each as the one camera of its slice.
TEST(SessionCameras, ObserveObservesEveryCamera) {
  Session s = MakeStereoSession();
  s.views.clear();
  const Observations obs = Observe(s);
  std::string all;
  for (const std::string& w : obs.warnings) all += w + "\n";
  EXPECT_EQ(all.find("not observed"), std::string::npos) << all;
  EXPECT_EQ(all.find("camera endoscope"), std::string::npos) << all;
  ASSERT_EQ(obs.more_cameras.size(), 1u);
  EXPECT_EQ(obs.more_cameras[0].camera.name, "d435");
  const Observations slice = obs.CameraSlice(0);
  EXPECT_EQ(slice.camera_frame, "d435");
  EXPECT_EQ(slice.camera->name, "d435");
  EXPECT_TRUE(slice.more_cameras.empty());
  EXPECT_THROW(obs.CameraSlice(1), CalibrationError);
}

// A v1 file and the same session as a one-camera list: the same session
// (and the same fingerprint), and the list form reads back to the v1 text.
TEST(SessionCameras, EveryBundledDatasetAsAOneCameraList) {
  const fs::path datasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";
  int tested = 0;
  for (const auto& entry : fs::directory_iterator(datasets)) {
    const fs::path yaml = entry.path() / "session.yaml";
    if (!fs::is_regular_file(yaml)) continue;
    SCOPED_TRACE(yaml.string());
    const Session v1 = LoadSession(entry.path());
    if (!v1.camera) continue;
    // A v1 file (a stereo dataset has no v1 form).
    if (v1.NeedsCamerasList()) continue;
    EXPECT_FALSE(v1.cameras_list);
    Session list = v1;
    list.cameras_list = true;
    const std::string list_text = SessionToYaml(list);
    ASSERT_NE(list_text.find("\ncameras:\n  - name: "), std::string::npos);
    const Session back =
        SessionFromYaml(list_text, entry.path(), /*check_files=*/true);
    EXPECT_TRUE(back.cameras_list);
    EXPECT_TRUE(back.more_cameras.empty());
    EXPECT_EQ(SessionToYaml(back), list_text);
    Session as_v1 = back;
    as_v1.cameras_list = false;
    EXPECT_EQ(SessionToYaml(as_v1), SessionToYaml(v1));
    EXPECT_EQ(SessionFingerprint(back), SessionFingerprint(v1));
    ++tested;
  }
  EXPECT_GE(tested, 2);
}

// ---------------------------------------------------------------------------
// Validation: each case mutates the valid stereo session's YAML.

struct BadCase {
  std::string name;
  std::function<void(YAML::Node&)> mutate;
  std::vector<std::string> expected;  // all must appear in the message
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

std::vector<BadCase> BadCases() {
  using N = YAML::Node;
  std::vector<BadCase> c;
  c.push_back({"BothCameraAndCameras",
               [](N& r) { r["camera"] = r["cameras"][0]; },
               {"cameras", "both camera and cameras"}});
  c.push_back({"EmptyCameras",
               [](N& r) { r["cameras"] = YAML::Load("[]"); },
               {"cameras", "is empty"}});
  c.push_back(
      {"NameMissing",
       [](N& r) { r["cameras"][1].remove("name"); },
       {"cameras[1].name", "every camera of a cameras: list has a name"}});
  c.push_back({"DuplicateName",
               [](N& r) { r["cameras"][1]["name"] = "endoscope"; },
               {"cameras[1].name", "is also cameras[0]"}});
  c.push_back({"NameOfAnArm",
               [](N& r) { r["cameras"][1]["name"] = "PSM1"; },
               {"cameras[1].name", "cannot name a camera"}});
  c.push_back({"UnknownMount",
               [](N& r) { r["cameras"][1]["mount"] = "PSM9"; },
               {"cameras[1].mount", "neither 'fixed' nor the name of an arm"}});
  c.push_back({"SecondOnAnotherArm",
               [](N& r) { r["cameras"][1]["mount"] = "PSM1"; },
               {"cameras[1].mount", "ride on one arm at most"}});
  c.push_back({"FirstFixedSecondOnArm",
               [](N& r) {
                 r["cameras"][0]["mount"] = "fixed";
                 r["cameras"][1]["mount"] = "ECM";
                 for (auto v : r["views"]) v.remove("arm_pose");
               },
               {"cameras[1].mount", "list the camera on the arm first"}});
  c.push_back(
      {"BadDepthSource",
       [](N& r) { r["cameras"][0]["depth"]["source"] = "sgbm"; },
       {"cameras[0].depth.source", "'sgbm'", "measured", "stereo", "none"}});
  c.push_back({"StereoDepthWithoutRightEye",
               [](N& r) {
                 r["cameras"][1]["depth"] = YAML::Load("{source: stereo}");
                 for (auto v : r["views"])
                   if (v["images"]["d435"]) v["images"]["d435"].remove("depth");
               },
               {"cameras[1].depth.source", "no right eye"}});
  c.push_back({"ScaleWithoutMeasuredDepth",
               [](N& r) { r["cameras"][0]["depth"]["scale"] = 0.001; },
               {"cameras[0].depth.scale", "only measured depth"}});
  c.push_back({"RightColorMissing",
               [](N& r) { r["cameras"][0]["right"].remove("color"); },
               {"cameras[0].right.color", "missing"}});
  c.push_back({"RightFocalInMillimetres",
               [](N& r) { r["cameras"][0]["right"]["color"]["fx"] = 4e6; },
               {"cameras[0].right.color.fx", "not a plausible focal length"}});
  c.push_back({"BaselineInMillimetres",
               [](N& r) {
                 r["cameras"][0]["right"]["T_left_right"]["xyz"] =
                     YAML::Load("[5.0, 0, 0]");
               },
               {"cameras[0].right.T_left_right.xyz", "baseline of 5 m"}});
  c.push_back({"ZeroBaseline",
               [](N& r) {
                 r["cameras"][0]["right"]["T_left_right"]["xyz"] =
                     YAML::Load("[0.0, 0, 0]");
               },
               {"cameras[0].right.T_left_right.xyz", "baseline"}});
  c.push_back(
      {"CovarianceNotPositiveDefinite",
       [](N& r) {
         N cov = r["cameras"][0]["right"]["T_left_right"]["covariance"];
         cov[0] = -1e-8;
       },
       {"cameras[0].right.T_left_right.covariance", "positive definite"}});
  c.push_back({"CovarianceOf1e300",  // issue 25, R10: a sigma of 1e150 m
               [](N& r) {
                 N cov = r["cameras"][0]["right"]["T_left_right"]["covariance"];
                 for (int i = 0; i < 36; i += 7) cov[i] = 1e300;
               },
               {"cameras[0].right.T_left_right.covariance",
                "variance of 1e+300", "at most 100"}});
  c.push_back({"CovarianceTooShort",
               [](N& r) {
                 r["cameras"][0]["right"]["T_left_right"]["covariance"] =
                     YAML::Load("[1.0e-8, 0, 0]");
               },
               {"cameras[0].right.T_left_right.covariance"}});
  c.push_back({"FlatColorInListForm",
               [](N& r) { r["views"][0]["color"] = "left/000.png"; },
               {"views[0].color", "images: {<camera name>"}});
  c.push_back({"ImagesMissing",
               [](N& r) { r["views"][2].remove("images"); },
               {"views[2].images", "missing"}});
  c.push_back({"ImagesOfAnUnknownCamera",
               [](N& r) {
                 r["views"][0]["images"]["zed"] =
                     r["views"][0]["images"]["d435"];
               },
               {"views[0].images.zed", "not a camera of this session",
                "endoscope, d435"}});
  c.push_back(
      {"FirstCameraNotInView",
       [](N& r) { r["views"][0]["images"].remove("endoscope"); },
       {"views[0].images.endoscope", "every view holds the first camera"}});
  c.push_back(
      {"RightImageOfAMonoCamera",
       [](N& r) { r["views"][0]["images"]["d435"]["right"] = "left/000.png"; },
       {"views[0].images.d435.right", "has no right eye"}});
  c.push_back({"DepthImageOfACameraWithoutDepth",
               [](N& r) {
                 r["views"][0]["images"]["endoscope"]["depth"] =
                     "d435/depth/000.png";
               },
               {"views[0].images.endoscope.depth", "depth source none"}});
  c.push_back(
      {"MissingRightImage",
       [](N& r) {
         r["views"][1]["images"]["endoscope"]["right"] = "right/009.png";
       },
       {"views[1].images.endoscope.right", "right/009.png", "not found"}});
  return c;
}

class InvalidCamerasTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(InvalidCamerasTest, ThrowsInputErrorNamingFileFieldAndLine) {
  const Session valid = MakeStereoSession();
  TempDir dir;
  WriteImages(valid, dir.path());
  YAML::Node root = YAML::Load(SessionToYaml(valid));
  GetParam().mutate(root);
  YAML::Emitter emitter;
  emitter << root;
  WriteText(dir.path() / "session.yaml", emitter.c_str());
  try {
    LoadSession(dir.path());
    ADD_FAILURE() << "no error for:\n" << emitter.c_str();
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(e.file(), (dir.path() / "session.yaml").string());
    EXPECT_NE(message.find("line "), std::string::npos) << message;
    for (const std::string& part : GetParam().expected)
      EXPECT_NE(message.find(part), std::string::npos)
          << "'" << part << "' not in: " << message;
  }
}

INSTANTIATE_TEST_SUITE_P(Session, InvalidCamerasTest,
                         ::testing::ValuesIn(BadCases()),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           return info.param.name;
                         });

// The v1 camera block keeps the v1 grammar: no right eye, no depth source.
TEST(SessionCameras, V1CameraBlockRejectsTheListOnlyFields) {
  const Session valid = MakeStereoSession();
  YAML::Node root = YAML::Load(SessionToYaml(valid));
  YAML::Node cam = YAML::Clone(root["cameras"][0]);
  root.remove("cameras");
  cam["depth"] = YAML::Load("{scale: 0.001}");
  root["camera"] = cam;
  YAML::Node views = YAML::Load("[]");
  for (auto v : root["views"]) {
    YAML::Node flat;
    flat["color"] = v["images"]["endoscope"]["color"];
    flat["arm_pose"] = v["arm_pose"];
    views.push_back(flat);
  }
  root["views"] = views;
  YAML::Emitter emitter;
  emitter << root;
  try {
    SessionFromYaml(emitter.c_str());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera.right"), std::string::npos)
        << e.what();
  }
  root["camera"].remove("right");
  root["camera"]["depth"]["source"] = "none";
  YAML::Emitter again;
  again << root;
  try {
    SessionFromYaml(again.c_str());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera.depth.source"),
              std::string::npos)
        << e.what();
  }
  root["camera"]["depth"].remove("source");
  YAML::Emitter ok;
  ok << root;
  EXPECT_NO_THROW(SessionFromYaml(ok.c_str()));
}

}  // namespace
}  // namespace touchcal
