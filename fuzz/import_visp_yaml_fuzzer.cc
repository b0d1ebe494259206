// libFuzzer target: the ViSP importer's pose reader, ReadVispPoseFile()
// (pose_rPe_N.yaml, a vpPoseVector), on the input written to a scratch
// file.
//
// Contract checked: it returns or throws InputError (never another
// exception, a crash, UB or a leak); a pose it returns has a finite
// translation of at most 10 m and a rotation matrix that is orthonormal
// with determinant +1.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const std::filesystem::path file =
      fuzz::ScratchDir() / "franka_pose_rPe_1.yaml";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) fuzz::Fail("cannot write the scratch file " + file.string());
  }
  Rigid3 pose;
  try {
    pose = ReadVispPoseFile(file);
  } catch (const InputError&) {
    return 0;
  }
  if (!pose.t.allFinite() || pose.t.norm() > 10.0) {
    fuzz::Fail("a pose with a translation that is not finite or > 10 m",
               text);
  }
  const Eigen::Matrix3d R = pose.rotation();
  if (!R.allFinite() ||
      (R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-9 ||
      std::abs(R.determinant() - 1.0) > 1e-9) {
    fuzz::Fail("a pose whose rotation is not a rotation", text);
  }
  return 0;
}
