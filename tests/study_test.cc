// The accuracy study engine: exact recovery without noise, consistent
// summaries, a finite positive bound, refined no worse than the paper's
// closed form, determinism, sweeps and formatting. Fixed seeds throughout.
#include "touchcal/study.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "touchcal/errors.h"
#include "touchcal/metrics.h"
#include "touchcal/refine.h"

namespace touchcal {
namespace {

double RmsOf(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x * x, ++n;
  return std::sqrt(s / n);
}

TEST(Study, MetricsOfTheBuiltinScenarios) {
  const auto fixed = StudyMetrics(BuiltinScenario("paper-fixed-camera"));
  ASSERT_EQ(fixed.size(), 3u);
  EXPECT_EQ(fixed[0].name, "PSM1<->PSM2 transfer");
  EXPECT_EQ(fixed[1].name, "camera<->PSM1 transfer");
  EXPECT_EQ(fixed[2].name, "camera<->PSM2 transfer");
  const auto ecm = StudyMetrics(BuiltinScenario("ecm-mounted"));
  ASSERT_EQ(ecm.size(), 5u);
  EXPECT_EQ(ecm[3].name, "hand-eye translation");
  EXPECT_EQ(ecm[4].unit, "deg");
  // The per-view camera chain's bound comes from the joint covariance.
  EXPECT_TRUE(ecm[1].has_crlb);
}

void ExpectNoiseFreeExact(const std::string& scenario_name, size_t methods) {
  StudyOptions options;
  options.seeds = 3;
  const StudyResult r = RunStudy(BuiltinScenario(scenario_name), options);
  EXPECT_EQ(r.methods.size(), methods);
  EXPECT_EQ(r.refined_not_converged, 0);
  for (const MethodMetricResult& row : r.rows) {
    EXPECT_EQ(row.failures, 0) << row.method << " " << row.metric;
    // Touches are rounded to 1 nm in the simulation: errors of ~1e-6 mm.
    EXPECT_LT(row.rms, 1e-4) << row.method << " " << row.metric;
    if (std::isfinite(row.crlb)) {
      // Declared sigmas are unchanged, so the bound is not zero.
      EXPECT_GT(row.crlb, 0.05) << row.metric;
      EXPECT_DOUBLE_EQ(row.efficiency, row.crlb / row.rms);
    }
  }
}

TEST(Study, NoiseFreeFixedCameraEveryMethodExact) {
  // closed-form, kabsch, mono, refined
  ExpectNoiseFreeExact("noise-free-fixed", 4);
}

TEST(Study, NoiseFreeArmMountedCameraEveryMethodExact) {
  ExpectNoiseFreeExact("noise-free-ecm", 11);  // + 7 OpenCV hand-eye methods
}

TEST(Study, PaperSetupSummariesConsistentAndBoundPositive) {
  StudyOptions options;
  options.seeds = 40;
  options.first_seed = 100;
  // The world of the closed form: depth read at its true scale. With the
  // depth scale estimated (the default), refined spends the depth's range
  // information on the scale and the closed form, which trusts the scale,
  // is better on the camera here (0.79 vs 0.49 mm); tests/
  // depth_scale_mc_test.cc checks the default in worlds with a scale error.
  options.refine.estimate_depth_scale = false;
  const StudyResult r =
      RunStudy(BuiltinScenario("paper-fixed-camera"), options);
  ASSERT_EQ(r.rows.size(), 4u * 3u);  // 4 methods x 3 metrics
  EXPECT_EQ(r.crlb_unavailable, 0);
  for (const StudyMetric& m : r.metrics) {
    const auto& crlb = r.crlb_per_seed.at(m.name);
    ASSERT_EQ(crlb.size(), 40u);
    for (double c : crlb) {
      EXPECT_TRUE(std::isfinite(c)) << m.name;
      EXPECT_GT(c, 0.0) << m.name;
      EXPECT_LT(c, 5.0) << m.name << " mm: sub-mm touches give a sub-mm bound";
    }
    const MethodMetricResult* refined = r.Find("refined", m.name);
    const MethodMetricResult* closed = r.Find("closed-form", m.name);
    ASSERT_NE(refined, nullptr);
    ASSERT_NE(closed, nullptr);
    EXPECT_DOUBLE_EQ(refined->ratio_to_refined, 1.0);
    for (const std::string& method : r.methods) {
      const MethodMetricResult* row = r.Find(method, m.name);
      ASSERT_NE(row, nullptr);
      EXPECT_EQ(row->trials, 40);
      EXPECT_NEAR(row->rms, RmsOf(r.errors.at(method).at(m.name)), 1e-12);
      EXPECT_NEAR(row->crlb, RmsOf(crlb), 1e-12);
      EXPECT_DOUBLE_EQ(row->efficiency, row->crlb / row->rms);
      EXPECT_DOUBLE_EQ(row->ratio_to_refined, row->rms / refined->rms);
    }
    // The claim of the refinement: no worse than the paper's closed form on
    // the same 40 sessions (11-14% better over 200 seeds,
    // docs/performance.md).
    EXPECT_LE(refined->rms, closed->rms) << m.name;
    // And near the bound: 40 seeds know an RMS to ~11% (1/sqrt(2*40)).
    EXPECT_GT(refined->efficiency, 0.75) << m.name;
    EXPECT_LT(refined->efficiency, 1.33) << m.name;
  }
}

// Largest relative difference between the per-seed errors of two studies,
// seed i of `a` against seed i + offset of `b`. Not bit-exact: the
// refinement's noise estimation goes through ceres::Covariance, whose block
// order follows heap addresses, so the last bits of a refined result depend
// on what ran before in the process.
double MaxRelativeDifference(const StudyResult& a, const StudyResult& b,
                             size_t offset) {
  double worst = 0;
  for (const auto& [method, metrics] : a.errors)
    for (const auto& [metric, errors] : metrics)
      for (size_t i = 0; i < errors.size(); ++i) {
        const double x = errors[i],
                     y = b.errors.at(method).at(metric).at(i + offset);
        if (std::isnan(x) || std::isnan(y)) {
          if (std::isnan(x) != std::isnan(y)) worst = 1;
          continue;
        }
        worst = std::max(worst, std::abs(x - y) / std::max(std::abs(y), 1e-12));
      }
  return worst;
}

TEST(Study, SameSeedsSameNumbersWhateverTheThreads) {
  StudyOptions options;
  options.seeds = 6;
  options.methods = {"closed-form", "opencv-park"};
  const Scenario s = BuiltinScenario("ecm-mounted");
  const StudyResult a = RunStudy(s, options);
  options.threads = 2;
  int calls = 0;
  options.progress = [&](int done, int total) {
    ++calls;
    EXPECT_LE(done, total);
  };
  const StudyResult b = RunStudy(s, options);
  EXPECT_EQ(calls, 6);
  ASSERT_EQ(a.methods, b.methods);
  EXPECT_EQ(a.methods.back(), "refined");  // always run: the reference
  // Bit-identical: every parameter block lives in one buffer in creation
  // order (problems/parameter_arena.h), so Ceres' address-ordered
  // covariance columns no longer follow the thread's heap. Before, a seed
  // solved on a worker thread differed by up to 2.1e-8 relative.
  EXPECT_EQ(MaxRelativeDifference(a, b, 0), 0.0);
  // Seed i is the same session in a study that starts elsewhere.
  options.first_seed = 4;
  options.seeds = 3;
  const StudyResult c = RunStudy(s, options);
  EXPECT_EQ(MaxRelativeDifference(c, a, 3), 0.0);  // threads = 2 vs 1
}

TEST(Study, ArmMountedRefinedHandEyeBeatsOpenCv) {
  // The same 20 sessions for every method; over 200 seeds refined is at
  // 0.62x OpenCV Park's RMS in translation and 0.78x in rotation
  // (docs/performance.md), so 20 seeds (RMS known to ~16%) leave a margin.
  StudyOptions options;
  options.seeds = 20;
  options.first_seed = 500;
  options.methods = {"opencv-park", "opencv-tsai"};
  const StudyResult r = RunStudy(BuiltinScenario("ecm-mounted"), options);
  for (const std::string m : {"hand-eye translation", "hand-eye rotation"}) {
    const double refined = r.Find("refined", m)->rms;
    EXPECT_LT(refined, r.Find("opencv-park", m)->rms) << m;
    EXPECT_LT(refined, r.Find("opencv-tsai", m)->rms) << m;
    EXPECT_GT(r.Find("refined", m)->efficiency, 0.7) << m;
  }
}

TEST(Study, InapplicableAndUnknownMethods) {
  StudyOptions options;
  options.seeds = 1;
  options.methods = {"opencv", "kabsch"};
  const StudyResult r =
      RunStudy(BuiltinScenario("paper-fixed-camera"), options);
  EXPECT_EQ(r.methods, (std::vector<std::string>{"kabsch", "refined"}));
  EXPECT_EQ(r.skipped_methods.size(), 7u);
  options.methods = {"bundle-adjustment"};
  EXPECT_THROW(RunStudy(BuiltinScenario("paper-fixed-camera"), options),
               InputError);
  options.methods = {};
  options.seeds = 0;
  EXPECT_THROW(RunStudy(BuiltinScenario("paper-fixed-camera"), options),
               InputError);
}

TEST(Study, SweepsChangeTheScenario) {
  const Scenario base = BuiltinScenario("paper-fixed-camera");
  const auto noise = MakeSweep(base, "touch-noise");
  ASSERT_EQ(noise.size(), 5u);
  EXPECT_EQ(noise[0].label, "0.3 mm");
  for (const SimArm& arm : noise[4].scenario.arms) {
    EXPECT_DOUBLE_EQ(arm.touch_noise, 2.0e-3);
    EXPECT_DOUBLE_EQ(arm.touch_sigma, 2.0e-3);
  }
  const auto dots = MakeSweep(base, "dots", {3, 16});
  ASSERT_EQ(dots.size(), 2u);
  EXPECT_EQ(dots[0].scenario.board.dots.size(), 3u);
  ASSERT_EQ(dots[1].scenario.board.dots.size(), 16u);
  EXPECT_NEAR(dots[1].scenario.board.dots[4].xyz.y(), 0.050, 1e-12);  // 90 deg
  const auto views =
      MakeSweep(BuiltinScenario("ecm-mounted"), "views", {2, 20});
  EXPECT_EQ(views[1].scenario.num_views, 20);
  const auto outlier = MakeSweep(base, "outlier", {0, 12});
  EXPECT_EQ(outlier[0].scenario.arms[0].outliers, 0);
  EXPECT_EQ(outlier[1].scenario.arms[0].outliers, 1);
  EXPECT_DOUBLE_EQ(outlier[1].scenario.arms[0].outlier_size, 12e-3);
  EXPECT_EQ(MakeSweep(base, "none").size(), 1u);
  EXPECT_THROW(MakeSweep(base, "lighting"), InputError);
  EXPECT_THROW(MakeSweep(base, "dots", {2}), InputError);
  EXPECT_THROW(MakeSweep(base, "views", {2.5}), InputError);

  // Less touch noise gives a smaller error and bound (a paired sweep).
  StudyOptions options;
  options.seeds = 20;
  options.methods = {"refined"};
  const StudyResult lo = RunStudy(noise[0].scenario, options);
  const StudyResult hi = RunStudy(noise[4].scenario, options);
  const std::string m = "PSM1<->PSM2 transfer";
  EXPECT_LT(lo.Find("refined", m)->rms, hi.Find("refined", m)->rms);
  EXPECT_LT(lo.Find("refined", m)->crlb, hi.Find("refined", m)->crlb);
}

TEST(Study, SplitSweepValue) {
  EXPECT_EQ(SplitSweepValue("0.25 mm"),
            std::make_pair(0.25, std::string("mm")));
  EXPECT_EQ(SplitSweepValue("12 dots"),
            std::make_pair(12.0, std::string("dots")));
  EXPECT_TRUE(std::isnan(SplitSweepValue("").first));
  EXPECT_EQ(SplitSweepValue("").second, "");
  EXPECT_TRUE(std::isnan(SplitSweepValue("big").first));
  EXPECT_EQ(SplitSweepValue("big").second, "big");
  // Every sweep's labels split into the value it was made from.
  for (const std::string sweep : {"touch-noise", "dots", "views", "outlier",
                                  "depth-scale", "misregistration"}) {
    for (const SweepPoint& p :
         MakeSweep(BuiltinScenario("paper-fixed-camera"), sweep)) {
      EXPECT_DOUBLE_EQ(SplitSweepValue(p.label).first, p.value) << p.label;
      EXPECT_FALSE(SplitSweepValue(p.label).second.empty()) << p.label;
    }
  }
}

// NEES by hand: a known perturbation [dt, r] in the convention of
// geometry.h (R_true = Exp(r) R_hat, t_true = t_hat + dt) against a
// covariance with a different sigma per axis and a correlation.
TEST(Study, TransformNeesHandCase) {
  const Rigid3 T_hat = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.3, -0.5, 1.1), Eigen::Vector3d(0.1, -0.2, 0.3));
  Vector6d delta;
  delta << 1e-3, -2e-3, 0.5e-3, 0.01, 0.0, -0.02;
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << 1e-6, 4e-6, 1e-6, 1e-4, 1e-4, 4e-4;
  // A translation correlation between x and y: rho = 0.5.
  cov(0, 1) = cov(1, 0) = 0.5 * 1e-3 * 2e-3;
  Calibration truth, est;
  TransformEstimate e{"board", "PSM1", T_hat, cov};
  est.Set(e);
  est.Set(TransformEstimate{"board", "PSM2", T_hat, std::nullopt});
  truth.Set(TransformEstimate{"board", "PSM1", Perturb(T_hat, delta), {}});
  truth.Set(TransformEstimate{"board", "PSM2", T_hat, {}});
  const auto nees = TransformNees(est, truth);
  ASSERT_EQ(nees.size(), 1u);  // PSM2 has no covariance
  ASSERT_EQ(nees.count("board<-PSM1"), 1u);
  // Translation: x = 1 sigma, y = -1 sigma, rho 0.5:
  //   (1 + 1 - 2 * 0.5 * 1 * (-1)) / (1 - 0.25) = 3 / 0.75 = 4; z: 0.25.
  // Rotation: 1 + 0 + 1 = 2.
  EXPECT_NEAR(nees.at("board<-PSM1"), 4 + 0.25 + 2, 1e-6);
  // A right-hand rotation perturbation would not give the same number.
  Rigid3 right = T_hat;
  right.q = Eigen::Quaterniond(T_hat.rotation() * ExpSO3(delta.tail<3>()));
  right.t += delta.head<3>();
  truth.Set(TransformEstimate{"board", "PSM1", right, {}});
  EXPECT_GT(std::abs(TransformNees(est, truth).at("board<-PSM1") - 6.25), 0.1);
}

// The depth sweeps set the scenario's depth errors and the study reports
// the refined NEES per transform. A 3 % scale bias moves the closed form
// (which takes the board plane from the depth) by millimetres; the refined
// figures depend on whether the joint problem models the scale (issue 16,
// solver side), so they are printed, not asserted here.
TEST(Study, DepthSweeps) {
  const Scenario base = BuiltinScenario("paper-fixed-camera");
  const auto scale = MakeSweep(base, "depth-scale");
  ASSERT_EQ(scale.size(), 6u);
  EXPECT_EQ(scale[3].label, "1.5 %");
  EXPECT_DOUBLE_EQ(scale[3].scenario.depth_scale_bias, 0.015);
  const auto mis = MakeSweep(base, "misregistration");
  ASSERT_EQ(mis.size(), 4u);
  EXPECT_EQ(mis[3].label, "2 px");
  EXPECT_NEAR(mis[3].scenario.depth_misregistration_px.norm(), 2.0, 1e-12);
  EXPECT_NEAR(mis[3].scenario.depth_misregistration_px.x(),
              mis[3].scenario.depth_misregistration_px.y(), 1e-12);
  EXPECT_THROW(MakeSweep(base, "depth-scale", {12}), InputError);
  EXPECT_THROW(MakeSweep(base, "misregistration", {-1}), InputError);

  StudyOptions options;
  options.seeds = 20;
  options.threads = 2;
  options.methods = {"closed-form", "refined"};
  const StudyResult lo = RunStudy(scale[0].scenario, options);
  const StudyResult hi = RunStudy(scale[5].scenario, options);
  ASSERT_EQ(lo.refined_nees.size(), 4u);  // board<-PSM1/PSM2/ECM/camera
  ASSERT_EQ(lo.refined_nees.count("board<-camera"), 1u);
  for (const auto& [name, per_seed] : lo.refined_nees_per_seed)
    EXPECT_EQ(per_seed.size(), 20u) << name;
  const std::string m = "camera<->PSM1 transfer";
  std::printf(
      "depth scale 0 %%: refined %.3f mm, closed form %.3f mm, "
      "mean NEES %.2f; 3 %%: refined %.3f mm, closed form %.3f mm, "
      "mean NEES %.2f\n",
      lo.Find("refined", m)->rms, lo.Find("closed-form", m)->rms,
      lo.refined_mean_nees, hi.Find("refined", m)->rms,
      hi.Find("closed-form", m)->rms, hi.refined_mean_nees);
  // Bias-free: an honest covariance (6 ideal; 20 seeds x 4 transforms).
  EXPECT_GT(lo.refined_mean_nees, 3);
  EXPECT_LT(lo.refined_mean_nees, 9);
  EXPECT_GT(hi.Find("closed-form", m)->rms, 3 * lo.Find("closed-form", m)->rms);
  for (const auto& [name, value] : hi.refined_nees)
    EXPECT_TRUE(std::isfinite(value)) << name;
  // The table shows the NEES of every sweep point.
  std::vector<StudyResult> results = {lo, hi};
  results[0].sweep = results[1].sweep = "depth-scale";
  results[0].sweep_value = scale[0].label;
  results[1].sweep_value = scale[5].label;
  const std::string md = FormatStudy(results, "markdown");
  EXPECT_NE(md.find("refined NEES per transform"), std::string::npos) << md;
  EXPECT_NE(md.find("| 3 % |"), std::string::npos) << md;
}

TEST(Study, Formats) {
  StudyOptions options;
  options.seeds = 2;
  std::vector<StudyResult> results;
  results.push_back(RunStudy(BuiltinScenario("paper-fixed-camera"), options));
  for (const SweepPoint& p :
       MakeSweep(BuiltinScenario("paper-fixed-camera"), "outlier", {0, 8})) {
    StudyResult r = RunStudy(p.scenario, options);
    r.sweep = "outlier";
    r.sweep_value = p.label;
    results.push_back(r);
  }
  const std::string csv = FormatStudy(results, "csv");
  std::istringstream is(csv);
  int lines = 0;
  for (std::string line; std::getline(is, line);) ++lines;
  EXPECT_EQ(lines, 1 + 3 * 12);  // header + (4 methods x 3 metrics) per result
  // The sweep value is a number, its unit a column of its own.
  EXPECT_EQ(csv.rfind("scenario,sweep,value,value_unit,seeds,", 0), 0u) << csv;
  EXPECT_NE(csv.find(",mean_seconds,refined_mean_nees\n"), std::string::npos);
  EXPECT_NE(csv.find(",outlier,8,mm,2,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",outlier,0,mm,2,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("paper-fixed-camera,none,,,2,"), std::string::npos) << csv;
  EXPECT_EQ(csv.find("mm\","), std::string::npos) << csv;
  const std::string md = FormatStudy(results, "markdown");
  EXPECT_NE(md.find("| metric | method | RMS | CRLB |"), std::string::npos);
  EXPECT_NE(md.find("| outlier |"), std::string::npos);  // the pivoted sweep
  EXPECT_NE(md.find("| 8 mm |"), std::string::npos);
  EXPECT_FALSE(FormatStudy(results, "table").empty());
  EXPECT_THROW(FormatStudy(results, "html"), InputError);
  // The plot: the sweep's points only, a panel per metric.
  const std::string svg = StudySweepSvg(results);
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find("PSM1&lt;-&gt;PSM2 transfer (mm)"), std::string::npos);
  EXPECT_NE(svg.find("camera&lt;-&gt;PSM2 transfer (mm)"), std::string::npos);
  EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos);  // the CRLB
  EXPECT_NE(svg.find(">outlier (mm)<"), std::string::npos) << svg;
  EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
  EXPECT_THROW(StudySweepSvg({results[0]}), InputError);  // no sweep
}

// The Jacobians of MountedCameraArmCovariance against central differences
// of the chain T_camera_arm = (T_board_mount * tip * X)^-1 * T_board_arm on
// the box-plus of each input (geometry.h), with a full (correlated) joint
// covariance.
TEST(Study, MountedCameraArmCovarianceMatchesNumericJacobian) {
  const Rigid3 bm = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.3, -1.2, 0.4), Eigen::Vector3d(0.02, 0.21, 0.24));
  const Rigid3 tip = Rigid3::FromRotationVector(
      Eigen::Vector3d(-0.5, 0.2, 2.1), Eigen::Vector3d(0.05, -0.03, 0.18));
  const Rigid3 x =
      Rigid3::FromRotationVector(Eigen::Vector3d(0.01, -0.02, 0.6),
                                 Eigen::Vector3d(-0.0025, 0.0008, 0.008));
  const Rigid3 ba = Rigid3::FromRotationVector(
      Eigen::Vector3d(0.35, -0.42, 2.05), Eigen::Vector3d(0.17, -0.11, 0.13));
  auto chain = [&](const Rigid3& m, const Rigid3& e, const Rigid3& a) {
    return (m * tip * e).inverse() * a;
  };
  const Rigid3 nominal = chain(bm, x, ba);
  Eigen::Matrix<double, 6, 18> J;
  const double h = 1e-6;
  for (int k = 0; k < 18; ++k) {
    Vector6d d = Vector6d::Zero();
    d[k % 6] = h;
    Rigid3 in[3] = {bm, x, ba}, lo[3] = {bm, x, ba};
    in[k / 6] = Perturb(in[k / 6], d);
    lo[k / 6] = Perturb(lo[k / 6], -d);
    J.col(k) = (BoxMinus(chain(in[0], in[1], in[2]), nominal) -
                BoxMinus(chain(lo[0], lo[1], lo[2]), nominal)) /
               (2 * h);
  }
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd A(18, 18);
  for (int i = 0; i < 18; ++i)
    for (int j = 0; j < 18; ++j) A(i, j) = n01(rng);
  Eigen::VectorXd scale(18);
  for (int k = 0; k < 18; ++k) scale[k] = k % 6 < 3 ? 1e-4 : 1e-3;  // m, rad
  const Eigen::MatrixXd joint =
      scale.asDiagonal() * (A * A.transpose() / 18.0) * scale.asDiagonal();
  const Matrix6d numeric = J * joint * J.transpose();
  const Matrix6d analytic = MountedCameraArmCovariance(bm, tip, x, ba, joint);
  EXPECT_LT((analytic - numeric).norm(), 1e-6 * numeric.norm())
      << analytic << "\n\n"
      << numeric;
  EXPECT_THROW(
      MountedCameraArmCovariance(bm, tip, x, ba, joint.topLeftCorner(12, 12)),
      InputError);
}

// The refinement's joint covariance holds the transforms' own covariances on
// its diagonal and the cross-covariances the relative transforms use.
TEST(Study, JointCovarianceConsistentWithTheTransforms) {
  std::mt19937 rng(11);
  SimTruth truth;
  const Scenario s = BuiltinScenario("ecm-mounted");
  const Observations obs = SimulateObservations(s, rng, &truth);
  const Calibration c = Refine(obs, truth.truth, RefineOptions{});
  ASSERT_TRUE(c.joint_covariance);
  const PoseJointCovariance& joint = *c.joint_covariance;
  EXPECT_EQ(joint.covariance.rows(), 6 * static_cast<int>(joint.poses.size()));
  for (const auto& [parent, child] :
       {std::pair<std::string, std::string>{"board", "PSM1"},
        {"board", "ECM"},
        {"ECM_tip", "camera"}}) {
    const TransformEstimate* t = c.Find(parent, child);
    ASSERT_TRUE(t && t->covariance) << parent << "<-" << child;
    const auto block = joint.Of({{parent, child}});
    ASSERT_TRUE(block) << parent << "<-" << child;
    EXPECT_LT((*block - *t->covariance).norm(), 1e-12 * t->covariance->norm());
  }
  EXPECT_FALSE(joint.Of({{"board", "camera"}}));
  // PSM1 <- PSM2 = T_board_PSM1^-1 * T_board_PSM2 from the joint 12x12.
  const auto both = joint.Of({{"board", "PSM1"}, {"board", "PSM2"}});
  ASSERT_TRUE(both);
  const Rigid3 b1 = c.Find("board", "PSM1")->T_parent_child;
  const Rigid3 b2 = c.Find("board", "PSM2")->T_parent_child;
  Matrix6d J1, J2;
  ComposeJacobians(b1.inverse(), b2, &J1, &J2);
  Eigen::Matrix<double, 6, 12> J;
  J << J1 * InverseJacobian(b1), J2;
  const Matrix6d rel = J * *both * J.transpose();
  const TransformEstimate* r = nullptr;
  for (const auto& t : c.relative_transforms)
    if (t.parent == "PSM1" && t.child == "PSM2") r = &t;
  ASSERT_TRUE(r && r->covariance);
  EXPECT_LT((rel - *r->covariance).norm(), 1e-9 * r->covariance->norm());
}

// End to end: the camera<->PSM transfer of an arm-mounted camera now has a
// bound, and the refined result attains it (200 seeds: 0.9-1.1,
// docs/performance.md; 30 seeds know an RMS to ~13 %).
TEST(Study, ArmMountedCameraArmTransferHasABound) {
  StudyOptions options;
  options.seeds = 30;
  options.first_seed = 700;
  options.methods = {"refined"};
  options.threads = 2;
  const StudyResult r = RunStudy(BuiltinScenario("ecm-mounted"), options);
  EXPECT_EQ(r.crlb_unavailable, 0);
  for (const std::string m :
       {"camera<->PSM1 transfer", "camera<->PSM2 transfer"}) {
    const MethodMetricResult* row = r.Find("refined", m);
    ASSERT_TRUE(row) << m;
    for (double b : r.crlb_per_seed.at(m)) EXPECT_TRUE(std::isfinite(b)) << m;
    EXPECT_GT(row->crlb, 0.1) << m;  // mm
    std::cout << m << ": refined " << row->rms << " mm, CRLB " << row->crlb
              << " mm, efficiency " << row->efficiency << "\n";
    EXPECT_GT(row->efficiency, 0.75) << m;
    EXPECT_LT(row->efficiency, 1.3) << m;
  }
}

TEST(Study, StereoBaselineSweep) {
  const Scenario base = BuiltinScenario("endoscope-ecm");
  const auto points = MakeSweep(base, "stereo-baseline");
  ASSERT_EQ(points.size(), 6u);
  EXPECT_EQ(points[0].label, "3 mm");
  EXPECT_EQ(points[5].label, "50 mm");
  const StereoPartner& declared = *base.camera.right;
  for (const SweepPoint& p : points) {
    const StereoPartner& right = *p.scenario.camera.right;
    EXPECT_NEAR(right.T_left_right.t.norm(), p.value * 1e-3, 1e-12);
    EXPECT_LT((right.T_left_right.t.normalized() -
               declared.T_left_right.t.normalized())
                  .norm(),
              1e-12);
    // Toed in by the change of the vergence angle; ~none at 5 mm (the base's
    // baseline is 5.001 mm).
    const double toe_in = std::atan(p.value * 1e-3 / base.camera_distance) -
                          std::atan(declared.Baseline() / base.camera_distance);
    EXPECT_NEAR(RotationError(right.T_left_right, declared.T_left_right),
                std::abs(toe_in), 1e-9);
    if (p.value == 5) {
      EXPECT_LT(RotationError(right.T_left_right, declared.T_left_right), 2e-5);
    }
    // The right eye turns towards the left one's optical axis: its z axis
    // gains a component against the baseline for b > b0.
    const Eigen::Vector3d z = right.T_left_right.rotation().col(2);
    const Eigen::Vector3d z0 = declared.T_left_right.rotation().col(2);
    if (p.value > 5) {
      EXPECT_LT((z - z0).dot(declared.T_left_right.t), 0);
    }
    EXPECT_EQ(*right.covariance, *declared.covariance);
  }
  auto field_of = [](const Scenario& s, const std::vector<double>& values) {
    try {
      MakeSweep(s, "stereo-baseline", values);
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(field_of(base, {0}), "sweep");
  EXPECT_EQ(field_of(base, {-5}), "sweep");
  EXPECT_EQ(field_of(base, {250}), "sweep");
  EXPECT_EQ(field_of(base, {200}), "(no error)");
  EXPECT_EQ(field_of(BuiltinScenario("ecm-mounted"), {}), "sweep");  // mono
  EXPECT_EQ(field_of(BuiltinScenario("paper-fixed-camera"), {5}), "sweep");
}

}  // namespace
}  // namespace touchcal
