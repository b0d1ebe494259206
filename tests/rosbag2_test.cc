// ROS 2 bags (include/touchcal/rosbag2.h, src/ros2/, docs/recording.md):
// hand-checked CDR bytes of every message type, sessions round-tripped
// through .db3 and MCAP (uncompressed, zstd and lz4 chunks) to the same
// session and calibration, and every bad input refused by name. No ROS:
// this test also runs under the sanitizers.
#include "touchcal/rosbag2.h"

#include <gtest/gtest.h>

#include <fstream>

#include "src/ros2/cdr.h"
#include "src/ros2/mcap.h"
#include "src/ros2/ros2_messages.h"
#include "tests/bag_press_util.h"
#include "tests/test_util.h"
#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/pipeline.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

fs::path Dataset(const std::string& name) {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name;
}

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}
Bytes Zeros(size_t n) { return Bytes(n, 0); }

const ros2::CdrContext kContext{"fixture.db3", "/topic"};

// Every shorter prefix of a message is an InputError naming the file and
// the topic, never a crash.
template <typename Decode>
void ExpectEveryPrefixRefused(const Bytes& full, size_t last_field_end,
                              Decode decode) {
  for (size_t n = 0; n < last_field_end; ++n) {
    try {
      decode(full.data(), n, kContext);
      ADD_FAILURE() << "a prefix of " << n << " bytes decoded";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "fixture.db3");
      EXPECT_EQ(e.field(), "/topic");
      EXPECT_NE(std::string(e.what()).find("does not decode"),
                std::string::npos)
          << e.what();
    }
  }
}

// ---- Hand-checked CDR fixtures ---------------------------------------------
// Offsets in the comments are relative to the end of the 4-byte
// encapsulation header, where CDR alignment starts.

TEST(Cdr, PoseStampedLittleEndian) {
  const Bytes bytes = Cat({
      {0x00, 0x01, 0x00, 0x00},  // CDR little endian, options 0
      {0x00, 0xF1, 0x53, 0x65},  // 0: stamp.sec = 1700000000 = 0x6553F100
      {0x80, 0xB2, 0xE6, 0x0E},  // 4: stamp.nanosec = 250000000 = 0x0EE6B280
      {0x05, 0x00, 0x00, 0x00},  // 8: frame_id length 5 (4 chars + NUL)
      {'P', 'S', 'M', '1', 0},   // 12: "PSM1\0"
      Zeros(7),                  // 17: padding to 24 (doubles align to 8)
      {0, 0, 0, 0, 0, 0, 0xF0, 0x3F},  // 24: position.x = 1.0
      {0, 0, 0, 0, 0, 0, 0x00, 0xC0},  // 32: position.y = -2.0
      {0, 0, 0, 0, 0, 0, 0xD0, 0x3F},  // 40: position.z = 0.25
      {0, 0, 0, 0, 0, 0, 0xE0, 0x3F},  // 48: orientation.x = 0.5
      {0, 0, 0, 0, 0, 0, 0xE0, 0x3F},  // 56: orientation.y = 0.5
      {0, 0, 0, 0, 0, 0, 0xE0, 0x3F},  // 64: orientation.z = 0.5
      {0, 0, 0, 0, 0, 0, 0xE0, 0x3F},  // 72: orientation.w = 0.5
  });
  ASSERT_EQ(bytes.size(), 84u);
  const ros2::PoseStamped m =
      ros2::DecodePoseStamped(bytes.data(), bytes.size(), kContext);
  EXPECT_EQ(m.header.stamp.sec, 1700000000);
  EXPECT_EQ(m.header.stamp.nanosec, 250000000u);
  EXPECT_EQ(m.header.stamp.Ns(), 1700000000250000000);
  EXPECT_EQ(m.header.frame_id, "PSM1");
  EXPECT_EQ(m.position, (std::array<double, 3>{1.0, -2.0, 0.25}));
  EXPECT_EQ(m.orientation, (std::array<double, 4>{0.5, 0.5, 0.5, 0.5}));
  EXPECT_EQ(ros2::Encode(m), bytes);
  const Rigid3 T = ros2::PoseOf(m, "f", "/t");
  EXPECT_EQ(T.t, Eigen::Vector3d(1.0, -2.0, 0.25));
  EXPECT_DOUBLE_EQ(T.q.w(), 0.5);
  ExpectEveryPrefixRefused(bytes, bytes.size(), ros2::DecodePoseStamped);
}

TEST(Cdr, TransformStampedBigEndian) {
  const Bytes bytes = Cat({
      {0x00, 0x00, 0x00, 0x00},        // CDR big endian
      {0x00, 0x00, 0x00, 0x01},        // 0: stamp.sec = 1
      {0x00, 0x00, 0x00, 0x02},        // 4: stamp.nanosec = 2
      {0x00, 0x00, 0x00, 0x01},        // 8: frame_id length 1 (the NUL only)
      {0},                             // 12: ""
      Zeros(3),                        // 13: padding to 16
      {0x00, 0x00, 0x00, 0x03},        // 16: child_frame_id length 3
      {'a', 'b', 0},                   // 20: "ab\0"
      Zeros(1),                        // 23: padding to 24
      {0x3F, 0xF0, 0, 0, 0, 0, 0, 0},  // 24: translation.x = 1.0
      {0x3F, 0xE0, 0, 0, 0, 0, 0, 0},  // 32: translation.y = 0.5
      {0xC0, 0x00, 0, 0, 0, 0, 0, 0},  // 40: translation.z = -2.0
      Zeros(24),                       // 48: rotation.x, y, z = 0
      {0x3F, 0xF0, 0, 0, 0, 0, 0, 0},  // 72: rotation.w = 1.0
  });
  ASSERT_EQ(bytes.size(), 84u);
  const ros2::TransformStamped m =
      ros2::DecodeTransformStamped(bytes.data(), bytes.size(), kContext);
  EXPECT_EQ(m.header.stamp.sec, 1);
  EXPECT_EQ(m.header.stamp.nanosec, 2u);
  EXPECT_EQ(m.header.frame_id, "");
  EXPECT_EQ(m.child_frame_id, "ab");
  EXPECT_EQ(m.translation, (std::array<double, 3>{1.0, 0.5, -2.0}));
  EXPECT_EQ(m.rotation, (std::array<double, 4>{0, 0, 0, 1}));
  EXPECT_EQ(ros2::Encode(m, /*big_endian=*/true), bytes);
  // The same message little endian decodes to the same fields.
  const Bytes le = ros2::Encode(m);
  EXPECT_EQ(le[1], 0x01);
  const auto m2 = ros2::DecodeTransformStamped(le.data(), le.size(), kContext);
  EXPECT_EQ(m2.translation, m.translation);
  EXPECT_EQ(m2.child_frame_id, "ab");
  ExpectEveryPrefixRefused(bytes, bytes.size(), ros2::DecodeTransformStamped);
}

TEST(Cdr, Joy) {
  const Bytes bytes = Cat({
      {0x00, 0x01, 0x00, 0x00},  // little endian
      {0x03, 0x00, 0x00, 0x00},  // 0: stamp.sec = 3
      {0x00, 0x00, 0x00, 0x00},  // 4: stamp.nanosec = 0
      {0x02, 0x00, 0x00, 0x00},  // 8: frame_id length 2
      {'f', 0},                  // 12: "f\0"
      Zeros(2),                  // 14: padding to 16
      {0x02, 0x00, 0x00, 0x00},  // 16: axes: 2 floats
      {0x00, 0x00, 0x00, 0x3F},  // 20: 0.5f = 0x3F000000
      {0x00, 0x00, 0x80, 0xBF},  // 24: -1.0f = 0xBF800000
      {0x03, 0x00, 0x00, 0x00},  // 28: buttons: 3 int32
      {0x01, 0x00, 0x00, 0x00},  // 32: 1
      {0x00, 0x00, 0x00, 0x00},  // 36: 0
      {0xFF, 0xFF, 0xFF, 0xFF},  // 40: -1
  });
  ASSERT_EQ(bytes.size(), 48u);
  const ros2::Joy m = ros2::DecodeJoy(bytes.data(), bytes.size(), kContext);
  EXPECT_EQ(m.header.stamp.sec, 3);
  EXPECT_EQ(m.header.frame_id, "f");
  EXPECT_EQ(m.axes, (std::vector<float>{0.5f, -1.0f}));
  EXPECT_EQ(m.buttons, (std::vector<int32_t>{1, 0, -1}));
  EXPECT_EQ(ros2::PedalOf(m), ros2::PedalState::kPressed);
  EXPECT_EQ(ros2::Encode(m), bytes);
  ExpectEveryPrefixRefused(bytes, bytes.size(), ros2::DecodeJoy);
}

TEST(Cdr, ImageRgb8) {
  const Bytes bytes = Cat({
      {0x00, 0x01, 0x00, 0x00},  // little endian
      {0x0A, 0x00, 0x00, 0x00},  // 0: stamp.sec = 10
      {0x14, 0x00, 0x00, 0x00},  // 4: stamp.nanosec = 20
      {0x02, 0x00, 0x00, 0x00},  // 8: frame_id length 2
      {'c', 0},                  // 12: "c\0"
      Zeros(2),                  // 14: padding to 16
      {0x02, 0x00, 0x00, 0x00},  // 16: height = 2
      {0x03, 0x00, 0x00, 0x00},  // 20: width = 3
      {0x05, 0x00, 0x00, 0x00},  // 24: encoding length 5
      {'r', 'g', 'b', '8', 0},   // 28: "rgb8\0"
      {0x00},                    // 33: is_bigendian = 0
      Zeros(2),                  // 34: padding to 36
      {0x09, 0x00, 0x00, 0x00},  // 36: step = 9 (3 px * 3 bytes)
      {0x12, 0x00, 0x00, 0x00},  // 40: data: 18 bytes
      {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17},  // 44
  });
  ASSERT_EQ(bytes.size(), 66u);
  const ros2::Image m = ros2::DecodeImage(bytes.data(), bytes.size(), kContext);
  EXPECT_EQ(m.header.stamp.Ns(), 10000000020);
  EXPECT_EQ(m.header.frame_id, "c");
  EXPECT_EQ(m.height, 2u);
  EXPECT_EQ(m.width, 3u);
  EXPECT_EQ(m.encoding, "rgb8");
  EXPECT_EQ(m.is_bigendian, 0);
  EXPECT_EQ(m.step, 9u);
  ASSERT_EQ(m.data.size(), 18u);
  EXPECT_EQ(m.data[17], 17);
  // rmw pads the payload to 4 bytes; so does the encoder.
  EXPECT_EQ(ros2::Encode(m), Cat({bytes, Zeros(2)}));
  const cv::Mat bgr = ros2::ColorImageOf(m, "f", "/t");
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(2, 1, 0));     // RGB -> BGR
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 2), cv::Vec3b(17, 16, 15));  // last pixel
  ExpectEveryPrefixRefused(bytes, bytes.size(), ros2::DecodeImage);
}

TEST(Cdr, CameraInfoPlumbBob) {
  auto le = [](uint64_t bits) {
    Bytes b(8);
    for (int i = 0; i < 8; ++i) b[i] = static_cast<uint8_t>(bits >> 8 * i);
    return b;
  };
  const Bytes one = {0, 0, 0, 0, 0, 0, 0xF0, 0x3F};  // 1.0
  const Bytes bytes = Cat({
      {0x00, 0x01, 0x00, 0x00},  // little endian
      {0x05, 0x00, 0x00, 0x00},  // 0: stamp.sec = 5
      {0x06, 0x00, 0x00, 0x00},  // 4: stamp.nanosec = 6
      {0x01, 0x00, 0x00, 0x00},  // 8: frame_id length 1
      {0},                       // 12: ""
      Zeros(3),                  // 13: padding to 16
      {0xE0, 0x01, 0x00, 0x00},  // 16: height = 480
      {0x80, 0x02, 0x00, 0x00},  // 20: width = 640
      {0x0A, 0x00, 0x00, 0x00},  // 24: distortion_model length 10
      {'p', 'l', 'u', 'm', 'b', '_', 'b', 'o', 'b', 0},  // 28
      Zeros(2),                                          // 38: to 40
      {0x05, 0x00, 0x00, 0x00},                          // 40: d: 5 doubles
      Zeros(4),                                          // 44: to 48
      {0, 0, 0, 0, 0, 0, 0xB9, 0x3F},  // 48: d[0] = 0x3FB9000000000000
      {0, 0, 0, 0, 0, 0, 0xD0, 0xBF},  // 56: d[1] = -0.25
      Zeros(16),                       // 64: d[2], d[3] = 0
      one,                             // 80: d[4] = 1.0
      le(0x4082C00000000000),          // 88: k[0] = fx = 600
      Zeros(8),                        // 96: k[1]
      le(0x4074000000000000),          // 104: k[2] = cx = 320
      Zeros(8),                        // 112: k[3]
      le(0x4083100000000000),          // 120: k[4] = fy = 610
      le(0x406E000000000000),          // 128: k[5] = cy = 240
      Zeros(16),                       // 136: k[6], k[7]
      one,                             // 152: k[8]
      one,
      Zeros(24),
      one,
      Zeros(24),
      one,  // 160: r = identity
      Zeros(80),
      one,
      Zeros(8),                  // 232: p, p[10] = 1
      {0x01, 0x00, 0x00, 0x00},  // 328: binning_x = 1
      {0x02, 0x00, 0x00, 0x00},  // 332: binning_y = 2
      {0x03, 0x00, 0x00, 0x00},  // 336: roi.x_offset = 3
      {0x04, 0x00, 0x00, 0x00},  // 340: roi.y_offset = 4
      {0x05, 0x00, 0x00, 0x00},  // 344: roi.height = 5
      {0x06, 0x00, 0x00, 0x00},  // 348: roi.width = 6
      {0x01},                    // 352: roi.do_rectify = true
  });
  ASSERT_EQ(bytes.size(), 357u);
  const ros2::CameraInfo m =
      ros2::DecodeCameraInfo(bytes.data(), bytes.size(), kContext);
  EXPECT_EQ(m.header.stamp.sec, 5);
  EXPECT_EQ(m.header.stamp.nanosec, 6u);
  EXPECT_EQ(m.height, 480u);
  EXPECT_EQ(m.width, 640u);
  EXPECT_EQ(m.distortion_model, "plumb_bob");
  EXPECT_EQ(m.d, (std::vector<double>{0.09765625, -0.25, 0, 0, 1.0}));
  EXPECT_EQ(m.k, (std::array<double, 9>{600, 0, 320, 0, 610, 240, 0, 0, 1}));
  EXPECT_EQ(m.r, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_EQ(m.p, (std::array<double, 12>{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0}));
  EXPECT_EQ(m.binning_x, 1u);
  EXPECT_EQ(m.binning_y, 2u);
  EXPECT_EQ(m.roi.x_offset, 3u);
  EXPECT_EQ(m.roi.y_offset, 4u);
  EXPECT_EQ(m.roi.height, 5u);
  EXPECT_EQ(m.roi.width, 6u);
  EXPECT_TRUE(m.roi.do_rectify);
  EXPECT_EQ(ros2::Encode(m), Cat({bytes, Zeros(3)}));
  const ColorIntrinsics c = ros2::IntrinsicsOf(m, "f", "/t");
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.fx, 600);
  EXPECT_EQ(c.fy, 610);
  EXPECT_EQ(c.cx, 320);
  EXPECT_EQ(c.cy, 240);
  EXPECT_EQ(c.distortion, (std::array<double, 5>{0.09765625, -0.25, 0, 0, 1}));
  ExpectEveryPrefixRefused(bytes, bytes.size(), ros2::DecodeCameraInfo);
}

TEST(Cdr, MalformedBytesNameWhatIsWrong) {
  // A PoseStamped whose frame_id claims 1000 bytes.
  Bytes b = ros2::Encode(ros2::PoseStamped{});
  b[12] = 0xE8;  // length 0x3E8 = 1000 (it was 1)
  b[13] = 0x03;
  try {
    ros2::DecodePoseStamped(b.data(), b.size(), kContext);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "fixture.db3: /topic: a geometry_msgs/msg/PoseStamped "
                  "message does not decode: header.frame_id needs a string "
                  "of 1000 bytes"),
              std::string::npos)
        << e.what();
  }
  // A sequence count far beyond the bytes left: no allocation, an error.
  ros2::Image image;
  image.data = {1, 2, 3};
  Bytes im = ros2::Encode(image);
  const size_t count_at = im.size() - 4 - 4;  // before the 3 data bytes + pad
  im[count_at + 3] = 0x7F;
  EXPECT_THROW(ros2::DecodeImage(im.data(), im.size(), kContext), InputError);
  // XCDR2 / parameter lists are not plain CDR.
  Bytes x2 = ros2::Encode(ros2::Joy{});
  x2[1] = 0x07;
  try {
    ros2::DecodeJoy(x2.data(), x2.size(), kContext);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("encapsulation header is 0x0007"),
              std::string::npos)
        << e.what();
  }
  // A string without its NUL.
  Bytes nonul = ros2::Encode(ros2::Joy{});
  nonul[16] = 'x';  // the frame_id's NUL
  EXPECT_THROW(ros2::DecodeJoy(nonul.data(), nonul.size(), kContext),
               InputError);
}

// ---- Round trips -----------------------------------------------------------

// Session YAML without the lines that may differ (name).
std::string Content(const Session& s) {
  Session c = s;
  c.name = "";
  return SessionToYaml(c);
}

void ExpectSameImages(const Session& a, const Session& b) {
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t v = 0; v < a.views.size(); ++v) {
    EXPECT_EQ(
        cv::norm(LoadColorImage(a, v), LoadColorImage(b, v), cv::NORM_INF), 0)
        << v;
    EXPECT_EQ(
        cv::norm(LoadDepthImage(a, v), LoadDepthImage(b, v), cv::NORM_INF), 0)
        << v;
  }
}

void ExpectSameCalibration(const Calibration& a, const Calibration& b,
                           double tol) {
  ASSERT_EQ(a.transforms.size(), b.transforms.size());
  for (const auto& t : a.transforms) {
    const auto* u = b.Find(t.parent, t.child);
    ASSERT_NE(u, nullptr) << t.parent << "<-" << t.child;
    EXPECT_LT((t.T_parent_child.t - u->T_parent_child.t).norm(), tol)
        << t.parent << "<-" << t.child;
    EXPECT_LT(t.T_parent_child.q.angularDistance(u->T_parent_child.q), tol)
        << t.parent << "<-" << t.child;
    ASSERT_EQ(t.covariance.has_value(), u->covariance.has_value());
    if (t.covariance)
      EXPECT_LT((*t.covariance - *u->covariance).norm(),
                tol * t.covariance->norm() + 1e-30);
  }
}

struct Loaded {
  Session session;
  std::vector<cv::Mat> color, depth;
};

Loaded LoadWithImages(const std::string& dataset) {
  Loaded l;
  l.session = LoadSession(Dataset(dataset));
  for (size_t v = 0; v < l.session.views.size(); ++v) {
    l.color.push_back(LoadColorImage(l.session, v));
    l.depth.push_back(LoadDepthImage(l.session, v));
  }
  return l;
}

struct Variant {
  std::string name;     // bag path under the temp dir
  std::string storage;  // for folders
  std::string compression;
  std::string pose_type;
};

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, Db3AndMcapGiveTheSameSessionAndCalibration) {
  TempDir dir;
  const Loaded original = LoadWithImages(GetParam());
  const Calibration direct = CalibrateSession(original.session);
  const Variant variants[] = {
      {"rec", "sqlite3", "", "mixed"},    // folder + metadata.yaml
      {"rec.db3", "", "", "transform"},   // the .db3 alone
      {"plain.mcap", "", "", "pose"},     // uncompressed chunks
      {"zstd", "mcap", "zstd", "mixed"},  // folder, zstd chunks
      {"lz4.mcap", "", "lz4", "mixed"},   // lz4 chunks
  };
  for (const Variant& v : variants) {
    SCOPED_TRACE(v.name);
    Rosbag2WriteOptions o;
    o.storage = v.storage.empty() ? "sqlite3" : v.storage;
    o.compression = v.compression;
    o.pose_type = v.pose_type;
    const fs::path bag = dir.path() / v.name;
    const fs::path plan = dir.path() / (v.name + ".plan.yaml");
    WriteRosbag2(original.session, original.color, original.depth, bag, plan,
                 o);
    ASSERT_TRUE(fs::exists(bag));
    if (fs::is_directory(bag)) ASSERT_TRUE(fs::exists(bag / "metadata.yaml"));
    const AcquiredSession acquired = ImportRosbag2(bag, LoadPlan(plan));
    const Session imported =
        WriteAcquiredSession(acquired, dir.path() / ("s-" + v.name), false);
    EXPECT_EQ(imported.name, original.session.name);
    EXPECT_EQ(Content(imported), Content(original.session));
    ExpectSameImages(imported, original.session);
    ExpectSameCalibration(direct, CalibrateSession(imported), 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Datasets, RoundTrip,
                         ::testing::Values("paper-fixed-camera",
                                           "ecm-mounted"));

// Issue 25 (U12): each touch press lasts about 1 s (it lasted 20 ms, one
// reading), and holds exactly the session's readings.
TEST(Rosbag2Presses, LastASecondAndHoldTheSessionsReadings) {
  TempDir dir;
  for (const char* name : {"paper-fixed-camera", "ecm-mounted"}) {
    SCOPED_TRACE(name);
    const Loaded original = LoadWithImages(name);
    const fs::path bag = dir.path() / (std::string(name) + ".db3");
    const fs::path plan_file = dir.path() / (std::string(name) + ".plan.yaml");
    WriteRosbag2(original.session, original.color, original.depth, bag,
                 plan_file, Rosbag2WriteOptions());
    const Plan plan = LoadPlan(plan_file);
    ExpectOneSecondPresses(ReadRosbag2(bag, plan), plan, original.session);
  }
}

// The tool: --format rosbag2 on a bag folder, the summary, exit 0.
TEST(Rosbag2Tool, ImportsABagFolder) {
  TempDir dir;
  const Loaded original = LoadWithImages("paper-fixed-camera");
  const fs::path bag = dir.path() / "bag";
  Rosbag2WriteOptions o;
  o.storage = "mcap";
  o.compression = "zstd";
  WriteRosbag2(original.session, original.color, original.depth, bag,
               dir.path() / "plan.yaml", o);
  const RunResult r = RunTool("import-session",
                              {"--format", "rosbag2", "--input", bag.string(),
                               "--plan", (dir.path() / "plan.yaml").string(),
                               "--output", (dir.path() / "out").string()},
                              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("imported 27 touches"), std::string::npos) << r.err;
  EXPECT_EQ(Content(LoadSession(dir.path() / "out")),
            Content(original.session));
}

// simulate-session --format rosbag2 writes a bag that imports to the
// session simulate-session writes directly with the same seed.
TEST(Rosbag2Tool, SimulatedBagImportsToTheSimulatedSession) {
  TempDir dir;
  const std::string d = dir.path().string();
  ASSERT_EQ(
      RunTool("simulate-session",
              {"--scenario", "paper-fixed-camera", "--seed", "5", "--format",
               "rosbag2", "--compression", "zstd", "--output", d + "/rec.mcap"},
              dir.path())
          .code,
      0);
  ASSERT_TRUE(fs::exists(dir.path() / "rec.plan.yaml"));
  ASSERT_TRUE(fs::exists(dir.path() / "rec.ground_truth.yaml"));
  ASSERT_EQ(RunTool("simulate-session",
                    {"--scenario", "paper-fixed-camera", "--seed", "5",
                     "--output", d + "/direct"},
                    dir.path())
                .code,
            0);
  const RunResult r =
      RunTool("import-session",
              {"--format", "rosbag2", "--input", d + "/rec.mcap", "--plan",
               d + "/rec.plan.yaml", "--output", d + "/in"},
              dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Session direct = LoadSession(dir.path() / "direct");
  const Session imported = LoadSession(dir.path() / "in");
  EXPECT_EQ(Content(imported), Content(direct));
  ExpectSameImages(imported, direct);
}

// ---- Bad inputs ------------------------------------------------------------

std::string ImportError(const fs::path& bag, const Plan& plan) {
  try {
    ImportRosbag2(bag, plan);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

void WriteBytes(const fs::path& file, const Bytes& b) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()),
            static_cast<std::streamsize>(b.size()));
}

Bytes ReadBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in),
               std::istreambuf_iterator<char>());
}

// A bag of hand-made messages: one PoseStamped on /PSM1/measured_cp and
// whatever extra adds.
Bytes SmallMcap(const std::function<void(ros2::McapWriter&)>& extra) {
  ros2::McapWriter w("");
  ros2::PoseStamped p;
  p.header.stamp.sec = 1;
  w.Write(w.Channel("/PSM1/measured_cp", ros2::kPoseStamped), 1000000000,
          ros2::Encode(p));
  extra(w);
  return w.Finish();
}

// A bag with one valid message on every topic of the plan, except topic,
// which holds data of type (lz4 chunks).
Bytes EveryTopicMcap(const Loaded& l, const Plan& plan,
                     const std::string& topic, const std::string& type,
                     const Bytes& data) {
  ros2::McapWriter w("lz4");
  auto put = [&](const std::string& t, const char* ty, const Bytes& b) {
    if (t == topic)
      w.Write(w.Channel(t, type), 10, data);
    else
      w.Write(w.Channel(t, ty), 10, b);
  };
  for (const PlanArm& a : plan.arms)
    put(plan.topics.Arm(a.name), ros2::kPoseStamped,
        ros2::Encode(ros2::PoseStamped{}));
  put(plan.topics.touch_pedal, ros2::kJoy, ros2::Encode(ros2::JoyMsg(true)));
  put(plan.topics.color, ros2::kImage,
      ros2::Encode(ros2::ColorMsg(l.color[0], "rgb8")));
  put(plan.topics.depth, ros2::kImage,
      ros2::Encode(ros2::DepthMsg16(l.depth[0])));
  put(plan.topics.camera_info, ros2::kCameraInfo,
      ros2::Encode(ros2::CameraInfoMsg(l.session.camera->color)));
  return w.Finish();
}

TEST(Rosbag2BadInputs, AreInputErrorsNamingTheFile) {
  TempDir dir;
  const Loaded original = LoadWithImages("paper-fixed-camera");
  const Plan plan = PlanForSession(original.session);
  const fs::path db3 = dir.path() / "good.db3";
  const fs::path mcap = dir.path() / "good.mcap";
  WriteRosbag2(original.session, original.color, original.depth, db3,
               dir.path() / "p1.yaml");
  Rosbag2WriteOptions zstd;
  zstd.compression = "zstd";
  WriteRosbag2(original.session, original.color, original.depth, mcap,
               dir.path() / "p2.yaml", zstd);

  // Truncated files.
  for (const fs::path& good : {db3, mcap}) {
    const Bytes all = ReadBytes(good);
    const fs::path cut = dir.path() / ("cut" + good.extension().string());
    WriteBytes(cut, Bytes(all.begin(), all.begin() + all.size() * 7 / 10));
    const std::string e = ImportError(cut, plan);
    EXPECT_EQ(e.find(cut.string() + ": cannot read the bag (truncated"), 0u)
        << e;
  }
  // Not a bag at all.
  WriteBytes(dir.path() / "text.db3", {'h', 'e', 'l', 'l', 'o'});
  EXPECT_NE(ImportError(dir.path() / "text.db3", plan)
                .find("text.db3: cannot read the bag"),
            std::string::npos);

  {
    // The missing topic lists the bag's topics and types.
    const fs::path bag = dir.path() / "missing.mcap";
    WriteBytes(bag, SmallMcap([](ros2::McapWriter&) {}));
    const std::string e = ImportError(bag, plan);
    EXPECT_EQ(e.find(bag.string() + ": "), 0u) << e;
    EXPECT_NE(e.find("missing: the plan needs"), std::string::npos) << e;
    EXPECT_NE(e.find("the bag has 1 topics: /PSM1/measured_cp "
                     "(geometry_msgs/msg/PoseStamped)"),
              std::string::npos)
        << e;
  }
  {
    // A wrong type: the colour topic holds CompressedImage.
    const fs::path bag = dir.path() / "wrong.mcap";
    WriteBytes(bag, EveryTopicMcap(original, plan, plan.topics.color,
                                   "sensor_msgs/msg/CompressedImage",
                                   ros2::Encode(ros2::Joy{})));
    const std::string e = ImportError(bag, plan);
    EXPECT_NE(
        e.find(bag.string() + ": " + plan.topics.color +
               ": has messages of type sensor_msgs/msg/CompressedImage; "
               "colour images must be sensor_msgs/msg/Image (record the raw "
               "image topic"),
        std::string::npos)
        << e;
  }
  {
    // A bad CDR string length: the touch pedal's frame_id claims 255 bytes.
    Bytes joy = ros2::Encode(ros2::JoyMsg(true));
    joy[12] = 0xFF;
    const fs::path bag = dir.path() / "badstring.mcap";
    WriteBytes(bag, EveryTopicMcap(original, plan, plan.topics.touch_pedal,
                                   ros2::kJoy, joy));
    const std::string e = ImportError(bag, plan);
    EXPECT_NE(e.find(bag.string() + ": " + plan.topics.touch_pedal +
                     ": a sensor_msgs/msg/Joy message does not decode: "
                     "header.frame_id needs a string of 255 bytes"),
              std::string::npos)
        << e;
  }
  {
    // A bad CDR sequence length: the depth frame is cut short (its data
    // sequence claims more bytes than the message has).
    Bytes d = ros2::Encode(ros2::DepthMsg16(original.depth[0]));
    d.resize(d.size() / 2);
    const fs::path bag = dir.path() / "shortdepth.mcap";
    WriteBytes(bag, EveryTopicMcap(original, plan, plan.topics.depth,
                                   ros2::kImage, d));
    const std::string e = ImportError(bag, plan);
    EXPECT_NE(e.find(bag.string() + ": " + plan.topics.depth +
                     ": a sensor_msgs/msg/Image message does not decode: "
                     "data is a sequence of"),
              std::string::npos)
        << e;
  }
  {
    // An unknown chunk compression: the lz4 bag with its compression
    // string "lz4" patched to "xz4" (a valid MCAP with a codec touchcal
    // does not have).
    const fs::path lz4 = dir.path() / "lz4.mcap";
    Rosbag2WriteOptions o;
    o.compression = "lz4";
    WriteRosbag2(original.session, original.color, original.depth, lz4,
                 dir.path() / "p3.yaml", o);
    Bytes b = ReadBytes(lz4);
    const std::string needle = std::string("\x03\0\0\0lz4", 7);
    auto at = std::search(b.begin(), b.end(), needle.begin(), needle.end());
    ASSERT_NE(at, b.end());
    at[4] = 'x';
    const fs::path bag = dir.path() / "xz4.mcap";
    WriteBytes(bag, b);
    const std::string e = ImportError(bag, plan);
    EXPECT_EQ(e.find(bag.string() + ": "), 0u) << e;
    EXPECT_NE(e.find("is compressed with 'xz4'; touchcal reads uncompressed, "
                     "zstd and lz4 chunks"),
              std::string::npos)
        << e;
  }
  {
    // A chunk whose bytes were changed: the CRC says so.
    Bytes b = ReadBytes(mcap);
    b[b.size() / 2] ^= 0xFF;
    const fs::path bag = dir.path() / "flipped.mcap";
    WriteBytes(bag, b);
    const std::string e = ImportError(bag, plan);
    EXPECT_EQ(e.find(bag.string() + ": "), 0u) << e;
  }
  {
    // A folder whose metadata.yaml names a file it does not have.
    const fs::path bag = dir.path() / "folder";
    fs::create_directories(bag);
    WriteText(bag / "metadata.yaml",
              "rosbag2_bagfile_information:\n  relative_file_paths: "
              "[gone_0.db3]\n");
    const std::string e = ImportError(bag, plan);
    EXPECT_NE(e.find("metadata.yaml: "
                     "rosbag2_bagfile_information.relative_file_paths: names "
                     "gone_0.db3"),
              std::string::npos)
        << e;
  }
}

// The tool on a bad bag: exit 3, the file named, nothing written.
TEST(Rosbag2Tool, BadBagExitsThreeAndWritesNothing) {
  TempDir dir;
  const Session s = LoadSession(Dataset("paper-fixed-camera"));
  WriteText(dir.path() / "plan.yaml", PlanToYaml(PlanForSession(s)));
  WriteBytes(dir.path() / "x.mcap", SmallMcap([](ros2::McapWriter&) {}));
  const RunResult r = RunTool(
      "import-session",
      {"--format", "rosbag2", "--input", (dir.path() / "x.mcap").string(),
       "--plan", (dir.path() / "plan.yaml").string(), "--output",
       (dir.path() / "out").string()},
      dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("import-session: error: " +
                       (dir.path() / "x.mcap").string() + ": "),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
  const RunResult no_plan = RunTool("import-session",
                                    {"--format", "rosbag2", "--input", "x",
                                     "--output", (dir.path() / "o").string()},
                                    dir.path());
  EXPECT_EQ(no_plan.code, 2);
}

}  // namespace
}  // namespace touchcal
