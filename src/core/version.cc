#include "touchcal/version.h"

#include "touchcal_version_config.h"  // generated: cmake/version_config.h.in

namespace touchcal {

std::string Version() { return TOUCHCAL_VERSION; }

std::string GitCommit() { return TOUCHCAL_GIT_COMMIT; }

std::string VersionString() { return Version() + " (" + GitCommit() + ")"; }

}  // namespace touchcal
