#include "touchcal/pipeline.h"

#include "touchcal/closed_form.h"
#include "touchcal/input_checks.h"

namespace touchcal {

namespace {

// The input checks' warnings go before the solver's.
void AddWarnings(const std::vector<std::string>& warnings, Calibration* cal) {
  std::vector<std::string> all = warnings;
  for (std::string& w : cal->warnings) all.push_back(std::move(w));
  cal->warnings = std::move(all);
}

}  // namespace

Calibration CalibrateObservations(const Observations& obs,
                                  const PipelineOptions& options) {
  // Degenerate data fail here with a message that says what to record,
  // rather than inside a solver.
  const std::vector<std::string> warnings =
      CheckObservations(obs, options.method);
  Calibration result;
  if (options.method != "refined") {
    result = SolveSeedMethod(obs, options.method);
  } else {
    const Calibration seed = SolveSeedMethod(obs, "closed-form");
    result = Refine(obs, seed, options.refine);
  }
  AddWarnings(warnings, &result);
  result.excluded_touches = obs.excluded_touches;
  return result;
}

Calibration CalibrateSession(const Session& session,
                             const PipelineOptions& options) {
  const Observations obs = Observe(session, options.observe);
  return CalibrateObservations(obs, options);
}

}  // namespace touchcal
