// Every method on every bundled dataset, against its ground truth. It
// prints the numbers of docs/accuracy.md's dataset tables, which
// scripts/update-accuracy-docs writes from compare-calibrations (the same
// computation; tests/accuracy_docs_test.cc keeps the doc current).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "touchcal/calibration.h"
#include "touchcal/closed_form.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/refine.h"
#include "touchcal/session.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

struct Row {
  std::string method;
  double worst_mm = 0, worst_deg = 0;  // over the transforms
  double psm12_rms_mm = 0;
};

Row Evaluate(const Calibration& est, const Calibration& truth, const std::string& label) {
  Row row;
  row.method = est.method;
  for (const auto& t : truth.transforms) {
    const TransformEstimate* e = est.Find(t.parent, t.child);
    if (!e) continue;
    const double mm = TranslationError(e->T_parent_child, t.T_parent_child) * 1e3;
    const double deg = RotationError(e->T_parent_child, t.T_parent_child) * 180 / M_PI;
    std::printf("  %-12s %-10s %-8s <- %-8s %8.3f mm %8.3f deg\n", label.c_str(),
                est.method.c_str(), t.parent.c_str(), t.child.c_str(), mm, deg);
    row.worst_mm = std::max(row.worst_mm, mm);
    row.worst_deg = std::max(row.worst_deg, deg);
  }
  const auto ws = WorkspacePoints();
  row.psm12_rms_mm =
      PointTransferError(RelativeTransform(est, "PSM1", "PSM2"),
                         RelativeTransform(truth, "PSM1", "PSM2"),
                         RelativeTransform(truth, "PSM2", "board"), ws)
          .rms *
      1e3;
  std::printf("  %-12s %-10s PSM1<->PSM2 workspace point transfer RMS %.3f mm\n", label.c_str(),
              est.method.c_str(), row.psm12_rms_mm);
  return row;
}

TEST(BundledDatasets, EveryMethodAgainstTruth) {
  const fs::path root = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";
  int sessions = 0;
  for (const std::string name : {"paper-fixed-camera", "ecm-mounted", "hard"}) {
    const fs::path dir = root / name;
    ASSERT_TRUE(fs::exists(dir / "session.yaml")) << dir;
    const Session session = LoadSession(dir);
    const Calibration truth = LoadCalibration(dir / "ground_truth.yaml");
    const Observations obs = Observe(session);
    std::vector<std::string> methods = AvailableSeedMethods(obs);
    methods.push_back("refined");
    std::map<std::string, Row> rows;
    for (const auto& method : methods) {
      PipelineOptions options;
      options.method = ParseMethod(method);
      const Calibration est = CalibrateObservations(obs, options);
      rows[method] = Evaluate(est, truth, name);
    }
    // Plausibility bounds far outside the noise (a broken method is off by
    // centimetres): touchcal's own methods within 10 mm / 3 deg on every
    // transform. The OpenCV baselines are printed, not bounded: Andreff and
    // Li are known to be weak in translation on few, similar views.
    for (const auto& [method, row] : rows) {
      if (method.rfind("opencv-", 0) == 0) continue;
      EXPECT_LT(row.worst_mm, 10.0) << name << " " << method;
      EXPECT_LT(row.worst_deg, 3.0) << name << " " << method;
    }
    // The refined PSM1<->PSM2 transfer is at least as good as the closed
    // form's up to 0.2 mm (a single session is one noisy draw).
    EXPECT_LT(rows["refined"].psm12_rms_mm, rows["closed-form"].psm12_rms_mm + 0.2) << name;
    ++sessions;
  }
  EXPECT_EQ(sessions, 3);
}

}  // namespace
}  // namespace touchcal
