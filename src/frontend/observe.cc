// The camera front end: marker detection in colour, board points in depth,
// plane fit and the paper's alignment of the marker pose on the plane.
#include <algorithm>
#include <cmath>
#include <string>

#include "touchcal/board_alignment.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"
#include "touchcal/plane_fit.h"
#include "touchcal/target.h"

namespace touchcal {
namespace {

// Fewer depth points than this are not trusted for a plane.
constexpr size_t kMinDepthPoints = 50;

// Distance in the board plane from (x, y) to the boundary of the marker's
// black square of side s (inside and outside alike).
double DistanceToMarkerEdge(double x, double y, double s) {
  const double h = 0.5 * s;
  const double ax = std::abs(x), ay = std::abs(y);
  if (ax <= h && ay <= h) return h - std::max(ax, ay);
  const double dx = std::max(ax - h, 0.0), dy = std::max(ay - h, 0.0);
  return std::hypot(dx, dy);
}

// Reference dots of an image with intrinsics k near where the pose
// T_camera_board puts them; a warning names the image ("colour", "the right
// image") when some are missing.
std::vector<std::pair<int, Eigen::Vector2d>> FindDots(
    const cv::Mat& grey, const Board& board, const ColorIntrinsics& k,
    const Rigid3& T_camera_board, const ObserveOptions& options,
    const std::string& image, ViewObservations* view) {
  std::vector<Eigen::Vector3d> p;
  std::vector<double> radius_px;
  for (const auto& dot : board.dots) {
    p.push_back(T_camera_board * board.SeenPoint(dot.xyz));
    radius_px.push_back(k.fx * options.dot_search_radius /
                        std::max(p.back().z(), 1e-3));
  }
  for (const auto& q : p)
    if (q.z() <= 0) return {};
  const auto found = DetectDotCentres(grey, ProjectPoints(p, k), radius_px);
  if (found.size() < board.dots.size()) {
    view->warnings.push_back(std::to_string(board.dots.size() - found.size()) +
                             " of " + std::to_string(board.dots.size()) +
                             " reference dots not found in " + image);
  }
  return found;
}

// Reference dots near where the aligned pose puts them.
void DetectViewDots(const cv::Mat& grey, const Board& board,
                    const Camera& camera, const ObserveOptions& options,
                    ViewObservations* view) {
  view->dots_px =
      FindDots(grey, board, camera.color, view->T_camera_board_aligned, options,
               "colour", view);
}

// A stereo camera's right image: the marker's corners (right_points) and
// the reference dots near where the left eye's aligned pose, carried
// through T_left_right, puts them (or the right eye's own PnP pose when
// the left eye did not find the marker).
void ObserveRightEye(const Session& session, const cv::Mat& grey,
                     const MarkerDetectionOptions& detection_options,
                     const ObserveOptions& options, ViewObservations* view) {
  const Camera& camera = *session.camera;
  const StereoPartner& right = *camera.right;
  const MarkerDetection detection =
      DetectMarker(grey, session.board.marker, right.color, detection_options);
  for (const auto& w : detection.warnings)
    view->warnings.push_back("right image: " + w);
  if (!detection.found) {
    view->warnings.push_back("marker not found in the right image");
    return;
  }
  const auto corners = MarkerCornersInBoard(session.board.marker.size);
  for (int k = 0; k < 4; ++k)
    view->right_points.push_back({k, corners[k], detection.corners_px[k]});
  if (!options.detect_dots) return;
  const Rigid3 T_right_board =
      view->marker_found
          ? right.T_left_right.inverse() * view->T_camera_board_aligned
          : SolveMarkerPose(detection.corners_px, session.board.marker.size,
                            right.color);
  view->right_dots_px =
      FindDots(grey, session.board, right.color, T_right_board, options,
               "the right image", view);
}

std::string ViewLabel(const Session& session, size_t i) {
  if (session.views[i].color.empty()) return "view " + std::to_string(i);
  return "view " + std::to_string(i) + " (" + session.views[i].color + ")";
}

// A view of a chessboard, ChArUco or ArUco grid: its points and PnP pose.
// Depth is not used with these targets (their board region and edges are
// not modelled by the depth extraction).
void ObserveTargetView(const Session& session, size_t i, const cv::Mat& grey,
                       const ObserveOptions& options, ViewObservations* view) {
  const Camera& camera = *session.camera;
  const TargetDetection detection =
      DetectTarget(grey, session.board, camera.color);
  for (const auto& w : detection.warnings) view->warnings.push_back(w);
  view->marker_found = detection.found;
  if (!detection.found) {
    view->warnings.push_back(session.board.target.type + " not found");
    return;
  }
  view->target_points = detection.points;
  if (!session.views[i].depth.empty())
    view->warnings.push_back("depth is not used with a " +
                             session.board.target.type + " target");
  try {
    CompleteViewGeometry(session.board, camera, options, view);
  } catch (const CalibrationError& e) {
    view->marker_found = false;
    view->target_points.clear();
    view->warnings.push_back(std::string("target pose failed (") + e.what() +
                             "); view skipped");
  }
}

}  // namespace

double BoardRegionRadius(const Board& board, const ObserveOptions& options) {
  if (options.board_radius > 0) return options.board_radius;
  double r = 0;
  for (const auto& dot : board.dots) r = std::max(r, dot.xyz.head<2>().norm());
  return r + 0.010;
}

std::vector<Eigen::Vector3d> BoardRegionRim(const Board& board,
                                            const Rigid3& T_camera_board,
                                            const ObserveOptions& options) {
  const double radius = BoardRegionRadius(board, options);
  std::vector<Eigen::Vector3d> rim;
  for (int k = 0; k < 64; ++k) {
    const double a = 2 * M_PI * k / 64;
    rim.push_back(T_camera_board * Eigen::Vector3d(radius * std::cos(a),
                                                   radius * std::sin(a), 0));
    if (rim.back().z() <= 0) return {};  // not in front of the camera
  }
  return rim;
}

double DepthPlaneThreshold(const Camera& camera, double z,
                           const ObserveOptions& options) {
  const double sigma = camera.depth.SigmaZ(z, camera.color.fx);
  return std::max(options.ransac_sigmas * sigma, 2.0 * camera.depth.scale);
}

std::vector<Eigen::Vector3d> ExtractBoardDepthPoints(
    const cv::Mat& depth, const Camera& camera, const Board& board,
    const Rigid3& T_camera_board, const ObserveOptions& options) {
  std::vector<Eigen::Vector3d> points;
  if (depth.empty() || depth.type() != CV_16UC1) return points;
  const ColorIntrinsics& K = camera.color;
  // Bounding box of the region's projection.
  const std::vector<Eigen::Vector3d> rim =
      BoardRegionRim(board, T_camera_board, options);
  if (rim.empty()) return points;
  const std::vector<Eigen::Vector2d> rim_px = ProjectPoints(rim, K);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& q : rim_px) {
    x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y());
    x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
  }
  const int ix0 = std::max(0, static_cast<int>(std::floor(x0)) - 1);
  const int iy0 = std::max(0, static_cast<int>(std::floor(y0)) - 1);
  const int ix1 = std::min(depth.cols - 1, static_cast<int>(std::ceil(x1)) + 1);
  const int iy1 = std::min(depth.rows - 1, static_cast<int>(std::ceil(y1)) + 1);
  if (ix1 < ix0 || iy1 < iy0) return points;

  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> z_measured;
  for (int y = iy0; y <= iy1; ++y) {
    const uint16_t* row = depth.ptr<uint16_t>(y);
    for (int x = ix0; x <= ix1; ++x) {
      if (row[x] == 0) continue;  // hole
      pixels.emplace_back(x, y);
      z_measured.push_back(row[x] * camera.depth.scale);
    }
  }
  return SelectBoardRegionPoints(UndistortToNormalized(pixels, K), z_measured,
                                 board, T_camera_board, options);
}

std::vector<Eigen::Vector3d> SelectBoardRegionPoints(
    const std::vector<Eigen::Vector2d>& rays, const std::vector<double>& z,
    const Board& board, const Rigid3& T_camera_board,
    const ObserveOptions& options) {
  std::vector<Eigen::Vector3d> points;
  const double radius = BoardRegionRadius(board, options);
  const double keep_radius = radius - options.edge_margin;

  // Board membership from the ray's intersection with the predicted plane:
  // n . (lambda r) + d = 0 with n = R e_z, d = -n . t.
  const Eigen::Matrix3d R = T_camera_board.rotation();
  const Eigen::Vector3d n = R.col(2);
  const double d = -n.dot(T_camera_board.t);
  const double s = board.marker.size;
  for (size_t i = 0; i < rays.size(); ++i) {
    const Eigen::Vector3d r(rays[i].x(), rays[i].y(), 1.0);
    const double nr = n.dot(r);
    if (std::abs(nr) < 1e-9) continue;
    const double lambda = -d / nr;  // = predicted z, since r.z = 1
    if (lambda <= 0) continue;
    const Eigen::Vector3d p_board =
        R.transpose() * (lambda * r - T_camera_board.t);
    if (p_board.head<2>().norm() > keep_radius) continue;
    if (DistanceToMarkerEdge(p_board.x(), p_board.y(), s) < options.edge_margin)
      continue;
    if (std::abs(z[i] - lambda) > 0.02 + 0.05 * lambda) continue;
    points.push_back(z[i] * r);
  }
  if (options.max_depth_points > 0 &&
      points.size() > options.max_depth_points) {
    // Uniform subsample (deterministic).
    std::vector<Eigen::Vector3d> kept;
    kept.reserve(options.max_depth_points);
    const double step =
        static_cast<double>(points.size()) / options.max_depth_points;
    for (size_t k = 0; k < options.max_depth_points; ++k)
      kept.push_back(points[static_cast<size_t>(k * step)]);
    points.swap(kept);
  }
  points.shrink_to_fit();  // kept per view for the whole run
  return points;
}

std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> MatchedStereoPixels(
    const ViewObservations& view) {
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> matched;
  for (const TargetPoint& r : view.right_points)
    if (r.id >= 0 && r.id < static_cast<int>(view.corners_px.size()))
      matched.emplace_back(view.corners_px[r.id], r.px);
  for (const auto& [dot, px] : view.right_dots_px)
    for (const auto& [left_dot, left_px] : view.dots_px)
      if (left_dot == dot) matched.emplace_back(left_px, px);
  return matched;
}

void CompleteViewGeometry(const Board& board, const Camera& camera,
                          const ObserveOptions& options,
                          ViewObservations* view) {
  view->plane_in_camera.reset();
  if (!view->marker_found) return;
  view->T_camera_board_pnp =
      board.target.IsMarker()
          ? SolveMarkerPose(view->corners_px, board.marker.size, camera.color)
          : SolveTargetPose(view->target_points, camera.color);
  view->T_camera_board_aligned = view->T_camera_board_pnp;
  const Rigid3& T_pnp = view->T_camera_board_pnp;

  // A session without depth (or a target whose depth is not used) has
  // nothing to align to and nothing to warn about.
  if (view->depth_points.empty() &&
      (!board.target.IsMarker() ||
       camera.depth_source != DepthSource::kMeasured))
    return;
  if (view->depth_points.size() < kMinDepthPoints) {
    view->warnings.push_back(
        "only " + std::to_string(view->depth_points.size()) +
        " depth points on the board; marker pose not aligned to depth");
    return;
  }
  // Threshold at the farthest part of the board region.
  const double radius = BoardRegionRadius(board, options);
  double z_far = T_pnp.t.z();
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * M_PI * k / 8;
    z_far = std::max(z_far, (T_pnp * Eigen::Vector3d(radius * std::cos(a),
                                                     radius * std::sin(a), 0))
                                .z());
  }
  PlaneRansacOptions ransac;
  ransac.threshold = DepthPlaneThreshold(camera, z_far, options);
  PlaneFit fit;
  try {
    fit = FitPlaneRansac(view->depth_points, ransac);
  } catch (const CalibrationError& e) {
    view->warnings.push_back(std::string("depth plane fit failed (") +
                             e.what() + "); marker pose not aligned to depth");
    return;
  }
  // Board +z points to the camera: the camera origin is on the +n side.
  OrientPlaneTowards(Eigen::Vector3d::Zero(), &fit.plane);
  view->plane_in_camera = fit.plane;
  if (camera.depth_source == DepthSource::kStereo) {
    // Computed depth has mismatches (repeated texture, little texture)
    // that the joint problem's depth cost cannot down-weight point by
    // point: only the plane's inliers are kept.
    std::vector<Eigen::Vector3d> inliers;
    inliers.reserve(fit.inliers.size());
    for (size_t k : fit.inliers) inliers.push_back(view->depth_points[k]);
    view->depth_points.swap(inliers);
  }
  const double inlier_fraction =
      static_cast<double>(fit.inliers.size()) / view->depth_points.size();
  if (inlier_fraction < 0.5) {
    view->warnings.push_back(
        "only " + std::to_string(static_cast<int>(100 * inlier_fraction)) +
        " % of the board's depth points fit its plane");
  }
  const double tilt_deg =
      std::acos(std::clamp(fit.plane.normal.dot(T_pnp.rotation().col(2)), -1.0,
                           1.0)) *
      180 / M_PI;
  if (tilt_deg > 15) {
    view->warnings.push_back("depth plane and marker pose differ by " +
                             std::to_string(tilt_deg) + " deg");
  }
  try {
    view->T_camera_board_aligned = AlignPoseToPlane(T_pnp, fit.plane);
  } catch (const CalibrationError& e) {
    view->warnings.push_back(std::string("alignment to the depth plane "
                                         "failed (") +
                             e.what() + "); PnP pose used");
    view->T_camera_board_aligned = T_pnp;
  }
}

namespace {

// Session::more_cameras[k] as the one camera of the session: its images in
// the views' colour / depth / right fields (empty where a view lacks it).
Session CameraSession(const Session& session, size_t k) {
  Session one = session;
  one.camera = session.more_cameras[k];
  one.more_cameras.clear();
  for (View& v : one.views) {
    const ViewImages images = k < v.more.size() ? v.more[k] : ViewImages();
    v.color = images.color;
    v.depth = images.depth;
    v.right = images.right;
    v.more.clear();
  }
  return one;
}

// The observations of the session's first camera (the only one of a v1
// session).
Observations ObserveFirstCamera(const Session& session,
                                const ObserveOptions& options);

}  // namespace

Observations Observe(const Session& session, const ObserveOptions& options) {
  Observations obs = ObserveFirstCamera(session, options);
  // Every further camera through the same front end, its warnings named.
  for (size_t k = 0; k < session.more_cameras.size(); ++k) {
    Observations one = ObserveFirstCamera(CameraSession(session, k), options);
    for (const std::string& w : one.warnings)
      obs.warnings.push_back("camera " + session.more_cameras[k].name + ": " +
                             w);
    obs.more_cameras.push_back({*one.camera, std::move(one.views)});
  }
  return obs;
}

namespace {

Observations ObserveFirstCamera(const Session& session,
                                const ObserveOptions& options) {
  Observations obs;
  obs.board = session.board;
  obs.arms = ObserveArms(session);
  if (!session.camera) return obs;
  // A camera with stereo depth observes with its pair's depth model.
  obs.camera = WithStereoDepthModel(*session.camera);
  const Camera& camera = *obs.camera;
  if (camera.right && !session.board.target.IsMarker())
    obs.warnings.push_back("camera " + camera.name +
                           ": the right eye is observed for the single "
                           "marker board only; the left eye alone is "
                           "calibrated with a " +
                           session.board.target.type);
  MarkerDetectionOptions detection_options;
  detection_options.edge_line_refinement = options.edge_line_refinement;

  for (size_t i = 0; i < session.views.size(); ++i) {
    const View& view_in = session.views[i];
    ViewObservations view;
    view.view_index = i;
    view.T_arm_tip = view_in.arm_pose;
    view.T_camera_board_measured = view_in.target_pose;
    if (session.board.target.IsExternal()) {
      // A pose-pair view: the detector's pose is the observation.
      view.marker_found = true;
      view.T_camera_board_pnp = *view_in.target_pose;
      view.T_camera_board_aligned = *view_in.target_pose;
      obs.views.push_back(std::move(view));
      continue;
    }
    if (view_in.color.empty()) {
      // A further camera that this view holds no image of.
      obs.views.push_back(std::move(view));
      continue;
    }
    const cv::Mat grey = LoadColorImage(session, i);
    if (!session.board.target.IsMarker()) {
      ObserveTargetView(session, i, grey, options, &view);
      for (const auto& w : view.warnings)
        obs.warnings.push_back(ViewLabel(session, i) + ": " + w);
      obs.views.push_back(std::move(view));
      continue;
    }
    const MarkerDetection detection = DetectMarker(
        grey, session.board.marker, camera.color, detection_options);
    cv::Mat right_grey;  // loaded once for stereo depth and the right eye
    for (const auto& w : detection.warnings) view.warnings.push_back(w);
    view.marker_found = detection.found;
    if (!detection.found) {
      view.warnings.push_back("marker " + session.board.marker.dictionary +
                              " id " + std::to_string(session.board.marker.id) +
                              " not found");
    } else {
      view.corners_px = detection.corners_px;
      const Rigid3 T_pnp = SolveMarkerPose(
          view.corners_px, session.board.marker.size, camera.color);
      if (camera.depth_source == DepthSource::kStereo) {
        // Computed below, from both eyes' images and features.
      } else if (view_in.depth.empty()) {
        if (camera.depth_source == DepthSource::kMeasured)
          view.warnings.push_back("no depth image");
      } else {
        const cv::Mat depth = LoadDepthImage(session, i);
        view.depth_points = ExtractBoardDepthPoints(
            depth, camera, session.board, T_pnp, options);
      }
      CompleteViewGeometry(session.board, camera, options, &view);
      if (options.detect_dots)
        DetectViewDots(grey, session.board, camera, options, &view);
    }
    if (camera.right && !view_in.right.empty()) {
      right_grey = LoadRightImage(session, i);
      ObserveRightEye(session, right_grey, detection_options, options, &view);
    }
    if (view.marker_found && camera.depth_source == DepthSource::kStereo) {
      if (right_grey.empty()) {
        view.warnings.push_back("no right image: no stereo depth");
      } else {
        // The dots were found with the PnP pose; the depth plane now aligns
        // it (CompleteViewGeometry once more, with the points).
        view.depth_points = StereoBoardDepthPoints(
            grey, right_grey, camera, session.board, view.T_camera_board_pnp,
            MatchedStereoPixels(view), options, &view.warnings);
        CompleteViewGeometry(session.board, camera, options, &view);
      }
    }
    for (const auto& w : view.warnings)
      obs.warnings.push_back(ViewLabel(session, i) + ": " + w);
    obs.views.push_back(std::move(view));
  }
  if (!session.views.empty() && obs.NumViewsWithMarker() == 0) {
    obs.warnings.push_back(std::string("the ") +
                           (session.board.target.IsMarker()
                                ? "marker"
                                : session.board.target.type) +
                           " was found in no view");
  }
  return obs;
}

}  // namespace

}  // namespace touchcal
