// libFuzzer target: the CSV importer, ReadCsvParts() and
// AssembleRecording(), on a scratch folder set up once: images/ with
// frame_000.png, frame_001.png, frame_002.png and 1694012345.250.png
// (64x48 grey) and intrinsics.yaml. The input is poses.csv; a line
// "%%intrinsics" splits it, and what follows replaces intrinsics.yaml.
// Each input is read with --match auto, name and order.
//
// Contract checked: reading returns or throws InputError (never another
// exception, a crash, UB, a leak); a recording it returns pairs each row
// with a distinct image of the folder, has finite poses with unit
// quaternions, and assembles (when it does) with one view per row.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <set>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/importers.h"

namespace {

using namespace touchcal;
namespace fs = std::filesystem;

void WriteFile(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) fuzz::Fail("cannot write the scratch file " + file.string());
}

const std::string kIntrinsics =
    "width: 64\nheight: 48\nfx: 60.0\nfy: 61.0\ncx: 32.0\ncy: 24.0\n"
    "distortion: [0.01, -0.02, 0.0, 0.0]\n";

const fs::path& Folder() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::ScratchDir() / "csv";
    fs::create_directories(d / "images");
    int seed = 0;
    for (const char* name : {"frame_000.png", "frame_001.png", "frame_002.png",
                             "1694012345.250.png"}) {
      cv::Mat image(48, 64, CV_8UC1);
      cv::randu(image, cv::Scalar(10 * seed++), cv::Scalar(200));
      if (!cv::imwrite((d / "images" / name).string(), image)) {
        fuzz::Fail("cannot write the scratch images");
      }
    }
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const fs::path& dir = Folder();
  const size_t split = input.find("%%intrinsics\n");
  WriteFile(dir / "poses.csv", input.substr(0, split));
  WriteFile(dir / "intrinsics.yaml",
            split == std::string::npos ? kIntrinsics : input.substr(split + 13));
  for (const char* match : {"auto", "name", "order"}) {
    ImportOptions options;
    options.format = "csv";
    options.input = dir;
    options.mount = "target-on-arm";
    options.target = "chessboard:9x6:0.0236";
    options.match = match;
    RecordingParts parts;
    try {
      parts = ReadCsvParts(options);
    } catch (const InputError&) {
      continue;
    }
    std::set<fs::path> used;
    for (const ImportedView& v : parts.views) {
      if (!IsInsideFolder(v.image, dir / "images")) {
        fuzz::Fail("an image outside the images folder", input);
      }
      if (!used.insert(v.image).second) {
        fuzz::Fail("an image paired with two rows: " + v.image.string(),
                   input);
      }
      if (!v.T_arm_tip.t.allFinite() ||
          std::abs(v.T_arm_tip.q.norm() - 1.0) > 1e-9) {
        fuzz::Fail("a pose that is not finite or not a unit quaternion",
                   input);
      }
    }
    if (parts.views.empty()) fuzz::Fail("a recording without views", input);
    ImportedRecording recording;
    try {
      recording = AssembleRecording(parts, options);
    } catch (const InputError&) {
      continue;
    }
    if (recording.session.views.size() != parts.views.size()) {
      fuzz::Fail("an assembled recording that does not match its parts",
                 input);
    }
  }
  return 0;
}
