#include "touchcal/pipeline.h"

#include "touchcal/closed_form.h"

namespace touchcal {

Calibration CalibrateObservations(const Observations& obs,
                                  const PipelineOptions& options) {
  if (options.method != "refined") return SolveSeedMethod(obs, options.method);
  const Calibration seed = SolveSeedMethod(obs, "closed-form");
  return Refine(obs, seed, options.refine);
}

Calibration CalibrateSession(const Session& session,
                             const PipelineOptions& options) {
  const Observations obs = Observe(session, options.observe);
  return CalibrateObservations(obs, options);
}

}  // namespace touchcal
