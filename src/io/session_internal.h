// Shared by the session parser (session.cc), the writer
// (session_writer.cc) and the image reader (session_images.cc).
#pragma once

#include <string>

#include "touchcal/session.h"

namespace touchcal::session_internal {

// The session.yaml a session was read from, for error messages, or
// "<in-memory session>" for a session built in memory.
std::string SessionFile(const Session& session);

}  // namespace touchcal::session_internal
