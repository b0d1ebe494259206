#include "touchcal/errors.h"

#include <cstdio>

namespace touchcal {

std::string EscapeControlCharacters(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    switch (c) {
      case '\0':
        out += "\\0";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\x%02x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out;
}

InputError::InputError(std::string file, std::string field,
                       const std::string& message)
    : std::runtime_error(EscapeControlCharacters(
          file + ": " + (field.empty() ? "" : field + ": ") + message)),
      file_(std::move(file)),
      field_(std::move(field)) {}

}  // namespace touchcal
