// libFuzzer target: the pose-pair importers, ReadMoveItSamples() and
// ReadEasyHandeyeSamples() (docs/pose-pairs.md), on the input written to a
// scratch file, for both mounts.
//
// Contract checked: reading returns or throws InputError (never another
// exception, a crash, UB, a leak); a session it returns has finite arm and
// target poses with unit quaternions on every view and writes as YAML that
// parses back to the same text.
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
  namespace fs = std::filesystem;
  const fs::path file = fuzz::ScratchDir() / "samples.json";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data),
              static_cast<std::streamsize>(size));
    if (!out) fuzz::Fail("cannot write the scratch file");
  }
  for (const char* mount : {"camera-on-arm", "target-on-arm"}) {
    PosePairImportOptions o;
    o.mount = mount;
    for (int reader = 0; reader < 2; ++reader) {
      Session s;
      try {
        s = reader == 0 ? ReadMoveItSamples(file, o)
                        : ReadEasyHandeyeSamples(file, o);
      } catch (const InputError&) {
        continue;
      }
      for (const View& v : s.views) {
        if (!v.arm_pose || !v.target_pose)
          fuzz::Fail("a view without both poses");
        for (const Rigid3* T : {&*v.arm_pose, &*v.target_pose})
          if (!T->t.allFinite() || std::abs(T->q.norm() - 1) > 1e-9)
            fuzz::Fail("a pose that is not finite or not unit");
      }
      const std::string yaml = SessionToYaml(s);
      try {
        if (SessionToYaml(SessionFromYaml(yaml)) != yaml)
          fuzz::Fail("the session changed in a write/read round trip", yaml);
      } catch (const InputError& e) {
        fuzz::Fail(
            std::string("an imported session does not read back: ") + e.what(),
            yaml);
      }
    }
  }
  return 0;
}
