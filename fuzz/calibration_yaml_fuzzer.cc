// libFuzzer target: the calibration parser, CalibrationFromYaml().
//
// Contract checked: any text either parses or throws InputError, and a
// calibration that parses is written by CalibrationToYaml() as text that
// parses again to the same calibration (compared through a second write).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Calibration cal;
  try {
    cal = CalibrationFromYaml(text, "fuzz.yaml");
  } catch (const InputError&) {
    return 0;
  }
  const std::string yaml = CalibrationToYaml(cal);
  Calibration again;
  try {
    again = CalibrationFromYaml(yaml, "rewritten.yaml");
  } catch (const InputError& e) {
    fuzz::Fail(
        std::string("a parsed calibration does not read back: ") + e.what(),
        yaml);
  }
  if (CalibrationToYaml(again) != yaml) {
    fuzz::Fail("the calibration changed in a write/read round trip", yaml);
  }
  return 0;
}
