// Header checks of the importers' images (src/import/image_limits.h).
#include "src/import/image_limits.h"

#include <fstream>
#include <system_error>
#include <vector>

#include "touchcal/errors.h"
#include "touchcal/limits.h"
#include "touchcal/png_io.h"

namespace touchcal {

namespace {

uint32_t Be16(const unsigned char* b) { return (uint32_t{b[0]} << 8) | b[1]; }
int64_t Le32(const unsigned char* b) {
  return static_cast<int32_t>(uint32_t{b[0]} | (uint32_t{b[1]} << 8) |
                              (uint32_t{b[2]} << 16) | (uint32_t{b[3]} << 24));
}

// Reads up to n bytes from offset; fewer at the end of the file.
std::vector<unsigned char> ReadAt(std::ifstream& in, uint64_t offset,
                                  size_t n) {
  std::vector<unsigned char> buf(n);
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  if (!in) return {};
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(n));
  buf.resize(static_cast<size_t>(in.gcount()));
  return buf;
}

[[noreturn]] void Damaged(const std::filesystem::path& file,
                          const std::string& format, const std::string& why) {
  throw InputError(
      file.string(), "",
      "is a damaged " + format + " file (" + why + "); re-export the image");
}

// JPEG: the segments after SOI up to the first start-of-frame (SOF0-SOF15
// except DHT C4, JPG C8 and DAC CC), which holds precision, height, width.
bool JpegFrame(std::ifstream& in, const std::filesystem::path& file,
               ImageHeader* h) {
  uint64_t at = 2;
  for (int segments = 0; segments < 10000; ++segments) {
    std::vector<unsigned char> m = ReadAt(in, at, 2);
    if (m.size() < 2) Damaged(file, "JPEG", "it ends before the frame header");
    if (m[0] != 0xFF)
      Damaged(file, "JPEG", "bad marker before the frame header");
    if (m[1] == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    const unsigned marker = m[1];
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) ||
        marker == 0x01) {
      at += 2;  // markers without a length
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA)
      Damaged(file, "JPEG", "no frame header before the image data");
    std::vector<unsigned char> seg = ReadAt(in, at + 2, 8);
    if (seg.size() < 2) Damaged(file, "JPEG", "it ends in a segment header");
    const uint32_t length = Be16(seg.data());
    if (length < 2) Damaged(file, "JPEG", "a segment of length < 2");
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 &&
                     marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (seg.size() < 7 || length < 8)
        Damaged(file, "JPEG", "a short frame header");
      h->bit_depth = seg[2];
      h->height = Be16(seg.data() + 3);
      h->width = Be16(seg.data() + 5);
      return true;
    }
    at += 2 + length;
  }
  Damaged(file, "JPEG", "too many segments before the frame header");
}

}  // namespace

ImageHeader ReadImageHeader(const std::filesystem::path& file) {
  ImageHeader h;
  std::ifstream in(file, std::ios::binary);
  if (!in) return h;  // the decoder reports it
  const std::vector<unsigned char> b = ReadAt(in, 0, 33);
  static const unsigned char kPng[8] = {0x89, 'P',  'N',  'G',
                                        '\r', '\n', 0x1a, '\n'};
  if (b.size() >= 8 && std::equal(kPng, kPng + 8, b.begin())) {
    h.format = "PNG";
    PngHeader png;
    if (!ParsePngHeader(b.data(), b.size(), &png))
      Damaged(file, "PNG", "no IHDR header");
    h.width = png.width;
    h.height = png.height;
    h.bit_depth = png.bit_depth;
    return h;
  }
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) {
    h.format = "JPEG";
    JpegFrame(in, file, &h);
    return h;
  }
  if (b.size() >= 2 && b[0] == 'B' && b[1] == 'M') {
    h.format = "BMP";
    if (b.size() < 26) Damaged(file, "BMP", "a short header");
    const int64_t w = Le32(b.data() + 18), hh = Le32(b.data() + 22);
    h.width = static_cast<uint64_t>(w < 0 ? -w : w);
    h.height = static_cast<uint64_t>(hh < 0 ? -hh : hh);
    return h;
  }
  return h;
}

ImageHeader CheckImportImage(const std::filesystem::path& file,
                             const std::string& referenced_by) {
  const std::string named_by = referenced_by.empty()
                                   ? std::string()
                                   : " (named by " + referenced_by + ")";
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (!ec && size > limits::kMaxImageFileBytes) {
    throw InputError(file.string(), "",
                     "is an image file of " + std::to_string(size) + " bytes" +
                         named_by + ", more than the limit of " +
                         std::to_string(limits::kMaxImageFileBytes) +
                         " bytes; not decoded");
  }
  const ImageHeader h = ReadImageHeader(file);
  if (h.format.empty()) return h;
  if (h.width == 0 || h.height == 0 || h.width > limits::kMaxImageSide ||
      h.height > limits::kMaxImageSide ||
      h.width * h.height > limits::kMaxImagePixels) {
    throw InputError(file.string(), "",
                     "is a " + std::to_string(h.width) + "x" +
                         std::to_string(h.height) + " " + h.format + named_by +
                         ", more than the limit of " +
                         std::to_string(limits::kMaxImagePixels) + " pixels (" +
                         std::to_string(limits::kMaxImageSide) +
                         " per side) for an imported image; not decoded");
  }
  if (h.bit_depth > 8) {
    throw InputError(
        file.string(), "",
        "is not an 8-bit image (depth " + std::to_string(h.bit_depth) +
            " bits, " + h.format + " header)" + named_by +
            "; touchcal sessions need 8-bit grey or colour images: convert it "
            "first");
  }
  return h;
}

}  // namespace touchcal
