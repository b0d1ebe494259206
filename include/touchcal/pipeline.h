// The flow from session to result, in one place:
// load -> observe -> seed (closed form) -> build problem -> solve ->
// covariance -> result.
#pragma once

#include <filesystem>
#include <string>

#include "touchcal/calibration.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"

namespace touchcal {

struct PipelineOptions {
  std::string method = "refined";  // or any seed method
  ObserveOptions observe;
  RefineOptions refine;
};

Calibration CalibrateSession(const Session& session,
                             const PipelineOptions& options = {});
Calibration CalibrateObservations(const Observations& obs,
                                  const PipelineOptions& options = {});

}  // namespace touchcal
