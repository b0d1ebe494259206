// libFuzzer target: the ViSP importer's text readers, ReadVispTargetFile()
// (chessboard-data.txt / apriltag-data.txt) and ReadVispCameraXml() (the
// vpXmlParserCamera file), on the same input written to a scratch file.
//
// Contract checked: each reader returns or throws InputError (never another
// exception, a crash, UB, a leak or a deep recursion: issue 18 D1, where
// std::regex overflowed the stack on a long number); a target it returns
// is a chessboard with positive counts and a square in (0, 1] m, or an
// AprilTag dictionary with a size in (0, 1] m; intrinsics have positive
// finite focal lengths, a finite principal point and an image size from 0
// (any) to 65535. The XML reader is also asked for a 64x48 camera.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"

namespace {

using namespace touchcal;

void WriteFile(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) fuzz::Fail("cannot write the scratch file " + file.string());
}

void CheckTarget(const TargetDescription& d, const std::string& text) {
  const Board& b = d.board;
  if (b.target.type == "chessboard") {
    if (b.target.nx <= 0 || b.target.ny <= 0 || !(b.target.square > 0) ||
        !(b.target.square <= 1.0)) {
      fuzz::Fail("a chessboard with bad counts or square", text);
    }
  } else {
    if (b.marker.dictionary.rfind("DICT_APRILTAG_", 0) != 0 ||
        !d.marker_id_unknown || !(b.marker.size > 0) ||
        !(b.marker.size <= 1.0)) {
      fuzz::Fail("a marker target with a bad dictionary or size", text);
    }
  }
}

void CheckIntrinsics(const ColorIntrinsics& k, const std::string& text) {
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) ||
      !std::isfinite(k.fy) || !std::isfinite(k.cx) || !std::isfinite(k.cy) ||
      k.width < 0 || k.height < 0 || k.width > 65535 || k.height > 65535) {
    fuzz::Fail("intrinsics out of range", text);
  }
  for (const double d : k.distortion) {
    if (!std::isfinite(d)) fuzz::Fail("a distortion that is not finite", text);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const std::filesystem::path txt =
      fuzz::ScratchDir() / "chessboard-data.txt";
  static const std::filesystem::path xml = fuzz::ScratchDir() / "camera.xml";
  WriteFile(txt, text);
  WriteFile(xml, text);
  try {
    CheckTarget(ReadVispTargetFile(txt), text);
  } catch (const InputError&) {
  }
  for (const int width : {0, 64}) {
    try {
      CheckIntrinsics(ReadVispCameraXml(xml, width, width == 0 ? 0 : 48),
                      text);
    } catch (const InputError&) {
    }
  }
  return 0;
}
