// The project version (CMake's project(touchcal VERSION ...)) and the git
// commit the build was configured from.
#pragma once

#include <string>

namespace touchcal {

std::string ProjectVersion();  // "0.2.0"
std::string GitCommit();       // "abc1234", or "unknown" outside a git checkout
std::string VersionString();   // "0.2.0 (abc1234)"

}  // namespace touchcal
