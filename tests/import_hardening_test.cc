// Importers under hostile input (issue 18): long numbers in ViSP text files
// (D1: std::regex overflowed the stack), numbers that do not fit an int
// (D12: std::stoi threw, exit 1), and files outside --input (D9: absolute
// paths, "..", symbolic links), with --allow-outside-input as the one
// exception; and the import-session tool's exit codes for each.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

cv::Mat TestImage(int seed) {
  cv::Mat image(48, 64, CV_8UC1);
  cv::randu(image, cv::Scalar(seed % 50), cv::Scalar(200 + seed % 50));
  return image;
}

const std::string kPose =
    "rows: 6\ncols: 1\ndata:\n  - [0.3]\n  - [-0.03]\n  - [0.31]\n"
    "  - [-3.0]\n  - [0.02]\n  - [-0.45]\n";

std::string CameraXml(const std::string& width) {
  return "<?xml version=\"1.0\"?>\n<root>\n  <camera>\n    <name>Camera</name>"
         "\n    <image_width>" +
         width +
         "</image_width>\n    <image_height>48</image_height>\n"
         "    <model>\n      <type>perspectiveProjWithoutDistortion</type>\n"
         "      <px>60.5</px>\n      <py>61.25</py>\n      <u0>31.5</u0>\n"
         "      <v0>23.75</v0>\n    </model>\n  </camera>\n</root>\n";
}

// A small ViSP eye-in-hand folder: n views.
void MakeVispFolder(const fs::path& dir, int n) {
  for (int i = 1; i <= n; ++i) {
    cv::imwrite((dir / ("franka_image-" + std::to_string(i) + ".png")).string(),
                TestImage(i));
    WriteText(dir / ("franka_pose_rPe_" + std::to_string(i) + ".yaml"), kPose);
  }
  WriteText(dir / "franka_camera.xml", CameraXml("64"));
  WriteText(dir / "chessboard-data.txt",
            "Chessboard\n9 x 6\nsquare size: 0.0236 m\n");
}

ImportOptions VispOptions(const fs::path& dir) {
  ImportOptions o;
  o.format = "visp";
  o.input = dir;
  o.mount = "camera-on-arm";
  return o;
}

// An industrial_calibration folder with two views.
void MakeIcFolder(const fs::path& dir) {
  for (int i = 0; i < 2; ++i) {
    fs::create_directories(dir / "images");
    cv::imwrite((dir / "images" / (std::to_string(i) + ".png")).string(),
                TestImage(i));
    WriteText(dir / "poses" / (std::to_string(i) + ".yaml"),
              "x: 0.1\ny: 0.2\nz: 0.3\nqx: 0.0\nqy: 0.0\nqz: 0.0\nqw: 1.0\n");
  }
}

void WriteCalData(const fs::path& dir, const std::string& image1,
                  const std::string& pose1) {
  WriteText(dir / "cal_data.yaml",
            "data:\n  - {image: images/0.png, pose: poses/0.yaml}\n"
            "  - {image: '" +
                image1 + "', pose: '" + pose1 +
                "'}\n"
                "target_finder:\n  type: CharucoGridTargetFinder\n  rows: 7\n"
                "  cols: 5\n  chessboard_dim: 0.036\n  aruco_marker_dim: "
                "0.018\n  dictionary: 10\n"
                "intrinsics: {fx: 60.0, fy: 60.0, cx: 32.0, cy: 24.0}\n"
                "static_camera: false\n");
}

ImportOptions IcOptions(const fs::path& dir) {
  ImportOptions o;
  o.format = "industrial-calibration";
  o.input = dir;
  return o;
}

// Runs f; expects an InputError whose file ends with file_suffix, whose
// field is field, and whose message contains every word.
template <typename F>
void ExpectInputError(F f, const std::string& file_suffix,
                      const std::string& field,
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
    EXPECT_EQ(e.field(), field) << e.what();
    for (const std::string& w : words) {
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos)
          << "'" << w << "' not in: " << e.what();
    }
    // Messages quote a prefix of a long line, never all of it.
    EXPECT_LT(std::string(e.what()).size(), 1000u) << e.what();
  }
}

// ----- D1: long numbers in ViSP text (std::regex recursed per character) --

TEST(VispTextHardeningTest, LongNumbersAreRefusedWithoutACrash) {
  TempDir tmp;
  const fs::path f = tmp.path() / "chessboard-data.txt";
  // The issue's three inputs.
  WriteText(f, "Chessboard\n9 x 6\nsquare size: 0.0236" +
                   std::string(50000, '0') + " m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "line 3", {"characters long", "256"});
  WriteText(f, std::string(60000, '7') + "h11\nsize: 0.048 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "line 1", {"60003 characters"});
  WriteText(f, "Chessboard\n" + std::string(60000, '1') +
                   "\n9 x 6\nsquare size: 0.0236 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "line 2", {"60000 characters"});
  // The whole import refuses them too (the folder's target file).
  MakeVispFolder(tmp.path(), 2);
  WriteText(f, "Chessboard\n9 x 6\nsquare size: 0.0236" +
                   std::string(50000, '0') + " m\n");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "chessboard-data.txt", "line 3", {"characters long"});
}

TEST(VispTextHardeningTest, TheTokenizerReadsWhatTheRegexRead) {
  TempDir tmp;
  const fs::path f = tmp.path() / "t.txt";
  WriteText(f, "Chessboard\r\n9 x 6\r\nsquare size: 0.0236 m\r\n");
  TargetDescription d = ReadVispTargetFile(f);
  EXPECT_EQ(d.board.target.type, "chessboard");
  EXPECT_EQ(d.board.target.nx, 9);
  EXPECT_EQ(d.board.target.ny, 6);
  EXPECT_DOUBLE_EQ(d.board.target.square, 0.0236);
  WriteText(f, "chessboard\n  12X7\nSquare Size :23.6mm\n");
  d = ReadVispTargetFile(f);
  EXPECT_EQ(d.board.target.nx, 12);
  EXPECT_EQ(d.board.target.ny, 7);
  EXPECT_DOUBLE_EQ(d.board.target.square, 0.0236);
  // "sizes" without a colon is skipped; the next "size:" counts.
  WriteText(f, "Chessboard\n9 x 6\nsizes in metres, size: 2.5e-2\n");
  EXPECT_DOUBLE_EQ(ReadVispTargetFile(f).board.target.square, 0.025);
  // "9 x 6 corners" is not a counts line.
  WriteText(f, "Chessboard\n9 x 6 corners\nsquare size: 0.02 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "t.txt", "inner corners",
                   {"missing"});
  WriteText(f, "36H11 Ariltag\nsize: 4.8 cm\n");
  d = ReadVispTargetFile(f);
  EXPECT_EQ(d.board.marker.dictionary, "DICT_APRILTAG_36h11");
  EXPECT_TRUE(d.marker_id_unknown);
  EXPECT_DOUBLE_EQ(d.board.marker.size, 0.048);
  WriteText(f, "tag family x16h5\nsize: 0.03\n");
  EXPECT_EQ(ReadVispTargetFile(f).board.marker.dictionary,
            "DICT_APRILTAG_16h5");
  WriteText(f, "41h12\nsize: 0.03 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "t.txt", "family",
                   {"41h12", "not one of OpenCV's"});
  WriteText(f, "36h11\nsize: 0.03 furlong\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "t.txt", "size", {"unit"});
}

// ----- D12: numbers that do not fit an int (std::stoi threw) --------------

TEST(VispTextHardeningTest, NumbersTooLargeForAnIntNameTheFile) {
  TempDir tmp;
  const fs::path f = tmp.path() / "chessboard-data.txt";
  WriteText(f, "Chessboard\n99999999999 x 6\nsquare size: 0.0236 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "inner corners", {"99999999999 x 6", "too large"});
  WriteText(f, "Chessboard\n9 x 2147483648\nsquare size: 0.0236 m\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "inner corners", {"too large"});

  MakeVispFolder(tmp.path(), 2);
  for (const std::string n : {"99999999999", "2147483648"}) {
    const fs::path image = tmp.path() / ("franka_image-" + n + ".png");
    cv::imwrite(image.string(), TestImage(3));
    ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                     "franka_image-" + n + ".png", "",
                     {"'" + n + "'", "too large"});
    fs::remove(image);
  }
  WriteText(tmp.path() / "franka_pose_rPe_99999999999.yaml", kPose);
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_pose_rPe_99999999999.yaml", "", {"too large"});
  fs::remove(tmp.path() / "franka_pose_rPe_99999999999.yaml");
  // The largest int is a number like any other (an image without a pose).
  cv::imwrite((tmp.path() / "franka_image-2147483647.png").string(),
              TestImage(3));
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_image-2147483647.png", "", {"has no robot pose"});
}

// Found while writing import_visp_text_fuzzer's contract: counts the session
// refuses were returned, and refused only later against "<imported session>".
TEST(VispTextHardeningTest, CountsTheSessionRefusesNameTheTargetFile) {
  TempDir tmp;
  const fs::path f = tmp.path() / "chessboard-data.txt";
  for (const std::string counts : {"0 x 6", "9 x 1", "1001 x 6"}) {
    WriteText(f, "Chessboard\n" + counts + "\nsquare size: 0.0236 m\n");
    ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                     "target.inner_corners", {"2 to 1000"});
  }
}

TEST(VispTextHardeningTest, CameraXmlSizeMustBeAPixelCount) {
  TempDir tmp;
  const fs::path f = tmp.path() / "camera.xml";
  WriteText(f, CameraXml("64"));
  EXPECT_EQ(ReadVispCameraXml(f).width, 64);
  // 1e20 was cast to int (undefined; it printed -2147483648x48).
  for (const std::string bad : {"1e20", "-640", "64.5", "wide", "2147483648"}) {
    WriteText(f, CameraXml(bad));
    ExpectInputError([&] { ReadVispCameraXml(f); }, "camera.xml",
                     "camera[0].image_width", {"whole number of pixels"});
  }
}

// ----- D16: the messages of the importers ---------------------------------

TEST(ImportMessagesTest, ASizeThatIsNotANumberIsNotMissing) {
  TempDir tmp;
  const fs::path f = tmp.path() / "chessboard-data.txt";
  for (const std::string bad : {"nan", "inf", "abc"}) {
    WriteText(f, "Chessboard\n9 x 6\nsquare size: " + bad + " m\n");
    ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                     "square size",
                     {"'square size: " + bad + " m'", "not a number"});
  }
  WriteText(f, "Chessboard\n9 x 6\n");
  ExpectInputError([&] { ReadVispTargetFile(f); }, "chessboard-data.txt",
                   "square size", {"missing"});
}

// A damaged image is an InputError naming it, in touchcal's words; the
// decoders print nothing of their own on stderr.
TEST(ImportMessagesTest, DamagedImagesAreNamedAndDecodersStayQuiet) {
  TempDir tmp;
  const fs::path in = tmp.path() / "rec";
  MakeIcFolder(in);
  struct Case {
    std::string name;
    std::vector<std::string> words;
  };
  for (const Case& c : {Case{"1.jpg",
                             {"JPEG decoder says: Premature end of JPEG file",
                              "damaged or truncated"}},
                        Case{"1.png", {"libpng", "damaged or truncated"}}}) {
    const fs::path image = in / "images" / c.name;
    cv::imwrite(image.string(), TestImage(3));
    const std::string whole = ReadText(image);
    WriteText(image, whole.substr(0, whole.size() / 2));
    WriteCalData(in, "images/" + c.name, "poses/1.yaml");
    testing::internal::CaptureStderr();
    ExpectInputError([&] { ReadRecording(IcOptions(in)); }, c.name, "",
                     c.words);
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << c.name;
    // The whole file imports.
    WriteText(image, whole);
    EXPECT_EQ(ReadRecording(IcOptions(in)).session.views.size(), 2u);
  }
}

TEST(ImportMessagesTest, AFifoOrAFolderGivenAsAnImageIsNamedAsSuch) {
  TempDir tmp;
  const fs::path in = tmp.path() / "rec";
  MakeIcFolder(in);
  fs::create_directories(in / "images" / "dir.png");
  WriteCalData(in, "images/dir.png", "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {"dir.png", "is a directory"});
  ASSERT_EQ(::mkfifo((in / "images" / "fifo.png").c_str(), 0644), 0);
  WriteCalData(in, "images/fifo.png", "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {"fifo.png", "is a FIFO"});
  // The same for an importer that finds its images itself (ViSP).
  TempDir visp;
  MakeVispFolder(visp.path(), 3);
  fs::remove(visp.path() / "franka_image-2.png");
  ASSERT_EQ(::mkfifo((visp.path() / "franka_image-2.png").c_str(), 0644), 0);
  ExpectInputError([&] { ReadRecording(VispOptions(visp.path())); },
                   "franka_image-2.png", "", {"is a FIFO"});
  // A missing image is named by the field that gave it.
  WriteCalData(in, "images/none.png", "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {"none.png", "not found"});
}

// ----- D9: nothing is read from outside --input -------------------------

TEST(ImportInsideInputTest, IndustrialCalibrationPathsStayInside) {
  TempDir tmp, outside;
  const fs::path in = tmp.path() / "rec";
  MakeIcFolder(in);
  cv::imwrite((outside.path() / "1.png").string(), TestImage(7));
  WriteText(outside.path() / "1.yaml",
            "x: 0.1\ny: 0.2\nz: 0.3\nqx: 0.0\nqy: 0.0\nqz: 0.0\nqw: 1.0\n");
  WriteCalData(in, "images/1.png", "poses/1.yaml");
  EXPECT_EQ(ReadRecording(IcOptions(in)).session.views.size(), 2u);

  // An absolute path outside; "..": refused, naming the field.
  const std::string abs_image = (outside.path() / "1.png").string();
  WriteCalData(in, abs_image, "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {abs_image, "outside the input folder"});
  const std::string up =
      "../../" + outside.path().filename().string() + "/1.png";
  WriteCalData(in, up, "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {up, "outside the input folder"});
  WriteCalData(in, "/etc/passwd", "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {"/etc/passwd"});
  WriteCalData(in, "images/1.png", "/etc/passwd");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].pose", {"/etc/passwd"});
  // A ".." that comes back inside is fine.
  WriteCalData(in, "../rec/images/1.png", "poses/../poses/1.yaml");
  EXPECT_EQ(ReadRecording(IcOptions(in)).session.views.size(), 2u);

  // Symbolic links out of the folder: an image, a pose, cal_data.yaml.
  fs::remove(in / "images" / "1.png");
  fs::create_symlink(outside.path() / "1.png", in / "images" / "1.png");
  WriteCalData(in, "images/1.png", "poses/1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].image", {"symbolic links resolved", "1.png"});
  ImportOptions allowed = IcOptions(in);
  allowed.allow_outside_input = true;
  EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
  fs::remove(in / "images" / "1.png");
  cv::imwrite((in / "images" / "1.png").string(), TestImage(1));
  fs::remove(in / "poses" / "1.yaml");
  fs::create_symlink(outside.path() / "1.yaml", in / "poses" / "1.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml",
                   "data[1].pose", {"symbolic links resolved"});
  fs::remove(in / "poses" / "1.yaml");
  fs::copy_file(outside.path() / "1.yaml", in / "poses" / "1.yaml");
  fs::rename(in / "cal_data.yaml", outside.path() / "cal_data.yaml");
  fs::create_symlink(outside.path() / "cal_data.yaml", in / "cal_data.yaml");
  ExpectInputError([&] { ReadRecording(IcOptions(in)); }, "cal_data.yaml", "",
                   {"outside the input folder"});
  // A link inside the folder that stays inside is fine, and so is an input
  // folder that is itself a link.
  fs::remove(in / "cal_data.yaml");
  fs::rename(outside.path() / "cal_data.yaml", in / "cal_data.yaml");
  fs::rename(in / "images" / "1.png", in / "one.png");
  fs::create_symlink(in / "one.png", in / "images" / "1.png");
  fs::create_directory_symlink(in, tmp.path() / "link");
  EXPECT_EQ(ReadRecording(IcOptions(tmp.path() / "link")).session.views.size(),
            2u);
  // With the exception, an absolute path outside is read.
  WriteCalData(in, abs_image, "poses/1.yaml");
  EXPECT_EQ(ReadRecording(allowed).images[1], fs::path(abs_image));
}

TEST(ImportInsideInputTest, VispLinksOutOfTheFolderAreRefused) {
  TempDir tmp, outside;
  MakeVispFolder(tmp.path(), 2);
  EXPECT_EQ(ReadRecording(VispOptions(tmp.path())).session.views.size(), 2u);
  cv::imwrite((outside.path() / "x.png").string(), TestImage(9));
  fs::remove(tmp.path() / "franka_image-2.png");
  fs::create_symlink(outside.path() / "x.png",
                     tmp.path() / "franka_image-2.png");
  ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); },
                   "franka_image-2.png", "",
                   {outside.path().string(), "outside the input folder",
                    "--allow-outside-input"});
  ImportOptions allowed = VispOptions(tmp.path());
  allowed.allow_outside_input = true;
  EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
  fs::remove(tmp.path() / "franka_image-2.png");
  cv::imwrite((tmp.path() / "franka_image-2.png").string(), TestImage(2));
  // The camera XML, a pose file, the target file.
  for (const std::string name :
       {"franka_camera.xml", "franka_pose_rPe_1.yaml", "chessboard-data.txt"}) {
    fs::rename(tmp.path() / name, outside.path() / name);
    fs::create_symlink(outside.path() / name, tmp.path() / name);
    ExpectInputError([&] { ReadRecording(VispOptions(tmp.path())); }, name, "",
                     {"outside the input folder"});
    EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
    fs::remove(tmp.path() / name);
    fs::rename(outside.path() / name, tmp.path() / name);
  }
  // A link to a file inside the folder is fine.
  fs::rename(tmp.path() / "franka_camera.xml", tmp.path() / "camera.data");
  fs::create_symlink("camera.data", tmp.path() / "franka_camera.xml");
  EXPECT_EQ(ReadRecording(VispOptions(tmp.path())).session.views.size(), 2u);
}

TEST(ImportInsideInputTest, CsvDefaultsAndImagesStayInside) {
  TempDir tmp, outside;
  fs::create_directories(tmp.path() / "images");
  for (int i = 0; i < 2; ++i) {
    cv::imwrite(
        (tmp.path() / "images" / ("f" + std::to_string(i) + ".png")).string(),
        TestImage(i));
  }
  const std::string intrinsics =
      "width: 64\nheight: 48\nfx: 60.0\nfy: 61.0\ncx: 32.0\ncy: 24.0\n";
  WriteText(tmp.path() / "intrinsics.yaml", intrinsics);
  WriteText(tmp.path() / "poses.csv",
            "t,x,y,z,qx,qy,qz,qw\n0,0.1,0.2,0.3,0,0,0,1\n"
            "1,0.1,0.2,0.35,0,0,0,1\n");
  ImportOptions o;
  o.format = "csv";
  o.input = tmp.path();
  o.mount = "camera-on-arm";
  o.target = "chessboard:9x6:0.0236";
  EXPECT_EQ(ReadRecording(o).session.views.size(), 2u);
  ImportOptions allowed = o;
  allowed.allow_outside_input = true;
  // An image that links out of the images folder.
  cv::imwrite((outside.path() / "x.png").string(), TestImage(5));
  fs::remove(tmp.path() / "images" / "f1.png");
  fs::create_symlink(outside.path() / "x.png",
                     tmp.path() / "images" / "f1.png");
  ExpectInputError([&] { ReadRecording(o); }, "f1.png", "",
                   {"outside the input folder"});
  EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
  // An explicit --images folder elsewhere is read, but its images may not
  // link out of it.
  ImportOptions explicit_images = o;
  explicit_images.images = tmp.path() / "images";
  ExpectInputError([&] { ReadRecording(explicit_images); }, "f1.png", "",
                   {"outside the input folder"});
  fs::remove(tmp.path() / "images" / "f1.png");
  cv::imwrite((tmp.path() / "images" / "f1.png").string(), TestImage(1));
  // The default intrinsics.yaml and poses.csv as links out of the folder;
  // the same files given explicitly are read.
  for (const std::string name : {"intrinsics.yaml", "poses.csv"}) {
    fs::rename(tmp.path() / name, outside.path() / name);
    fs::create_symlink(outside.path() / name, tmp.path() / name);
    ExpectInputError([&] { ReadRecording(o); }, name, "",
                     {"outside the input folder"});
    EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
    ImportOptions given = o;
    if (name == "poses.csv") {
      given.poses = outside.path() / name;
    } else {
      given.intrinsics = outside.path() / name;
    }
    EXPECT_EQ(ReadRecording(given).session.views.size(), 2u);
    fs::remove(tmp.path() / name);
    fs::rename(outside.path() / name, tmp.path() / name);
  }
  // The default images folder as a link out.
  fs::rename(tmp.path() / "images", outside.path() / "images");
  fs::create_directory_symlink(outside.path() / "images",
                               tmp.path() / "images");
  ExpectInputError([&] { ReadRecording(o); }, "images", "",
                   {"outside the input folder"});
  EXPECT_EQ(ReadRecording(allowed).session.views.size(), 2u);
}

// ----- the tool -----------------------------------------------------------

int RunTool(const std::string& args, std::string* err = nullptr) {
  static int n = 0;
  const fs::path log = fs::temp_directory_path() /
                       ("import-hardening-" + std::to_string(::getpid()) + "-" +
                        std::to_string(n++) + ".log");
  const std::string tool = TOUCHCAL_BINARY_DIR "/bin/import-session";
  const int status = std::system(
      (tool + " " + args + " >/dev/null 2>" + log.string()).c_str());
  if (err) {
    std::ifstream in(log);
    std::ostringstream s;
    s << in.rdbuf();
    *err = s.str();
  }
  fs::remove(log);
  return WIFEXITED(status) ? WEXITSTATUS(status)
                           : 128 + WTERMSIG(status);  // 139: SIGSEGV
}

TEST(ImportHardeningToolTest, ExitCodesOfTheIssuesInputs) {
  if (!fs::exists(TOUCHCAL_BINARY_DIR "/bin/import-session")) {
    GTEST_SKIP() << "bin/import-session not built";
  }
  TempDir in, out_parent;
  MakeVispFolder(in.path(), 2);
  const std::string out = (out_parent.path() / "s").string();
  const std::string base = "--format visp --mount camera-on-arm --input " +
                           in.path().string() + " --output " + out;
  const fs::path target = in.path() / "chessboard-data.txt";
  std::string err;
  WriteText(target, "Chessboard\n9 x 6\nsquare size: 0.0236" +
                        std::string(50000, '0') + " m\n");
  EXPECT_EQ(RunTool(base, &err), 3);
  EXPECT_NE(err.find("chessboard-data.txt: line 3"), std::string::npos) << err;
  WriteText(target, std::string(60000, '4') + "h11\nsize: 0.048 m\n");
  EXPECT_EQ(RunTool(base), 3);
  WriteText(target, "Chessboard\n" + std::string(60000, '4') +
                        "\n9 x 6\nsquare size: 0.0236 m\n");
  EXPECT_EQ(RunTool(base), 3);
  WriteText(target, "Chessboard\n99999999999 x 6\nsquare size: 0.0236 m\n");
  EXPECT_EQ(RunTool(base, &err), 3);
  EXPECT_NE(err.find("chessboard-data.txt: inner corners"), std::string::npos)
      << err;
  WriteText(target, "Chessboard\n9 x 6\nsquare size: 0.0236 m\n");
  for (const std::string n : {"99999999999", "2147483648"}) {
    const fs::path image = in.path() / ("franka_image-" + n + ".png");
    cv::imwrite(image.string(), TestImage(3));
    EXPECT_EQ(RunTool(base, &err), 3);
    EXPECT_NE(err.find("franka_image-" + n + ".png"), std::string::npos) << err;
    fs::remove(image);
  }
  EXPECT_FALSE(fs::exists(out));
  // A link out of the folder: exit 3; read with either spelling of the flag.
  TempDir outside;
  fs::rename(in.path() / "franka_image-2.png", outside.path() / "2.png");
  fs::create_symlink(outside.path() / "2.png",
                     in.path() / "franka_image-2.png");
  EXPECT_EQ(RunTool(base, &err), 3);
  EXPECT_NE(err.find("franka_image-2.png"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(RunTool(base + " --allow-outside-input"), 0);
  EXPECT_EQ(RunTool(base + " --force --allow_outside_input"), 0);
  EXPECT_EQ(RunTool(base + " --force --allow-outside-input=false"), 3);
  EXPECT_EQ(RunTool(base + " --force --noallow-outside-input"), 3);
}

}  // namespace
}  // namespace touchcal
