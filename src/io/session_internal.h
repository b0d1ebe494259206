// Shared by the session parser (session.cc), the writer
// (session_writer.cc) and the image reader (session_images.cc).
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "src/io/yaml_io.h"
#include "touchcal/session.h"

namespace touchcal::session_internal {

// The session.yaml a session was read from, for error messages, or
// "<in-memory session>" for a session built in memory.
std::string SessionFile(const Session& session);

// The plausible range of a 1-sigma (docs/session-format.md, "Numbers"):
// outside it a value is a unit mistake or a typo, and a sigma near 0 or
// huge gives weights that overflow (a touch_sigma of 1e-300 makes every
// touch weigh 1e600) and a result of NaN.
struct SigmaRange {
  double min;
  double max;
  const char* unit;
};
constexpr SigmaRange kTouchSigma{1e-6, 0.1, "m"};
constexpr SigmaRange kToleranceSigma{1e-7, 0.01, "m"};
constexpr SigmaRange kCornerSigma{1e-3, 100.0, "px"};
constexpr SigmaRange kSubpixelSigma{1e-3, 10.0, "px"};
constexpr SigmaRange kPoseSigmaTranslation{1e-6, 1.0, "m"};
constexpr SigmaRange kPoseSigmaRotation{1e-6, 1.0, "rad"};

// An InputError at node unless min <= value <= max (value already known
// to be positive and finite); a length above its range in metres is
// named as millimetres.
void CheckSigma(const yaml_io::Reader& r, const YAML::Node& node,
                const std::string& field, double value,
                const SigmaRange& range);

}  // namespace touchcal::session_internal
