// libFuzzer target: the industrial_calibration importer,
// ReadIndustrialCalibrationParts() and AssembleRecording(), on a scratch
// folder set up once: images/0.png and images/1.png (64x48 grey),
// poses/0.yaml and poses/1.yaml. The input is cal_data.yaml; a line
// "%%pose" splits it, and what follows replaces poses/1.yaml.
//
// Contract checked: reading returns or throws InputError (never another
// exception, a crash, UB, a leak); every view it returns has an image and
// came from a file inside the folder (issue 18 D9: absolute paths, ".."
// and links out of the input are refused); a recording it assembles has
// one view per image, finite poses, and intrinsics of the images' size.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstddef>
#include <cstdint>
#include <fstream>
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

const std::string kPose =
    "x: 0.1\ny: 0.2\nz: 0.3\nqx: 0.0\nqy: 0.0\nqz: 0.0\nqw: 1.0\n";

// The recording folder, made once per process.
const fs::path& Folder() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::ScratchDir() / "ic";
    fs::create_directories(d / "images");
    fs::create_directories(d / "poses");
    for (int i = 0; i < 2; ++i) {
      cv::Mat image(48, 64, CV_8UC1);
      cv::randu(image, cv::Scalar(10 * i), cv::Scalar(200));
      if (!cv::imwrite((d / "images" / (std::to_string(i) + ".png")).string(),
                       image)) {
        fuzz::Fail("cannot write the scratch images");
      }
      WriteFile(d / "poses" / (std::to_string(i) + ".yaml"), kPose);
    }
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const fs::path& dir = Folder();
  const size_t split = input.find("%%pose\n");
  WriteFile(dir / "cal_data.yaml", input.substr(0, split));
  WriteFile(dir / "poses" / "1.yaml",
            split == std::string::npos ? kPose : input.substr(split + 7));
  ImportOptions options;
  options.format = "industrial-calibration";
  options.input = dir;
  RecordingParts parts;
  try {
    parts = ReadIndustrialCalibrationParts(options);
  } catch (const InputError&) {
    return 0;
  }
  if (parts.views.empty()) fuzz::Fail("a recording without views", input);
  if (parts.mount != "camera-on-arm" && parts.mount != "target-on-arm") {
    fuzz::Fail("a recording without a mount", input);
  }
  for (const ImportedView& v : parts.views) {
    if (!IsInsideFolder(v.image, dir)) {
      fuzz::Fail("an image outside the input folder: " + v.image.string(),
                 input);
    }
    if (!v.T_arm_tip.t.allFinite() || !v.T_arm_tip.q.coeffs().allFinite()) {
      fuzz::Fail("a pose that is not finite", input);
    }
  }
  ImportedRecording recording;
  try {
    recording = AssembleRecording(parts, options);
  } catch (const InputError&) {
    return 0;
  }
  const Session& s = recording.session;
  if (s.views.size() != parts.views.size() ||
      recording.images.size() != parts.views.size() || !s.camera ||
      s.camera->color.width != 64 || s.camera->color.height != 48) {
    fuzz::Fail("an assembled recording that does not match its parts", input);
  }
  return 0;
}
