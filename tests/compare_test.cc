// compare-calibrations: the engine on every bundled dataset (numbers checked
// against independent computations and the calibration file), the output
// formats parsed back, the tool's command line, and a Monte-Carlo check that
// the predicted sigmas match the observed errors.
#include "touchcal/compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>

#include "tests/test_util.h"
#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/metrics.h"
#include "touchcal/pipeline.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kDatasets = {"paper-fixed-camera", "ecm-mounted",
                                            "hard"};

fs::path DatasetDir(const std::string& name) {
  return fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name;
}

// Observations and the comparison of each dataset, computed once.
struct DatasetRun {
  Session session;
  Observations obs;
  Calibration truth;
  CompareResult result;
};

const DatasetRun& Dataset(const std::string& name) {
  static std::map<std::string, std::unique_ptr<DatasetRun>> cache;
  auto& slot = cache[name];
  if (!slot) {
    slot = std::make_unique<DatasetRun>();
    slot->session = LoadSession(DatasetDir(name));
    slot->obs = Observe(slot->session);
    slot->truth = LoadCalibration(DatasetDir(name) / "ground_truth.yaml");
    CompareOptions options;
    options.truth = slot->truth;
    options.draws = 300;  // predicted max/std: 300 draws suffice for tests
    slot->result = CompareCalibrations(slot->obs, options);
    slot->result.session_name = name;
  }
  return *slot;
}

const Calibration& CalibrationOf(const CompareResult& r,
                                 const std::string& source) {
  for (const auto& [s, c] : r.calibrations)
    if (s == source) return c;
  throw std::runtime_error("no source " + source);
}

double Value(const CompareResult& r, const std::string& section,
             const std::string& source, const std::string& item,
             const std::string& quantity) {
  const CompareRow* row = r.Find(section, source, item, quantity);
  if (!row) {
    ADD_FAILURE() << "missing row " << section << "/" << source << "/" << item
                  << "/" << quantity;
    return std::nan("");
  }
  return row->value;
}

// A minimal RFC 4180 reader: lines of cells.
std::vector<std::vector<std::string>> ParseCsv(const std::string& csv) {
  std::vector<std::vector<std::string>> lines;
  std::vector<std::string> cur;
  std::string cell;
  bool quoted = false;
  for (size_t i = 0; i < csv.size(); ++i) {
    const char c = csv[i];
    if (quoted) {
      if (c == '"' && i + 1 < csv.size() && csv[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cur.push_back(cell);
      cell.clear();
    } else if (c == '\n') {
      cur.push_back(cell);
      cell.clear();
      lines.push_back(cur);
      cur.clear();
    } else {
      cell += c;
    }
  }
  return lines;
}

class CompareDatasets : public ::testing::TestWithParam<std::string> {};

TEST_P(CompareDatasets, MethodsAndTransformErrorsMatchIndependentComputation) {
  const DatasetRun& run = Dataset(GetParam());
  const CompareResult& r = run.result;
  std::vector<std::string> expected = {"closed-form", "kabsch", "refined"};
  if (GetParam() == "ecm-mounted")
    expected = {"closed-form", "kabsch", "opencv-park", "refined"};
  EXPECT_EQ(r.sources, expected);
  for (const auto& [source, cal] : r.calibrations) {
    for (const auto& t : cal.transforms) {
      const auto* tt = run.truth.Find(t.parent, t.child);
      ASSERT_NE(tt, nullptr);
      const std::string item = t.parent + "<-" + t.child;
      // Tolerance: the same double computation, mm.
      EXPECT_NEAR(Value(r, "transform-error", source, item, "translation"),
                  TranslationError(t.T_parent_child, tt->T_parent_child) * 1e3,
                  1e-9);
      EXPECT_NEAR(
          Value(r, "transform-error", source, item, "rotation"),
          RotationError(t.T_parent_child, tt->T_parent_child) * 180 / M_PI,
          1e-9);
      const CompareRow* row =
          r.Find("transform-error", source, item, "translation");
      if (source == "refined") {
        ASSERT_TRUE(t.covariance.has_value()) << item;
        EXPECT_NEAR(
            row->predicted,
            std::sqrt(t.covariance->topLeftCorner<3, 3>().trace()) * 1e3, 1e-9);
      } else {
        EXPECT_TRUE(std::isnan(row->predicted))
            << source << " has no covariance";
      }
    }
  }
  // The refined numbers agree with the docs' table (docs/accuracy.md),
  // which the datasets test prints: board<-PSM1 of paper-fixed-camera.
  if (GetParam() == "paper-fixed-camera")
    EXPECT_NEAR(
        Value(r, "transform-error", "refined", "board<-PSM1", "translation"),
        1.19, 0.02);
}

TEST_P(CompareDatasets, ResidualsMatchTheRefinementsOwnStatistics) {
  const DatasetRun& run = Dataset(GetParam());
  const Calibration& refined = CalibrationOf(run.result, "refined");
  const ResidualSet set = EvaluateResiduals(run.obs, refined);
  ASSERT_FALSE(refined.residuals.empty());
  // With a camera on an arm the refinement also estimates a per-view error
  // of the recorded tip poses (and the pixel sigma), which the file does not
  // store: the camera residuals here are those of the file applied with the
  // recorded poses, so only the touches can match.
  const bool carried = !run.obs.camera->IsFixed();
  int compared = 0;
  for (const auto& g : refined.residuals) {
    if (carried && g.name != "touch") continue;
    const ResidualGroup* mine = set.Group(g.name);
    ASSERT_NE(mine, nullptr) << g.name;
    ++compared;
    EXPECT_EQ(mine->count, g.count) << g.name;
    // Same residuals re-evaluated (depth: nuisance refitted at the poses).
    EXPECT_NEAR(mine->rms, g.rms, 1e-3 * std::max(1.0, g.rms)) << g.name;
    if (!carried)
      EXPECT_NEAR(mine->variance_factor, g.variance_factor,
                  0.01 * std::max(1.0, g.variance_factor))
          << g.name;
  }
  EXPECT_GE(compared, carried ? 1 : 6);
  if (!carried) EXPECT_NEAR(set.variance_factor, refined.variance_factor, 0.01);
  // The table's depth row is that group's RMS.
  EXPECT_NEAR(Value(run.result, "residual", "refined", "depth", "rms"),
              set.Group("depth")->rms, 1e-12);
}

TEST_P(CompareDatasets, CrossValidationMatchesAHandLoop) {
  const DatasetRun& run = Dataset(GetParam());
  // Closed form, recomputed here: drop each dot, solve, predict.
  std::map<std::string, std::pair<double, int>> sum;
  for (size_t k = 0; k < run.obs.board.dots.size(); ++k) {
    Observations o = run.obs;
    for (auto& arm : o.arms) {
      std::vector<TouchObservation> kept;
      for (const auto& t : arm.touches)
        if (t.is_top || t.dot_index != static_cast<int>(k)) kept.push_back(t);
      arm.touches = kept;
    }
    const Calibration cal = SolveSeedMethod(o, "closed-form");
    for (const auto& arm : run.obs.arms)
      for (const auto& t : arm.touches) {
        if (t.is_top || t.dot_index != static_cast<int>(k)) continue;
        const auto* est = cal.Find("board", arm.name);
        ASSERT_NE(est, nullptr);
        const double e =
            (est->T_parent_child.inverse() * run.obs.board.dots[k].xyz -
             t.p_in_arm)
                .norm();
        sum[arm.name].first += e * e;
        sum[arm.name].second += 1;
      }
  }
  for (const auto& [arm, s] : sum) {
    EXPECT_NEAR(
        Value(run.result, "cross-validation", "closed-form", arm, "rms"),
        std::sqrt(s.first / s.second) * 1e3, 1e-9)
        << arm;
    // Refined: the predicted RMS includes the touch noise, so it is at
    // least sqrt(3) touch sigmas.
    const CompareRow* row =
        run.result.Find("cross-validation", "refined", arm, "rms");
    ASSERT_NE(row, nullptr);
    EXPECT_GE(row->predicted,
              std::sqrt(3.0) * run.obs.FindArm(arm)->touch_sigma * 1e3 - 1e-9);
    if (GetParam() == "hard" && arm == "PSM1") {
      // The 8 mm mis-touch of dot 3: cross-validation must single it out.
      const CompareRow* worst =
          run.result.Find("cross-validation", "refined", arm, "worst");
      ASSERT_NE(worst, nullptr);
      EXPECT_EQ(worst->note, "dot 3");
      EXPECT_GT(worst->value, 5.0);
      continue;
    }
    // Observed and predicted within a factor 2 on each arm (8 dots).
    EXPECT_GT(row->value / row->predicted, 0.5) << arm;
    EXPECT_LT(row->value / row->predicted, 2.0) << arm;
  }
}

TEST_P(CompareDatasets, PaperChecksMatchTheirDefinitions) {
  const DatasetRun& run = Dataset(GetParam());
  const CompareResult& r = run.result;
  const Calibration& cal = CalibrationOf(r, "refined");
  // Check 1 by its definition: both arms commanded to x (50 mm above the
  // board); where they end up, with the truth.
  const Rigid3 T_1b = cal.Find("board", "PSM1")->T_parent_child.inverse();
  const Rigid3 T_2b = cal.Find("board", "PSM2")->T_parent_child.inverse();
  const Rigid3 T_b1 = run.truth.Find("board", "PSM1")->T_parent_child;
  const Rigid3 T_b2 = run.truth.Find("board", "PSM2")->T_parent_child;
  double s2 = 0, mx = 0;
  int n = 0;
  for (const auto& p : WorkspacePoints(0.05, 0.0, 0.01)) {
    const Eigen::Vector3d x(p.x(), p.y(), 0.05);
    const double d = ((T_b1 * (T_1b * x)) - (T_b2 * (T_2b * x))).norm();
    s2 += d * d;
    mx = std::max(mx, d);
    ++n;
  }
  EXPECT_NEAR(Value(r, "same-point", "refined", "PSM1<->PSM2", "rms"),
              std::sqrt(s2 / n) * 1e3, 1e-6);
  EXPECT_NEAR(Value(r, "same-point", "refined", "PSM1<->PSM2", "max"), mx * 1e3,
              1e-6);
  // Check 3 at r = 50 mm: circle in x-z centred 50 mm above the board.
  std::vector<double> d;
  for (int k = 0; k < 72; ++k) {
    const double a = 2 * M_PI * k / 72;
    const Eigen::Vector3d x(0.05 * std::cos(a), 0, 0.05 + 0.05 * std::sin(a));
    d.push_back(((T_b1 * (T_1b * x)) - (T_b2 * (T_2b * x))).norm());
  }
  double mean = 0, var = 0;
  for (double v : d) mean += v / d.size();
  for (double v : d) var += (v - mean) * (v - mean) / d.size();
  EXPECT_NEAR(Value(r, "circles", "refined", "PSM1<->PSM2 r=50mm", "std"),
              std::sqrt(var) * 1e3, 1e-6);
  EXPECT_NEAR(Value(r, "circles", "refined", "PSM1<->PSM2 r=50mm", "max"),
              *std::max_element(d.begin(), d.end()) * 1e3, 1e-6);
  // Only the PSM pair traces circles (the paper's dual-arm test).
  EXPECT_EQ(r.Find("circles", "refined", "ECM<->PSM1 r=50mm", "rms"), nullptr);

  // Check 2 by its definition: the camera sees x; PSM1 goes there.
  const auto ws = WorkspacePoints();
  double g2 = 0;
  for (const auto& view : run.obs.views) {
    const auto pose = Rig::Of(run.obs).CameraPose(cal, view);
    const auto pose_true = Rig::Of(run.obs).CameraPose(run.truth, view);
    if (!pose || !pose_true || !view.marker_found) continue;
    for (const auto& x : ws) {
      const Eigen::Vector3d p_c = pose_true->inverse() * x;
      const Eigen::Vector3d got = T_b1 * (T_1b * (*pose * p_c));
      g2 += (got - x).squaredNorm();
    }
    if (run.obs.camera->IsFixed()) break;  // one pose for every view
  }
  const double views =
      run.obs.camera->IsFixed() ? 1 : run.obs.NumViewsWithMarker();
  EXPECT_NEAR(Value(r, "grasp", "refined", "PSM1", "rms"),
              std::sqrt(g2 / (ws.size() * views)) * 1e3, 1e-6);
  // Predicted sigmas: with a fixed camera for every arm; on the ECM only
  // for the carrier (no cross-covariance in the file for the others).
  const CompareRow* g = r.Find("grasp", "refined", "PSM1", "rms");
  EXPECT_EQ(std::isfinite(g->predicted), run.obs.camera->IsFixed());
  // The closed form has no covariance: no predicted numbers.
  EXPECT_TRUE(std::isnan(
      r.Find("same-point", "closed-form", "PSM1<->PSM2", "rms")->predicted));
}

TEST_P(CompareDatasets, FormatsParseBack) {
  const CompareResult& r = Dataset(GetParam()).result;
  // CSV: a minimal RFC 4180 reader.
  const std::string csv = FormatCompare(r, "csv");
  const auto lines = ParseCsv(csv);
  ASSERT_EQ(lines.size(), 1 + r.rows.size() + r.notes.size());
  EXPECT_EQ(lines[0].size(), 8u);
  for (size_t k = 0; k < r.rows.size(); ++k) {
    const auto& l = lines[k + 1];
    ASSERT_EQ(l.size(), 8u);
    const CompareRow& row = r.rows[k];
    EXPECT_EQ(l[0], row.section);
    EXPECT_EQ(l[2], row.item);
    if (std::isnan(row.value))
      EXPECT_EQ(l[5], "");
    else
      EXPECT_NEAR(std::stod(l[5]), row.value,
                  1e-8 * std::max(1.0, std::abs(row.value)));
    if (!std::isnan(row.predicted))
      EXPECT_NEAR(std::stod(l[6]), row.predicted,
                  1e-8 * std::max(1.0, std::abs(row.predicted)));
  }

  // JSON: a minimal recursive-descent parser into a flat list of rows.
  const std::string json = FormatCompare(r, "json");
  struct Parser {
    const std::string& s;
    size_t i = 0;
    std::vector<std::map<std::string, std::string>> rows;
    void Ws() {
      while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i])))
        ++i;
    }
    std::string String() {
      EXPECT_EQ(s[i], '"');
      ++i;
      std::string out;
      while (i < s.size() && s[i] != '"') {
        if (s[i] == '\\') {
          ++i;
          if (s[i] == 'u') {
            out +=
                static_cast<char>(std::stoi(s.substr(i + 1, 4), nullptr, 16));
            i += 4;
          } else {
            out += s[i];
          }
        } else {
          out += s[i];
        }
        ++i;
      }
      ++i;
      return out;
    }
    // Returns a scalar's text; objects inside "rows" are collected.
    std::string Value(bool in_rows) {
      Ws();
      if (s[i] == '{') {
        ++i;
        std::map<std::string, std::string> obj;
        Ws();
        while (s[i] != '}') {
          Ws();
          const std::string key = String();
          Ws();
          EXPECT_EQ(s[i], ':');
          ++i;
          obj[key] = Value(key == "rows");
          Ws();
          if (s[i] == ',') ++i;
          Ws();
        }
        ++i;
        if (in_rows) rows.push_back(obj);
        return "{}";
      }
      if (s[i] == '[') {
        ++i;
        Ws();
        while (s[i] != ']') {
          Value(in_rows);
          Ws();
          if (s[i] == ',') ++i;
          Ws();
        }
        ++i;
        return "[]";
      }
      if (s[i] == '"') return String();
      const size_t start = i;
      while (i < s.size() &&
             std::string(",}] \n").find(s[i]) == std::string::npos)
        ++i;
      return s.substr(start, i - start);
    }
  } parser{json};
  parser.Value(false);
  parser.Ws();
  EXPECT_EQ(parser.i, json.size()) << "trailing text after the JSON value";
  ASSERT_EQ(parser.rows.size(), r.rows.size());
  for (size_t k = 0; k < r.rows.size(); ++k) {
    EXPECT_EQ(parser.rows[k]["source"], r.rows[k].source);
    EXPECT_EQ(parser.rows[k]["quantity"], r.rows[k].quantity);
    if (std::isnan(r.rows[k].value))
      EXPECT_EQ(parser.rows[k]["value"], "null");
    else
      EXPECT_NEAR(std::stod(parser.rows[k]["value"]), r.rows[k].value,
                  1e-8 * std::max(1.0, std::abs(r.rows[k].value)));
  }

  // Table and markdown: every section with rows, every source, the legend.
  for (const std::string format : {"table", "markdown"}) {
    const std::string text = FormatCompare(r, format);
    for (const auto& [id, title] : CompareSections()) {
      bool has_rows = false;
      for (const auto& row : r.rows) has_rows |= row.section == id;
      EXPECT_EQ(text.find(title) != std::string::npos, has_rows)
          << format << " " << id;
    }
    for (const auto& s : r.sources) EXPECT_NE(text.find(s), std::string::npos);
    EXPECT_NE(text.find("\u00b1"), std::string::npos);
  }
  EXPECT_THROW(FormatCompare(r, "xml"), InputError);
}

INSTANTIATE_TEST_SUITE_P(AllDatasets, CompareDatasets,
                         ::testing::ValuesIn(kDatasets));

TEST(Compare, WithoutTruthOnlyPredictedChecksAndLoadedFiles) {
  const DatasetRun& run = Dataset("paper-fixed-camera");
  TempDir dir;
  const Calibration& refined = CalibrationOf(run.result, "refined");
  SaveCalibration(refined, dir.path() / "mine.yaml");
  CompareOptions options;
  options.methods = {"closed-form", "opencv-park"};  // park: not applicable
  options.calibrations = {
      {"mine.yaml", LoadCalibration(dir.path() / "mine.yaml")}};
  options.draws = 200;
  const CompareResult r = CompareCalibrations(run.obs, options);
  EXPECT_EQ(r.sources, (std::vector<std::string>{"closed-form", "mine.yaml"}));
  bool park_note = false;
  for (const auto& n : r.notes)
    park_note |= n.find("opencv-park: skipped") == 0;
  EXPECT_TRUE(park_note);
  for (const auto& row : r.rows) {
    EXPECT_NE(row.section, "transform-error");
    EXPECT_NE(row.section, "transfer");
    if (row.section == "same-point" || row.section == "circles" ||
        row.section == "grasp") {
      EXPECT_TRUE(std::isnan(row.value)) << "no truth: only predicted";
      EXPECT_EQ(row.source, "mine.yaml") << "closed form has no covariance";
    }
  }
  // The loaded file's predicted sigma is the file's covariance: the
  // PSM1<->PSM2 same-point RMS equals the transfer RMS of its covariance
  // at 50 mm (up to the draws: 200 draws, ~5%).
  const auto* rel = [&]() -> const TransformEstimate* {
    for (const auto& t : refined.relative_transforms)
      if (t.parent == "PSM1" && t.child == "PSM2") return &t;
    return nullptr;
  }();
  ASSERT_NE(rel, nullptr);
  std::vector<Eigen::Vector3d> layer;
  for (const auto& p : WorkspacePoints(0.05, 0.0, 0.01))
    layer.push_back(Eigen::Vector3d(p.x(), p.y(), 0.05));
  const double analytic =
      PredictedTransferRms(rel->T_parent_child, *rel->covariance,
                           RelativeTransform(refined, "PSM2", "board"), layer) *
      1e3;
  const CompareRow* row =
      r.Find("same-point", "mine.yaml", "PSM1<->PSM2", "rms");
  ASSERT_NE(row, nullptr);
  EXPECT_NEAR(row->predicted, analytic, 0.1 * analytic);
  // Cross-validation reruns the file's method.
  EXPECT_NE(r.Find("cross-validation", "mine.yaml", "PSM1", "rms"), nullptr);

  CompareOptions bad;
  bad.methods = {"magic"};
  EXPECT_THROW(CompareCalibrations(run.obs, bad), InputError);
}

// Monte-Carlo: on simulated sessions (fast mode) the covariance's predicted
// RMS and the observed RMS error agree per transform. For each number the
// ratio is sqrt(sum over seeds of predicted^2 / sum of observed^2): the
// predicted RMS against the observed RMS over the seeds (a ratio of single
// draws would be dominated by the seeds whose error happens to be near 0).
// Returns the ratios by "section item quantity".
std::map<std::string, double> PredictedOverObserved(
    const std::string& scenario_name, int seeds, int cv_seeds,
    uint32_t seed_base) {
  const Scenario scenario = BuiltinScenario(scenario_name);
  std::map<std::string, std::pair<double, double>> ms;  // obs^2, pred^2 sums
  std::map<std::string, int> count;
  for (int seed = 1; seed <= seeds; ++seed) {
    std::mt19937 rng(seed_base + seed);
    SimTruth truth;
    const Observations obs = SimulateObservations(scenario, rng, &truth);
    CompareOptions options;
    options.methods = {"refined"};
    options.truth = truth.truth;
    options.cross_validation = seed <= cv_seeds;  // one refinement per dot
    options.draws = 100;
    const CompareResult r = CompareCalibrations(obs, options);
    EXPECT_EQ(r.sources, std::vector<std::string>{"refined"})
        << "seed " << seed;
    for (const auto& row : r.rows) {
      const bool wanted =
          row.section == "transform-error" ||
          (row.section == "transfer" && row.quantity == "rms") ||
          (row.section == "cross-validation" && row.quantity == "rms");
      if (!wanted) continue;
      EXPECT_TRUE(std::isfinite(row.predicted))
          << row.section << " " << row.item;
      if (!std::isfinite(row.predicted) || !std::isfinite(row.value)) continue;
      const std::string key = row.section + " " + row.item + " " + row.quantity;
      auto& s = ms[key];
      s.first += row.value * row.value;
      s.second += row.predicted * row.predicted;
      ++count[key];
    }
  }
  std::map<std::string, double> ratios;
  for (const auto& [name, s] : ms) {
    const double ratio = std::sqrt(s.second / s.first);
    std::printf("  %-18s %-45s predicted/observed RMS = %.2f (%d seeds)\n",
                scenario_name.c_str(), name.c_str(), ratio, count[name]);
    ratios[name] = ratio;
    // Every seed must contribute (a failed solve would bias the ratio).
    const bool cv = name.rfind("cross-validation", 0) == 0;
    EXPECT_EQ(count[name], cv ? cv_seeds : seeds) << name;
  }
  return ratios;
}

// Fixed camera, the paper's bench: 4 board transforms (translation and
// rotation), 6 tool pairs, 3 arms' cross-validation.
TEST(Compare, PredictedSigmaMatchesObservedErrorOverSeeds) {
  // 40 seeds (10 with cross-validation, 8 refinements each): the RMS of a
  // 3-dof error over 40 seeds is known to about +-8% (1-sigma), over 10
  // seeds x 8 dots to about +-5%; [0.5, 2] is the acceptance band.
  const auto ratios = PredictedOverObserved("paper-fixed-camera", 40, 10, 1000);
  EXPECT_EQ(ratios.size(), 8u + 6u + 3u);
  for (const auto& [name, ratio] : ratios) {
    EXPECT_GT(ratio, 0.5) << name;
    EXPECT_LT(ratio, 2.0) << name;
  }
}

// Camera on the ECM: the hand-eye ECM_tip<-camera and the arms' bases, with
// the refinement's per-view arm-pose errors and estimated noise.
TEST(Compare, PredictedSigmaMatchesObservedErrorOverSeedsArmMountedCamera) {
  // 40 seeds; 3 with cross-validation (8 refinements each, ~3 s per seed
  // with the per-view arm-pose errors): 24 held-out dots per arm.
  const auto ratios = PredictedOverObserved("ecm-mounted", 40, 3, 2000);
  EXPECT_TRUE(ratios.count("transform-error ECM_tip<-camera translation"));
  EXPECT_TRUE(ratios.count("transform-error ECM_tip<-camera rotation"));
  // 4 transforms x 2, 3 arm pairs, 3 arms' cross-validation.
  EXPECT_EQ(ratios.size(), 8u + 3u + 3u);
  for (const auto& [name, ratio] : ratios) {
    EXPECT_GT(ratio, 0.5) << name;
    EXPECT_LT(ratio, 2.0) << name;
  }
}

// ---- The tool
// ------------------------------------------------------------------

fs::path Tool() {
  return fs::path(TOUCHCAL_BINARY_DIR) / "bin" / "compare-calibrations";
}

int Shell(const std::string& command) {
  const int status = std::system((command + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The tool on every bundled dataset: the numbers it writes are the
// library's (the same computation, draws and seeds), section by section.
TEST_P(CompareDatasets, ToolRunsAndPrintsTheLibrarysNumbers) {
  if (!fs::exists(Tool())) GTEST_SKIP() << "build compare-calibrations first";
  const DatasetRun& run = Dataset(GetParam());
  TempDir dir;
  const fs::path out = dir.path() / "compare.csv";
  // The camera on the ECM: cross-validation of that dataset takes ~20 s
  // per run (32 refinements); the library run above already checks it, so
  // the tool skips it there.
  const bool cv = GetParam() != "ecm-mounted";
  const std::string command =
      Tool().string() + " --session " + DatasetDir(GetParam()).string() +
      " --truth " + (DatasetDir(GetParam()) / "ground_truth.yaml").string() +
      " --draws 300 --format csv --output " + out.string() +
      (cv ? "" : " --cross_validation=false");
  ASSERT_EQ(Shell(command), 0) << command;
  const auto lines = ParseCsv(ReadFile(out));
  ASSERT_GT(lines.size(), 1u);
  EXPECT_EQ(lines[0],
            (std::vector<std::string>{"section", "source", "item", "quantity",
                                      "unit", "value", "predicted", "note"}));
  size_t rows = 0;
  std::set<std::string> sections;
  for (size_t k = 1; k < lines.size(); ++k) {
    const auto& l = lines[k];
    ASSERT_EQ(l.size(), 8u) << k;
    if (l[0] == "note") continue;
    ++rows;
    sections.insert(l[0]);
    const CompareRow* row = run.result.Find(l[0], l[1], l[2], l[3]);
    ASSERT_NE(row, nullptr)
        << l[0] << "/" << l[1] << "/" << l[2] << "/" << l[3];
    EXPECT_EQ(l[4], row->unit);
    if (std::isnan(row->value)) {
      EXPECT_EQ(l[5], "");
    } else {
      // %.9g in the file.
      EXPECT_NEAR(std::stod(l[5]), row->value,
                  1e-8 * std::max(1.0, std::abs(row->value)))
          << l[0] << "/" << l[1] << "/" << l[2] << "/" << l[3];
    }
    if (!std::isnan(row->predicted))
      EXPECT_NEAR(std::stod(l[6]), row->predicted,
                  1e-8 * std::max(1.0, std::abs(row->predicted)))
          << l[0] << "/" << l[1] << "/" << l[2] << "/" << l[3];
  }
  // Every library row is in the file (but cross-validation when skipped).
  size_t expected = 0;
  for (const auto& row : run.result.rows)
    expected += cv || row.section != "cross-validation";
  EXPECT_EQ(rows, expected);
  for (const char* s : {"transform-error", "transfer", "residual", "same-point",
                        "grasp", "circles"})
    EXPECT_TRUE(sections.count(s)) << s;
  EXPECT_EQ(sections.count("cross-validation"), cv ? 1u : 0u);
}

TEST(CompareTool, WritesCsvAndRefusesToOverwriteOrWriteIntoTheSession) {
  if (!fs::exists(Tool())) GTEST_SKIP() << "build compare-calibrations first";
  TempDir dir;
  const std::string session = DatasetDir("paper-fixed-camera").string();
  const std::string out = (dir.path() / "c.csv").string();
  const std::string base = Tool().string() + " --session " + session +
                           " --methods closed-form --cross_validation=false";
  EXPECT_EQ(Shell(base + " --format csv --output " + out), 0);
  std::ifstream in(out);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "section,source,item,quantity,unit,value,predicted,note");
  EXPECT_EQ(Shell(base + " --format csv --output " + out), 2);  // exists
  EXPECT_EQ(Shell(base + " --format csv --output " + out + " --force"), 0);
  EXPECT_EQ(Shell(base + " --output " + session + "/compare.txt"), 2);
  EXPECT_FALSE(fs::exists(DatasetDir("paper-fixed-camera") / "compare.txt"));
  EXPECT_EQ(Shell(base + " --format xml"), 2);
  EXPECT_EQ(Shell(base + " --methods nonsense"), 2);
  EXPECT_EQ(Shell(Tool().string() + " --session " + dir.path().string()), 3);
  EXPECT_EQ(Shell(base + " --truth " + (dir.path() / "missing.yaml").string()),
            3);
  // --force without --output: allowed (it lets --calibrations of another
  // session through, with a warning).
  EXPECT_EQ(Shell(base + " --force"), 0);
  EXPECT_EQ(Shell(base + " stray"), 2);  // positional argument
  EXPECT_EQ(Shell(base + " --draws=abc"), 2);
  EXPECT_EQ(Shell(Tool().string()), 2);  // no --session
  // The message names the tool (RunToolMain).
  const std::string err = (dir.path() / "err.txt").string();
  std::system((base + " --format xml 2>" + err).c_str());
  EXPECT_EQ(ReadFile(err).rfind("compare-calibrations: error: --format", 0), 0u)
      << ReadFile(err);

  // Inside a session only with --allow_output_in_session, and never over
  // one of its inputs (a copy of the session: the source tree stays as is).
  const fs::path copy = dir.path() / "session";
  fs::copy(DatasetDir("paper-fixed-camera"), copy, fs::copy_options::recursive);
  const std::string in_copy = Tool().string() + " --session " + copy.string() +
                              " --methods closed-form --cross_validation=false";
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "c.txt").string()), 2);
  EXPECT_FALSE(fs::exists(copy / "c.txt"));
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "c.txt").string() +
                  " --allow_output_in_session"),
            0);
  EXPECT_TRUE(fs::exists(copy / "c.txt"));
  const std::string yaml = ReadFile(copy / "session.yaml");
  EXPECT_EQ(Shell(in_copy + " --output " + (copy / "session.yaml").string() +
                  " --allow_output_in_session --force"),
            2);
  EXPECT_EQ(
      Shell(in_copy + " --output " + (copy / "ground_truth.yaml").string() +
            " --truth " + (copy / "ground_truth.yaml").string() +
            " --allow_output_in_session --force"),
      2);
  EXPECT_EQ(ReadFile(copy / "session.yaml"), yaml);
  // No temporary file left beside the outputs.
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos)
        << e.path();
}

}  // namespace
}  // namespace touchcal
