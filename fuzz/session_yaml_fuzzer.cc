// libFuzzer target: the session parser, SessionFromYaml().
//
// Contract checked: any text either parses or throws InputError (never
// another exception, a crash, UB or a leak), and a session that parses is
// written by SessionToYaml() as text that parses again to the same session
// (compared through a second write).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/errors.h"
#include "touchcal/session.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Session session;
  try {
    // No folder and no file checks: paths are validated lexically only, so
    // the result does not depend on what lies in the working folder.
    session = SessionFromYaml(text, {}, /*check_files=*/false, "fuzz.yaml");
  } catch (const InputError&) {
    return 0;
  }
  const std::string yaml = SessionToYaml(session);
  Session again;
  try {
    again = SessionFromYaml(yaml, {}, false, "rewritten.yaml");
  } catch (const InputError& e) {
    fuzz::Fail(std::string("a parsed session does not read back: ") + e.what(),
               yaml);
  }
  if (SessionToYaml(again) != yaml) {
    fuzz::Fail("the session changed in a write/read round trip", yaml);
  }
  return 0;
}
