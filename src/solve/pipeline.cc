#include "touchcal/pipeline.h"

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/input_checks.h"
#include "touchcal/residuals.h"
#include "touchcal/version.h"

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
      CheckObservations(obs, MethodName(options.method));
  Calibration result;
  if (options.method != Method::kRefined) {
    result = SolveSeedMethod(obs, options.method);
    // The same residuals as a refined result's: the one model at this
    // method's transforms, under the declared noise.
    const ResidualSet set = EvaluateResiduals(obs, result, options.refine);
    result.residuals = set.groups;
    result.outliers = set.outliers;
    result.variance_factor = set.variance_factor;
  } else {
    const Calibration seed = SolveSeedMethod(obs, Method::kClosedForm);
    result = Refine(obs, seed, options.refine);
  }
  AddWarnings(warnings, &result);
  result.touchcal_version = VersionString();
  result.excluded_touches = obs.excluded_touches;
  CheckResultFinite(result);  // never a result its readers refuse
  return result;
}

std::string CheckSessionFingerprint(const Session& session,
                                    const Calibration& calibration,
                                    const std::string& calibration_file,
                                    bool force) {
  const std::string session_path =
      session.dir.empty() ? "(session)" : session.dir.string();
  if (calibration.session_fingerprint.empty())
    return calibration_file +
           " states no session fingerprint (an older or hand-written file): "
           "it cannot be checked that it was computed from " +
           session_path;
  const std::string mine = SessionFingerprint(session);
  if (calibration.session_fingerprint == mine) return "";
  const std::string what = calibration_file +
                           " was computed from another session (fingerprint " +
                           calibration.session_fingerprint + "), not from " +
                           session_path + " (fingerprint " + mine + ")";
  if (!force)
    throw InputError(
        calibration_file, "session_fingerprint",
        what +
            "; judge a calibration on its own session, or pass --force to "
            "compare it anyway");
  return what + "; compared anyway (--force)";
}

Calibration CalibrateSession(const Session& session,
                             const PipelineOptions& options) {
  const Observations obs = Observe(session, options.observe);
  Calibration result = CalibrateObservations(obs, options);
  result.session_fingerprint = SessionFingerprint(session);
  return result;
}

}  // namespace touchcal
