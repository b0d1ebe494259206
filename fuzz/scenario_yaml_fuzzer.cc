// libFuzzer target: the simulator's scenario files, LoadScenario() (which
// reads a file, so the input is written to a scratch file first).
//
// Contract checked: any file either loads as a valid scenario or throws
// InputError; a loaded scenario passes ValidateScenario().
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/simulator.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const auto file = fuzz::ScratchDir() / "scenario.yaml";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data),
              static_cast<std::streamsize>(size));
  }
  Scenario scenario;
  try {
    scenario = LoadScenario(file);
  } catch (const InputError&) {
    return 0;
  }
  try {
    ValidateScenario(scenario, "loaded scenario");
  } catch (const InputError& e) {
    fuzz::Fail(std::string("a loaded scenario is invalid: ") + e.what());
  }
  return 0;
}
