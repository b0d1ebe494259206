// Simulated sessions: the truth draws shared by both modes, the full
// rendering mode and the fast observation-level mode.
//
// Order of the random draws (one std::mt19937, never reseeded), identical in
// both modes so that one seed gives one truth:
//   1. board manufacturing error of every dot,
//   2. camera poses of the views (arm-mounted camera) and the recorded tip
//      poses' kinematic noise,
//   3. touches, arm by arm (outlier choice, contact error, sample jitter),
//   4. the correlated depth field of every view,
// then the mode's own draws (image and depth noise, or corner and depth-point
// noise), view by view, and last
//   5. the extra cameras (Scenario::more_cameras): camera by camera a right
//      eye's declared T_left_right, the depth field of every view, and (full
//      mode) its images view by view,
// so that a scenario without extra cameras draws exactly as before and
// adding one changes nothing of the first camera's data.
#include "touchcal/simulator.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "src/core/text_util.h"
#include "src/io/yaml_io.h"
#include "src/sim/sim_internal.h"
#include "touchcal/board_alignment.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/output_folder.h"
#include "touchcal/plane_fit.h"
#include "touchcal/png_io.h"
#include "touchcal/rig.h"

namespace touchcal {
namespace {

std::array<Eigen::Vector3d, 4> MarkerCorners(double s) {
  return {Eigen::Vector3d(-s / 2, s / 2, 0), Eigen::Vector3d(s / 2, s / 2, 0),
          Eigen::Vector3d(s / 2, -s / 2, 0),
          Eigen::Vector3d(-s / 2, -s / 2, 0)};
}

}  // namespace

bool sim::BoardVisibleIn(double marker_size, int depth_border_px,
                         const ColorIntrinsics& K, const Rigid3& T_camera_board,
                         const std::vector<Eigen::Vector3d>& dots) {
  std::vector<Eigen::Vector3d> pts(dots.begin(), dots.end());
  for (const Eigen::Vector3d& c : MarkerCorners(marker_size)) pts.push_back(c);
  const double margin = 15.0;
  for (const Eigen::Vector3d& p : pts) {
    const Eigen::Vector3d pc = T_camera_board * p;
    if (pc.z() <= 0.05) return false;
    const Eigen::Vector2d px = sim::ProjectToPixel(K, pc);
    if (px.x() < std::max<double>(margin, depth_border_px + margin) ||
        px.y() < margin || px.x() > K.width - 1 - margin ||
        px.y() > K.height - 1 - margin)
      return false;
  }
  return true;
}

Scenario sim::ExtraCameraScenario(const Scenario& scenario,
                                  const SimExtraCamera& x) {
  Scenario out = scenario;
  out.more_cameras.clear();
  out.has_camera = true;
  out.camera = x.camera;
  out.T_board_camera = x.T_board_camera;
  out.blur_sigma_px = x.blur_sigma_px;
  out.image_noise = x.image_noise;
  out.supersample = x.supersample;
  out.depth_hole_fraction = x.depth_hole_fraction;
  out.depth_border_px = x.depth_border_px;
  out.depth_scale_bias = 0.0;
  out.depth_misregistration_px = Eigen::Vector2d::Zero();
  return out;
}

namespace {

namespace fs = std::filesystem;

constexpr double kDeg = kDegToRad;  // degrees -> radians

Eigen::Vector3d Gaussian3(std::mt19937& rng, double sigma) {
  std::normal_distribution<double> n01(0.0, 1.0);
  const double x = n01(rng), y = n01(rng), z = n01(rng);
  return sigma * Eigen::Vector3d(x, y, z);
}

// Rounds to 1 nm: readable files, far below any noise of the model.
Eigen::Vector3d RoundNm(const Eigen::Vector3d& p) {
  return (p * 1e9).array().round() / 1e9;
}

// The board is inside the colour image, and in the right eye's of a stereo
// camera.
bool BoardVisible(const Scenario& sc, const Rigid3& T_camera_board,
                  const std::vector<Eigen::Vector3d>& dots) {
  const double s = sc.board.marker.size;
  const int band = sc.depth_border_px;
  if (!sim::BoardVisibleIn(s, band, sc.camera.color, T_camera_board, dots))
    return false;
  if (!sc.camera.right) return true;
  return sim::BoardVisibleIn(
      s, band, sc.camera.right->color,
      sc.camera.right->T_left_right.inverse() * T_camera_board, dots);
}

// Camera poses T_board_camera of an arm-mounted camera: views spread in
// azimuth around the board, tilted by about view_spread_deg, rolled, at
// about camera_distance, aimed near the centre.
std::vector<Rigid3> DrawMountedViews(const Scenario& sc,
                                     const std::vector<Eigen::Vector3d>& dots,
                                     std::mt19937& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Rigid3> views;
  for (int i = 0; i < sc.num_views; ++i) {
    Rigid3 T_board_camera;
    bool ok = false;
    for (int attempt = 0; attempt < 200 && !ok; ++attempt) {
      // Shrink the spread if the board keeps leaving the image.
      const double shrink = attempt < 100 ? 1.0 : 0.5;
      const double azimuth =
          2 * M_PI * (i + 0.5 * (u01(rng) - 0.5)) / sc.num_views;
      const double tilt =
          shrink * sc.view_spread_deg * kDeg * (0.5 + 0.7 * u01(rng));
      const double distance = sc.camera_distance * (0.9 + 0.2 * u01(rng));
      const double roll = (u01(rng) - 0.5) * 120.0 * kDeg;
      // Two statements: the order of evaluation of a call's arguments is
      // unspecified (g++ and clang differ), and the same seed must draw the
      // same session with every compiler.
      // (y is drawn first: the order g++ used, which made the bundled
      // datasets.)
      const double target_y = 0.02 * (u01(rng) - 0.5);
      const double target_x = 0.02 * (u01(rng) - 0.5);
      const Eigen::Vector3d target(target_x, target_y, 0.0);
      const Eigen::Vector3d eye =
          target +
          distance * Eigen::Vector3d(std::sin(tilt) * std::cos(azimuth),
                                     std::sin(tilt) * std::sin(azimuth),
                                     std::cos(tilt));
      T_board_camera = sim::LookAtBoard(eye, target, roll);
      ok = BoardVisible(sc, T_board_camera.inverse(), dots);
    }
    if (!ok) {
      throw InputError(sc.name, "camera_distance",
                       "cannot place view " + std::to_string(i) +
                           " so that the board is inside the image; increase "
                           "camera_distance or reduce view_spread_deg");
    }
    views.push_back(T_board_camera);
  }
  return views;
}

std::vector<Touch> DrawTouches(const Scenario& sc, const SimArm& arm,
                               const std::vector<Eigen::Vector3d>& true_dots,
                               std::mt19937& rng, SimTruth* truth) {
  const Board& board = sc.board;
  std::vector<int> ids = arm.touched_dots;
  if (ids.empty())
    for (const Dot& d : board.dots) ids.push_back(d.id);
  // Which contacts are mis-touches: a partial Fisher-Yates draw.
  std::vector<size_t> order(ids.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (int k = 0; k < arm.outliers; ++k) {
    std::uniform_int_distribution<size_t> pick(k, order.size() - 1);
    std::swap(order[k], order[pick(rng)]);
  }
  std::vector<bool> is_outlier(ids.size(), false);
  for (int k = 0; k < arm.outliers; ++k) is_outlier[order[k]] = true;

  const Rigid3 T_arm_board = arm.T_board_arm.inverse();
  std::uniform_real_distribution<double> angle(0.0, 2 * M_PI);
  auto contact = [&](const Eigen::Vector3d& p_board) {
    // One contact error, then the jitter of each reading, then the arm's
    // systematic scale error on what it reports.
    const Eigen::Vector3d p_arm =
        T_arm_board * p_board + Gaussian3(rng, arm.touch_noise);
    std::vector<Eigen::Vector3d> samples;
    for (int s = 0; s < arm.samples_per_touch; ++s) {
      const Eigen::Vector3d jitter = arm.samples_per_touch > 1
                                         ? Gaussian3(rng, arm.sample_jitter)
                                         : Eigen::Vector3d::Zero();
      samples.push_back(RoundNm((p_arm + jitter) * (1.0 + arm.scale_error)));
    }
    return samples;
  };

  std::vector<Touch> touches;
  for (size_t i = 0; i < ids.size(); ++i) {
    Eigen::Vector3d p_board = true_dots[board.DotIndex(ids[i])];
    if (is_outlier[i]) {
      const double a = angle(rng);
      const Eigen::Vector3d disp =
          arm.outlier_size * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
      p_board += disp;
      truth->outliers.push_back({arm.name, ids[i], disp});
    }
    Touch t;
    t.dot = ids[i];
    t.samples = contact(p_board);
    touches.push_back(t);
  }
  if (arm.touch_top && board.top && board.top->xyz) {
    Touch t;
    t.is_top = true;
    t.samples = contact(*board.top->xyz);
    touches.push_back(t);
  }
  return touches;
}

std::string ViewFile(const std::string& folder, size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s/%03zu.png", folder.c_str(), i);
  return name;
}

// Everything that both modes share.
struct Drawn {
  Session session;
  SimTruth truth;
};

Drawn DrawTruth(const Scenario& sc, std::mt19937& rng) {
  ValidateScenario(sc, sc.name);
  Drawn out;
  SimTruth& truth = out.truth;
  Session& session = out.session;
  session.name = sc.name;
  session.board = sc.board;

  // 1. Board manufacturing error.
  std::normal_distribution<double> n01(0.0, 1.0);
  for (const Dot& d : sc.board.dots) {
    const double ex = n01(rng), ey = n01(rng), ez = n01(rng);
    truth.true_dots.push_back(d.xyz +
                              Eigen::Vector3d(sc.board_in_plane_error * ex,
                                              sc.board_in_plane_error * ey,
                                              sc.board_flatness_error * ez));
  }

  // 2. Camera poses.
  const SimArm* mount_arm = nullptr;
  if (sc.has_camera && !sc.camera.IsFixed()) {
    for (const SimArm& a : sc.arms)
      if (a.name == sc.camera.mount) mount_arm = &a;
  }
  if (sc.has_camera) {
    std::vector<Rigid3> T_board_cameras;
    if (mount_arm) {
      T_board_cameras = DrawMountedViews(sc, truth.true_dots, rng);
    } else {
      T_board_cameras.assign(sc.num_views, sc.T_board_camera);
      if (!BoardVisible(sc, sc.T_board_camera.inverse(), truth.true_dots)) {
        throw InputError(sc.name, "camera.pose",
                         "the fixed camera does not see the whole board "
                         "(marker and dots)");
      }
    }
    session.camera = sc.camera;
    for (size_t i = 0; i < T_board_cameras.size(); ++i) {
      truth.T_camera_board.push_back(T_board_cameras[i].inverse());
      View v;
      v.color = ViewFile("color", i);
      if (sc.camera.depth_source == DepthSource::kMeasured)
        v.depth = ViewFile("depth", i);
      if (sc.camera.right) v.right = ViewFile("right", i);
      if (mount_arm) {
        // T_arm_tip = T_board_arm^-1 T_board_camera T_tip_camera^-1.
        const Rigid3 T_arm_tip = mount_arm->T_board_arm.inverse() *
                                 T_board_cameras[i] * sc.T_tip_camera.inverse();
        truth.T_arm_tip.push_back(T_arm_tip);
        Vector6d noise;
        noise.head<3>() = Gaussian3(rng, sc.arm_pose_noise_t);
        noise.tail<3>() = Gaussian3(rng, sc.arm_pose_noise_r);
        Rigid3 recorded = Perturb(T_arm_tip, noise);
        recorded.t = RoundNm(recorded.t);
        v.arm_pose = recorded;
      }
      session.views.push_back(v);
    }
  }

  // 2b. A stereo camera's declared calibration: T_left_right drawn from its
  // declared covariance around the truth (the scenario's).
  if (sc.has_camera && sc.camera.right && sc.camera.right->covariance) {
    const Eigen::LLT<Matrix6d> llt(*sc.camera.right->covariance);
    Vector6d z;
    for (int k = 0; k < 6; ++k) z[k] = n01(rng);
    session.camera->right->T_left_right =
        Perturb(sc.camera.right->T_left_right, llt.matrixL() * z);
  }

  // 3. Touches.
  for (const SimArm& a : sc.arms) {
    Arm arm;
    arm.name = a.name;
    arm.touch_sigma = a.touch_sigma;
    arm.touches = DrawTouches(sc, a, truth.true_dots, rng, &truth);
    session.arms.push_back(arm);
  }

  // 4. Correlated depth field per view. A static field is the first view's
  // in every view; the other views' fields are still drawn so that the
  // option changes no other draw of the session.
  for (size_t i = 0; i < session.views.size(); ++i)
    truth.depth_fields.push_back(
        sim::DrawDepthField(sc.depth_error, sc.correlated_depth, rng));
  if (sc.depth_error.is_static) {
    for (size_t i = 1; i < truth.depth_fields.size(); ++i)
      truth.depth_fields[i] = truth.depth_fields[0];
  }
  truth.depth_scale_bias = sc.depth_scale_bias;
  truth.depth_misregistration_px = sc.depth_misregistration_px;
  truth.depth_field_static = sc.depth_error.is_static;

  Calibration& cal = truth.truth;
  cal.method = "truth";
  cal.status = SolveStatus::kSimulated;
  cal.status_detail = "scenario " + sc.name;
  for (const SimArm& a : sc.arms) {
    TransformEstimate e;
    e.parent = "board";
    e.child = a.name;
    e.T_parent_child = a.T_board_arm;
    cal.Set(e);
  }
  if (sc.has_camera) {
    // The camera's transform as every result names it (rig.h).
    const FramePair frames = Rig::Of(session).CameraFrames();
    TransformEstimate e;
    e.parent = frames.parent;
    e.child = frames.child;
    e.T_parent_child = mount_arm ? sc.T_tip_camera : sc.T_board_camera;
    cal.Set(e);
    if (sc.camera.right) {
      const FramePair right = Rig::Of(session).RightEyeFrames();
      cal.Set({right.parent, right.child, sc.camera.right->T_left_right,
               std::nullopt});
    }
  }
  for (size_t i = 0; i < sc.board.dots.size(); ++i)
    cal.dot_corrections[sc.board.dots[i].id] =
        truth.true_dots[i] - sc.board.dots[i].xyz;
  // The true pose of every view (the recorded tip poses carry
  // arm_pose_noise), quaternions with w >= 0 as the reader returns them.
  auto canonical = [](Rigid3 T) {
    if (T.q.w() < 0) T.q.coeffs() = -T.q.coeffs();
    return T;
  };
  for (size_t i = 0; i < truth.T_camera_board.size(); ++i) {
    ViewTruth v;
    v.view = static_cast<int>(i);
    v.T_board_camera = canonical(truth.T_camera_board[i].inverse());
    if (i < truth.T_arm_tip.size()) v.T_arm_tip = canonical(truth.T_arm_tip[i]);
    cal.views.push_back(v);
  }
  return out;
}

// 5. The extra cameras, after every other draw (full mode: after the first
// camera's images): per camera a right eye's declared T_left_right (drawn
// from its covariance around the truth), then its depth field of every view.
void DrawExtraCameras(const Scenario& sc, std::mt19937& rng, Drawn* drawn) {
  if (sc.more_cameras.empty()) return;
  Session& session = drawn->session;
  SimTruth& truth = drawn->truth;
  std::normal_distribution<double> n01(0.0, 1.0);
  session.cameras_list = true;
  for (const SimExtraCamera& x : sc.more_cameras) {
    Camera camera = x.camera;
    if (camera.right && camera.right->covariance) {
      const Eigen::LLT<Matrix6d> llt(*camera.right->covariance);
      Vector6d z;
      for (int k = 0; k < 6; ++k) z[k] = n01(rng);
      camera.right->T_left_right =
          Perturb(x.camera.right->T_left_right, llt.matrixL() * z);
    }
    const bool depth = camera.depth_source == DepthSource::kMeasured;
    std::vector<SimDepthField> fields;
    for (size_t i = 0; depth && i < session.views.size(); ++i)
      fields.push_back(
          sim::DrawDepthField(sc.depth_error, sc.correlated_depth, rng));
    if (sc.depth_error.is_static)
      for (size_t i = 1; i < fields.size(); ++i) fields[i] = fields[0];
    truth.more_depth_fields.push_back(fields);

    const std::string& name = camera.name;
    for (size_t i = 0; i < session.views.size(); ++i) {
      ViewImages images;
      images.color = ViewFile(name + "/color", i);
      if (depth) images.depth = ViewFile(name + "/depth", i);
      if (camera.right) images.right = ViewFile(name + "/right", i);
      session.views[i].more.push_back(images);
    }
    truth.truth.Set({"board", name, x.T_board_camera, std::nullopt});
    if (camera.right)
      truth.truth.Set(
          {name, name + "_right", x.camera.right->T_left_right, std::nullopt});
    session.more_cameras.push_back(camera);
  }
}

// The images of one camera (sc.camera, sc's image formation) in every view:
// per view its colour image, its depth image (measured depth) and its right
// eye's image (a stereo camera), in this order of the draws.
void RenderCamera(const Scenario& sc, const cv::Mat& cells,
                  const std::vector<Eigen::Vector3d>& true_dots,
                  const std::vector<Rigid3>& T_camera_board,
                  const std::vector<SimDepthField>& depth_fields,
                  std::mt19937& rng, std::vector<cv::Mat>* color,
                  std::vector<cv::Mat>* depth_images,
                  std::vector<cv::Mat>* right) {
  const cv::Mat sample_grid =
      sim::NormalizedSampleGrid(sc.camera.color, sc.supersample);
  // The depth pixel (u, v) looks along colour pixel (u + du, v + dv).
  const cv::Mat pixel_grid = sim::NormalizedSampleGrid(
      sc.camera.color, 1, sc.depth_misregistration_px);
  // The right eye: the same board and truth through T_left_right, with the
  // right eye's intrinsics.
  Scenario right_eye = sc;
  cv::Mat right_grid;
  if (sc.camera.right) {
    right_eye.camera.color = sc.camera.right->color;
    right_grid =
        sim::NormalizedSampleGrid(right_eye.camera.color, sc.supersample);
  }
  const bool depth = sc.camera.depth_source == DepthSource::kMeasured;
  for (size_t i = 0; i < T_camera_board.size(); ++i) {
    color->push_back(sim::RenderColor(sc, cells, true_dots, T_camera_board[i],
                                      sample_grid, rng));
    if (depth)
      depth_images->push_back(sim::RenderDepth(
          sc, T_camera_board[i], depth_fields[i], pixel_grid, rng));
    if (sc.camera.right)
      right->push_back(sim::RenderColor(
          right_eye, cells, true_dots,
          sc.camera.right->T_left_right.inverse() * T_camera_board[i],
          right_grid, rng));
  }
}

}  // namespace

SimulatedSession SimulateSession(const Scenario& scenario, std::mt19937& rng) {
  Drawn drawn = DrawTruth(scenario, rng);
  if (!scenario.has_camera) {
    SimulatedSession sim;
    sim.session = std::move(drawn.session);
    sim.truth = std::move(drawn.truth);
    return sim;
  }
  const cv::Mat cells = sim::MarkerCells(scenario.board.marker, scenario.name);
  SimulatedSession sim;
  RenderCamera(scenario, cells, drawn.truth.true_dots,
               drawn.truth.T_camera_board, drawn.truth.depth_fields, rng,
               &sim.color, &sim.depth, &sim.right);
  DrawExtraCameras(scenario, rng, &drawn);
  const size_t num_views = drawn.session.views.size();
  for (size_t k = 0; k < scenario.more_cameras.size(); ++k) {
    const SimExtraCamera& x = scenario.more_cameras[k];
    sim.more_color.emplace_back();
    sim.more_depth.emplace_back();
    sim.more_right.emplace_back();
    RenderCamera(sim::ExtraCameraScenario(scenario, x), cells,
                 drawn.truth.true_dots,
                 std::vector<Rigid3>(num_views, x.T_board_camera.inverse()),
                 drawn.truth.more_depth_fields[k], rng, &sim.more_color.back(),
                 &sim.more_depth.back(), &sim.more_right.back());
  }
  sim.session = std::move(drawn.session);
  sim.truth = std::move(drawn.truth);
  return sim;
}

// The files of WriteSimulatedSession into a new folder, session.yaml last.
static void WriteSimulatedSessionFiles(const SimulatedSession& sim,
                                       const fs::path& dir);

void WriteSimulatedSession(const SimulatedSession& sim, const fs::path& dir,
                           bool overwrite) {
  std::error_code ec;
  fs::path out = dir.lexically_normal();
  if (!out.empty() && out.filename().empty() && out.has_parent_path()) {
    out = out.parent_path();
  }
  if (out.empty() || out.filename() == "." || out.filename() == "..") {
    throw OutputError("output '" + dir.string() +
                      "': expected the path of a session folder");
  }
  const fs::path parent = out.has_parent_path() ? out.parent_path() : ".";
  CleanStaleTemporaries(parent);
  if (fs::exists(fs::symlink_status(out, ec)) &&
      (fs::is_symlink(fs::symlink_status(out, ec)) ||
       !fs::is_directory(out, ec)))
    throw OutputError("output " + out.string() + " exists and is not a folder");
  // The session folder is created, its parent is not.
  CheckOutputFolderExists(out);
  const bool existed = fs::exists(out, ec);
  if (existed && !fs::is_empty(out, ec)) {
    if (!overwrite) {
      throw OutputError("output folder " + out.string() +
                        " is not empty; choose another folder or use --force");
    }
    // --force replaces only a folder touchcal wrote (D4, D7).
    CheckReplaceableOutputFolder(out);
  }
  // Written into a hidden folder beside the output, then swapped in with one
  // atomic rename: a failure (a full disk) or a kill at any moment leaves the
  // old folder as it was, or the complete new session.
  const fs::path tmp = CreateTemporaryFolderBeside(out, "sim");
  try {
    WriteSimulatedSessionFiles(sim, tmp);
    if (existed) CheckReplaceableOutputFolder(out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  ReplaceFolderAtomic(tmp, out);
}

static void WriteSimulatedSessionFiles(const SimulatedSession& sim,
                                       const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir / "color", ec);
  if (!ec && !sim.depth.empty()) fs::create_directories(dir / "depth", ec);
  if (!ec && !sim.right.empty()) fs::create_directories(dir / "right", ec);
  if (ec) {
    throw OutputError("cannot create " + dir.string() + ": " + ec.message());
  }
  // PNG: maximum compression (the bundled datasets are committed).
  constexpr int kPngLevel = 9;
  for (size_t i = 0; i < sim.color.size(); ++i) {
    const View& v = sim.session.views[i];
    WritePngFile(dir / v.color, sim.color[i], false, kPngLevel);
    if (i < sim.depth.size())
      WritePngFile(dir / v.depth, sim.depth[i], false, kPngLevel);
    if (i < sim.right.size())
      WritePngFile(dir / v.right, sim.right[i], false, kPngLevel);
  }
  // The extra cameras: <name>/{color,depth,right}/NNN.png.
  auto write = [&](const std::vector<std::vector<cv::Mat>>& images, size_t k,
                   auto file_of) {
    for (size_t i = 0; k < images.size() && i < images[k].size(); ++i) {
      const fs::path file = dir / file_of(sim.session.views[i].more[k]);
      fs::create_directories(file.parent_path(), ec);
      if (ec) {
        throw OutputError("cannot create " + file.parent_path().string() +
                          ": " + ec.message());
      }
      WritePngFile(file, images[k][i], false, kPngLevel);
    }
  };
  for (size_t k = 0; k < sim.session.more_cameras.size(); ++k) {
    write(sim.more_color, k, [](const ViewImages& im) { return im.color; });
    write(sim.more_depth, k, [](const ViewImages& im) { return im.depth; });
    write(sim.more_right, k, [](const ViewImages& im) { return im.right; });
  }
  WriteFileAtomic(dir / "ground_truth.yaml", GroundTruthToYaml(sim.truth),
                  false);
  // session.yaml last: a folder with a session.yaml is complete.
  SaveSession(sim.session, dir, false);
}

Observations SimulateObservations(const Scenario& scenario, std::mt19937& rng,
                                  SimTruth* truth_out) {
  Drawn drawn = DrawTruth(scenario, rng);
  const Session& session = drawn.session;
  const SimTruth& truth = drawn.truth;
  Observations obs;
  obs.board = session.board;
  obs.camera = session.camera;
  obs.arms = ObserveArms(session);

  if (scenario.has_camera) {
    const ColorIntrinsics& K = scenario.camera.color;
    const DepthModel& dm = scenario.camera.depth;
    const cv::Mat camera_matrix = K.CameraMatrix();
    const cv::Mat dist = K.DistortionCoeffs();
    const double s = scenario.board.marker.size;
    const auto corners = MarkerCorners(s);
    std::vector<cv::Point3d> object;
    for (const Eigen::Vector3d& c : corners)
      object.emplace_back(c.x(), c.y(), c.z());
    std::normal_distribution<double> n01(0.0, 1.0);
    std::uniform_real_distribution<double> u11(-1.0, 1.0);

    for (size_t i = 0; i < session.views.size(); ++i) {
      const Rigid3& T_camera_board = truth.T_camera_board[i];
      ViewObservations v;
      v.view_index = i;
      v.T_arm_tip = session.views[i].arm_pose;

      // Corners: true projection (with distortion) plus detector noise.
      bool inside = true;
      std::vector<cv::Point2d> image;
      for (size_t k = 0; k < 4; ++k) {
        const Eigen::Vector2d px =
            sim::ProjectToPixel(K, T_camera_board * corners[k]);
        const double nx = n01(rng), ny = n01(rng);
        v.corners_px[k] =
            px + scenario.corner_noise_px * Eigen::Vector2d(nx, ny);
        image.emplace_back(v.corners_px[k].x(), v.corners_px[k].y());
        inside = inside && px.x() >= 0 && px.y() >= 0 &&
                 px.x() <= K.width - 1 && px.y() <= K.height - 1;
      }
      v.marker_found = inside;
      cv::Mat rvec, tvec;
      if (!cv::solvePnP(object, image, camera_matrix, dist, rvec, tvec, false,
                        cv::SOLVEPNP_IPPE_SQUARE)) {
        throw CalibrationError("simulator: solvePnP failed on view " +
                               std::to_string(i));
      }
      v.T_camera_board_pnp = Rigid3::FromRotationVector(
          Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1),
                          rvec.at<double>(2)),
          Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1),
                          tvec.at<double>(2)));

      if (scenario.fast_dot_centres) {
        for (size_t d = 0; d < truth.true_dots.size(); ++d) {
          const Eigen::Vector2d px = sim::ProjectToPixel(
              K, T_camera_board * scenario.board.SeenPoint(truth.true_dots[d]));
          const double nx = n01(rng), ny = n01(rng);
          v.dots_px.emplace_back(
              static_cast<int>(d),
              px + scenario.dot_noise_px * Eigen::Vector2d(nx, ny));
        }
      }
      // A stereo camera's right eye: the same points through T_left_right.
      if (scenario.camera.right) {
        const ColorIntrinsics& KR = scenario.camera.right->color;
        const Rigid3 T_right_board =
            scenario.camera.right->T_left_right.inverse() * T_camera_board;
        for (size_t k = 0; k < 4; ++k) {
          const Eigen::Vector2d px =
              sim::ProjectToPixel(KR, T_right_board * corners[k]);
          const double nx = n01(rng), ny = n01(rng);
          v.right_points.push_back(
              {static_cast<int>(k), corners[k],
               px + scenario.corner_noise_px * Eigen::Vector2d(nx, ny)});
        }
        for (size_t d = 0;
             scenario.fast_dot_centres && d < truth.true_dots.size(); ++d) {
          const Eigen::Vector2d px = sim::ProjectToPixel(
              KR, T_right_board * scenario.board.SeenPoint(truth.true_dots[d]));
          const double nx = n01(rng), ny = n01(rng);
          v.right_dots_px.emplace_back(
              static_cast<int>(d),
              px + scenario.dot_noise_px * Eigen::Vector2d(nx, ny));
        }
      }

      // Depth points: uniform on the board region the front end keeps, each
      // measured along its pixel ray.
      const double R = scenario.fast_depth_radius;
      const double keep_out = 0.5 * s + scenario.fast_depth_margin;
      const SimDepthField& field = truth.depth_fields[i];
      const int wanted = scenario.camera.depth_source == DepthSource::kMeasured
                             ? scenario.fast_depth_points
                             : 0;
      const Eigen::Vector2d& shift = scenario.depth_misregistration_px;
      const bool misregistered = !shift.isZero(0.0);
      const Eigen::Vector3d board_normal = T_camera_board.rotation().col(2);
      const double normal_dot_t = board_normal.dot(T_camera_board.t);
      for (long attempt = 0; static_cast<int>(v.depth_points.size()) < wanted &&
                             attempt < 50L * wanted;
           ++attempt) {
        const double x = R * u11(rng), y = R * u11(rng);
        const double gaussian = n01(rng);
        if (x * x + y * y > R * R) continue;
        if (std::abs(x) <= keep_out && std::abs(y) <= keep_out) continue;
        const Eigen::Vector3d p = T_camera_board * Eigen::Vector3d(x, y, 0);
        if (p.z() <= 0) continue;
        const Eigen::Vector2d px = sim::ProjectToPixel(K, p);
        if (px.x() < scenario.depth_border_px || px.y() < 0 ||
            px.x() > K.width - 1 || px.y() > K.height - 1)
          continue;
        const double z = p.z();
        // Misregistration: the reading at pixel px belongs to the board
        // point seen at colour pixel px + d (its true depth z_seen); it is
        // back-projected along px's ray like the front end does.
        double z_seen = z;
        if (misregistered) {
          const Eigen::Vector2d xy =
              sim::PixelToNormalized(K, px.x() + shift.x(), px.y() + shift.y());
          const double denom =
              board_normal.dot(Eigen::Vector3d(xy.x(), xy.y(), 1));
          if (!(denom < 0)) continue;
          z_seen = normal_dot_t / denom;
        }
        double measured =
            (1.0 + scenario.depth_scale_bias) * z_seen +
            scenario.depth_noise_factor * dm.SigmaZ(z_seen, K.fx) * gaussian +
            field.Evaluate(K, px.x(), px.y(), p);
        if (scenario.fast_quantize_depth)
          measured = std::round(measured / dm.scale) * dm.scale;
        v.depth_points.push_back(p * (measured / z));
      }
      if (v.depth_points.size() >= 3) {
        Plane plane = FitPlaneLeastSquares(v.depth_points);
        OrientPlaneTowards(Eigen::Vector3d::Zero(), &plane);
        v.plane_in_camera = plane;
        v.T_camera_board_aligned =
            AlignPoseToPlane(v.T_camera_board_pnp, plane);
      } else {
        v.warnings.push_back("too few depth points on the board");
        v.T_camera_board_aligned = v.T_camera_board_pnp;
      }
      obs.views.push_back(v);
    }
  }
  // The extra cameras are not observed yet; their truth is drawn after
  // every other draw, as in the full mode.
  DrawExtraCameras(scenario, rng, &drawn);
  if (truth_out) *truth_out = drawn.truth;
  return obs;
}

std::string GroundTruthToYaml(const SimTruth& truth) {
  std::string out = CalibrationToYaml(truth.truth);
  if (truth.depth_scale_bias == 0 && truth.depth_misregistration_px.isZero(0) &&
      !truth.depth_field_static)
    return out;
  using yaml_io::FormatDouble;
  const Eigen::Vector2d& d = truth.depth_misregistration_px;
  out += "simulated_depth:\n";
  out += "  depth_scale_bias: " + FormatDouble(truth.depth_scale_bias) + "\n";
  out += "  depth_misregistration_px: [" + FormatDouble(d.x()) + ", " +
         FormatDouble(d.y()) + "]\n";
  out += std::string("  depth_field_static: ") +
         (truth.depth_field_static ? "true" : "false") + "\n";
  return out;
}

SimDepthTruth SimDepthTruthFromYaml(const std::string& yaml,
                                    const std::string& file_for_errors) {
  const yaml_io::Reader rd(file_for_errors);
  const YAML::Node root = rd.Parse(yaml);
  SimDepthTruth t;
  if (!yaml_io::Reader::Has(root, "simulated_depth")) return t;
  const std::string p = "simulated_depth";
  const YAML::Node n = root[p];
  rd.ExpectMap(n, p);
  if (yaml_io::Reader::Has(n, "depth_scale_bias"))
    t.depth_scale_bias =
        rd.Double(n["depth_scale_bias"], yaml_io::Join(p, "depth_scale_bias"));
  if (yaml_io::Reader::Has(n, "depth_misregistration_px")) {
    const std::vector<double> d =
        rd.Doubles(n["depth_misregistration_px"],
                   yaml_io::Join(p, "depth_misregistration_px"), 2);
    t.depth_misregistration_px = Eigen::Vector2d(d[0], d[1]);
  }
  if (yaml_io::Reader::Has(n, "depth_field_static"))
    t.depth_field_static = rd.Bool(n["depth_field_static"],
                                   yaml_io::Join(p, "depth_field_static"));
  return t;
}

SimDepthTruth LoadSimDepthTruth(const fs::path& ground_truth) {
  return SimDepthTruthFromYaml(
      yaml_io::ReadTextFile(ground_truth,
                            "expected a simulated session's ground_truth.yaml"),
      ground_truth.string());
}

std::string ObservationsToYaml(const Observations& obs) {
  using yaml_io::FormatDouble;
  using yaml_io::FormatQuaternion;
  using yaml_io::FormatString;
  using yaml_io::FormatVector3;
  auto pose = [](const Rigid3& T) {
    return "{xyz: " + FormatVector3(T.t) +
           ", quat_xyzw: " + FormatQuaternion(T.q) + "}";
  };
  std::ostringstream out;
  out << "format: touchcal-observations/1  # simulate-session --fast dump\n";
  out << "arms:\n";
  for (const ArmObservations& a : obs.arms) {
    out << "  - name: " << FormatString(a.name) << "\n";
    out << "    touch_sigma: " << FormatDouble(a.touch_sigma) << "\n";
    out << "    touches:\n";
    for (const TouchObservation& t : a.touches) {
      out << "      - {dot: "
          << (t.is_top ? std::string("top")
                       : std::to_string(obs.board.dots[t.dot_index].id))
          << ", p_in_arm: " << FormatVector3(t.p_in_arm)
          << ", num_samples: " << t.num_samples << "}\n";
    }
  }
  out << "views:" << (obs.views.empty() ? " []" : "") << "\n";
  for (const ViewObservations& v : obs.views) {
    out << "  - view: " << v.view_index << "\n";
    out << "    marker_found: " << (v.marker_found ? "true" : "false") << "\n";
    out << "    corners_px: [";
    for (size_t k = 0; k < 4; ++k) {
      out << (k ? ", " : "") << "[" << FormatDouble(v.corners_px[k].x()) << ", "
          << FormatDouble(v.corners_px[k].y()) << "]";
    }
    out << "]\n";
    out << "    T_camera_board_pnp: " << pose(v.T_camera_board_pnp) << "\n";
    if (v.plane_in_camera) {
      out << "    plane_in_camera: {normal: "
          << FormatVector3(v.plane_in_camera->normal)
          << ", d: " << FormatDouble(v.plane_in_camera->d) << "}\n";
    }
    out << "    T_camera_board_aligned: " << pose(v.T_camera_board_aligned)
        << "\n";
    if (v.T_arm_tip) out << "    T_arm_tip: " << pose(*v.T_arm_tip) << "\n";
    out << "    depth_points: " << v.depth_points.size() << "\n";
  }
  return out.str();
}

}  // namespace touchcal
