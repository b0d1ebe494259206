// A result that is not a finite number is a calibration failure naming the
// quantity (exit 4), never a file that touchcal's own readers refuse
// (issue 25, R10). The observations are simulated (no images) and then
// given a sigma that no session may hold (the session reader refuses it;
// the library API does not go through the reader).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

Observations Simulated() {
  std::mt19937 rng(7);
  SimTruth truth;
  return SimulateObservations(BuiltinScenario("paper-fixed-camera"), rng,
                              &truth);
}

// What CalibrateObservations throws, or what it returned written out.
std::string Outcome(const Observations& obs) {
  try {
    const Calibration c = CalibrateObservations(obs, PipelineOptions());
    return "no error; the result:\n" + CalibrationToYaml(c);
  } catch (const CalibrationError& e) {
    return e.what();
  }
}

TEST(ResultFinite, TinyTouchSigmaIsACalibrationError) {
  Observations obs = Simulated();
  obs.arms[0].touch_sigma = 1e-300;
  const std::string outcome = Outcome(obs);
  EXPECT_NE(outcome.find("is not a finite number"), std::string::npos)
      << outcome.substr(0, 2000);
  EXPECT_NE(outcome.find("nothing was written"), std::string::npos)
      << outcome.substr(0, 2000);
}

TEST(ResultFinite, ValidObservationsPass) {
  const Observations obs = Simulated();
  const Calibration c = CalibrateObservations(obs, PipelineOptions());
  EXPECT_NO_THROW(CheckResultFinite(c));
  Calibration bad = c;
  bad.variance_factor = std::nan("");
  EXPECT_THROW(CheckResultFinite(bad), CalibrationError);
  bad = c;
  ASSERT_TRUE(bad.transforms[0].covariance.has_value());
  (*bad.transforms[0].covariance)(2, 2) = 1e300;
  try {
    CheckResultFinite(bad);
    ADD_FAILURE() << "no error";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("covariance has a variance of 1e+300"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace touchcal
