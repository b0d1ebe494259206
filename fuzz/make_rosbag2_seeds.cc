// The one-off generator of fuzz/corpus/cdr_fuzzer/ and
// fuzz/corpus/mcap_fuzzer/ (not built by CMake), from the project's own
// encoders:
//   g++ -std=c++17 -I. -Iinclude fuzz/make_rosbag2_seeds.cc \
//     build/libtouchcal_rosbag2.a build/libtouchcal.a -lzstd -llz4 \
//     -o /tmp/mrs && /tmp/mrs fuzz/corpus
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "src/ros2/cdr.h"
#include "src/ros2/mcap.h"

using namespace touchcal::ros2;
namespace fs = std::filesystem;

static void Write(const fs::path& file, const std::vector<uint8_t>& b) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()),
            static_cast<std::streamsize>(b.size()));
}

static std::vector<uint8_t> Sel(uint8_t which, std::vector<uint8_t> b) {
  b.insert(b.begin(), which);
  return b;
}

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const fs::path cdr = fs::path(argv[1]) / "cdr_fuzzer";
  const fs::path mcap = fs::path(argv[1]) / "mcap_fuzzer";
  fs::create_directories(cdr);
  fs::create_directories(mcap);
  PoseStamped pose;
  pose.header.stamp = {1700000000, 250000000};
  pose.header.frame_id = "PSM1_base";
  pose.position = {0.1, -0.02, 0.3};
  pose.orientation = {0, 0, 0.6, 0.8};
  TransformStamped tf;
  tf.header = pose.header;
  tf.child_frame_id = "PSM1";
  tf.translation = pose.position;
  tf.rotation = pose.orientation;
  Joy joy;
  joy.header.stamp = {5, 6};
  joy.axes = {0.5f};
  joy.buttons = {1};
  Image rgb;
  rgb.header.frame_id = "camera_color_optical_frame";
  rgb.height = 2;
  rgb.width = 3;
  rgb.encoding = "rgb8";
  rgb.step = 9;
  rgb.data = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17};
  Image d16 = rgb;
  d16.encoding = "16UC1";
  d16.width = 2;
  d16.step = 4;
  d16.data = {0xE8, 0x03, 0x00, 0x00, 0xD0, 0x07, 0x10, 0x27};
  Image d32 = d16;
  d32.encoding = "32FC1";
  d32.is_bigendian = 1;
  d32.width = 1;
  d32.data = {0x3F, 0x80, 0, 0, 0x7F, 0xC0, 0, 0};  // 1.0 m, NaN
  CameraInfo info;
  info.height = 480;
  info.width = 640;
  info.distortion_model = "plumb_bob";
  info.d = {0.1, -0.2, 0.001, 0.002, 0.05};
  info.k = {615, 0, 320, 0, 615, 240, 0, 0, 1};
  info.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.p = {615, 0, 320, 0, 0, 615, 240, 0, 0, 0, 1, 0};
  CameraInfo rational = info;
  rational.distortion_model = "rational_polynomial";
  rational.d = {0.1, -0.2, 0.001, 0.002, 0.05, 0, 0, 0};
  Write(cdr / "pose_le.bin", Sel(0, Encode(pose)));
  Write(cdr / "pose_be.bin", Sel(0, Encode(pose, true)));
  Write(cdr / "transform_le.bin", Sel(1, Encode(tf)));
  Write(cdr / "transform_be.bin", Sel(1, Encode(tf, true)));
  Write(cdr / "joy.bin", Sel(2, Encode(joy)));
  Write(cdr / "image_rgb8.bin", Sel(3, Encode(rgb)));
  Write(cdr / "image_16uc1_be.bin", Sel(3, Encode(d16, true)));
  Write(cdr / "image_32fc1.bin", Sel(3, Encode(d32)));
  Write(cdr / "camera_info.bin", Sel(4, Encode(info)));
  Write(cdr / "camera_info_rational_be.bin", Sel(4, Encode(rational, true)));
  std::vector<uint8_t> cut = Sel(4, Encode(info));
  cut.resize(cut.size() / 2);
  Write(cdr / "camera_info_truncated.bin", cut);

  struct Variant {
    const char* name;
    const char* compression;
    bool crc;
  } variants[] = {
      {"plain.mcap", "", true},    {"plain_nocrc.mcap", "", false},
      {"zstd.mcap", "zstd", true}, {"zstd_nocrc.mcap", "zstd", false},
      {"lz4.mcap", "lz4", true},   {"lz4_nocrc.mcap", "lz4", false}};
  for (const Variant& v : variants) {
    McapWriter w(v.compression, 200, v.crc);
    const uint16_t a = w.Channel("/PSM1/measured_cp", kPoseStamped);
    const uint16_t b = w.Channel("/footpedals/coag", kJoy);
    w.Write(a, 1000, Encode(pose));
    w.Write(b, 2000, Encode(joy));
    w.Write(a, 3000, Encode(tf));
    w.Write(w.Channel("/camera/color/image_raw", kImage), 4000, Encode(rgb));
    std::vector<uint8_t> bytes = w.Finish();
    Write(mcap / v.name, bytes);
    if (std::string(v.compression) == "zstd") {
      bytes.resize(bytes.size() * 2 / 3);
      Write(mcap / "zstd_truncated.mcap", bytes);
    }
  }
  return 0;
}
