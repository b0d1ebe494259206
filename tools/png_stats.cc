// png-stats: is an image blank? Prints its size, the number of distinct
// colours and the fraction of pixels that differ from the most common one
// (the background), and the last row that is not background. Used by scripts/render-report on the headless-browser
// screenshot; --crop also writes a part of the image (for looking at a
// tall screenshot piece by piece).
//
//   png-stats FILE [--min_colours 16] [--min_foreground 0.01]
//             [--crop x,y,w,h --crop_output part.png]
//
// Exit 0 when the image has at least min_colours distinct colours and
// min_foreground of non-background pixels, 1 when it looks blank, 2 on a
// bad command line, 3 when the file cannot be read.
#include <gflags/gflags.h>

#include <cstdio>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <unordered_map>

#include "touchcal/tool_main.h"

DEFINE_int32(min_colours, 16, "fewest distinct colours of a non-blank image");
DEFINE_double(min_foreground, 0.01,
              "smallest fraction of non-background pixels of a non-blank image");
DEFINE_string(crop, "", "x,y,w,h: also write this part of the image");
DEFINE_string(crop_output, "", "file for --crop");

int main(int argc, char** argv) {
  const char kUsage[] =
      "png-stats FILE [--min_colours N] [--min_foreground F] [--crop x,y,w,h "
      "--crop_output F]";
  gflags::SetUsageMessage(kUsage);
  if (touchcal::PrintToolHelpOrVersion(kUsage, argc, argv, std::cout)) return 0;
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  if (argc != 2) {
    std::cerr << "usage: png-stats FILE [--min_colours N] [--min_foreground F]\n";
    return 2;
  }
  const cv::Mat img = cv::imread(argv[1], cv::IMREAD_COLOR);
  if (img.empty()) {
    std::cerr << "error: cannot read image " << argv[1] << "\n";
    return 3;
  }
  std::unordered_map<uint32_t, size_t> histogram;
  for (int y = 0; y < img.rows; ++y) {
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x)
      ++histogram[(row[x][0] << 16) | (row[x][1] << 8) | row[x][2]];
  }
  size_t background = 0;
  uint32_t background_colour = 0;
  for (const auto& [colour, n] : histogram)
    if (n > background) {
      background = n;
      background_colour = colour;
    }
  const double total = static_cast<double>(img.rows) * img.cols;
  const double foreground = 1.0 - background / total;
  // The last row with a pixel that is not the background: a screenshot
  // whose content reaches its bottom row was cut off by the window height.
  int last_row = -1;
  for (int y = img.rows - 1; y >= 0 && last_row < 0; --y) {
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x)
      if (static_cast<uint32_t>((row[x][0] << 16) | (row[x][1] << 8) |
                                row[x][2]) != background_colour) {
        last_row = y;
        break;
      }
  }
  std::printf("%s: %d x %d, %zu colours, %.1f%% non-background, content "
              "ends at row %d\n",
              argv[1], img.cols, img.rows, histogram.size(), 100 * foreground,
              last_row);
  if (!FLAGS_crop.empty()) {
    int x, y, w, h;
    if (std::sscanf(FLAGS_crop.c_str(), "%d,%d,%d,%d", &x, &y, &w, &h) != 4 ||
        FLAGS_crop_output.empty()) {
      std::cerr << "error: --crop x,y,w,h needs four integers and --crop_output\n";
      return 2;
    }
    const cv::Rect r = cv::Rect(x, y, w, h) & cv::Rect(0, 0, img.cols, img.rows);
    if (r.area() == 0 || !cv::imwrite(FLAGS_crop_output, img(r))) {
      std::cerr << "error: cannot write the crop to " << FLAGS_crop_output << "\n";
      return 3;
    }
  }
  const bool blank = static_cast<int>(histogram.size()) < FLAGS_min_colours ||
                     foreground < FLAGS_min_foreground;
  if (blank) std::printf("looks blank\n");
  return blank ? 1 : 0;
}
