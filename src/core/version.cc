#include "touchcal/version.h"

#ifndef TOUCHCAL_VERSION
#define TOUCHCAL_VERSION "unknown"
#endif
#ifndef TOUCHCAL_GIT_COMMIT
#define TOUCHCAL_GIT_COMMIT "unknown"
#endif

namespace touchcal {

std::string ProjectVersion() { return TOUCHCAL_VERSION; }
std::string GitCommit() { return TOUCHCAL_GIT_COMMIT; }
std::string VersionString() { return ProjectVersion() + " (" + GitCommit() + ")"; }

}  // namespace touchcal
