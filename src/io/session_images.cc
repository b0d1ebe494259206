// The images of a session (session.h): each PNG's header is checked against
// the session's declared size, bit depth and channels before it is decoded,
// so that a wrong or hostile image never makes the decoder allocate it.
#include <cstdint>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "src/io/session_internal.h"
#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/limits.h"
#include "touchcal/png_io.h"
#include "touchcal/session.h"

namespace touchcal {

namespace fs = std::filesystem;
using session_internal::SessionFile;
using yaml_io::Index;

namespace {

// ---------------------------------------------------------------------------
// Images.

const View& CheckedView(const Session& session, size_t view_index) {
  const std::string file = SessionFile(session);
  if (!session.camera) {
    throw InputError(file, "camera",
                     "the session has no camera, so it has no images");
  }
  if (view_index >= session.views.size()) {
    throw InputError(file, Index("views", view_index),
                     "no such view; the session has " +
                         std::to_string(session.views.size()) + " view(s)");
  }
  return session.views[view_index];
}

std::string SizeMismatch(const std::string& rel, uint64_t w, uint64_t h,
                         const ColorIntrinsics& k) {
  return "image '" + rel + "' is " + std::to_string(w) + "x" +
         std::to_string(h) + " pixels but camera.color says " +
         std::to_string(k.width) + "x" + std::to_string(k.height) +
         "; fix the intrinsics or record at that size (depth must be "
         "aligned to colour: one depth pixel per colour pixel)";
}

// Reads a PNG of the session's image size. The header is checked before
// decoding, so a wrong size is reported precisely and a damaged header
// claiming a huge image never makes the decoder allocate it.
// What a view's image must be, checked on the PNG header before decoding.
enum class ImageKind { kColour, kDepth };

std::string DepthOfHeader(int bit_depth) {
  return bit_depth == 16 ? "16-bit" : "8-bit";
}

// Channels of the decoded image (png_io.h) for a colour type; palette and
// RGB count 3 (a palette with transparency is found after decoding).
int ChannelsOfHeader(int colour_type) {
  switch (colour_type) {
    case 2:
    case 3:
      return 3;
    case 4:
    case 6:
      return 4;
    default:
      return 1;
  }
}

// The same refusals as LoadColorImage / LoadDepthImage make on the decoded
// image, made on the header so that no wrong image is decoded.
void CheckHeaderKind(const Session& session, const std::string& rel,
                     const std::string& field, const PngHeader& header,
                     ImageKind kind) {
  const std::string file = SessionFile(session);
  const int channels = ChannelsOfHeader(header.colour_type);
  if (kind == ImageKind::kColour) {
    if (header.bit_depth == 16) {
      throw InputError(file, field,
                       "image '" + rel +
                           "' is 16-bit; colour images must be "
                           "8-bit grey or BGR PNGs");
    }
    if (channels == 4) {
      throw InputError(
          file, field,
          "image '" + rel +
              "' has 4 channels; colour images "
              "must be 8-bit grey (1 channel) or BGR (3 channels), "
              "without alpha");
    }
    return;
  }
  if (header.bit_depth != 16 || channels != 1) {
    throw InputError(
        file, field,
        "image '" + rel + "' is " + DepthOfHeader(header.bit_depth) + " with " +
            std::to_string(channels) +
            " channel(s); depth images must be 16-bit single-channel PNGs "
            "in depth units (camera.depth.scale metres each, 0 = no "
            "reading)");
  }
}

// k: the intrinsics whose size the image must have (the first camera's
// colour, or its right eye's).
cv::Mat ReadImage(const Session& session, const std::string& rel,
                  const std::string& field, ImageKind kind,
                  const ColorIntrinsics& k) {
  const std::string file = SessionFile(session);
  const fs::path full = ResolveInsideSession(session.dir, rel, file, field);
  std::error_code ec;
  const std::string file_kind = yaml_io::NonRegularFileKind(full);
  if (file_kind == "does not exist") {
    throw InputError(file, field,
                     "image file '" + rel +
                         "' not found in the session folder; fix the path "
                         "(relative to session.yaml) or add the image");
  }
  if (!file_kind.empty()) {
    throw InputError(
        file, field,
        "image '" + rel + "' " + file_kind +
            "; an image must be a regular PNG file (fix the path, relative to "
            "session.yaml)");
  }
  // A PNG is at most a few bytes per pixel plus headers; far larger files
  // are not images of this camera.
  const uintmax_t size = fs::file_size(full, ec);
  const uintmax_t max_size = std::min<uintmax_t>(
      uintmax_t{16} * static_cast<uintmax_t>(k.width) * k.height + (1u << 20),
      limits::kMaxImageFileBytes);
  if (ec || size > max_size) {
    throw InputError(
        file, field,
        "image file '" + rel + "' is " +
            (ec ? std::string("unreadable") : std::to_string(size) + " bytes") +
            ", far more than a PNG of " + std::to_string(k.width) + "x" +
            std::to_string(k.height) + " pixels can be; check the path");
  }
  std::string bytes;
  {
    std::ifstream in(full, std::ios::binary);
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (!in) {
      throw InputError(
          file, field,
          "image file '" + rel + "' cannot be read; check its permissions");
    }
    bytes = buffer.str();
  }
  PngHeader header;
  if (!ParsePngHeader(reinterpret_cast<const unsigned char*>(bytes.data()),
                      bytes.size(), &header)) {
    throw InputError(file, field,
                     "image file '" + rel +
                         "' cannot be decoded: it is not a PNG file; "
                         "session images are PNG "
                         "(docs/session-format.md): convert it, e.g. with "
                         "cv::imwrite(\"x.png\", image)");
  }
  if (header.width != static_cast<uint32_t>(k.width) ||
      header.height != static_cast<uint32_t>(k.height)) {
    throw InputError(file, field,
                     SizeMismatch(rel, header.width, header.height, k));
  }
  CheckHeaderKind(session, rel, field, header, kind);
  // 2^28 pixels (16k x 16k) is far beyond any RGB-D camera; decoding more
  // would need gigabytes.
  if (static_cast<uint64_t>(k.width) * static_cast<uint64_t>(k.height) >
      (uint64_t{1} << 28)) {
    throw InputError(file, "camera.color",
                     "is " + std::to_string(k.width) + "x" +
                         std::to_string(k.height) +
                         " pixels, too large to load; check width and "
                         "height");
  }
  cv::Mat image;
  try {
    image = DecodePng(bytes, rel);
  } catch (const InputError& e) {
    // DecodePng's message ends with libpng's reason in parentheses.
    const std::string why = e.what();
    const size_t at = why.find("(libpng: ");
    throw InputError(file, field,
                     "image file '" + rel +
                         "' cannot be decoded (a damaged or truncated PNG" +
                         (at == std::string::npos ? std::string(")")
                                                  : "; " + why.substr(at + 1)) +
                         "; re-export the image");
  }
  if (image.cols != k.width || image.rows != k.height) {
    throw InputError(file, field, SizeMismatch(rel, image.cols, image.rows, k));
  }
  return image;
}

std::string BitDepth(const cv::Mat& image) {
  switch (image.depth()) {
    case CV_8U:
    case CV_8S:
      return "8-bit";
    case CV_16U:
    case CV_16S:
      return "16-bit";
    default:
      return "floating-point or 32-bit";
  }
}

}  // namespace

void ValidateSessionImages(const Session& session) {
  if (!session.camera) return;
  for (size_t i = 0; i < session.views.size(); ++i) {
    if (!session.views[i].color.empty()) LoadColorImage(session, i);
    if (!session.views[i].depth.empty()) LoadDepthImage(session, i);
    if (!session.views[i].right.empty()) LoadRightImage(session, i);
  }
}

// A colour image at rel of the size of k, as 8-bit grey.
static cv::Mat GreyImage(const Session& session, const std::string& rel,
                         const std::string& field, const ColorIntrinsics& k) {
  const cv::Mat image = ReadImage(session, rel, field, ImageKind::kColour, k);
  if (image.depth() != CV_8U) {
    throw InputError(SessionFile(session), field,
                     "image '" + rel + "' is " + BitDepth(image) +
                         "; colour images must be 8-bit grey or BGR PNGs");
  }
  if (image.channels() == 1) return image;
  if (image.channels() == 3) {
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }
  throw InputError(SessionFile(session), field,
                   "image '" + rel + "' has " +
                       std::to_string(image.channels()) +
                       " channels; colour images must be 8-bit grey (1 "
                       "channel) or BGR (3 channels), without alpha");
}

cv::Mat LoadColorImage(const Session& session, size_t view_index) {
  const View& view = CheckedView(session, view_index);
  return GreyImage(session, view.color, Index("views", view_index) + ".color",
                   session.camera->color);
}

cv::Mat LoadRightImage(const Session& session, size_t view_index) {
  const View& view = CheckedView(session, view_index);
  const std::string field =
      Index("views", view_index) + ".images." + session.camera->name + ".right";
  if (!session.camera->right || view.right.empty())
    throw InputError(SessionFile(session), field,
                     "the view has no right-eye image");
  return GreyImage(session, view.right, field, session.camera->right->color);
}

cv::Mat LoadDepthImage(const Session& session, size_t view_index) {
  const View& view = CheckedView(session, view_index);
  const std::string field = Index("views", view_index) + ".depth";
  const std::string file = SessionFile(session);
  if (view.depth.empty()) {
    throw InputError(file, field,
                     "this view has no depth image; add depth: "
                     "depth/NNN.png to the view");
  }
  if (!session.camera->depth.aligned_to_color) {
    throw InputError(file, "camera.depth.aligned_to_color",
                     "is false; touchcal needs depth images aligned to the "
                     "colour image; record with alignment on and set "
                     "aligned_to_color: true");
  }
  const cv::Mat image = ReadImage(session, view.depth, field, ImageKind::kDepth,
                                  session.camera->color);
  if (image.type() != CV_16UC1) {
    throw InputError(
        file, field,
        "image '" + view.depth + "' is " + BitDepth(image) + " with " +
            std::to_string(image.channels()) +
            " channel(s); depth images must be 16-bit single-channel PNGs "
            "in depth units (camera.depth.scale metres each, 0 = no "
            "reading)");
  }
  return image;
}

}  // namespace touchcal
