// A small CDR (XCDR1, "plain" CDR as ROS 2's rmw writes it) decoder and
// encoder for exactly the ROS 2 messages of a touchcal recording
// (docs/recording.md): geometry_msgs/msg/PoseStamped, TransformStamped,
// sensor_msgs/msg/Joy, Image and CameraInfo. No ROS 2 headers.
//
// Layout: a 4-byte encapsulation header (0x00 0x00 big endian, 0x00 0x01
// little endian, then 2 option bytes), then the fields in order; every
// primitive is aligned to its size relative to the first byte after the
// header; strings are a uint32 length that counts the terminating NUL, the
// bytes and the NUL; sequences are a uint32 count and the elements; fixed
// arrays are the elements only. Bytes after the last field are ignored
// (rmw pads the payload to 4 bytes).
//
// Every malformed byte sequence is an InputError naming the file (source),
// the topic and what is wrong; no allocation is larger than the bytes left.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace touchcal {
namespace ros2 {

constexpr const char* kPoseStamped = "geometry_msgs/msg/PoseStamped";
constexpr const char* kTransformStamped = "geometry_msgs/msg/TransformStamped";
constexpr const char* kImage = "sensor_msgs/msg/Image";
constexpr const char* kCameraInfo = "sensor_msgs/msg/CameraInfo";
constexpr const char* kJoy = "sensor_msgs/msg/Joy";

// builtin_interfaces/msg/Time.
struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  int64_t Ns() const { return int64_t{sec} * 1000000000 + nanosec; }
  bool IsZero() const { return sec == 0 && nanosec == 0; }
  static Time FromNs(int64_t ns);
};

// std_msgs/msg/Header.
struct Header {
  Time stamp;
  std::string frame_id;
};

struct PoseStamped {
  Header header;
  std::array<double, 3> position{0, 0, 0};        // x y z
  std::array<double, 4> orientation{0, 0, 0, 1};  // x y z w
};

struct TransformStamped {
  Header header;
  std::string child_frame_id;
  std::array<double, 3> translation{0, 0, 0};
  std::array<double, 4> rotation{0, 0, 0, 1};  // x y z w
};

struct Joy {
  Header header;
  std::vector<float> axes;
  std::vector<int32_t> buttons;
};

struct Image {
  Header header;
  uint32_t height = 0, width = 0;
  std::string encoding;
  uint8_t is_bigendian = 0;
  uint32_t step = 0;
  std::vector<uint8_t> data;
};

struct RegionOfInterest {
  uint32_t x_offset = 0, y_offset = 0, height = 0, width = 0;
  bool do_rectify = false;
};

struct CameraInfo {
  Header header;
  uint32_t height = 0, width = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{}, r{};
  std::array<double, 12> p{};
  uint32_t binning_x = 0, binning_y = 0;
  RegionOfInterest roi;
};

// Where a message comes from, for the errors: "<source>: <topic>: a
// <type> message ...".
struct CdrContext {
  std::string source;  // the bag file
  std::string topic;
};

PoseStamped DecodePoseStamped(const uint8_t* data, size_t size,
                              const CdrContext& context);
TransformStamped DecodeTransformStamped(const uint8_t* data, size_t size,
                                        const CdrContext& context);
Joy DecodeJoy(const uint8_t* data, size_t size, const CdrContext& context);
Image DecodeImage(const uint8_t* data, size_t size, const CdrContext& context);
CameraInfo DecodeCameraInfo(const uint8_t* data, size_t size,
                            const CdrContext& context);

// The encoder (the test writer): little endian unless big_endian.
std::vector<uint8_t> Encode(const PoseStamped& m, bool big_endian = false);
std::vector<uint8_t> Encode(const TransformStamped& m, bool big_endian = false);
std::vector<uint8_t> Encode(const Joy& m, bool big_endian = false);
std::vector<uint8_t> Encode(const Image& m, bool big_endian = false);
std::vector<uint8_t> Encode(const CameraInfo& m, bool big_endian = false);

}  // namespace ros2
}  // namespace touchcal
