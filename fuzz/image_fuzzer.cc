// libFuzzer target: colour and depth image loading, LoadColorImage() and
// LoadDepthImage(), on a one-view session whose colour and depth file is the
// fuzz input.
//
// Contract checked: a file either loads, as CV_8UC1 (colour) or CV_16UC1
// (depth) of exactly the camera's size, or throws InputError.
//
// Two helps for the fuzzer, so that it reaches the decoder and the checks
// after it instead of stopping at the first gate:
// - the camera's size is taken from the PNG header when it is small
//   (<= 256 x 256), else 64 x 48: most inputs then pass the size check;
// - for inputs of even length the CRC of every PNG chunk is recomputed, so
//   that libpng does not reject a mutated chunk for its checksum alone (odd
//   lengths keep the bytes as they are and exercise the CRC errors).
#include <array>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/session.h"

namespace {

uint32_t Be32(const std::string& b, size_t at) {
  return (uint32_t{static_cast<unsigned char>(b[at])} << 24) |
         (uint32_t{static_cast<unsigned char>(b[at + 1])} << 16) |
         (uint32_t{static_cast<unsigned char>(b[at + 2])} << 8) |
         uint32_t{static_cast<unsigned char>(b[at + 3])};
}

// CRC-32 of PNG chunks (ISO 3309, polynomial 0xedb88320).
uint32_t Crc32(const char* data, size_t n) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c = table[(c ^ static_cast<unsigned char>(data[i])) & 0xff] ^ (c >> 8);
  }
  return c ^ 0xffffffffu;
}

void FixChunkCrcs(std::string* png) {
  size_t at = 8;  // after the signature
  while (at + 12 <= png->size()) {
    const uint32_t length = Be32(*png, at);
    if (length > png->size() - at - 12) return;
    const uint32_t crc = Crc32(png->data() + at + 4, length + 4);
    for (int k = 0; k < 4; ++k) {
      (*png)[at + 8 + length + k] = static_cast<char>(crc >> (24 - 8 * k));
    }
    at += 12 + length;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  std::string bytes(reinterpret_cast<const char*>(data), size);
  int width = 64, height = 48;
  if (bytes.size() >= 24 && bytes.compare(12, 4, "IHDR") == 0) {
    const uint32_t w = Be32(bytes, 16), h = Be32(bytes, 20);
    if (w >= 1 && w <= 256 && h >= 1 && h <= 256) {
      width = static_cast<int>(w);
      height = static_cast<int>(h);
    }
  }
  if (bytes.size() % 2 == 0) FixChunkCrcs(&bytes);
  {
    std::ofstream out(fuzz::ScratchDir() / "image.png",
                      std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  Session session;
  session.dir = fuzz::ScratchDir();
  Camera camera;
  camera.color.width = width;
  camera.color.height = height;
  camera.color.cx = width / 2.0;
  camera.color.cy = height / 2.0;
  session.camera = camera;
  session.views.push_back(View{"image.png", "image.png", std::nullopt});

  try {
    const cv::Mat grey = LoadColorImage(session, 0);
    if (grey.type() != CV_8UC1 || grey.cols != width || grey.rows != height) {
      fuzz::Fail("LoadColorImage returned " + std::to_string(grey.cols) + "x" +
                 std::to_string(grey.rows) + " type " +
                 std::to_string(grey.type()));
    }
  } catch (const InputError&) {
  }
  try {
    const cv::Mat depth = LoadDepthImage(session, 0);
    if (depth.type() != CV_16UC1 || depth.cols != width ||
        depth.rows != height) {
      fuzz::Fail("LoadDepthImage returned " + std::to_string(depth.cols) +
                 "x" + std::to_string(depth.rows) + " type " +
                 std::to_string(depth.type()));
    }
  } catch (const InputError&) {
  }
  return 0;
}
