// The touchcal version: the CMake project version and the git commit the
// build was configured at.
#pragma once

#include <string>

namespace touchcal {

// "0.1.0 (abc1234)": PROJECT_VERSION and `git rev-parse --short HEAD` at
// configure time ("unknown" outside a git checkout or without git).
std::string VersionString();

}  // namespace touchcal
