// libFuzzer target: the CDR decoder of the ROS 2 messages (src/ros2/cdr.h)
// and the conversions to touchcal types (src/ros2/ros2_messages.h).
//
// Input: one selector byte (mod 5: PoseStamped, TransformStamped, Joy,
// Image, CameraInfo), then the CDR bytes (encapsulation header first).
// Contract checked: any bytes either decode or throw InputError (never
// another exception, a crash, UB, a leak or an allocation beyond the input);
// a message that decodes is encoded (in its byte order) to bytes that
// decode and encode again to the same bytes; the conversions (pose, colour
// and depth image, intrinsics, pedal) succeed or throw InputError.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "src/ros2/cdr.h"
#include "src/ros2/ros2_messages.h"
#include "touchcal/errors.h"

namespace {

using namespace touchcal;

template <typename Msg, typename Decode>
void RoundTrip(const Msg& m, bool big_endian, Decode decode,
               const ros2::CdrContext& ctx) {
  const std::vector<uint8_t> once = ros2::Encode(m, big_endian);
  std::vector<uint8_t> twice;
  try {
    twice = ros2::Encode(decode(once.data(), once.size(), ctx), big_endian);
  } catch (const InputError& e) {
    fuzz::Fail(std::string("an encoded message does not decode: ") + e.what());
  }
  if (once != twice) fuzz::Fail("encode(decode(encode(m))) != encode(m)");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int which = data[0] % 5;
  const uint8_t* cdr = data + 1;
  const size_t n = size - 1;
  const bool big_endian = n >= 2 && cdr[1] == 0;
  const ros2::CdrContext ctx{"fuzz.db3", "/topic"};
  try {
    switch (which) {
      case 0: {
        const auto m = ros2::DecodePoseStamped(cdr, n, ctx);
        RoundTrip(m, big_endian, ros2::DecodePoseStamped, ctx);
        ros2::PoseOf(m, "fuzz.db3", "/topic");
        break;
      }
      case 1: {
        const auto m = ros2::DecodeTransformStamped(cdr, n, ctx);
        RoundTrip(m, big_endian, ros2::DecodeTransformStamped, ctx);
        ros2::PoseOf(m, "fuzz.db3", "/topic");
        break;
      }
      case 2: {
        const auto m = ros2::DecodeJoy(cdr, n, ctx);
        RoundTrip(m, big_endian, ros2::DecodeJoy, ctx);
        ros2::PedalOf(m);
        break;
      }
      case 3: {
        const auto m = ros2::DecodeImage(cdr, n, ctx);
        RoundTrip(m, big_endian, ros2::DecodeImage, ctx);
        try {
          ros2::ColorImageOf(m, "fuzz.db3", "/topic");
        } catch (const InputError&) {
        }
        double scale = 0;
        int invalid = 0;
        ros2::DepthImageOf(m, "fuzz.db3", "/topic", &scale, &invalid);
        break;
      }
      default: {
        const auto m = ros2::DecodeCameraInfo(cdr, n, ctx);
        RoundTrip(m, big_endian, ros2::DecodeCameraInfo, ctx);
        ros2::IntrinsicsOf(m, "fuzz.db3", "/topic");
        break;
      }
    }
  } catch (const InputError&) {
  }
  return 0;
}
