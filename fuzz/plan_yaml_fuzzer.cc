// libFuzzer target: the recording plan reader, PlanFromYaml()
// (touchcal-plan/1, include/touchcal/plan.h).
//
// Contract checked: any text either parses or throws InputError (never
// another exception, a crash, UB or a leak); a plan that parses is written
// by PlanToYaml() as text that parses again to the same plan (compared
// through a second write).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Plan plan;
  try {
    plan = PlanFromYaml(text, "fuzz.yaml");
  } catch (const InputError&) {
    return 0;
  }
  const std::string yaml = PlanToYaml(plan);
  try {
    if (PlanToYaml(PlanFromYaml(yaml, "rewritten.yaml")) != yaml)
      fuzz::Fail("the plan changed in a write/read round trip", yaml);
  } catch (const InputError& e) {
    fuzz::Fail(std::string("a parsed plan does not read back: ") + e.what(),
               yaml);
  }
  return 0;
}
