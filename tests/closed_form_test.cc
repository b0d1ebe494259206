#include "touchcal/closed_form.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/simulator.h"

namespace touchcal {
namespace {

// ---- A noise-free scene built by hand ------------------------------------

Board CircleBoard() {
  Board board;
  board.marker = {"DICT_4X4_50", 0, 0.030};
  for (int k = 0; k < 8; ++k) {
    const double a = k * M_PI / 4;
    board.dots.push_back(
        {k, Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), 0)});
  }
  board.top = TopPoint{Eigen::Vector3d(0, 0, 0.05)};
  return board;
}

// Camera in the board frame at eye, looking at target, image "up" roughly
// along up (board frame).
Rigid3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
              const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = (-up).cross(z).normalized();  // image y is down
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  return Rigid3(R, eye);  // T_board_camera
}

ArmObservations TouchAll(const std::string& name, const Board& board,
                         const Rigid3& T_board_arm) {
  ArmObservations arm;
  arm.name = name;
  const Rigid3 T_arm_board = T_board_arm.inverse();
  for (size_t i = 0; i < board.dots.size(); ++i) {
    TouchObservation t;
    t.dot_index = static_cast<int>(i);
    t.p_in_arm = T_arm_board * board.dots[i].xyz;
    arm.touches.push_back(t);
  }
  TouchObservation top;
  top.is_top = true;
  top.p_in_arm = T_arm_board * *board.top->xyz;
  arm.touches.push_back(top);
  return arm;
}

// Exact corners (cv::projectPoints) and depth points exactly on the board,
// then the front end's own PnP + plane + alignment.
ViewObservations MakeView(size_t index, const Board& board,
                          const Camera& camera, const Rigid3& T_camera_board) {
  ViewObservations view;
  view.view_index = index;
  view.marker_found = true;
  std::vector<Eigen::Vector3d> corners;
  for (const auto& c : MarkerCornersInBoard(board.marker.size))
    corners.push_back(T_camera_board * c);
  const auto px = ProjectPoints(corners, camera.color);
  for (int k = 0; k < 4; ++k) view.corners_px[k] = px[k];
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j) {
      const Eigen::Vector3d p(0.005 * i, 0.005 * j, 0);
      if (p.norm() > 0.058 ||
          (std::abs(p.x()) < 0.02 && std::abs(p.y()) < 0.02))
        continue;
      view.depth_points.push_back(T_camera_board * p);
    }
  CompleteViewGeometry(board, camera, ObserveOptions{}, &view);
  return view;
}

struct Scene {
  Observations obs;
  Rigid3 T_board_psm1, T_board_psm2, T_board_ecm;
  Rigid3 T_board_camera;  // fixed camera
  Rigid3 T_tip_camera;    // ECM-mounted camera
};

Scene MakeScene(bool ecm_mounted, bool distortion) {
  Scene s;
  s.obs.board = CircleBoard();
  s.T_board_psm1 =
      Rigid3::FromRotationVector({0.3, -0.2, 2.0}, {0.10, -0.05, 0.15});
  s.T_board_psm2 =
      Rigid3::FromRotationVector({-0.4, 0.1, -2.2}, {-0.12, 0.03, 0.14});
  s.T_board_ecm =
      Rigid3::FromRotationVector({2.5, 0.3, 0.2}, {0.01, -0.2, 0.35});
  s.obs.arms.push_back(TouchAll("PSM1", s.obs.board, s.T_board_psm1));
  s.obs.arms.push_back(TouchAll("PSM2", s.obs.board, s.T_board_psm2));
  Camera camera;
  camera.mount = ecm_mounted ? "ECM" : "fixed";
  if (distortion) camera.color.distortion = {0.12, -0.25, 0.001, -0.0015, 0.1};
  s.obs.camera = camera;
  s.T_board_camera = LookAt({0.05, -0.15, 0.25}, {0.005, 0.0, 0.0}, {0, 1, 0});
  s.T_tip_camera =
      Rigid3::FromRotationVector({0.05, -0.03, 1.2}, {0.004, 0.012, 0.03});
  if (!ecm_mounted) {
    for (size_t v = 0; v < 3; ++v)
      s.obs.views.push_back(
          MakeView(v, s.obs.board, camera, s.T_board_camera.inverse()));
    return s;
  }
  s.obs.arms.push_back(TouchAll("ECM", s.obs.board, s.T_board_ecm));
  const std::vector<Eigen::Vector3d> eyes = {
      {0.0, -0.1, 0.28},  {0.12, 0.0, 0.26},  {-0.1, 0.08, 0.27},
      {0.05, 0.12, 0.25}, {-0.08, -0.1, 0.3}, {0.02, 0.02, 0.32}};
  const std::vector<Eigen::Vector3d> ups = {{0, 1, 0},    {1, 0.3, 0},
                                            {-0.4, 1, 0}, {1, -1, 0},
                                            {0.2, 1, 0},  {-1, 0, 0}};
  for (size_t v = 0; v < eyes.size(); ++v) {
    const Rigid3 T_board_camera = LookAt(eyes[v], {0.003, -0.002, 0}, ups[v]);
    ViewObservations view =
        MakeView(v, s.obs.board, camera, T_board_camera.inverse());
    // T_board_ecm * T_ecm_tip * X = T_board_camera.
    view.T_arm_tip =
        s.T_board_ecm.inverse() * T_board_camera * s.T_tip_camera.inverse();
    s.obs.views.push_back(view);
  }
  return s;
}

void ExpectTransform(const Calibration& cal, const std::string& parent,
                     const std::string& child, const Rigid3& truth,
                     double t_tol, double r_tol) {
  const TransformEstimate* e = cal.Find(parent, child);
  ASSERT_NE(e, nullptr) << cal.method << ": no " << parent << "->" << child;
  EXPECT_LT(TranslationError(e->T_parent_child, truth), t_tol)
      << cal.method << " " << parent << "->" << child;
  EXPECT_LT(RotationError(e->T_parent_child, truth), r_tol)
      << cal.method << " " << parent << "->" << child;
}

// ---- Hand-computed unit cases ---------------------------------------------

TEST(Fit2DRigidTest, QuarterTurnByHand) {
  // a rotated by +90 deg and shifted by (1, 2): (x, y) -> (1 - y, 2 + x).
  const std::vector<Eigen::Vector2d> a = {{1, 0}, {0, 1}, {-1, 0}, {0, -2}};
  std::vector<Eigen::Vector2d> b;
  for (const auto& p : a) b.emplace_back(1 - p.y(), 2 + p.x());
  Eigen::Matrix2d R;
  Eigen::Vector2d t;
  Fit2DRigid(a, b, &R, &t);
  EXPECT_NEAR(R(0, 0), 0, 1e-12);
  EXPECT_NEAR(R(1, 0), 1, 1e-12);
  EXPECT_NEAR(R(0, 1), -1, 1e-12);
  EXPECT_NEAR(t.x(), 1, 1e-12);
  EXPECT_NEAR(t.y(), 2, 1e-12);
}

TEST(Fit2DRigidTest, LeastSquaresAngleWithSymmetricNoise) {
  // Two points at +/-1 on x, targets rotated by +0.1 and +0.3 rad: the LS
  // angle is their mean 0.2 (equal lever arms).
  const std::vector<Eigen::Vector2d> a = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  const std::vector<Eigen::Vector2d> b = {{std::cos(0.1), std::sin(0.1)},
                                          {-std::cos(0.1), -std::sin(0.1)},
                                          {-std::sin(0.3), std::cos(0.3)},
                                          {std::sin(0.3), -std::cos(0.3)}};
  Eigen::Matrix2d R;
  Eigen::Vector2d t;
  Fit2DRigid(a, b, &R, &t);
  EXPECT_NEAR(std::atan2(R(1, 0), R(0, 0)), 0.2, 1e-12);
  EXPECT_NEAR(t.norm(), 0, 1e-12);
}

TEST(KabschTest, RecoversKnownTransformAndIsProper) {
  const Rigid3 T = Rigid3::FromRotationVector({0.2, -1.0, 0.5}, {1, 2, 3});
  // Planar points: the SVD has a zero singular value, where a naive Kabsch
  // may return a reflection.
  std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}},
                               b;
  for (const auto& p : a) b.push_back(T * p);
  const Rigid3 est = KabschRegistration(a, b);
  EXPECT_LT(TranslationError(est, T), 1e-12);
  EXPECT_LT(RotationError(est, T), 1e-12);
  EXPECT_NEAR(est.rotation().determinant(), 1.0, 1e-12);
  EXPECT_THROW(KabschRegistration({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}},
                                  {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}),
               CalibrationError);
}

TEST(RotationAveragingTest, SymmetricPairAveragesToIdentity) {
  const double theta = 0.4;
  const Eigen::Matrix3d R =
      AverageRotations({ExpSO3({0, 0, theta}), ExpSO3({0, 0, -theta})});
  EXPECT_LT((R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(RotationAveragingTest, WeightedSameAxisIsWeightedAngle) {
  // About one axis the geodesic mean is the weighted mean angle:
  // (1 * 0.1 + 3 * 0.5) / 4 = 0.4 rad.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  const Eigen::Matrix3d R =
      AverageRotations({ExpSO3(0.1 * axis), ExpSO3(0.5 * axis)}, {1.0, 3.0});
  EXPECT_LT((LogSO3(R) - 0.4 * axis).norm(), 1e-12);
}

TEST(RotationAveragingTest, NotTheQuaternionComponentMean) {
  // Three rotations about different axes: the Karcher mean satisfies
  // sum Log(R^T R_i) = 0 (first-order optimality), checked directly.
  const std::vector<Eigen::Matrix3d> Rs = {
      ExpSO3({0.9, 0, 0}), ExpSO3({0, 0.9, 0}), ExpSO3({0, 0, 0.9})};
  const Eigen::Matrix3d R = AverageRotations(Rs);
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (const auto& Ri : Rs) g += LogSO3(R.transpose() * Ri);
  EXPECT_LT(g.norm(), 1e-10);
}

ToolPoints PointsOf(const Board& board, const Rigid3& T_board_tool,
                    bool with_top) {
  ToolPoints p;
  p.tool = "PSM1";
  for (const auto& dot : board.dots) {
    p.points_in_tool.push_back(T_board_tool.inverse() * dot.xyz);
    p.points_in_board.push_back(dot.xyz);
  }
  if (with_top) {
    p.top_in_tool = T_board_tool.inverse() * *board.top->xyz;
    p.top_in_board = *board.top->xyz;
  }
  return p;
}

TEST(ToolFrameClosedFormTest, HandCaseFlippedBoard) {
  // Tool frame = board turned upside down (180 deg about x) and shifted:
  // the board's +z is the tool's -z, so the orientation matters.
  const Board board = CircleBoard();
  const Rigid3 T_board_tool(ExpSO3({M_PI, 0, 0}), Eigen::Vector3d(0.1, 0, 0));
  for (bool with_top : {true, false}) {
    const Rigid3 T =
        ToolFrameClosedForm(PointsOf(board, T_board_tool, with_top));
    EXPECT_LT(TranslationError(T, T_board_tool), 1e-12);
    EXPECT_LT(RotationError(T, T_board_tool), 1e-12);
  }
}

TEST(ToolFrameClosedFormTest, OutOfPlaneTouchExcludedFromOrigin) {
  const Board board = CircleBoard();
  const Rigid3 T_board_tool =
      Rigid3::FromRotationVector({0.3, 0.2, -1.0}, {0.05, 0.1, -0.2});
  ToolPoints p = PointsOf(board, T_board_tool, true);
  // Dot 2 touched 6 mm above the board (the tool hit the rim of the dot).
  p.points_in_tool[2] = T_board_tool.inverse() *
                        (board.dots[2].xyz + Eigen::Vector3d(0, 0, 0.006));
  const Rigid3 T = ToolFrameClosedForm(p);
  EXPECT_LT(TranslationError(T, T_board_tool), 1e-12);
  EXPECT_LT(RotationError(T, T_board_tool), 1e-12);
}

TEST(ToolFrameClosedFormTest, DegenerateCasesThrow) {
  const Board board = CircleBoard();
  const Rigid3 T_board_tool =
      Rigid3::FromRotationVector({0.1, 0.2, 0.3}, {0.01, 0.02, 0.03});
  ToolPoints base = PointsOf(board, T_board_tool, true);

  ToolPoints two = base;  // fewer than 3 distinct dots (one touched twice)
  two.points_in_tool = {base.points_in_tool[0], base.points_in_tool[1],
                        base.points_in_tool[1]};
  two.points_in_board = {base.points_in_board[0], base.points_in_board[1],
                         base.points_in_board[1]};
  EXPECT_THROW(ToolFrameClosedForm(two), CalibrationError);

  ToolPoints collinear = base;  // dots 0, 4 and the board centre
  collinear.points_in_board = {board.dots[0].xyz, board.dots[4].xyz,
                               Eigen::Vector3d::Zero()};
  collinear.points_in_tool.clear();
  for (const auto& b : collinear.points_in_board)
    collinear.points_in_tool.push_back(T_board_tool.inverse() * b);
  EXPECT_THROW(ToolFrameClosedForm(collinear), CalibrationError);

  ToolPoints top_on_plane = base;
  top_on_plane.top_in_tool =
      T_board_tool.inverse() * Eigen::Vector3d(0, 0, 0.001);
  try {
    ToolFrameClosedForm(top_on_plane);
    ADD_FAILURE() << "no error for a top point on the plane";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("top point"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("PSM1"), std::string::npos);
  }

  ToolPoints top_below = base;  // top touched below: contradicts the dot order
  top_below.top_in_tool = T_board_tool.inverse() * Eigen::Vector3d(0, 0, -0.05);
  EXPECT_THROW(ToolFrameClosedForm(top_below), CalibrationError);
}

// ---- Noise-free scenes: every method recovers the truth ----------------

// 1e-6 m / 1e-5 rad is the requirement; the observations are exact,
// so only round-off (and OpenCV's iterative solvers) remain.
constexpr double kTolT = 1e-6, kTolR = 1e-5;

TEST(SeedMethodsTest, FixedCameraNoiseFreeEveryMethod) {
  for (bool distortion : {false, true}) {
    const Scene s = MakeScene(false, distortion);
    const auto methods = AvailableSeedMethods(s.obs);
    EXPECT_EQ(methods,
              (std::vector<std::string>{"closed-form", "kabsch", "mono"}));
    for (const auto& m : methods) {
      const Calibration cal = SolveSeedMethod(s.obs, m);
      EXPECT_EQ(cal.method, m);
      ExpectTransform(cal, "board", "PSM1", s.T_board_psm1, kTolT, kTolR);
      ExpectTransform(cal, "board", "PSM2", s.T_board_psm2, kTolT, kTolR);
      ExpectTransform(cal, "board", "camera", s.T_board_camera, kTolT, kTolR);
    }
  }
}

TEST(SeedMethodsTest, EcmMountedNoiseFreeEveryMethod) {
  for (bool distortion : {false, true}) {
    const Scene s = MakeScene(true, distortion);
    const auto methods = AvailableSeedMethods(s.obs);
    EXPECT_EQ(methods.size(), 10u);  // closed-form, kabsch, mono, 7 OpenCV
    for (const auto& m : methods) {
      const Calibration cal = SolveSeedMethod(s.obs, m);
      ExpectTransform(cal, "board", "PSM1", s.T_board_psm1, kTolT, kTolR);
      ExpectTransform(cal, "board", "PSM2", s.T_board_psm2, kTolT, kTolR);
      ExpectTransform(cal, "board", "ECM", s.T_board_ecm, kTolT, kTolR);
      ExpectTransform(cal, "ECM_tip", "camera", s.T_tip_camera, kTolT, kTolR);
      EXPECT_EQ(cal.Find("board", "camera"), nullptr);
    }
  }
}

TEST(SeedMethodsTest, EcmWithoutTouchesFallsBackToHandEye) {
  Scene s = MakeScene(true, false);
  s.obs.arms.pop_back();  // ECM did not touch
  const Calibration cal = SolveSeedMethod(s.obs, "closed-form");
  ExpectTransform(cal, "board", "ECM", s.T_board_ecm, kTolT, kTolR);
  ExpectTransform(cal, "ECM_tip", "camera", s.T_tip_camera, kTolT, kTolR);
  EXPECT_FALSE(cal.warnings.empty());
}

TEST(SeedMethodsTest, NoisyTouchesGiveSmallErrors) {
  // 1 mm touch noise on 9 touches: errors of a few mm and ~1 deg at most.
  Scene s = MakeScene(false, false);
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0, 1e-3);
  for (auto& arm : s.obs.arms)
    for (auto& t : arm.touches)
      t.p_in_arm += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  for (const auto& m : {"closed-form", "kabsch"}) {
    const Calibration cal = SolveSeedMethod(s.obs, m);
    ExpectTransform(cal, "board", "PSM1", s.T_board_psm1, 4e-3, 3 * M_PI / 180);
    ExpectTransform(cal, "board", "PSM2", s.T_board_psm2, 4e-3, 3 * M_PI / 180);
  }
}

TEST(SeedMethodsTest, MissingMarkerWarnsAndNoMarkerThrows) {
  Scene s = MakeScene(false, false);
  s.obs.views[1].marker_found = false;
  const Calibration cal = SolveSeedMethod(s.obs, "closed-form");
  ExpectTransform(cal, "board", "camera", s.T_board_camera, kTolT, kTolR);
  ASSERT_EQ(cal.warnings.size(), 1u);
  EXPECT_NE(cal.warnings[0].find("view 1"), std::string::npos);
  for (auto& v : s.obs.views) v.marker_found = false;
  EXPECT_THROW(SolveSeedMethod(s.obs, "closed-form"), CalibrationError);
}

TEST(SeedMethodsTest, DegenerateArmAndUnknownMethod) {
  Scene s = MakeScene(false, false);
  s.obs.arms[0].touches.resize(2);  // PSM1 touched 2 dots only
  try {
    SolveSeedMethod(s.obs, "closed-form");
    ADD_FAILURE() << "no error for 2 touches";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("PSM1"), std::string::npos);
  }
  EXPECT_THROW(SolveSeedMethod(MakeScene(false, false).obs, "opencv-park"),
               InputError);  // not applicable to a fixed camera
}

// ---- With the simulator ---------------------------------------------------

void ExpectMatchesTruth(const Calibration& cal, const Calibration& truth,
                        double t_tol, double r_tol) {
  for (const auto& t : truth.transforms)
    ExpectTransform(cal, t.parent, t.child, t.T_parent_child, t_tol, r_tol);
}

TEST(SeedMethodsSimulatorTest, NoiseFreeObservationsEveryMethod) {
  for (const char* name : {"noise-free-fixed", "noise-free-ecm"}) {
    std::mt19937 rng(21);
    SimTruth truth;
    const Observations obs =
        SimulateObservations(BuiltinScenario(name), rng, &truth);
    for (const auto& m : AvailableSeedMethods(obs)) {
      SCOPED_TRACE(std::string(name) + " " + m);
      ExpectMatchesTruth(SolveSeedMethod(obs, m), truth.truth, kTolT, kTolR);
    }
  }
}

// Rendered images and depth, written to disk and read back: the whole front
// end. Bounds are plausibility bounds: arms touch with 0.5-1 mm noise on a
// 50 mm circle (rotation sigma ~0.6 deg, 3 deg = 5 sigma), the camera sees
// the marker with 2 grey levels of noise and correlated depth errors of
// ~0.3 mm.
TEST(SeedMethodsSimulatorTest, RenderedSessionEndToEnd) {
  for (const char* name : {"paper-fixed-camera", "ecm-mounted"}) {
    SCOPED_TRACE(name);
    std::mt19937 rng(31);
    Scenario scenario = BuiltinScenario(name);
    scenario.supersample = 2;  // keeps the test fast; edges still sub-pixel
    const SimulatedSession sim = SimulateSession(scenario, rng);
    const std::filesystem::path dir =
        std::filesystem::path(TOUCHCAL_BINARY_DIR) / "test_sessions" /
        (std::string("closed_form_") + name);
    // WriteSimulatedSession creates the session folder, not its parent.
    std::filesystem::create_directories(dir.parent_path());
    WriteSimulatedSession(sim, dir, /*overwrite=*/true);
    const Session session = LoadSession(dir);
    const Observations obs = Observe(session);
    EXPECT_EQ(obs.NumViewsWithMarker(), static_cast<int>(session.views.size()));
    for (const auto& view : obs.views) {
      ASSERT_TRUE(view.plane_in_camera.has_value());
      const Rigid3& T_true = sim.truth.T_camera_board[view.view_index];
      // PnP with edge-line corners: sub-mm; the aligned pose inherits the
      // depth error field (offset and tilt ~0.3 mm, 1-sigma).
      EXPECT_LT(TranslationError(view.T_camera_board_pnp, T_true), 1e-3);
      EXPECT_LT(TranslationError(view.T_camera_board_aligned, T_true), 2e-3);
      EXPECT_LT(RotationError(view.T_camera_board_aligned, T_true),
                1.0 * M_PI / 180);
      // Reference dots: found near their true projections (the detector
      // reaches ~0.05 px on these images; 0.3 px = corner_sigma_px).
      EXPECT_EQ(view.dots_px.size(), session.board.dots.size());
      for (const auto& [dot, px] : view.dots_px) {
        const Eigen::Vector2d truth = ProjectPoints(
            {T_true * sim.truth.true_dots[dot]}, session.camera->color)[0];
        EXPECT_LT((px - truth).norm(), 0.3) << "dot " << dot;
      }
    }
    for (const auto& m : AvailableSeedMethods(obs)) {
      SCOPED_TRACE(m);
      const Calibration cal = SolveSeedMethod(obs, m);
      for (const auto& t : sim.truth.truth.transforms) {
        // OpenCV's Andreff and Li lose the hand-eye translation when the
        // marker stays near the image centre (every view sees it at about
        // the same t_camera_board); only their rotations are bounded.
        const bool loose_t = t.child == "camera" || t.child == "ECM";
        const bool weak = m == "opencv-andreff" || m == "opencv-li";
        // A rotation error of an arm moves its far origin by |t| times that
        // error (the ECM base is ~0.3 m from the board); the hand-eye
        // inherits the ECM's error over the same lever. The fixed camera
        // depends on the marker and depth only.
        double r_tol = 3.0 * M_PI / 180;
        double lever = t.T_parent_child.t.norm();
        if (t.child == "camera" && t.parent != "board") {
          const auto* ecm = sim.truth.truth.Find("board", "ECM");
          ASSERT_NE(ecm, nullptr);
          lever = ecm->T_parent_child.t.norm();
        }
        double t_tol = 3e-3 + lever * r_tol;
        if (t.child == "camera" && t.parent == "board") {
          t_tol = 2e-3;
          r_tol = 0.5 * M_PI / 180;
        }
        ExpectTransform(cal, t.parent, t.child, t.T_parent_child,
                        (weak && loose_t) ? 0.1 : t_tol, r_tol);
      }
    }
  }
}

}  // namespace
}  // namespace touchcal
