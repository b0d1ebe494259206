// Image limits of the importers (include/touchcal/limits.h): an input image
// is read with cv::imread, which decodes everything it is given. Its header
// is parsed here first (PNG IHDR, JPEG SOF, BMP info header), so that a
// small file claiming a huge image is refused before it is decoded.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace touchcal {

struct ImageHeader {
  std::string format;  // "PNG", "JPEG", "BMP", or "" when not recognised
  uint64_t width = 0, height = 0;
  int bit_depth = 0;  // bits per channel (PNG, JPEG); 0 when unknown
};

// Reads the first bytes of file. An unknown format is returned with
// format "" (imread then decides); a recognised one with a damaged header
// is an InputError.
ImageHeader ReadImageHeader(const std::filesystem::path& file);

// InputError naming file (and referenced_by, when given) unless the file is
// at most limits::kMaxImageFileBytes and its header, when recognised, is of
// at most limits::kMaxImagePixels pixels and limits::kMaxImageSide per
// side, with 8 bits per channel. Call before cv::imread.
ImageHeader CheckImportImage(const std::filesystem::path& file,
                             const std::string& referenced_by = "");

}  // namespace touchcal
