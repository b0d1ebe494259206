// The flow from session to result, in one place:
// load -> observe -> seed (closed form) -> build problem -> solve ->
// covariance -> result.
#pragma once

#include <filesystem>
#include <string>

#include "touchcal/calibration.h"
#include "touchcal/methods.h"
#include "touchcal/observations.h"
#include "touchcal/refine.h"

namespace touchcal {

struct PipelineOptions {
  Method method = Method::kRefined;  // or any seed method (methods.h)
  ObserveOptions observe;
  RefineOptions refine;
};

// The whole flow; the result states the session's fingerprint, the
// touchcal version, and (for every method) its residuals under the one
// residual model (residuals.h).
Calibration CalibrateSession(const Session& session,
                             const PipelineOptions& options = {});
// Is calibration (read from calibration_file) a result of this session?
// Compares Calibration::session_fingerprint with SessionFingerprint(session).
// A mismatch is an InputError naming both files and both fingerprints
// (exit 3) unless force, when it comes back as a warning; a calibration that
// states no fingerprint (written by an older touchcal or by hand) comes back
// as a warning too. Empty when they match.
std::string CheckSessionFingerprint(const Session& session,
                                    const Calibration& calibration,
                                    const std::string& calibration_file,
                                    bool force);

// CalibrationError naming the first quantity of a result that is not a
// finite number (a transform, a covariance, a depth scale, the variance
// factor, a residual group's rms or chi^2, a dot correction, an arm-pose
// error) or a covariance its reader would refuse (a variance above 100 m^2
// or rad^2): such a result is never written (exit 4; docs/tools.md).
// CalibrateObservations checks every result it returns.
void CheckResultFinite(const Calibration& calibration);

Calibration CalibrateObservations(const Observations& obs,
                                  const PipelineOptions& options = {});

}  // namespace touchcal
