// PNG codec of the library (src/io/png_io.cc): round trips of every supported
// type, agreement with cv::imdecode(IMREAD_UNCHANGED) on PNGs of every colour
// type and bit depth (written by cv::imencode, or by libpng directly for the
// types OpenCV does not write: grey + alpha, palette, tRNS, 1/2/4-bit,
// interlaced), and InputError on damaged input.
#include "touchcal/png_io.h"

#include <gtest/gtest.h>
#include <png.h>

#include <csetjmp>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

std::string Str(const std::vector<unsigned char>& v) {
  return std::string(v.begin(), v.end());
}

cv::Mat RandomImage(int rows, int cols, int type, uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  const double hi = CV_MAT_DEPTH(type) == CV_16U ? 65536.0 : 256.0;
  rng.fill(m, cv::RNG::UNIFORM, 0.0, hi);
  return m;
}

// True when a and b have the same size, type and pixels.
::testing::AssertionResult SameImage(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type())
    return ::testing::AssertionFailure()
           << cv::typeToString(a.type()) << " " << a.cols << "x" << a.rows
           << " vs " << cv::typeToString(b.type()) << " " << b.cols << "x"
           << b.rows;
  if (a.empty()) return ::testing::AssertionSuccess();
  const double d = cv::norm(a, b, cv::NORM_INF);
  if (d != 0) return ::testing::AssertionFailure() << "max difference " << d;
  return ::testing::AssertionSuccess();
}

cv::Mat OpenCvDecode(const std::string& bytes) {
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8U,
                    const_cast<char*>(bytes.data()));
  return cv::imdecode(raw, cv::IMREAD_UNCHANGED);
}

// ---- a raw libpng writer for the colour types OpenCV does not write -------

struct RawPng {
  int width = 0, height = 0, bit_depth = 8, color_type = PNG_COLOR_TYPE_GRAY;
  bool interlaced = false;
  std::vector<unsigned char> pixels;   // PNG order, rows packed, big-endian
  std::vector<png_color> palette;      // PLTE
  std::vector<unsigned char> trans;    // tRNS for palette
  bool has_trans_value = false;        // tRNS for grey / RGB
  png_color_16 trans_value{};
};

void AppendBytes(png_structp png, png_bytep data, size_t n) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), n);
}

bool WriteRawStage(png_structp png, png_infop info, const RawPng& p,
                   png_bytep* rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_IHDR(png, info, p.width, p.height, p.bit_depth, p.color_type,
               p.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!p.palette.empty())
    png_set_PLTE(png, info, p.palette.data(),
                 static_cast<int>(p.palette.size()));
  if (!p.trans.empty())
    png_set_tRNS(png, info, p.trans.data(), static_cast<int>(p.trans.size()),
                 nullptr);
  if (p.has_trans_value) png_set_tRNS(png, info, nullptr, 0, &p.trans_value);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

std::string WriteRaw(const RawPng& p) {
  std::string out;
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_set_write_fn(png, &out, AppendBytes, nullptr);
  const size_t rowbytes =
      (static_cast<size_t>(p.width) * p.bit_depth *
           (p.color_type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
            : p.color_type == PNG_COLOR_TYPE_RGB      ? 3
            : p.color_type == PNG_COLOR_TYPE_RGB_ALPHA ? 4
                                                       : 1) +
       7) / 8;
  std::vector<unsigned char> pixels = p.pixels;
  pixels.resize(rowbytes * p.height);
  std::vector<png_bytep> rows(p.height);
  for (int r = 0; r < p.height; ++r) rows[r] = pixels.data() + r * rowbytes;
  const bool ok = WriteRawStage(png, info, p, rows.data());
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(ok);
  return out;
}

std::vector<unsigned char> RandomBytes(size_t n, uint64_t seed) {
  std::vector<unsigned char> v(n);
  cv::RNG rng(seed);
  for (auto& b : v) b = static_cast<unsigned char>(rng.uniform(0, 256));
  return v;
}

// CRC-32 of PNG chunks (ISO 3309, polynomial 0xedb88320), bit by bit.
uint32_t Crc32(const char* data, size_t n) {
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c ^= static_cast<unsigned char>(data[i]);
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xffffffffu;
}

// ---- round trips ------------------------------------------------------------

TEST(PngIoTest, RoundTripEveryType) {
  const int types[] = {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4};
  uint64_t seed = 1;
  for (int type : types) {
    for (int level : {0, 3, 9}) {
      for (const cv::Size size : {cv::Size(1, 1), cv::Size(37, 23)}) {
        SCOPED_TRACE(cv::typeToString(type) + " level " +
                     std::to_string(level) + " " + std::to_string(size.width));
        const cv::Mat img = RandomImage(size.height, size.width, type, seed++);
        const std::string png = Str(EncodePng(img, level));
        EXPECT_TRUE(SameImage(DecodePng(png, "x.png"), img));
        // OpenCV reads it as the same image: channel order and byte order
        // are those of OpenCV, not just self-consistent.
        EXPECT_TRUE(SameImage(OpenCvDecode(png), img));
      }
    }
  }
}

TEST(PngIoTest, RoundTripOfView) {
  // A non-continuous Mat (a region of a larger one).
  const cv::Mat big = RandomImage(40, 50, CV_16UC3, 7);
  const cv::Mat roi = big(cv::Rect(3, 5, 20, 11));
  ASSERT_FALSE(roi.isContinuous());
  EXPECT_TRUE(SameImage(DecodePng(Str(EncodePng(roi)), "roi"), roi));
}

TEST(PngIoTest, EncodingIsDeterministic) {
  const cv::Mat a = RandomImage(30, 40, CV_8UC3, 11);
  cv::Mat b = a.clone();
  EXPECT_EQ(EncodePng(a), EncodePng(b));
  b.at<cv::Vec3b>(7, 9)[1] ^= 1;
  EXPECT_NE(EncodePng(a), EncodePng(b));
  // A higher level does not make a (compressible) image bigger.
  const cv::Mat flat(100, 100, CV_16UC1, cv::Scalar(1234));
  EXPECT_LE(EncodePng(flat, 9).size(), EncodePng(flat, 0).size());
}

// The simulator writes the bundled datasets through EncodePng: same bytes
// as OpenCV's encoder at the same level, so regenerating them is a no-op.
TEST(PngIoTest, BytesEqualImencodeAtSameLevel) {
  uint64_t seed = 50;
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3}) {
    for (int level : {1, 3, 9}) {
      SCOPED_TRACE(cv::typeToString(type) + " level " + std::to_string(level));
      cv::Mat img = RandomImage(24, 32, type, seed++);
      cv::GaussianBlur(img, img, cv::Size(5, 5), 2.0);  // compressible
      std::vector<unsigned char> expected;
      ASSERT_TRUE(cv::imencode(".png", img, expected,
                               {cv::IMWRITE_PNG_COMPRESSION, level}));
      EXPECT_EQ(EncodePng(img, level), expected);
    }
  }
}

TEST(PngIoTest, EncodeRejectsUnsupportedTypes) {
  EXPECT_THROW(EncodePng(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(EncodePng(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))),
               std::invalid_argument);
  EXPECT_THROW(EncodePng(cv::Mat(4, 4, CV_8UC2, cv::Scalar(0))),
               std::invalid_argument);
  EXPECT_THROW(EncodePng(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 10),
               std::invalid_argument);
}

// ---- agreement with cv::imdecode -------------------------------------------

TEST(PngIoTest, MatchesImdecodeOnOpenCvPngs) {
  struct Case {
    int type;
    std::vector<int> params;
  };
  const std::vector<Case> cases = {
      {CV_8UC1, {}},
      {CV_8UC3, {}},
      {CV_8UC4, {}},
      {CV_16UC1, {}},
      {CV_16UC3, {}},
      {CV_16UC4, {}},
      {CV_8UC3, {cv::IMWRITE_PNG_COMPRESSION, 9}},
      {CV_8UC1, {cv::IMWRITE_PNG_BILEVEL, 1}},  // 1-bit grey
      {CV_16UC1, {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE}},
  };
  uint64_t seed = 100;
  for (const Case& c : cases) {
    SCOPED_TRACE(cv::typeToString(c.type));
    const cv::Mat img = RandomImage(29, 31, c.type, seed++);
    std::vector<unsigned char> bytes;
    ASSERT_TRUE(cv::imencode(".png", img, bytes, c.params));
    const std::string png = Str(bytes);
    const cv::Mat ours = DecodePng(png, "x.png");
    EXPECT_TRUE(SameImage(ours, OpenCvDecode(png)));
    if (c.params.empty()) EXPECT_TRUE(SameImage(ours, img));
  }
}

TEST(PngIoTest, MatchesImdecodeOnOtherColourTypes) {
  struct Case {
    std::string name;
    RawPng png;
    int expected_type;
  };
  std::vector<Case> cases;
  const int w = 13, h = 9;
  uint64_t seed = 200;
  auto raw = [&](int bit_depth, int color_type, size_t bytes_per_row) {
    RawPng p;
    p.width = w;
    p.height = h;
    p.bit_depth = bit_depth;
    p.color_type = color_type;
    p.pixels = RandomBytes(bytes_per_row * h, seed++);
    return p;
  };
  for (int bits : {1, 2, 4})
    cases.push_back({"grey " + std::to_string(bits) + "-bit",
                     raw(bits, PNG_COLOR_TYPE_GRAY, (w * bits + 7) / 8),
                     CV_8UC1});
  cases.push_back({"grey+alpha 8", raw(8, PNG_COLOR_TYPE_GRAY_ALPHA, 2 * w),
                   CV_8UC4});
  cases.push_back({"grey+alpha 16", raw(16, PNG_COLOR_TYPE_GRAY_ALPHA, 4 * w),
                   CV_16UC4});
  {
    RawPng p = raw(8, PNG_COLOR_TYPE_GRAY, w);
    p.has_trans_value = true;
    p.trans_value.gray = p.pixels[0];
    cases.push_back({"grey+tRNS", p, CV_8UC1});
  }
  {
    RawPng p = raw(8, PNG_COLOR_TYPE_RGB, 3 * w);
    p.has_trans_value = true;
    p.trans_value.red = p.pixels[0];
    p.trans_value.green = p.pixels[1];
    p.trans_value.blue = p.pixels[2];
    cases.push_back({"RGB+tRNS", p, CV_8UC4});
  }
  {
    RawPng p = raw(16, PNG_COLOR_TYPE_RGB, 6 * w);
    p.interlaced = true;
    cases.push_back({"RGB 16 interlaced", p, CV_16UC3});
  }
  {
    RawPng p = raw(8, PNG_COLOR_TYPE_RGB_ALPHA, 4 * w);
    p.interlaced = true;
    cases.push_back({"RGBA interlaced", p, CV_8UC4});
  }
  for (int bits : {2, 8}) {
    RawPng p = raw(bits, PNG_COLOR_TYPE_PALETTE, (w * bits + 7) / 8);
    const int entries = 1 << bits;
    const auto colours = RandomBytes(3 * entries, seed++);
    for (int k = 0; k < entries; ++k)
      p.palette.push_back({colours[3 * k], colours[3 * k + 1],
                           colours[3 * k + 2]});
    cases.push_back({"palette " + std::to_string(bits), p, CV_8UC3});
    p.trans = RandomBytes(entries / 2, seed++);  // the rest opaque
    cases.push_back({"palette+tRNS " + std::to_string(bits), p, CV_8UC4});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string png = WriteRaw(c.png);
    const cv::Mat ours = DecodePng(png, "x.png");
    EXPECT_EQ(ours.type(), c.expected_type) << cv::typeToString(ours.type());
    EXPECT_EQ(ours.cols, w);
    EXPECT_EQ(ours.rows, h);
    EXPECT_TRUE(SameImage(ours, OpenCvDecode(png)));
    // First pixel, worked out from the raw bytes (not from OpenCV).
    const auto& px = c.png.pixels;
    if (c.name == "palette 8" || c.name == "palette+tRNS 8") {
      const png_color& e = c.png.palette[px[0]];
      const uchar* got = ours.ptr<uchar>(0);
      EXPECT_EQ(got[0], e.blue);
      EXPECT_EQ(got[1], e.green);
      EXPECT_EQ(got[2], e.red);
      if (ours.channels() == 4)
        EXPECT_EQ(got[3], px[0] < c.png.trans.size() ? c.png.trans[px[0]] : 255);
    }
    if (c.name == "grey 1-bit") {
      EXPECT_EQ(ours.at<uchar>(0, 0), (px[0] & 0x80) ? 255 : 0);
    }
    if (c.name == "grey+alpha 16") {
      const cv::Vec4w got = ours.at<cv::Vec4w>(0, 0);
      const int grey = px[0] * 256 + px[1], alpha = px[2] * 256 + px[3];
      EXPECT_EQ(got, cv::Vec4w(grey, grey, grey, alpha));
    }
  }
}

// ---- damaged input ----------------------------------------------------------

void ExpectInputError(const std::string& bytes, const std::string& why) {
  try {
    const cv::Mat m = DecodePng(bytes, "views/x.png");
    ADD_FAILURE() << why << ": decoded to " << m.cols << "x" << m.rows;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "views/x.png") << why;
    EXPECT_NE(std::string(e.what()).find("views/x.png"), std::string::npos);
  }
}

TEST(PngIoTest, NotAPng) {
  ExpectInputError("", "empty");
  ExpectInputError("this is not a png", "text");
  ExpectInputError("\x89PNG\r\n\x1a\n", "signature only");
  const cv::Mat grey = RandomImage(8, 8, CV_8UC1, 3);
  std::vector<unsigned char> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", grey, jpeg));
  ExpectInputError(Str(jpeg), "JPEG");
}

TEST(PngIoTest, EveryTruncationThrows) {
  for (int type : {CV_8UC3, CV_16UC1}) {
    const std::string png = Str(EncodePng(RandomImage(6, 7, type, 5)));
    ASSERT_NO_THROW(DecodePng(png, "x"));
    for (size_t n = 0; n < png.size(); ++n)
      ExpectInputError(png.substr(0, n), "cut at " + std::to_string(n));
  }
}

TEST(PngIoTest, CorruptDataThrows) {
  const std::string png = Str(EncodePng(RandomImage(20, 20, CV_8UC3, 9)));
  // A flipped bit anywhere after the signature breaks a chunk's CRC (or
  // its length): every such copy must be rejected with an InputError.
  for (size_t at = 8; at < png.size(); ++at) {
    std::string bad = png;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    ExpectInputError(bad, "bit flipped at " + std::to_string(at));
  }
  // Trailing bytes after IEND are ignored (as by OpenCV).
  EXPECT_TRUE(SameImage(DecodePng(png + "junk", "x"), OpenCvDecode(png)));
}

TEST(PngIoTest, CorruptPixelDataWithValidCrcs) {
  // Pixel data that are not valid zlib, with correct CRCs: a clean error.
  RawPng p;
  p.width = 16;
  p.height = 16;
  p.pixels = RandomBytes(256, 42);
  std::string png = WriteRaw(p);
  const size_t idat = png.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  png[idat + 4] = static_cast<char>(0xff);  // zlib header byte: invalid
  const size_t length = (static_cast<unsigned char>(png[idat - 4]) << 24) |
                        (static_cast<unsigned char>(png[idat - 3]) << 16) |
                        (static_cast<unsigned char>(png[idat - 2]) << 8) |
                        static_cast<unsigned char>(png[idat - 1]);
  const uint32_t crc = Crc32(png.data() + idat, length + 4);
  for (int k = 0; k < 4; ++k)
    png[idat + 4 + length + k] = static_cast<char>(crc >> (24 - 8 * k));
  EXPECT_TRUE(OpenCvDecode(png).empty());
  ExpectInputError(png, "bad zlib stream");
}

// ---- files ------------------------------------------------------------------

TEST(PngIoTest, Files) {
  TempDir dir;
  const auto path = dir.path() / "sub" / "a.png";
  const cv::Mat img = RandomImage(12, 10, CV_16UC3, 77);
  // The folder must exist (WriteFileAtomic creates none).
  EXPECT_THROW(WritePngFile(path, img, false), OutputError);
  std::filesystem::create_directory(dir.path() / "sub");
  WritePngFile(path, img, false);
  EXPECT_TRUE(SameImage(ReadPngFile(path), img));
  EXPECT_TRUE(SameImage(cv::imread(path.string(), cv::IMREAD_UNCHANGED), img));
  EXPECT_THROW(WritePngFile(path, img, false), OutputError);
  const cv::Mat other = RandomImage(12, 10, CV_8UC1, 78);
  WritePngFile(path, other, true);
  EXPECT_TRUE(SameImage(ReadPngFile(path), other));
  try {
    ReadPngFile(dir.path() / "missing.png");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), (dir.path() / "missing.png").string());
  }
}

}  // namespace
}  // namespace touchcal
