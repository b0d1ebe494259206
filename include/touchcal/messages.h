// The length cap of error messages and the library's warning channel.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace touchcal {

// The longest error message: a longer one keeps its first
// kMaxErrorMessageBytes bytes and says how long it was, so that a message
// about a huge input (10^6 entries) stays readable and small. InputError
// applies it to its message, the tools to every message they print.
constexpr std::size_t kMaxErrorMessageBytes = 2000;
// text, cut to kMaxErrorMessageBytes as above (never inside a UTF-8
// character).
std::string CapMessageLength(const std::string& text);

// The library's warning channel: a problem that does not stop the work (an
// unknown key in a file of a newer minor format version, or in a
// calibration file). By default a warning is one line on stderr,
// "warning: <text>"; a handler replaces that (tests collect them). Returns
// the previous handler; an empty handler restores the default.
using WarningHandler = std::function<void(const std::string&)>;
WarningHandler SetWarningHandler(WarningHandler handler);
// Control characters are escaped and the length capped, as for errors.
void Warn(const std::string& message);

}  // namespace touchcal
