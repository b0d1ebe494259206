// Human-readable summary of a calibration (mm and degrees).
#pragma once

#include <string>

#include "touchcal/calibration.h"

namespace touchcal {

std::string FormatSummary(const Calibration& calibration);

}  // namespace touchcal
