// PNG codec on libpng (see include/touchcal/png_io.h).
//
// libpng reports errors by longjmp to the setjmp of png_jmpbuf(). To keep
// that well defined in C++, every libpng call that can fail runs inside a
// small "stage" function whose frame holds no object with a destructor; the
// stage sets the jump point and returns false when libpng jumps back. The
// png/info structures, the pixel buffer and the row pointers all belong to
// the caller, whose destructors (ReadGuard/WriteGuard) free them whatever
// happened.
#include "touchcal/png_io.h"

#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>
#include <stdexcept>

#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/limits.h"

namespace touchcal {

namespace {

// Shared with the libpng callbacks through the error and I/O pointers.
// Plain data only: libpng may longjmp over code that uses it.
struct Context {
  char message[200] = "unknown libpng error";
  const unsigned char* data = nullptr;  // reading
  size_t size = 0;
  size_t pos = 0;
  std::vector<unsigned char>* out = nullptr;  // writing
};

void OnError(png_structp png, png_const_charp message) {
  auto* ctx = static_cast<Context*>(png_get_error_ptr(png));
  std::snprintf(ctx->message, sizeof ctx->message, "%s",
                message ? message : "unknown libpng error");
  png_longjmp(png, 1);  // does not return; nothing printed to stderr
}

void OnWarning(png_structp, png_const_charp) {}  // warnings are not errors

void OnRead(png_structp png, png_bytep dst, size_t n) {
  auto* ctx = static_cast<Context*>(png_get_io_ptr(png));
  if (n > ctx->size - ctx->pos) png_error(png, "the file ends early");
  std::memcpy(dst, ctx->data + ctx->pos, n);
  ctx->pos += n;
}

void OnWrite(png_structp png, png_bytep src, size_t n) {
  auto* ctx = static_cast<Context*>(png_get_io_ptr(png));
  bool ok = true;
  try {
    ctx->out->insert(ctx->out->end(), src, src + n);
  } catch (...) {  // no C++ exception may cross libpng's C frames
    ok = false;
  }
  if (!ok) png_error(png, "out of memory");
}

void OnFlush(png_structp) {}

struct ReadGuard {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~ReadGuard() {
    if (png) png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
  }
};

struct WriteGuard {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~WriteGuard() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
  }
};

struct Header {
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int bit_depth = 0;
  int color_type = 0;
  int num_trans = 0;
};

// Stage 1: signature, IHDR and everything up to the image data.
bool ReadHeaderStage(png_structp png, png_infop info, Header* h) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  int interlace = 0, compression = 0, filter = 0;
  png_get_IHDR(png, info, &h->width, &h->height, &h->bit_depth, &h->color_type,
               &interlace, &compression, &filter);
  png_bytep trans = nullptr;
  png_color_16p trans_values = nullptr;
  int num_trans = 0;
  if (png_get_valid(png, info, PNG_INFO_tRNS))
    png_get_tRNS(png, info, &trans, &num_trans, &trans_values);
  h->num_trans = num_trans;
  return true;
}

// Stage 2: the transformations to OpenCV's layout, then the pixels into rows
// (rowbytes each) and the chunks after them up to IEND.
bool ReadPixelsStage(png_structp png, png_infop info, const Header& h,
                     int channels, png_bytep* rows, size_t rowbytes,
                     bool* layout_mismatch) {
  if (setjmp(png_jmpbuf(png))) return false;
  if (h.bit_depth == 16) {
    const uint16_t one = 1;
    unsigned char first = 0;
    std::memcpy(&first, &one, 1);
    if (first == 1) png_set_swap(png);  // PNG is big-endian
  }
  if (channels < 4)
    png_set_strip_alpha(png);
  else
    png_set_tRNS_to_alpha(png);
  if (h.color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((h.color_type & PNG_COLOR_MASK_COLOR) == 0 && h.bit_depth < 8)
    png_set_expand_gray_1_2_4_to_8(png);
  if (channels > 1) {
    if (h.color_type & PNG_COLOR_MASK_COLOR)
      png_set_bgr(png);
    else
      png_set_gray_to_rgb(png);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != rowbytes) {
    *layout_mismatch = true;
    return false;
  }
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  return true;
}

struct WriteParams {
  png_uint_32 width;
  png_uint_32 height;
  int bit_depth;
  int color_type;
  int compression_level;
  bool swap;
  bool bgr;
};

bool WriteStage(png_structp png, png_infop info, const WriteParams& p,
                png_bytep* rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_compression_level(png, p.compression_level);
  // zlib's default strategy rather than libpng's Z_FILTERED: the bytes are
  // then those of cv::imencode with IMWRITE_PNG_COMPRESSION, so that the
  // bundled datasets regenerate byte-identical (tests/png_io_test.cc).
  png_set_compression_strategy(png, Z_DEFAULT_STRATEGY);
  png_set_IHDR(png, info, p.width, p.height, p.bit_depth, p.color_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (p.bgr) png_set_bgr(png);
  if (p.swap) png_set_swap(png);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

bool LittleEndian() {
  const uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace

cv::Mat DecodePng(const std::string& bytes, const std::string& what) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 8 || png_sig_cmp(data, 0, 8) != 0)
    throw InputError(what, "", "is not a PNG file (no PNG signature)");
  Context ctx;
  ctx.data = data;
  ctx.size = bytes.size();
  ReadGuard guard;
  guard.png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &ctx, OnError, OnWarning);
  if (!guard.png) throw std::bad_alloc();
  guard.info = png_create_info_struct(guard.png);
  if (!guard.info) throw std::bad_alloc();
  png_set_read_fn(guard.png, &ctx, OnRead);
  png_set_user_limits(guard.png, limits::kMaxImageSide, limits::kMaxImageSide);

  Header h;
  if (!ReadHeaderStage(guard.png, guard.info, &h))
    throw InputError(
        what, "",
        std::string("is a damaged PNG (libpng: ") + ctx.message + ")");
  // OpenCV's choice of Mat type for IMREAD_UNCHANGED.
  int channels = 1;
  switch (h.color_type) {
    case PNG_COLOR_TYPE_RGB:
    case PNG_COLOR_TYPE_PALETTE:
      channels = h.num_trans > 0 ? 4 : 3;
      break;
    case PNG_COLOR_TYPE_GRAY_ALPHA:
    case PNG_COLOR_TYPE_RGB_ALPHA:
      channels = 4;
      break;
    default:
      channels = 1;
  }
  const int depth = h.bit_depth == 16 ? CV_16U : CV_8U;
  // The header's size is checked before the pixels are allocated
  // (include/touchcal/limits.h: kMaxImagePixels, kMaxImageSide); libpng
  // itself has refused sides above kMaxImageSide (png_set_user_limits).
  if (h.width == 0 || h.height == 0 ||
      static_cast<uint64_t>(h.width) * h.height > limits::kMaxImagePixels)
    throw InputError(
        what, "",
        "is a " + std::to_string(h.width) + "x" + std::to_string(h.height) +
            " PNG, more than the limit of " +
            std::to_string(limits::kMaxImagePixels) + " pixels; not decoded");
  cv::Mat image(static_cast<int>(h.height), static_cast<int>(h.width),
                CV_MAKETYPE(depth, channels));
  std::vector<png_bytep> rows(h.height);
  for (png_uint_32 r = 0; r < h.height; ++r) rows[r] = image.ptr(r);
  bool layout_mismatch = false;
  if (!ReadPixelsStage(guard.png, guard.info, h, channels, rows.data(),
                       image.cols * image.elemSize(), &layout_mismatch)) {
    if (layout_mismatch)
      throw InputError(what, "",
                       "has a PNG colour type / bit depth combination "
                       "that cannot be decoded");
    throw InputError(what, "",
                     std::string("is a damaged or truncated PNG (libpng: ") +
                         ctx.message + ")");
  }
  return image;
}

std::vector<unsigned char> EncodePng(const cv::Mat& image,
                                     int compression_level) {
  if (image.empty()) throw std::invalid_argument("EncodePng: empty image");
  if (image.dims != 2)
    throw std::invalid_argument("EncodePng: not a 2-D image");
  if (compression_level < 0 || compression_level > 9)
    throw std::invalid_argument("EncodePng: compression level " +
                                std::to_string(compression_level) +
                                " is not in 0-9");
  const int ch = image.channels();
  if ((image.depth() != CV_8U && image.depth() != CV_16U) ||
      (ch != 1 && ch != 3 && ch != 4))
    throw std::invalid_argument("EncodePng: type " +
                                cv::typeToString(image.type()) +
                                " is not CV_8UC1/3/4 or CV_16UC1/3/4");
  WriteParams p;
  p.width = static_cast<png_uint_32>(image.cols);
  p.height = static_cast<png_uint_32>(image.rows);
  p.bit_depth = image.depth() == CV_16U ? 16 : 8;
  p.color_type = ch == 1   ? PNG_COLOR_TYPE_GRAY
                 : ch == 3 ? PNG_COLOR_TYPE_RGB
                           : PNG_COLOR_TYPE_RGB_ALPHA;
  p.compression_level = compression_level;
  p.swap = p.bit_depth == 16 && LittleEndian();
  p.bgr = ch > 1;

  std::vector<unsigned char> out;
  Context ctx;
  ctx.out = &out;
  WriteGuard guard;
  guard.png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &ctx, OnError, OnWarning);
  if (!guard.png) throw std::bad_alloc();
  guard.info = png_create_info_struct(guard.png);
  if (!guard.info) throw std::bad_alloc();
  png_set_write_fn(guard.png, &ctx, OnWrite, OnFlush);
  // libpng does not modify the rows it writes (transforms work on a copy).
  std::vector<png_bytep> rows(image.rows);
  for (int r = 0; r < image.rows; ++r)
    rows[r] = const_cast<png_bytep>(image.ptr(r));
  if (!WriteStage(guard.png, guard.info, p, rows.data()))
    throw std::runtime_error(std::string("PNG encoding failed: ") +
                             ctx.message);
  return out;
}

cv::Mat ReadPngFile(const std::filesystem::path& path) {
  limits::CheckFileSize(path, limits::kMaxImageFileBytes, "PNG file");
  // Opening a FIFO would block, a directory "opens" and reads nothing.
  const std::string kind = yaml_io::NonRegularFileKind(path);
  if (kind == "does not exist")
    throw InputError(path.string(), "", "file not found");
  if (!kind.empty())
    throw InputError(path.string(), "", kind + "; expected a PNG file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), "", "cannot be opened");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (!in) throw InputError(path.string(), "", "cannot be read");
  return DecodePng(buffer.str(), path.string());
}

void WritePngFile(const std::filesystem::path& path, const cv::Mat& image,
                  bool overwrite, int compression_level) {
  const std::vector<unsigned char> png = EncodePng(image, compression_level);
  WriteFileAtomic(path, std::string(png.begin(), png.end()), overwrite);
}

bool ParsePngHeader(const unsigned char* b, size_t size, PngHeader* h) {
  static const unsigned char kSignature[8] = {0x89, 'P',  'N',  'G',
                                              '\r', '\n', 0x1a, '\n'};
  // Signature, then the IHDR chunk: length (13), "IHDR", width, height,
  // bit depth, colour type, ... (all integers big-endian).
  if (size < 8 + 8 + 13) return false;
  if (!std::equal(kSignature, kSignature + 8, b)) return false;
  auto be32 = [&](size_t at) {
    return (uint32_t{b[at]} << 24) | (uint32_t{b[at + 1]} << 16) |
           (uint32_t{b[at + 2]} << 8) | uint32_t{b[at + 3]};
  };
  if (be32(8) != 13 || std::string(b + 12, b + 16) != "IHDR") return false;
  h->width = be32(16);
  h->height = be32(20);
  h->bit_depth = b[24];
  h->colour_type = b[25];
  return true;
}

}  // namespace touchcal
