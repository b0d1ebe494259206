#include "touchcal/errors.h"

#include <cstdio>
#include <iostream>
#include <mutex>

#include "touchcal/messages.h"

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

std::string CapMessageLength(const std::string& text) {
  if (text.size() <= kMaxErrorMessageBytes) return text;
  size_t n = kMaxErrorMessageBytes;
  // Back up over UTF-8 continuation bytes to a character boundary.
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  return text.substr(0, n) +
         "... (message cut: " + std::to_string(text.size()) + " bytes in all)";
}

namespace {

std::mutex warning_mutex;
WarningHandler& Handler() {
  static WarningHandler handler;
  return handler;
}

}  // namespace

WarningHandler SetWarningHandler(WarningHandler handler) {
  std::lock_guard<std::mutex> lock(warning_mutex);
  WarningHandler previous = std::move(Handler());
  Handler() = std::move(handler);
  return previous;
}

void Warn(const std::string& message) {
  const std::string line = CapMessageLength(EscapeControlCharacters(message));
  WarningHandler handler;
  {
    std::lock_guard<std::mutex> lock(warning_mutex);
    handler = Handler();
  }
  if (handler) {
    handler(line);
  } else {
    std::cerr << "warning: " << line << std::endl;
  }
}

InputError::InputError(std::string file, std::string field,
                       const std::string& message)
    : std::runtime_error(CapMessageLength(EscapeControlCharacters(
          file + ": " + (field.empty() ? "" : field + ": ") + message))),
      file_(std::move(file)),
      field_(std::move(field)) {}

}  // namespace touchcal
