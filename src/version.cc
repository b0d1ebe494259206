// include/touchcal/version.h. TOUCHCAL_VERSION and TOUCHCAL_GIT_COMMIT are
// compile definitions of this file only (CMakeLists.txt), so a new commit
// rebuilds one file.
#include "touchcal/version.h"

#ifndef TOUCHCAL_VERSION
#error "TOUCHCAL_VERSION must be defined by the build (CMakeLists.txt)"
#endif
#ifndef TOUCHCAL_GIT_COMMIT
#define TOUCHCAL_GIT_COMMIT "unknown"
#endif

namespace touchcal {

std::string VersionString() {
  return std::string(TOUCHCAL_VERSION) + " (" + TOUCHCAL_GIT_COMMIT + ")";
}

}  // namespace touchcal
