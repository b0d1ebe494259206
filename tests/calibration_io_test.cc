// Calibration files: exact round trips with and without covariance and with
// every extra, unknown keys ignored, validation errors, bundled ground truth.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>

#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string() + ":" +
                    std::to_string(e.is_regular_file() ? e.file_size() : 0));
  }
  std::sort(names.begin(), names.end());
  return names;
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Rigid3 RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  return Rigid3::FromRotationVector(
      Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2.0,
      Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3);
}

// A random symmetric positive definite matrix with realistic scales
// (0.1 mm, 1 mrad).
Matrix6d RandomCovariance(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Matrix6d A;
  for (int i = 0; i < 36; ++i) A(i / 6, i % 6) = n(rng);
  const Vector6d scale =
      (Vector6d() << 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3).finished();
  Matrix6d cov = scale.asDiagonal() * (A * A.transpose()) * scale.asDiagonal();
  return 0.5 * (cov + cov.transpose());  // exactly symmetric
}

Calibration MakeCalibration(std::mt19937& rng, bool with_covariance) {
  Calibration c;
  c.method = "refined";
  for (const char* child : {"PSM1", "PSM2", "ECM", "camera"}) {
    TransformEstimate e;
    e.parent = "board";
    e.child = child;
    e.T_parent_child = RandomPose(rng);
    if (with_covariance) e.covariance = RandomCovariance(rng);
    c.transforms.push_back(e);
  }
  return c;
}

void AddExtras(Calibration* c) {
  c->status = SolveStatus::kSeedFallback;
  c->status_detail = "solve did not converge";
  c->variance_factor = 1.0234567890123457;
  c->residuals = {{"touch", "mm", 48, 0.81234, 45.1, 0.97},
                  {"corner", "px", 64, 0.31, 70.2, std::nan("")}};
  c->outliers = {{"touch", "PSM1 dot 3", 5.25}};
  c->warnings = {"view 2: marker not found, skipped",
                 "quotes \" and backslash \\ and: colon # hash\nnew line"};
  c->dot_corrections = {{0, Eigen::Vector3d(1e-5, -2e-5, 3e-6)},
                        {7, Eigen::Vector3d(0, 1.0 / 3.0 * 1e-4, 0)}};
  c->excluded_touches = {"PSM1:3", "PSM2:top"};
}

// Per-view truth as a simulated ground truth has it (tip pose optional).
void AddViews(std::mt19937& rng, Calibration* c) {
  for (int i = 0; i < 3; ++i) {
    ViewTruth v;
    v.view = 2 * i;  // gaps allowed, increasing
    v.T_board_camera = RandomPose(rng);
    if (i != 1) v.T_arm_tip = RandomPose(rng);
    c->views.push_back(v);
  }
}

void ExpectCalibrationsEqual(const Calibration& a, const Calibration& b) {
  EXPECT_EQ(a.format, b.format);
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.reference, b.reference);
  ASSERT_EQ(a.transforms.size(), b.transforms.size());
  for (size_t i = 0; i < a.transforms.size(); ++i) {
    const TransformEstimate& x = a.transforms[i];
    const TransformEstimate& y = b.transforms[i];
    EXPECT_EQ(x.parent, y.parent);
    EXPECT_EQ(x.child, y.child);
    // Exact: the file must keep every bit.
    EXPECT_EQ(x.T_parent_child.t, y.T_parent_child.t);
    EXPECT_EQ(x.T_parent_child.q.coeffs(), y.T_parent_child.q.coeffs());
    ASSERT_EQ(x.covariance.has_value(), y.covariance.has_value());
    if (x.covariance) EXPECT_EQ(*x.covariance, *y.covariance);
  }
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.variance_factor, b.variance_factor);
  ASSERT_EQ(a.residuals.size(), b.residuals.size());
  for (size_t i = 0; i < a.residuals.size(); ++i) {
    const ResidualGroup& x = a.residuals[i];
    const ResidualGroup& y = b.residuals[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.unit, y.unit);
    EXPECT_EQ(x.count, y.count);
    EXPECT_EQ(x.rms, y.rms);
    EXPECT_EQ(x.chi2, y.chi2);
    if (std::isnan(x.variance_factor)) {
      EXPECT_TRUE(std::isnan(y.variance_factor));
    } else {
      EXPECT_EQ(x.variance_factor, y.variance_factor);
    }
  }
  ASSERT_EQ(a.outliers.size(), b.outliers.size());
  for (size_t i = 0; i < a.outliers.size(); ++i) {
    EXPECT_EQ(a.outliers[i].group, b.outliers[i].group);
    EXPECT_EQ(a.outliers[i].what, b.outliers[i].what);
    EXPECT_EQ(a.outliers[i].normalized_residual,
              b.outliers[i].normalized_residual);
  }
  EXPECT_EQ(a.warnings, b.warnings);
  EXPECT_EQ(a.dot_corrections, b.dot_corrections);
  EXPECT_EQ(a.excluded_touches, b.excluded_touches);
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].view, b.views[i].view);
    EXPECT_EQ(a.views[i].T_board_camera.t, b.views[i].T_board_camera.t);
    EXPECT_EQ(a.views[i].T_board_camera.q.coeffs(),
              b.views[i].T_board_camera.q.coeffs());
    ASSERT_EQ(a.views[i].T_arm_tip.has_value(),
              b.views[i].T_arm_tip.has_value());
    if (a.views[i].T_arm_tip) {
      EXPECT_EQ(a.views[i].T_arm_tip->t, b.views[i].T_arm_tip->t);
      EXPECT_EQ(a.views[i].T_arm_tip->q.coeffs(),
                b.views[i].T_arm_tip->q.coeffs());
    }
  }
}

TEST(CalibrationRoundTrip, WithoutCovariance) {
  std::mt19937 rng(1);
  const Calibration c = MakeCalibration(rng, false);
  TempDir dir;
  const fs::path file = dir.path() / "result.yaml";
  SaveCalibration(c, file);
  const Calibration loaded = LoadCalibration(file);
  ExpectCalibrationsEqual(c, loaded);
  EXPECT_EQ(CalibrationToYaml(loaded), ReadText(file));
  EXPECT_EQ(ReadText(file).find("covariance"), std::string::npos);
}

TEST(CalibrationRoundTrip, WithCovarianceAndExtras) {
  std::mt19937 rng(2);
  Calibration c = MakeCalibration(rng, true);
  AddExtras(&c);
  TempDir dir;
  const fs::path file = dir.path() / "result.yaml";
  SaveCalibration(c, file);
  const Calibration loaded = LoadCalibration(file);
  ExpectCalibrationsEqual(c, loaded);
  EXPECT_EQ(CalibrationToYaml(loaded), CalibrationToYaml(c));
  SaveCalibration(loaded, file);
  ExpectCalibrationsEqual(c, LoadCalibration(file));
}

TEST(CalibrationRoundTrip, ExcludedTouchesAndPerViewTruth) {
  std::mt19937 rng(7);
  Calibration c = MakeCalibration(rng, false);
  c.excluded_touches = {"PSM1:3", "ECM:top", "PSM2:12"};
  AddViews(rng, &c);
  TempDir dir;
  const fs::path file = dir.path() / "truth.yaml";
  SaveCalibration(c, file);
  const std::string text = ReadText(file);
  const Calibration loaded = LoadCalibration(file);
  ExpectCalibrationsEqual(c, loaded);
  EXPECT_EQ(CalibrationToYaml(loaded), text);
  // Another YAML reader sees the documented structure.
  const YAML::Node root = YAML::Load(text);
  ASSERT_TRUE(root["excluded_touches"].IsSequence());
  EXPECT_EQ(root["excluded_touches"][0].as<std::string>(), "PSM1:3");
  ASSERT_EQ(root["views"].size(), 3u);
  EXPECT_EQ(root["views"][1]["view"].as<int>(), 2);
  EXPECT_FALSE(root["views"][1]["T_arm_tip"].IsDefined());
  EXPECT_EQ(root["views"][2]["T_arm_tip"]["xyz"][0].as<double>(),
            c.views[2].T_arm_tip->t.x());
  // Without them, neither key is written.
  const std::string plain = CalibrationToYaml(MakeCalibration(rng, false));
  EXPECT_EQ(plain.find("excluded_touches"), std::string::npos);
  EXPECT_EQ(plain.find("views"), std::string::npos);
}

TEST(CalibrationRoundTrip, CovarianceIs36FiniteSymmetricNumbersRowMajor) {
  std::mt19937 rng(3);
  const Calibration c = MakeCalibration(rng, true);
  // Read the file with yaml-cpp alone, as another program would.
  const YAML::Node root = YAML::Load(CalibrationToYaml(c));
  ASSERT_EQ(root["transforms"].size(), c.transforms.size());
  for (size_t t = 0; t < c.transforms.size(); ++t) {
    const YAML::Node cov = root["transforms"][t]["covariance"];
    ASSERT_TRUE(cov.IsSequence());
    ASSERT_EQ(cov.size(), 36u);
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) {
        const double v = cov[6 * i + j].as<double>();
        EXPECT_TRUE(std::isfinite(v));
        EXPECT_EQ(v, (*c.transforms[t].covariance)(i, j));  // row-major
        EXPECT_EQ(v, cov[6 * j + i].as<double>());          // symmetric
      }
    }
    const std::vector<double> q =
        root["transforms"][t]["quat_xyzw"].as<std::vector<double>>();
    ASSERT_EQ(q.size(), 4u);
    EXPECT_EQ(q[3], c.transforms[t].T_parent_child.q.w());  // w is last
    EXPECT_EQ(q[0], c.transforms[t].T_parent_child.q.x());
  }
  EXPECT_EQ(root["format"].as<std::string>(), "touchcal-calibration/1");
}

TEST(CalibrationRoundTrip, FromYamlInMemory) {
  std::mt19937 rng(6);
  Calibration c = MakeCalibration(rng, true);
  AddExtras(&c);
  ExpectCalibrationsEqual(c, CalibrationFromYaml(CalibrationToYaml(c)));
  try {
    CalibrationFromYaml("format: touchcal-calibration/1\n", "mem.yaml");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "mem.yaml");
    EXPECT_EQ(e.field(), "transforms");
  }
}

TEST(CalibrationLoad, UnknownKeysAreIgnored) {
  TempDir dir;
  const fs::path file = dir.path() / "future.yaml";
  WriteText(file,
            "format: touchcal-calibration/1\n"
            "method: kabsch\n"
            "solver_version: 7\n"
            "future_transforms:\n"
            "  - {parent: PSM1, child: PSM2, xyz: [0, 0, 0]}\n"
            "transforms:\n"
            "  - {parent: board, child: PSM1, xyz: [0.1, 0.2, -0.3],\n"
            "     quat_xyzw: [0, 0, 0, 1], frame_rate: 30, note: {a: b}}\n"
            "residuals:\n"
            "  - {name: touch, rms: 0.5, histogram: [1, 2, 3]}\n");
  // Ignored with a word (issue 25, U2): each names the key, and a typo its
  // closest known key.
  WarningCollector collect;
  const std::vector<std::string>& warnings = collect.warnings;
  const Calibration c = LoadCalibration(file);
  EXPECT_NO_THROW(CalibrationFromYaml(
      "format: touchcal-calibration/1\ntransforms: []\nvariance_fator: 2\n",
      "typo.yaml"));
  ASSERT_EQ(warnings.size(), 3u);
  EXPECT_NE(warnings[0].find("future.yaml: solver_version: unknown key"),
            std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[0].find("ignored"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[1].find("future_transforms: unknown key"),
            std::string::npos)
      << warnings[1];
  EXPECT_NE(warnings[2].find("typo.yaml: variance_fator: unknown key; did "
                             "you mean variance_factor?"),
            std::string::npos)
      << warnings[2];
  EXPECT_EQ(c.method, "kabsch");
  EXPECT_EQ(c.reference, "board");  // default
  ASSERT_EQ(c.transforms.size(), 1u);
  EXPECT_EQ(c.transforms[0].T_parent_child.t, Eigen::Vector3d(0.1, 0.2, -0.3));
  EXPECT_FALSE(c.transforms[0].covariance.has_value());
  ASSERT_EQ(c.residuals.size(), 1u);
  EXPECT_EQ(c.residuals[0].rms, 0.5);
}

TEST(CalibrationLoad, TinyQuaternionDeviationIsNormalised) {
  TempDir dir;
  const fs::path file = dir.path() / "c.yaml";
  // Norm 1.0005: a quaternion printed with 4 digits.
  WriteText(file,
            "format: touchcal-calibration/1\n"
            "transforms:\n"
            "  - {parent: board, child: camera, xyz: [0, 0, 0.3],\n"
            "     quat_xyzw: [1.0005, 0, 0, 0]}\n");
  const Calibration c = LoadCalibration(file);
  EXPECT_NEAR(c.transforms[0].T_parent_child.q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(c.transforms[0].T_parent_child.q.x(), 1.0, 1e-15);
}

struct BadCalibration {
  std::string name;
  std::string text;
  std::vector<std::string> expected;
};

void PrintTo(const BadCalibration& c, std::ostream* os) { *os << c.name; }

class InvalidCalibrationTest : public ::testing::TestWithParam<BadCalibration> {
};

TEST_P(InvalidCalibrationTest, ThrowsInputErrorAndWritesNothing) {
  TempDir dir;
  const fs::path file = dir.path() / "calibration.yaml";
  WriteText(file, GetParam().text);
  const auto before = Listing(dir.path());
  try {
    LoadCalibration(file);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file.string());
    for (const std::string& part : GetParam().expected) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << e.what();
    }
  }
  EXPECT_EQ(Listing(dir.path()), before);
}

const char kHead[] = "format: touchcal-calibration/1\ntransforms:\n";

std::string One(const std::string& fields) {
  return std::string(kHead) + "  - {parent: board, child: PSM1, " + fields +
         "}\n";
}

std::string Covariance(int n, double off_diagonal_10 = 0) {
  std::ostringstream s;
  s.precision(17);
  s << "covariance: [";
  for (int i = 0; i < n; ++i) {
    double v = (i % 7 == 0) ? 1e-6 : 0.0;
    if (i == 6) v = off_diagonal_10;  // entry (1, 0)
    s << (i ? ", " : "") << v;
  }
  s << "]";
  return s.str();
}

INSTANTIATE_TEST_SUITE_P(
    Calibration, InvalidCalibrationTest,
    ::testing::Values(
        BadCalibration{"Empty", "", {"empty"}},
        BadCalibration{
            "Malformed", "format: [touchcal\n", {"malformed YAML", "line"}},
        BadCalibration{
            "MissingFormat", "transforms: []\n", {"format", "missing"}},
        BadCalibration{"SessionGiven",
                       "format: touchcal-session/1\ntransforms: []\n",
                       {"format", "session file, not a calibration"}},
        BadCalibration{"WrongVersion",
                       "format: touchcal-calibration/9\ntransforms: []\n",
                       {"format", "not supported"}},
        BadCalibration{"MissingTransforms",
                       "format: touchcal-calibration/1\n",
                       {"transforms", "missing required field"}},
        BadCalibration{"MissingChild",
                       std::string(kHead) +
                           "  - {parent: board, xyz: [0, 0, 0], quat_xyzw: "
                           "[0, 0, 0, 1]}\n",
                       {"transforms[0].child", "missing"}},
        BadCalibration{"BadQuaternion",
                       One("xyz: [0, 0, 0], quat_xyzw: [0.5, 0, 0, 0.5]"),
                       {"transforms[0].quat_xyzw", "norm 0.707107", "unit"}},
        BadCalibration{"QuaternionNotNumbers",
                       One("xyz: [0, 0, 0], quat_xyzw: [a, b, c, d]"),
                       {"transforms[0].quat_xyzw[0]", "expected a number"}},
        BadCalibration{"NanTranslation",
                       One("xyz: [0, .nan, 0], quat_xyzw: [0, 0, 0, 1]"),
                       {"transforms[0].xyz[1]", "finite"}},
        BadCalibration{"Millimetres",
                       One("xyz: [100, 200, -300], quat_xyzw: [0, 0, 0, 1]"),
                       {"transforms[0].xyz", "looks like millimetres"}},
        BadCalibration{
            "CovarianceTooShort",
            One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1], " + Covariance(35)),
            {"transforms[0].covariance", "list of 36 numbers"}},
        BadCalibration{"CovarianceNotSymmetric",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1], " +
                           Covariance(36, 5e-7)),
                       {"transforms[0].covariance", "not symmetric"}},
        BadCalibration{"CovarianceNegativeVariance",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1], "
                           "covariance: [-1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, "
                           "0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, "
                           "1, 0, 0, 0, 0, 0, 0, 1]"),
                       {"transforms[0].covariance", "non-negative"}},
        BadCalibration{"DuplicateTransform",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "  - {parent: board, child: PSM1, xyz: [0, 0, 0], "
                           "quat_xyzw: [0, 0, 0, 1]}\n",
                       {"transforms[1]", "board -> PSM1"}},
        BadCalibration{"SameParentAndChild",
                       std::string(kHead) +
                           "  - {parent: PSM1, child: PSM1, xyz: [0, 0, 0], "
                           "quat_xyzw: [0, 0, 0, 1]}\n",
                       {"transforms[0]", "both 'PSM1'"}},
        BadCalibration{"ExcludedTouchNotASelector",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "excluded_touches: [\"PSM1:3\", PSM1]\n",
                       {"excluded_touches[1]", "'PSM1'", "ARM:DOT_ID"}},
        BadCalibration{"ExcludedTouchesNotAList",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "excluded_touches: \"PSM1:3\"\n",
                       {"excluded_touches", "expected a list"}},
        BadCalibration{"ViewWithoutPose",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "views:\n  - {view: 0}\n",
                       {"views[0].T_board_camera", "missing"}},
        BadCalibration{"ViewsOutOfOrder",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "views:\n"
                           "  - {view: 1, T_board_camera: {xyz: [0, 0, 0.3], "
                           "quat_xyzw: [1, 0, 0, 0]}}\n"
                           "  - {view: 1, T_board_camera: {xyz: [0, 0, 0.3], "
                           "quat_xyzw: [1, 0, 0, 0]}}\n",
                       {"views[1].view", "increasing"}},
        BadCalibration{"ViewNegative",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "views:\n"
                           "  - {view: -1, T_board_camera: {xyz: [0, 0, 0.3], "
                           "quat_xyzw: [1, 0, 0, 0]}}\n",
                       {"views[0].view", "negative"}},
        BadCalibration{"ViewTipPoseBadQuaternion",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "views:\n"
                           "  - {view: 0, T_board_camera: {xyz: [0, 0, 0.3], "
                           "quat_xyzw: [1, 0, 0, 0]},\n"
                           "     T_arm_tip: {xyz: [0, 0, 0], quat_xyzw: [1, 1, "
                           "0, 0]}}\n",
                       {"views[0].T_arm_tip.quat_xyzw", "unit"}},
        BadCalibration{"ViewPoseInMillimetres",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "views:\n"
                           "  - {view: 0, T_board_camera: {xyz: [0, 0, 300], "
                           "quat_xyzw: [1, 0, 0, 0]}}\n",
                       {"views[0].T_board_camera.xyz", "millimetres"}},
        BadCalibration{"TransformsNotAList",
                       "format: touchcal-calibration/1\ntransforms: 3\n",
                       {"transforms", "expected a list"}},
        // Issue 25, R11: numbers no result can hold.
        BadCalibration{"VarianceFactorNaN",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "variance_factor: .nan\n",
                       {"variance_factor", "'.nan', not a number", "(line 4)"}},
        BadCalibration{"VarianceFactorNegative",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "variance_factor: -2\n",
                       {"variance_factor", "is -2", ">= 0"}},
        BadCalibration{
            "CovarianceOf1e300",
            One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1], covariance: [" +
                [] {
                  std::string c;
                  for (int i = 0; i < 36; ++i)
                    c += std::string(i ? ", " : "") + (i % 7 ? "0" : "1e300");
                  return c;
                }() +
                "]"),
            {"transforms[0].covariance", "diagonal entry 0 is 1e+300",
             "not a plausible variance", "at most 100"}},
        BadCalibration{"SecondDocument",
                       One("xyz: [0, 0, 0], quat_xyzw: [0, 0, 0, 1]") +
                           "---\n" +
                           One("xyz: [1, 0, 0], quat_xyzw: [0, 0, "
                               "0, 1]"),
                       {"second YAML document", "(line 5)"}}),
    [](const ::testing::TestParamInfo<BadCalibration>& info) {
      return info.param.name;
    });

TEST(CalibrationLoad, MissingFile) {
  TempDir dir;
  EXPECT_THROW(LoadCalibration(dir.path() / "none.yaml"), InputError);
  EXPECT_THROW(LoadCalibration(dir.path()), InputError);  // a folder
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(CalibrationSave, RefusesToOverwriteWithoutForce) {
  std::mt19937 rng(4);
  const Calibration c = MakeCalibration(rng, true);
  TempDir dir;
  const fs::path file = dir.path() / "result.yaml";
  WriteText(file, "precious");
  try {
    SaveCalibration(c, file, /*overwrite=*/false);
    ADD_FAILURE();
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos);
  }
  EXPECT_EQ(ReadText(file), "precious");
  EXPECT_EQ(Listing(dir.path()).size(), 1u);  // no temporary left behind
  SaveCalibration(c, file, /*overwrite=*/true);
  ExpectCalibrationsEqual(c, LoadCalibration(file));
}

TEST(CalibrationMembers, FindAndSet) {
  std::mt19937 rng(5);
  Calibration c = MakeCalibration(rng, false);
  ASSERT_NE(c.Find("board", "ECM"), nullptr);
  EXPECT_EQ(c.Find("board", "ECM")->child, "ECM");
  EXPECT_EQ(c.Find("ECM", "board"), nullptr);  // direction matters
  TransformEstimate e;
  e.parent = "board";
  e.child = "ECM";
  e.T_parent_child = RandomPose(rng);
  c.Set(e);
  EXPECT_EQ(c.transforms.size(), 4u);  // replaced
  EXPECT_EQ(c.Find("board", "ECM")->T_parent_child.t, e.T_parent_child.t);
  e.parent = "ECM_tip";
  e.child = "camera";
  c.Set(e);
  EXPECT_EQ(c.transforms.size(), 5u);  // added
  EXPECT_NE(c.Find("ECM_tip", "camera"), nullptr);
}

TEST(CalibrationRoundTrip, EveryBundledGroundTruth) {
  const fs::path datasets = fs::path(TOUCHCAL_SOURCE_DIR) / "datasets";
  int tested = 0;
  if (fs::is_directory(datasets)) {
    for (const auto& entry : fs::directory_iterator(datasets)) {
      const fs::path file = entry.path() / "ground_truth.yaml";
      if (!fs::is_regular_file(file)) continue;
      SCOPED_TRACE(file.string());
      const Calibration original = LoadCalibration(file);
      EXPECT_FALSE(original.transforms.empty());
      TempDir dir;
      SaveCalibration(original, dir.path() / "copy.yaml");
      const Calibration again = LoadCalibration(dir.path() / "copy.yaml");
      ExpectCalibrationsEqual(original, again);
      EXPECT_EQ(CalibrationToYaml(again), CalibrationToYaml(original));
      ++tested;
    }
  }
  std::cout << "round-tripped " << tested << " bundled ground truth file(s)\n";
}

TEST(CalibrationRoundTrip, RelativeTransformsAndSolverStatistics) {
  Calibration cal;
  cal.method = "refined";
  cal.transforms.push_back(
      {"board", "PSM1",
       Rigid3::FromRotationVector(Eigen::Vector3d(0.1, 0.2, 0.3),
                                  Eigen::Vector3d(0.1, -0.2, 0.15)),
       std::nullopt});
  Matrix6d cov = Matrix6d::Identity() * 1e-6;
  cov(0, 3) = cov(3, 0) = 2e-7;
  cal.relative_transforms.push_back(
      {"PSM1", "PSM2",
       Rigid3::FromRotationVector(Eigen::Vector3d(-0.4, 0.1, 2.0),
                                  Eigen::Vector3d(0.3, 0.1, 0)),
       cov});
  cal.solver_iterations = 7;
  cal.solver_seconds = 0.125;
  const Calibration back =
      CalibrationFromYaml(CalibrationToYaml(cal), "mem.yaml");
  ASSERT_EQ(back.relative_transforms.size(), 1u);
  EXPECT_EQ(back.relative_transforms[0].parent, "PSM1");
  EXPECT_EQ(back.relative_transforms[0].child, "PSM2");
  EXPECT_EQ(back.relative_transforms[0].T_parent_child.t,
            cal.relative_transforms[0].T_parent_child.t);
  ASSERT_TRUE(back.relative_transforms[0].covariance.has_value());
  EXPECT_EQ(*back.relative_transforms[0].covariance, cov);
  EXPECT_EQ(back.solver_iterations, 7);
  EXPECT_EQ(back.solver_seconds, 0.125);
  EXPECT_EQ(CalibrationToYaml(back), CalibrationToYaml(cal));
}

}  // namespace
}  // namespace touchcal
