// libFuzzer target: the board reader of make-board, BoardFromYaml(), and the
// drawing, BoardToSvg().
//
// Contract checked: any text either parses or throws InputError (never
// another exception, a crash, UB or a leak); a board that parses is written
// by BoardToYaml() as text that parses again to the same board (compared
// through a second write); and it is either drawn or refused with an
// InputError (a board that cannot be printed).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "touchcal/board_print.h"
#include "touchcal/errors.h"
#include "touchcal/session.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace touchcal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  BoardBlock block;
  try {
    block = BoardFromYaml(text, "fuzz.yaml");
  } catch (const InputError&) {
    return 0;
  }
  const std::string yaml = BoardToYaml(block.board);
  Board again;
  try {
    again = BoardFromYaml(yaml, "rewritten.yaml").board;
  } catch (const InputError& e) {
    fuzz::Fail(std::string("a parsed board does not read back: ") + e.what(),
               yaml);
  }
  if (BoardToYaml(again) != yaml) {
    fuzz::Fail("the board changed in a write/read round trip", yaml);
  }
  BoardPrintOptions options;
  options.name = block.name;
  try {
    const std::string svg = BoardToSvg(block.board, options, "fuzz.yaml");
    if (svg.find("</svg>") == std::string::npos) {
      fuzz::Fail("the drawing is not a whole SVG", svg);
    }
  } catch (const InputError&) {
  }
  return 0;
}
