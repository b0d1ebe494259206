// Human-readable summary of a calibration (mm and degrees).
#pragma once

#include <string>

#include "touchcal/calibration.h"

namespace touchcal {

std::string FormatSummary(const Calibration& calibration);

// The camera's depth scale in words, e.g. "depth reads 1.7 % long (±0.2 %)",
// with advice when it is large (|s| > 1 % and > 3 sigma); "" when the
// calibration states no depth scale.
std::string FormatDepthScale(const Calibration& calibration);

}  // namespace touchcal
