// One-off generator of fuzz/corpus/image_fuzzer (see fuzz/README.md).
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>
int main(int argc, char** argv) {
  const std::string ds = argv[1], out = argv[2];
  auto save = [&](const std::string& name, const cv::Mat& m, std::vector<int> p = {}) {
    cv::imwrite(out + "/" + name, m, p);
  };
  auto write_bytes = [&](const std::string& name, const std::vector<uchar>& b) {
    std::ofstream f(out + "/" + name, std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), b.size());
  };
  cv::Mat color = cv::imread(ds + "/paper-fixed-camera/color/000.png", cv::IMREAD_UNCHANGED);
  cv::Mat depth = cv::imread(ds + "/paper-fixed-camera/depth/000.png", cv::IMREAD_UNCHANGED);
  cv::Mat ecm = cv::imread(ds + "/ecm-mounted/color/003.png", cv::IMREAD_UNCHANGED);
  // The marker region (centre of the image), scaled down to 64x48.
  cv::Rect centre(192, 144, 256, 192);
  cv::Mat c64, d64, e64;
  cv::resize(color(centre), c64, {64, 48}, 0, 0, cv::INTER_AREA);
  cv::resize(depth(centre), d64, {64, 48}, 0, 0, cv::INTER_NEAREST);
  cv::resize(ecm(centre), e64, {64, 48}, 0, 0, cv::INTER_AREA);
  save("color-bgr-64x48.png", c64);
  cv::Mat grey; if (c64.channels() == 3) cv::cvtColor(c64, grey, cv::COLOR_BGR2GRAY); else grey = c64;
  save("color-grey-64x48.png", grey);
  save("color-ecm-64x48.png", e64, {cv::IMWRITE_PNG_COMPRESSION, 0});
  save("depth-16u-64x48.png", d64);
  cv::Mat d8; d64.convertTo(d8, CV_8U, 1.0 / 4);
  save("depth-8u-64x48.png", d8);
  cv::Mat bgra; cv::cvtColor(grey, bgra, cv::COLOR_GRAY2BGRA);
  save("color-bgra-64x48.png", bgra);
  cv::Mat c16; c64.convertTo(c16, CV_16U, 256);
  save("color-16u3-64x48.png", c16);
  save("bilevel-64x48.png", grey > 128, {cv::IMWRITE_PNG_BILEVEL, 1});
  cv::Mat small; cv::resize(grey, small, {16, 12});
  save("grey-16x12.png", small, {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE});
  cv::Mat wide; cv::resize(d64, wide, {300, 20}, 0, 0, cv::INTER_NEAREST);
  save("depth-300x20.png", wide);  // larger than the fuzzer's size limit: 64x48 camera
  std::vector<uchar> bytes;
  cv::imencode(".png", grey, bytes);
  bytes.resize(bytes.size() / 2);
  write_bytes("truncated.png", bytes);
  cv::imencode(".jpg", grey, bytes);
  write_bytes("not-png.jpg", bytes);
  cv::imencode(".bmp", small, bytes);
  write_bytes("not-png.bmp", bytes);
  return 0;
}
