// The version of touchcal: the project version of CMakeLists.txt
// (project(touchcal VERSION ...)) and the git commit the build was
// configured from ("unknown" outside a git checkout). Tools print it for
// --version; calibration files can record it.
#pragma once

#include <string>

namespace touchcal {

// "0.1.0": the project version.
std::string Version();

// "c3eaba9": git rev-parse --short HEAD at configure time, or "unknown".
std::string GitCommit();

// "0.1.0 (c3eaba9)".
std::string VersionString();

}  // namespace touchcal
