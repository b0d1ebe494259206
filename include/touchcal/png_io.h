// PNG reading and writing through libpng, so that the library does not need
// OpenCV's imgcodecs (which, on Debian, loads ~140 shared libraries at start).
//
// DecodePng gives what cv::imdecode(bytes, cv::IMREAD_UNCHANGED) gives for a
// PNG (tests/png_io_test.cc compares the two for every colour type):
//   grey 1/2/4/8-bit        -> CV_8UC1      grey 16-bit          -> CV_16UC1
//   grey + alpha            -> CV_8UC4 / CV_16UC4 (B = G = R = grey, alpha)
//   RGB                     -> CV_8UC3 / CV_16UC3 in BGR order
//   RGB + tRNS              -> CV_8UC4 / CV_16UC4 BGRA
//   RGBA                    -> CV_8UC4 / CV_16UC4 BGRA
//   palette                 -> CV_8UC3 BGR; with tRNS CV_8UC4 BGRA
// Grey images with a tRNS chunk stay single-channel (as in OpenCV).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace touchcal {

// The IHDR of a PNG: size, bit depth per channel and colour type (0 grey,
// 2 RGB, 3 palette, 4 grey + alpha, 6 RGBA).
struct PngHeader {
  uint32_t width = 0, height = 0;
  int bit_depth = 0, colour_type = 0;
};

// Reads the header from the first 33 bytes of a file (signature, then the
// IHDR chunk); false when they are not a PNG signature followed by an IHDR
// of length 13. Checks nothing else: the caller decides what it accepts
// before decoding.
bool ParsePngHeader(const unsigned char* bytes, size_t size, PngHeader* header);

// Decodes a PNG file held in memory. Anything that is not a complete, valid
// PNG (wrong signature, truncated, corrupt data, bad CRC of a critical chunk,
// more than limits::kMaxImagePixels pixels, refused from the header before
// any pixel is allocated) is an InputError whose file is what_for_errors.
cv::Mat DecodePng(const std::string& bytes, const std::string& what_for_errors);

// Encodes CV_8UC1/3/4 or CV_16UC1/3/4 (channels in BGR / BGRA order) as
// grey, RGB or RGBA PNG of 8 or 16 bits. The bytes depend only on the image
// and compression_level (0-9; zlib's level, no time or text chunks); they
// are those of cv::imencode(".png", image, {IMWRITE_PNG_COMPRESSION, level}).
// Another type or an empty image is std::invalid_argument.
std::vector<unsigned char> EncodePng(const cv::Mat& image,
                                     int compression_level = 3);

// Reads and decodes a PNG file; an unreadable file or bad PNG is an
// InputError naming the path.
cv::Mat ReadPngFile(const std::filesystem::path& path);

// Encodes and writes atomically (WriteFileAtomic: OutputError when the file
// exists and overwrite is false).
void WritePngFile(const std::filesystem::path& path, const cv::Mat& image,
                  bool overwrite, int compression_level = 3);

}  // namespace touchcal
