// Importers: the real ViSP and industrial_calibration recordings in
// ../shared/realdata (read in place; skipped when absent), small in-test
// folders for every layout, every malformed input (InputError naming the
// file and the field), the output rules (existing output refused without
// --force and left untouched; a failed import leaves nothing), the AprilTag
// id found in the images, and the import-session tool's exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>

#include "tests/test_util.h"
#include "touchcal/dictionaries.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const fs::path kRealData =
    fs::path(TOUCHCAL_SOURCE_DIR) / ".." / "shared" / "realdata";

// ----- helpers
// ------------------------------------------------------------------

void WriteText(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out << text;
}

std::string ReadBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every entry under dir with size and time: "untouched" means this is equal.
std::map<std::string, std::pair<uintmax_t, fs::file_time_type>> Snapshot(
    const fs::path& dir) {
  std::map<std::string, std::pair<uintmax_t, fs::file_time_type>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    files[rel] = {e.is_regular_file() ? e.file_size() : 0, e.last_write_time()};
  }
  return files;
}

std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// A grey image with some texture, distinct per seed.
cv::Mat TestImage(int seed, int width = 64, int height = 48) {
  cv::Mat image(height, width, CV_8UC1);
  cv::randu(image, cv::Scalar(seed % 50), cv::Scalar(200 + seed % 50));
  return image;
}

// A white image with one AprilTag 36h11 marker (with its quiet zone).
cv::Mat TagImage(int id, int offset) {
  cv::Mat image(96, 128, CV_8UC1, cv::Scalar(255));
  cv::Mat tag;
  cv::aruco::drawMarker(
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11), id,
      48, tag, 1);
  tag.copyTo(image(cv::Rect(20 + offset, 20, 48, 48)));
  return image;
}

// Rodrigues' formula written out, independent of touchcal's ExpSO3.
Eigen::Matrix3d Rodrigues(const Eigen::Vector3d& r) {
  const double theta = r.norm();
  const Eigen::Vector3d u = r / theta;
  Eigen::Matrix3d K;
  K << 0, -u.z(), u.y(), u.z(), 0, -u.x(), -u.y(), u.x(), 0;
  return Eigen::Matrix3d::Identity() + std::sin(theta) * K +
         (1 - std::cos(theta)) * K * K;
}

std::string VispPose(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(17);
  s << "rows: 6\ncols: 1\ndata: \n";
  for (const double x : v) s << "  - [" << x << "]\n";
  return s.str();
}

std::string VispXml(int width, int height, const std::string& models) {
  return "<?xml version=\"1.0\"?>\n<root>\n  <!--a comment <camera>-->\n"
         "  <camera>\n    <name>Camera</name>\n    <image_width>" +
         std::to_string(width) + "</image_width>\n    <image_height>" +
         std::to_string(height) + "</image_height>\n" + models +
         "  </camera>\n</root>\n";
}

const std::string kModelWithout =
    "    <model>\n      <type>perspectiveProjWithoutDistortion</type>\n"
    "      <px>60.5</px>\n      <py>61.25</py>\n      <u0>31.5</u0>\n"
    "      <v0>23.75</v0>\n    </model>\n";

// A small ViSP eye-in-hand folder: n images 64x48, poses, XML, chessboard.
std::vector<std::vector<double>> MakeVispFolder(const fs::path& dir, int n) {
  std::vector<std::vector<double>> poses;
  for (int i = 1; i <= n; ++i) {
    cv::imwrite((dir / ("franka_image-" + std::to_string(i) + ".png")).string(),
                TestImage(i));
    const std::vector<double> v = {0.3 + 0.01 * i, -0.03, 0.31,
                                   -3.0 + 0.1 * i, 0.02,  -0.45};
    poses.push_back(v);
    WriteText(dir / ("franka_pose_rPe_" + std::to_string(i) + ".yaml"),
              VispPose(v));
  }
  WriteText(dir / "franka_camera.xml", VispXml(64, 48, kModelWithout));
  WriteText(dir / "chessboard-data.txt",
            "Chessboard\n9 x 6\nsquare size: 0.0236 m\n");
  WriteText(dir / "LICENSE.txt", "GPL\n");
  return poses;
}

ImportOptions VispOptions(const fs::path& dir) {
  ImportOptions o;
  o.format = "visp";
  o.input = dir;
  o.mount = "camera-on-arm";
  return o;
}

// Runs f, expects an InputError whose file ends with file_suffix and whose
// message contains every word.
template <typename F>
void ExpectInputError(F f, const std::string& file_suffix,
                      const std::vector<std::string>& words) {
  try {
    f();
    ADD_FAILURE() << "no InputError (expected one about " << file_suffix << ")";
  } catch (const InputError& e) {
    const std::string file = e.file();
    EXPECT_TRUE(file.size() >= file_suffix.size() &&
                file.compare(file.size() - file_suffix.size(),
                             file_suffix.size(), file_suffix) == 0)
        << "file '" << file << "', expected ...'" << file_suffix
        << "': " << e.what();
    for (const std::string& w : words) {
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos)
          << "'" << w << "' not in: " << e.what();
    }
  }
}

int RunTool(const std::string& args) {
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/import-session";
  const int status =
      std::system((tool + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

constexpr char kIntrinsics[] =
    "width: 64\nheight: 48\nfx: 60.0\nfy: 61.0\ncx: 32.0\ncy: 24.0\n"
    "distortion: [0.01, -0.02, 0.0, 0.0]\n";

// ----- ViSP: the real recording
// ------------------------------------------------

TEST(VispRealDataTest, EightViewsPosesIntrinsicsTarget) {
  const fs::path dir = kRealData / "visp-eye-in-hand";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  TempDir tmp;
  const fs::path out = tmp.path() / "visp-session";
  std::vector<std::string> notes;
  ImportSession(VispOptions(dir), out, false, &notes);
  // What the parser reads back is what is checked.
  const Session s = LoadSession(out);
  ASSERT_EQ(s.views.size(), 8u);
  ASSERT_TRUE(s.camera);
  const ColorIntrinsics& k = s.camera->color;
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
  EXPECT_DOUBLE_EQ(k.fx, 607.5931396484375);
  EXPECT_DOUBLE_EQ(k.fy, 607.574951171875);
  EXPECT_DOUBLE_EQ(k.cx, 323.46282958984375);
  EXPECT_DOUBLE_EQ(k.cy, 243.25529479980469);
  EXPECT_FALSE(k.HasDistortion());  // kud = -0
  EXPECT_EQ(s.board.target.type, "chessboard");
  EXPECT_EQ(s.board.target.nx, 9);
  EXPECT_EQ(s.board.target.ny, 6);
  EXPECT_DOUBLE_EQ(s.board.target.square, 0.0236);
  EXPECT_TRUE(s.board.dots.empty());
  ASSERT_EQ(s.arms.size(), 1u);
  EXPECT_EQ(s.arms[0].name, "arm");
  EXPECT_TRUE(s.arms[0].touches.empty());
  EXPECT_EQ(s.camera->mount, "arm");
  EXPECT_EQ(s.board.mount, "fixed");
  EXPECT_EQ(s.CarrierArm(), "arm");

  // View i is N = i + 1: same image bytes, pose equal to the file.
  for (size_t i = 0; i < 8; ++i) {
    const std::string n = std::to_string(i + 1);
    EXPECT_EQ(s.views[i].color, "color/00" + std::to_string(i) + ".png");
    EXPECT_TRUE(s.views[i].depth.empty());
    EXPECT_EQ(ReadBytes(out / s.views[i].color),
              ReadBytes(dir / ("franka_image-" + n + ".png")));
    const YAML::Node pose =
        YAML::LoadFile((dir / ("franka_pose_rPe_" + n + ".yaml")).string());
    double v[6];
    for (int j = 0; j < 6; ++j) v[j] = pose["data"][j][0].as<double>();
    ASSERT_TRUE(s.views[i].arm_pose);
    const Rigid3& T = *s.views[i].arm_pose;
    // Translation: exact through the session file (round-trip digits).
    EXPECT_EQ(T.t, Eigen::Vector3d(v[0], v[1], v[2]));
    // Rotation: the axis-angle vector through Rodrigues' formula; 1e-12
    // covers the quaternion stored in between.
    const Eigen::Matrix3d R = Rodrigues(Eigen::Vector3d(v[3], v[4], v[5]));
    EXPECT_LT((T.rotation() - R).cwiseAbs().maxCoeff(), 1e-12) << "view " << i;
  }
  // One pose by hand: franka_pose_rPe_1.yaml, theta u = (-3.01226,
  // 0.0236777, -0.451343): theta = sqrt(9.073710 + 0.000561 + 0.203711) =
  // 3.045978, a near half turn about u = (-0.98894, 0.00777, -0.14818);
  // R u = u, trace(R) = 1 + 2 cos(theta), q = (u sin(theta/2), cos(theta/2)).
  const Rigid3& T1 = *s.views[0].arm_pose;
  const Eigen::Vector3d tu(-3.01226, 0.0236777, -0.451343);
  const double theta = std::sqrt(3.01226 * 3.01226 + 0.0236777 * 0.0236777 +
                                 0.451343 * 0.451343);
  EXPECT_NEAR(theta, 3.045978, 1e-6);
  EXPECT_NEAR(tu.x() / theta, -0.98894, 1e-5);
  EXPECT_LT((T1.rotation() * (tu / theta) - tu / theta).norm(), 1e-12);
  EXPECT_NEAR(T1.rotation().trace(), 1 + 2 * std::cos(theta), 1e-12);
  EXPECT_NEAR(T1.q.w(), std::cos(theta / 2), 1e-12);
  EXPECT_NEAR(T1.q.x(), std::sin(theta / 2) * tu.x() / theta, 1e-12);
}

TEST(VispRealDataTest, TargetOnArmMountAndArmName) {
  const fs::path dir = kRealData / "visp-eye-in-hand";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  ImportOptions o = VispOptions(dir);
  o.mount = "target-on-arm";
  o.arm = "franka";
  const ImportedRecording r = ReadRecording(o);
  EXPECT_EQ(r.session.camera->mount, "fixed");
  EXPECT_EQ(r.session.board.mount, "franka");
  EXPECT_EQ(r.session.arms[0].name, "franka");
  EXPECT_EQ(r.session.name, "visp-eye-in-hand");
  ValidateSession(r.session);
}

// ----- industrial_calibration: the real recording
// -------------------------------

TEST(IndustrialCalibrationRealDataTest, SixteenViewsCharucoIntrinsics) {
  const fs::path dir = kRealData / "industrial-calibration-charuco";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  ImportOptions o;
  o.format = "industrial-calibration";
  o.input = dir;  // mount from static_camera: true
  TempDir tmp;
  const fs::path out = tmp.path() / "ic";
  ImportSession(o, out, false);
  const Session s = LoadSession(out);
  ASSERT_EQ(s.views.size(), 16u);
  const ColorIntrinsics& k = s.camera->color;
  EXPECT_EQ(k.width, 1600);
  EXPECT_EQ(k.height, 1200);
  EXPECT_DOUBLE_EQ(k.fx, 1352.02747);
  EXPECT_DOUBLE_EQ(k.fy, 1356.14287);
  EXPECT_DOUBLE_EQ(k.cx, 789.67065);
  EXPECT_DOUBLE_EQ(k.cy, 627.2995);
  EXPECT_FALSE(k.HasDistortion());
  const Target& t = s.board.target;
  EXPECT_EQ(t.type, "charuco");
  EXPECT_EQ(t.nx, 5);  // cols
  EXPECT_EQ(t.ny, 7);  // rows
  EXPECT_DOUBLE_EQ(t.square, 0.036195);
  EXPECT_DOUBLE_EQ(t.marker, 0.018256);
  EXPECT_EQ(t.dictionary, "DICT_6X6_250");
  EXPECT_EQ(t.first_id, 0);
  EXPECT_EQ(s.camera->mount, "fixed");  // static_camera: true
  EXPECT_EQ(s.board.mount, "arm");
  // data[1] lists pose before image, poses/1.yaml its keys out of order.
  EXPECT_EQ(ReadBytes(out / s.views[1].color),
            ReadBytes(dir / "images" / "1.png"));
  const Rigid3& T = *s.views[1].arm_pose;
  EXPECT_EQ(T.t, Eigen::Vector3d(-0.05534076331168009, 0.671557822839395,
                                 0.6493242659074356));
  const Eigen::Quaterniond q(0.2389443970328892, -0.5185738279099222,
                             0.8156548751868672, 0.0932410034123143);
  // The file's quaternion is unit to ~1e-16; sign kept (w > 0).
  EXPECT_LT((T.q.coeffs() - q.normalized().coeffs()).norm(), 1e-15);
  for (size_t i = 0; i < 16; ++i) {
    EXPECT_EQ(ReadBytes(out / s.views[i].color),
              ReadBytes(dir / "images" / (std::to_string(i) + ".png")));
  }
}

// squares [cols, rows] must fit the images: with the imported board,
// OpenCV's own ChArUco corners and PnP reproject to a pixel; with nx and ny
// swapped the corner ids land on other corners and PnP fails.
double CharucoReprojection(const cv::Mat& grey, int nx, int ny, const Target& t,
                           const ColorIntrinsics& k) {
  const auto dict =
      cv::aruco::getPredefinedDictionary(ArucoDictionaryId(t.dictionary));
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  cv::aruco::detectMarkers(grey, dict, corners, ids);
  const auto board = cv::aruco::CharucoBoard::create(
      nx, ny, static_cast<float>(t.square), static_cast<float>(t.marker), dict);
  std::vector<cv::Point2f> cc;
  std::vector<int> cid;
  cv::aruco::interpolateCornersCharuco(corners, ids, grey, board, cc, cid);
  if (cid.size() < 6) return 1e9;
  std::vector<cv::Point3f> obj;
  for (const int id : cid) obj.push_back(board->chessboardCorners[id]);
  cv::Mat rvec, tvec;
  cv::solvePnP(obj, cc, k.CameraMatrix(), k.DistortionCoeffs(), rvec, tvec);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, k.CameraMatrix(), k.DistortionCoeffs(),
                    proj);
  double sum = 0;
  for (size_t i = 0; i < proj.size(); ++i) {
    const cv::Point2f d = proj[i] - cc[i];
    sum += d.dot(d);
  }
  return std::sqrt(sum / proj.size());
}

TEST(IndustrialCalibrationRealDataTest, CharucoSquaresMatchTheImages) {
  const fs::path dir = kRealData / "industrial-calibration-charuco";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  ImportOptions o;
  o.format = "industrial-calibration";
  o.input = dir;
  const ImportedRecording r = ReadRecording(o);
  const Target& t = r.session.board.target;
  const ColorIntrinsics& k = r.session.camera->color;
  for (const size_t i : {0u, 10u}) {
    const cv::Mat grey = cv::imread(r.images[i].string(), cv::IMREAD_GRAYSCALE);
    // 1.5 px: their own acceptance RMS; measured 0.8 px on these images.
    EXPECT_LT(CharucoReprojection(grey, t.nx, t.ny, t, k), 1.5) << i;
    EXPECT_GT(CharucoReprojection(grey, t.ny, t.nx, t, k), 10.0) << i;
  }
}

TEST(IndustrialCalibrationRealDataTest, MountMustAgreeWithStaticCamera) {
  const fs::path dir = kRealData / "industrial-calibration-charuco";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  ImportOptions o;
  o.format = "industrial-calibration";
  o.input = dir / "cal_data.yaml";
  o.mount = "camera-on-arm";
  ExpectInputError([&] { ReadRecording(o); }, "cal_data.yaml",
                   {"static_camera", "--mount"});
}

// ----- ViSP: in-test folders
// --------------------------------------------------------

TEST(VispImportTest, SmallFolderAndDistortionModel) {
  TempDir tmp;
  const std::vector<std::vector<double>> poses = MakeVispFolder(tmp.path(), 3);
  // Two cameras (the first for another size) and a distortion model: the
  // 64x48 camera's perspectiveProjWithDistortion, kud -> k1.
  const std::string with =
      "    <model>\n      <type>perspectiveProjWithDistortion</type>\n"
      "      <px>62.0</px>\n      <py>62.5</py>\n      <u0>32.5</u0>\n"
      "      <v0>24.5</v0>\n      <kud>-0.125</kud>\n      <kdu>0.13</kdu>\n"
      "    </model>\n";
  std::string xml = VispXml(640, 480, kModelWithout);
  const std::string second = VispXml(64, 48, kModelWithout + with);
  xml.insert(xml.find("</root>"),
             second.substr(second.find("  <camera>"),
                           second.find("</root>") - second.find("  <camera>")));
  WriteText(tmp.path() / "franka_camera.xml", xml);
  const ImportedRecording r = ReadRecording(VispOptions(tmp.path()));
  ASSERT_EQ(r.session.views.size(), 3u);
  const ColorIntrinsics& k = r.session.camera->color;
  EXPECT_EQ(k.width, 64);
  EXPECT_DOUBLE_EQ(k.fx, 62.0);
  EXPECT_DOUBLE_EQ(k.cy, 24.5);
  EXPECT_DOUBLE_EQ(k.distortion[0], -0.125);
  for (int i = 1; i < 5; ++i) EXPECT_EQ(k.distortion[i], 0.0);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.images[i].filename(),
              "franka_image-" + std::to_string(i + 1) + ".png");
    EXPECT_EQ(r.session.views[i].arm_pose->t,
              Eigen::Vector3d(poses[i][0], poses[i][1], poses[i][2]));
  }
}

TEST(VispImportTest, MissingPartnersAndBadPoses) {
  TempDir tmp;
  MakeVispFolder(tmp.path(), 3);
  fs::remove(tmp.path() / "franka_image-2.png");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_2.yaml", {"has no image", "image-2"});
  cv::imwrite((tmp.path() / "franka_image-2.png").string(), TestImage(2));
  fs::remove(tmp.path() / "franka_pose_rPe_3.yaml");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_image-3.png", {"no robot pose", "pose_rPe_3"});
  // Five numbers.
  WriteText(tmp.path() / "franka_pose_rPe_3.yaml",
            "rows: 6\ncols: 1\ndata:\n  - [0.1]\n  - [0.2]\n  - [0.3]\n"
            "  - [0.1]\n  - [0.2]\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_3.yaml", {"data", "has 5 numbers"});
  // Degrees instead of radians.
  WriteText(tmp.path() / "franka_pose_rPe_3.yaml",
            VispPose({0.1, 0.2, 0.3, 90.0, 0.0, 0.0}));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_3.yaml", {"degrees"});
  // Millimetres.
  WriteText(tmp.path() / "franka_pose_rPe_3.yaml",
            VispPose({335.0, -32.0, 308.0, 0.1, 0.0, 0.0}));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_3.yaml", {"millimetres"});
  WriteText(tmp.path() / "franka_pose_rPe_3.yaml", "data: [0.1, 0.2\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_3.yaml", {});
}

TEST(VispImportTest, CameraAndTargetFileErrors) {
  TempDir tmp;
  MakeVispFolder(tmp.path(), 2);
  // Only a Kannala-Brandt model.
  WriteText(tmp.path() / "franka_camera.xml",
            VispXml(64, 48,
                    "    <model><type>ProjWithKannalaBrandtDistortion</type>"
                    "<px>60</px><py>60</py><u0>32</u0><v0>24</v0></model>\n"));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_camera.xml", {"no perspective model"});
  // A camera for another size only.
  WriteText(tmp.path() / "franka_camera.xml", VispXml(640, 480, kModelWithout));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_camera.xml", {"64x48", "640x480"});
  WriteText(tmp.path() / "franka_camera.xml",
            VispXml(64, 48,
                    "<model><type>perspectiveProjWithoutDistortion</type>"
                    "<px>60</px><u0>32</u0><v0>24</v0></model>"));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_camera.xml", {"py", "missing"});
  WriteText(tmp.path() / "franka_camera.xml", VispXml(64, 48, kModelWithout));
  // Two XML files: ambiguous.
  WriteText(tmp.path() / "other.xml", VispXml(64, 48, kModelWithout));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); }, "",
                   {"several XML files", "--intrinsics"});
  ImportOptions o = VispOptions(tmp.path());
  o.intrinsics = tmp.path() / "other.xml";
  EXPECT_EQ(ReadRecording(o).session.views.size(), 2u);
  fs::remove(tmp.path() / "other.xml");
  // Target text file problems.
  WriteText(tmp.path() / "chessboard-data.txt", "Chessboard\n9 x 6\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "chessboard-data.txt", {"square size", "missing"});
  WriteText(tmp.path() / "chessboard-data.txt",
            "Chessboard\n9 x 6\nsquare size: 23.6\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "chessboard-data.txt", {"millimetres"});
  WriteText(tmp.path() / "chessboard-data.txt",
            "Chessboard\n9 x 6\nsquare size: 23.6 mm\n");
  EXPECT_DOUBLE_EQ(
      ReadRecording(VispOptions(tmp.path())).session.board.target.square,
      0.0236);
  fs::remove(tmp.path() / "chessboard-data.txt");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); }, "",
                   {"no target description", "--target"});
  o = VispOptions(tmp.path());
  o.target = "chessboard:7x5:0.03";
  EXPECT_EQ(ReadRecording(o).session.board.target.nx, 7);
  WriteText(tmp.path() / "tag-data.txt", "Standard41h12 tag\nsize: 0.05 m\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "tag-data.txt", {"41h12", "not one of OpenCV"});
}

// ----- AprilTag: the id from the images
// ---------------------------------------------

void MakeTagFolder(const fs::path& dir, const std::vector<int>& ids) {
  for (size_t i = 0; i < ids.size(); ++i) {
    const std::string n = std::to_string(i + 1);
    cv::imwrite((dir / ("franka_image-" + n + ".png")).string(),
                ids[i] >= 0 ? TagImage(ids[i], static_cast<int>(i) * 8)
                            : cv::Mat(96, 128, CV_8UC1, cv::Scalar(255)));
    WriteText(dir / ("franka_pose_rPe_" + n + ".yaml"),
              VispPose({0.7, -0.03 * i, 0.41, 3.05, 0.004, 0.1}));
  }
  WriteText(dir / "franka_camera.xml",
            VispXml(128, 96,
                    "<model><type>perspectiveProjWithDistortion</type>"
                    "<px>120</px><py>120</py><u0>64</u0><v0>48</v0>"
                    "<kud>-0</kud><kdu>0</kdu></model>"));
  // ViSP's own file, typo included.
  WriteText(dir / "apriltag-data.txt", "36h11 Ariltag\nsize: 0.048 m\n");
}

TEST(AprilTagImportTest, TheOneIdTheImagesShow) {
  TempDir tmp;
  MakeTagFolder(tmp.path(), {5, 5, -1});  // the tag need not be in every view
  ImportOptions o = VispOptions(tmp.path());
  o.mount = "target-on-arm";
  const ImportedRecording r = ReadRecording(o);
  const Board& b = r.session.board;
  EXPECT_TRUE(b.target.IsMarker());
  EXPECT_EQ(b.marker.dictionary, "DICT_APRILTAG_36h11");
  EXPECT_EQ(b.marker.id, 5);
  EXPECT_DOUBLE_EQ(b.marker.size, 0.048);
  EXPECT_EQ(b.mount, "arm");
  ValidateSession(r.session);
}

TEST(AprilTagImportTest, SeveralOrNoIdsAreErrors) {
  {
    TempDir tmp;
    MakeTagFolder(tmp.path(), {5, 9});
    ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                     "apriltag-data.txt", {"id 5", "id 9", "--tag_id"});
    // --tag_id chooses.
    ImportOptions o = VispOptions(tmp.path());
    o.tag_id = 9;
    EXPECT_EQ(ReadRecording(o).session.board.marker.id, 9);
  }
  {
    TempDir tmp;
    MakeTagFolder(tmp.path(), {-1, -1});
    ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                     "apriltag-data.txt", {"no DICT_APRILTAG_36h11 tag"});
  }
}

// ----- industrial_calibration: in-test files
// -----------------------------------------

void MakeIcFolder(const fs::path& dir, const std::string& finder) {
  for (int i = 0; i < 2; ++i) {
    cv::Mat colour;
    cv::cvtColor(TestImage(i), colour, cv::COLOR_GRAY2BGR);
    cv::imwrite((dir / "images" / (std::to_string(i) + ".png")).string(),
                colour);
    WriteText(dir / "poses" / (std::to_string(i) + ".yaml"),
              "qw: 1.0\nx: 0.1\nqy: 0.0\ny: 0.2\nqx: 0.0\nz: 0.3\nqz: 0.0\n");
  }
  WriteText(dir / "cal_data.yaml",
            "data:\n  - {image: images/0.png, pose: poses/0.yaml}\n"
            "  - {pose: poses/1.yaml, image: images/1.png}\n"
            "target_finder:\n" +
                finder +
                "intrinsics: {fx: 60.0, fy: 60.0, cx: 32.0, cy: 24.0}\n"
                "static_camera: false\n");
}

TEST(IndustrialCalibrationImportTest, ArucoGridAndErrors) {
  TempDir tmp;
  fs::create_directories(tmp.path() / "images");
  MakeIcFolder(tmp.path(),
               "  type: ArucoGridTargetFinder\n  rows: 3\n  cols: 4\n"
               "  aruco_marker_dim: 0.0256\n  marker_gap: 0.0066\n"
               "  dictionary: 2\n");
  ImportOptions o;
  o.format = "industrial-calibration";
  o.input = tmp.path();
  const ImportedRecording r = ReadRecording(o);
  const Target& t = r.session.board.target;
  EXPECT_EQ(t.type, "aruco-grid");
  EXPECT_EQ(t.nx, 4);
  EXPECT_EQ(t.ny, 3);
  EXPECT_DOUBLE_EQ(t.separation, 0.0066);
  EXPECT_EQ(t.dictionary, "DICT_4X4_250");
  EXPECT_EQ(r.session.camera->mount, "arm");  // static_camera: false
  EXPECT_EQ(r.session.camera->color.width, 64);
  EXPECT_EQ(r.session.views[1].arm_pose->t, Eigen::Vector3d(0.1, 0.2, 0.3));
  // --intrinsics replaces the intrinsics block.
  WriteText(tmp.path() / "k.yaml", kIntrinsics);
  ImportOptions with_k = o;
  with_k.intrinsics = tmp.path() / "k.yaml";
  EXPECT_DOUBLE_EQ(ReadRecording(with_k).session.camera->color.distortion[0],
                   0.01);
  // --input may name cal_data.yaml itself: the session is named after its
  // folder, and an output inside that folder is still refused.
  {
    TempDir out_parent;
    ImportOptions file_input = o;
    file_input.input = tmp.path() / "cal_data.yaml";
    const Session s =
        ImportSession(file_input, out_parent.path() / "ic", false);
    EXPECT_EQ(s.views.size(), 2u);
    EXPECT_EQ(s.name, tmp.path().filename().string());
    EXPECT_THROW(ImportSession(file_input, tmp.path() / "ic", false),
                 OutputError);
    EXPECT_FALSE(fs::exists(tmp.path() / "ic"));
  }

  MakeIcFolder(tmp.path(),
               "  type: ModifiedCircleGridTargetFinder\n  rows: 10\n"
               "  cols: 10\n  spacing: 0.01\n");
  ExpectInputError([&] { ReadRecording(o); }, "cal_data.yaml",
                   {"target_finder.type", "circle grid"});
  const std::string charuco =
      "  type: CharucoGridTargetFinder\n  rows: 7\n  cols: 5\n"
      "  chessboard_dim: 0.036195\n  aruco_marker_dim: 0.018256\n"
      "  dictionary: 99\n";
  MakeIcFolder(tmp.path(), charuco);
  ExpectInputError([&] { ReadRecording(o); }, "cal_data.yaml",
                   {"target_finder.dictionary", "99"});
  MakeIcFolder(tmp.path(),
               "  type: CharucoGridTargetFinder\n  rows: 7\n"
               "  chessboard_dim: 0.036\n  aruco_marker_dim: "
               "0.018\n");
  ExpectInputError([&] { ReadRecording(o); }, "cal_data.yaml",
                   {"target_finder.cols", "missing"});
  // Pose files: a missing key, a non-unit quaternion, a missing file.
  MakeIcFolder(tmp.path(), charuco.substr(0, charuco.find("  dictionary")));
  WriteText(tmp.path() / "poses" / "1.yaml",
            "x: 0.1\ny: 0.2\nz: 0.3\nqx: 0.0\nqy: 0.0\nqz: 0.0\n");
  ExpectInputError([&] { ReadRecording(o); }, "1.yaml", {"qw", "missing"});
  WriteText(tmp.path() / "poses" / "1.yaml",
            "x: 0.1\ny: 0.2\nz: 0.3\nqx: 0.5\nqy: 0.0\nqz: 0.0\nqw: 0.5\n");
  ExpectInputError([&] { ReadRecording(o); }, "1.yaml", {"norm", "not 1"});
  fs::remove(tmp.path() / "poses" / "1.yaml");
  ExpectInputError([&] { ReadRecording(o); }, "1.yaml", {"not found"});
  fs::remove(tmp.path() / "images" / "1.png");
  ExpectInputError([&] { ReadRecording(o); }, "cal_data.yaml",
                   {"data[1].image", "not found"});
}

// ----- CSV
// ----------------------------------------------------------------------------

struct CsvRow {
  std::string t;
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
};

std::string CsvText(const std::vector<CsvRow>& rows,
                    const std::string& header = "t,x,y,z,qx,qy,qz,qw") {
  std::ostringstream s;
  s.precision(17);
  s << header << "\n";
  for (const CsvRow& r : rows) {
    s << r.t << "," << r.p.x() << "," << r.p.y() << "," << r.p.z() << ","
      << r.q.x() << "," << r.q.y() << "," << r.q.z() << "," << r.q.w() << "\n";
  }
  return s.str();
}

std::vector<CsvRow> RandomRows(const std::vector<std::string>& ts) {
  std::mt19937 rng(41);
  std::normal_distribution<double> n(0, 1);
  std::vector<CsvRow> rows;
  for (const std::string& t : ts) {
    Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
    q.normalize();
    if (q.w() < 0) q.coeffs() *= -1;
    rows.push_back({t, Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.1, q});
  }
  return rows;
}

ImportOptions CsvOptions(const fs::path& dir) {
  ImportOptions o;
  o.format = "csv";
  o.input = dir;
  o.mount = "camera-on-arm";
  o.target = "chessboard:9x6:0.0236";
  return o;
}

TEST(CsvImportTest, MatchByNameWithRowsInAnyOrder) {
  TempDir tmp, out_parent;
  fs::create_directories(tmp.path() / "images");
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03d.png", i);
    cv::imwrite((tmp.path() / "images" / name).string(), TestImage(i));
  }
  WriteText(tmp.path() / "intrinsics.yaml", kIntrinsics);
  std::vector<CsvRow> rows = RandomRows({"2", "0", "3", "1"});
  WriteText(tmp.path() / "poses.csv", "# comment line\n" + CsvText(rows));
  const ImportedRecording r = ReadRecording(CsvOptions(tmp.path()));
  ASSERT_EQ(r.session.views.size(), 4u);
  for (const CsvRow& row : rows) {
    const int t = std::stoi(row.t);
    EXPECT_EQ(r.images[t].filename(), "frame_00" + std::to_string(t) + ".png");
    EXPECT_EQ(r.session.views[t].arm_pose->t, row.p);
    EXPECT_LT((r.session.views[t].arm_pose->q.coeffs() - row.q.coeffs()).norm(),
              1e-15);
  }
  EXPECT_DOUBLE_EQ(r.session.camera->color.fy, 61.0);
  EXPECT_DOUBLE_EQ(r.session.camera->color.distortion[1], -0.02);
  // Written and loaded back.
  const fs::path out = out_parent.path() / "s";
  const Session s = WriteImportedSession(r, out, false);
  EXPECT_EQ(s.views.size(), 4u);
  EXPECT_EQ(ReadBytes(out / "color" / "002.png"),
            ReadBytes(tmp.path() / "images" / "frame_002.png"));
}

TEST(CsvImportTest, MatchByOrderAndCountMismatch) {
  TempDir tmp;
  for (const char* n : {"b.png", "a.png", "c.png"}) {
    cv::imwrite((tmp.path() / n).string(), TestImage(n[0]));
  }
  WriteText(tmp.path() / "intrinsics.yaml", kIntrinsics);
  // Timestamps that appear in no image name: paired in order.
  const std::vector<CsvRow> rows =
      RandomRows({"1694012345.30", "1694012345.10", "1694012345.20"});
  WriteText(tmp.path() / "poses.csv", CsvText(rows));
  const ImportedRecording r = ReadRecording(CsvOptions(tmp.path()));
  ASSERT_EQ(r.session.views.size(), 3u);
  EXPECT_EQ(r.images[0].filename(), "a.png");
  EXPECT_EQ(r.session.views[0].arm_pose->t, rows[1].p);  // t = ...10
  EXPECT_EQ(r.session.views[2].arm_pose->t, rows[0].p);  // t = ...30
  cv::imwrite((tmp.path() / "d.png").string(), TestImage(4));
  ExpectInputError([&] { ReadRecording(CsvOptions(tmp.path())); }, "poses.csv",
                   {"3 rows", "4 images"});
}

TEST(CsvImportTest, PartialNameMatchIsAnError) {
  TempDir tmp;
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((tmp.path() / ("img" + std::to_string(i) + ".png")).string(),
                TestImage(i));
  }
  WriteText(tmp.path() / "intrinsics.yaml", kIntrinsics);
  WriteText(tmp.path() / "poses.csv", CsvText(RandomRows({"0", "1", "7"})));
  ExpectInputError([&] { ReadRecording(CsvOptions(tmp.path())); }, "poses.csv",
                   {"t = 7", "matches no image", "--match order"});
  ImportOptions o = CsvOptions(tmp.path());
  o.match = "order";
  EXPECT_EQ(ReadRecording(o).session.views.size(), 3u);
}

TEST(CsvImportTest, MalformedRows) {
  TempDir tmp;
  cv::imwrite((tmp.path() / "0.png").string(), TestImage(0));
  WriteText(tmp.path() / "intrinsics.yaml", kIntrinsics);
  const auto read = [&] { ReadRecording(CsvOptions(tmp.path())); };
  WriteText(tmp.path() / "poses.csv",
            "t,x,y,z,qx,qy,qz,qw\n0,0.1,0.2,0.3,0,0,0\n");
  ExpectInputError(read, "poses.csv", {"line 2", "7 values"});
  WriteText(tmp.path() / "poses.csv",
            "t,x,y,z,qx,qy,qz,qw\n0,0.1,0.2,0.3,0,0,0,2\n");
  ExpectInputError(read, "poses.csv", {"line 2", "norm"});
  WriteText(tmp.path() / "poses.csv",
            "t,x,y,z,qx,qy,qz,qw\n0,100,200,300,0,0,0,1\n");
  ExpectInputError(read, "poses.csv", {"millimetres"});
  WriteText(tmp.path() / "poses.csv", "0,0.1,0.2,0.3,0,0,0,1\n");
  ExpectInputError(read, "poses.csv", {"no header"});
  WriteText(tmp.path() / "poses.csv", "t,x,y,z,qx,qy,qw\n");
  ExpectInputError(read, "poses.csv", {"no column 'qz'"});
  WriteText(tmp.path() / "poses.csv",
            "t,x,y,z,qx,qy,qz,qw\n0,0.1,abc,0.3,0,0,0,1\n");
  ExpectInputError(read, "poses.csv", {"column y", "abc"});
  // Columns in another order are fine.
  WriteText(tmp.path() / "poses.csv",
            "qw,qx,qy,qz,x,y,z,t\n1,0,0,0,0.1,0.2,0.3,0\n");
  EXPECT_EQ(ReadRecording(CsvOptions(tmp.path())).session.views[0].arm_pose->t,
            Eigen::Vector3d(0.1, 0.2, 0.3));
  // Intrinsics for another size.
  WriteText(tmp.path() / "intrinsics.yaml",
            "width: 640\nheight: 480\nfx: 600.0\nfy: 600.0\ncx: 320.0\n"
            "cy: 240.0\n");
  ExpectInputError(read, "intrinsics.yaml", {"640x480", "64x48"});
  WriteText(tmp.path() / "intrinsics.yaml", "width: 64\nheight: 48\nfx: 60\n");
  ExpectInputError(read, "intrinsics.yaml", {"fy", "missing"});
}

// ----- target specs
// ---------------------------------------------------------------

TEST(TargetSpecTest, SpecsAndFiles) {
  TargetDescription d = ParseTargetSpec("chessboard:9x6:0.0236");
  EXPECT_EQ(d.board.target.type, "chessboard");
  EXPECT_EQ(d.board.target.nx, 9);
  d = ParseTargetSpec("charuco:5x7:0.036:0.018:DICT_6X6_250:3");
  EXPECT_EQ(d.board.target.first_id, 3);
  EXPECT_DOUBLE_EQ(d.board.target.marker, 0.018);
  d = ParseTargetSpec("aruco-grid:4x3:0.0256:0.0066:DICT_4X4_250");
  EXPECT_DOUBLE_EQ(d.board.target.separation, 0.0066);
  d = ParseTargetSpec("marker:DICT_APRILTAG_36h11:auto:0.048");
  EXPECT_TRUE(d.marker_id_unknown);
  EXPECT_TRUE(d.board.target.IsMarker());
  d = ParseTargetSpec("marker:DICT_4X4_50:7:0.03");
  EXPECT_FALSE(d.marker_id_unknown);
  EXPECT_EQ(d.board.marker.id, 7);
  ExpectInputError([] { ParseTargetSpec("chessboard:9x6"); }, "--target",
                   {"chessboard:NXxNY:SQUARE"});
  ExpectInputError([] { ParseTargetSpec("chessboard:9x6:23.6"); }, "--target",
                   {"millimetres"});
  ExpectInputError(
      [] { ParseTargetSpec("charuco:5x7:0.018:0.036:DICT_6X6_250"); },
      "--target", {"marker", "not smaller than the square"});
  ExpectInputError([] { ParseTargetSpec("marker:DICT_FOO:1:0.03"); },
                   "--target", {"DICT_FOO"});
  ExpectInputError([] { ParseTargetSpec("circles:4x11:0.02"); }, "--target",
                   {"neither a target spec"});
  TempDir tmp;
  WriteText(tmp.path() / "t.yaml",
            "type: charuco\nsquares: [5, 7]\nsquare: 0.036195\nmarker: "
            "0.018256\ndictionary: DICT_6X6_250\n");
  d = ParseTargetSpec((tmp.path() / "t.yaml").string());
  EXPECT_EQ(d.board.target.ny, 7);
  WriteText(tmp.path() / "m.yaml",
            "marker: {dictionary: DICT_APRILTAG_36h11, size: 0.048}\n");
  d = ParseTargetSpec((tmp.path() / "m.yaml").string());
  EXPECT_TRUE(d.marker_id_unknown);
  WriteText(tmp.path() / "bad.yaml", "type: chessboard\nsquare: 0.02\n");
  ExpectInputError([&] { ParseTargetSpec((tmp.path() / "bad.yaml").string()); },
                   "bad.yaml", {"inner_corners"});
}

// ----- output rules
// ---------------------------------------------------------------

TEST(ImportOutputTest, ExistingOutputNeedsForceAndOnlyReplacesSessions) {
  TempDir in, out_parent;
  MakeVispFolder(in.path(), 2);
  const fs::path out = out_parent.path() / "session";
  ImportSession(VispOptions(in.path()), out, false);
  const auto before = Snapshot(out_parent.path());
  EXPECT_THROW(ImportSession(VispOptions(in.path()), out, false), OutputError);
  EXPECT_EQ(Snapshot(out_parent.path()), before);
  // --force replaces a session folder (here with 3 views).
  MakeVispFolder(in.path(), 3);
  EXPECT_EQ(ImportSession(VispOptions(in.path()), out, true).views.size(), 3u);
  EXPECT_EQ(Entries(out_parent.path()), std::vector<std::string>{"session"});
  // ... but never a folder that is not a session.
  const fs::path other = out_parent.path() / "notes";
  WriteText(other / "todo.txt", "keep me\n");
  const auto before_other = Snapshot(out_parent.path());
  EXPECT_THROW(ImportSession(VispOptions(in.path()), other, true), OutputError);
  EXPECT_EQ(Snapshot(out_parent.path()), before_other);
  // Output inside the input, or containing it.
  EXPECT_THROW(ImportSession(VispOptions(in.path()), in.path() / "s", false),
               OutputError);
  EXPECT_THROW(
      ImportSession(VispOptions(in.path()), in.path().parent_path(), true),
      OutputError);
}

TEST(ImportOutputTest, FailedImportLeavesNothing) {
  TempDir in, out_parent;
  MakeVispFolder(in.path(), 3);
  // Invalid input: nothing is created.
  fs::remove(in.path() / "franka_pose_rPe_2.yaml");
  EXPECT_THROW(
      ImportSession(VispOptions(in.path()), out_parent.path() / "s", false),
      InputError);
  EXPECT_TRUE(Entries(out_parent.path()).empty());
  // A failure while writing (an image vanishes after it was read): the
  // temporary folder is removed and no output appears.
  MakeVispFolder(in.path(), 3);
  const ImportedRecording r = ReadRecording(VispOptions(in.path()));
  fs::remove(in.path() / "franka_image-3.png");
  EXPECT_THROW(WriteImportedSession(r, out_parent.path() / "s", false),
               InputError);
  EXPECT_TRUE(Entries(out_parent.path()).empty());
  // The same with --force over an existing session: it is kept as it was.
  MakeVispFolder(in.path(), 3);
  ImportSession(VispOptions(in.path()), out_parent.path() / "s", false);
  const auto before = Snapshot(out_parent.path());
  const ImportedRecording r2 = ReadRecording(VispOptions(in.path()));
  fs::remove(in.path() / "franka_image-1.png");
  EXPECT_THROW(WriteImportedSession(r2, out_parent.path() / "s", true),
               InputError);
  EXPECT_EQ(Snapshot(out_parent.path()), before);
}

TEST(ImportOutputTest, ConvertsNonPngAndBgra) {
  TempDir in, out_parent;
  MakeVispFolder(in.path(), 2);
  // A JPEG and a BGRA PNG: written as PNG, BGR.
  fs::remove(in.path() / "franka_image-1.png");
  cv::Mat colour;
  cv::cvtColor(TestImage(1), colour, cv::COLOR_GRAY2BGR);
  cv::imwrite((in.path() / "franka_image-1.jpg").string(), colour);
  cv::Mat bgra;
  cv::cvtColor(TestImage(2), bgra, cv::COLOR_GRAY2BGRA);
  cv::imwrite((in.path() / "franka_image-2.png").string(), bgra);
  const Session s =
      ImportSession(VispOptions(in.path()), out_parent.path() / "s", false);
  for (size_t i = 0; i < 2; ++i) {
    const cv::Mat m =
        cv::imread((s.dir / s.views[i].color).string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(m.channels(), 3);
    EXPECT_EQ(m.cols, 64);
  }
  // 16-bit images are refused with the file named.
  cv::imwrite((in.path() / "franka_image-2.png").string(),
              cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000)));
  ExpectInputError([&] { ReadRecording(VispOptions(in.path())); },
                   "franka_image-2.png", {"8-bit"});
}

// ----- the tool
// -------------------------------------------------------------------

TEST(ImportToolTest, ExitCodes) {
  if (!fs::exists(TOUCHCAL_BINARY_DIR "/bin/import-session")) {
    GTEST_SKIP() << "bin/import-session not built";
  }
  TempDir in, out_parent;
  MakeVispFolder(in.path(), 2);
  const std::string out = (out_parent.path() / "s").string();
  const std::string base =
      "--format visp --input " + in.path().string() + " --output " + out;
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm"), 0);
  LoadSession(out);
  const auto before = Snapshot(out_parent.path());
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm"), 2);  // exists
  EXPECT_EQ(Snapshot(out_parent.path()), before);
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --force --arm PSM1"), 0);
  EXPECT_EQ(LoadSession(out).arms[0].name, "PSM1");
  // An existing file as the output: refused with and without --force, and
  // left as it was.
  const fs::path file_out = out_parent.path() / "notes.txt";
  WriteText(file_out, "keep me\n");
  const std::string file_base = "--format visp --input " + in.path().string() +
                                " --mount camera-on-arm --output " +
                                file_out.string();
  EXPECT_EQ(RunTool(file_base), 2);
  EXPECT_EQ(RunTool(file_base + " --force"), 2);
  EXPECT_EQ(ReadBytes(file_out), "keep me\n");
  fs::remove(file_out);
  EXPECT_EQ(RunTool(base), 2);                        // no --mount
  EXPECT_EQ(RunTool(base + " --mount sideways"), 2);  // bad mount
  EXPECT_EQ(RunTool("--format zip --input x --output y --mount camera-on-arm"),
            2);
  EXPECT_EQ(RunTool("--input x --output y"), 2);
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --bogus 1"), 2);
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --tag_id=abc"), 2);
  fs::remove(in.path() / "franka_pose_rPe_2.yaml");
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --force"), 3);
  EXPECT_EQ(Snapshot(out_parent.path()).size(), before.size());
  // A reserved or empty --arm is a bad option value: usage, exit 2.
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --force --arm board"), 2);
  EXPECT_EQ(RunTool(base + " --mount camera-on-arm --force --arm="), 2);
}

}  // namespace
}  // namespace touchcal
