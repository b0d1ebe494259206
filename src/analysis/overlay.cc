// The reprojection overlay of uncertainty-report (the paper's Fig. 3):
// what the camera detected and where the calibration puts it.
#include <opencv2/imgproc.hpp>

#include "touchcal/compare.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/marker_detection.h"
#include "touchcal/png_io.h"
#include "touchcal/report.h"
#include "touchcal/rig.h"

namespace touchcal {

namespace {

constexpr double kMagnify = 10.0;  // touch offsets drawn 10x

// A decoded PNG as cv::IMREAD_COLOR gives it: 8-bit BGR, alpha dropped,
// grey replicated, 16-bit samples cut to their high byte.
cv::Mat ToBgr8(const cv::Mat& decoded) {
  cv::Mat img = decoded;
  if (img.depth() == CV_16U) {
    cv::Mat high(img.size(), CV_MAKETYPE(CV_8U, img.channels()));
    for (int r = 0; r < img.rows; ++r) {
      const uint16_t* src = img.ptr<uint16_t>(r);
      uchar* dst = high.ptr<uchar>(r);
      for (int k = 0; k < img.cols * img.channels(); ++k)
        dst[k] = static_cast<uchar>(src[k] >> 8);
    }
    img = high;
  }
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  return img;
}

cv::Scalar ArmColour(size_t k) {
  // BGR: azure, magenta, orange, yellow, violet.
  static const cv::Scalar kColours[] = {{255, 160, 0},
                                        {255, 0, 255},
                                        {0, 150, 255},
                                        {0, 230, 230},
                                        {200, 80, 120}};
  return kColours[k % 5];
}

cv::Point2d P(const Eigen::Vector2d& u) { return {u.x(), u.y()}; }

bool Inside(const cv::Mat& img, const Eigen::Vector2d& u) {
  return u.allFinite() && u.x() > -1e4 && u.x() < 1e4 && u.y() > -1e4 &&
         u.y() < 1e4 && img.cols > 0;
}

void Cross(cv::Mat& img, const Eigen::Vector2d& u, const cv::Scalar& c,
           int size) {
  if (!Inside(img, u)) return;
  const cv::Point2d p = P(u);
  cv::line(img, p + cv::Point2d(-size, 0), p + cv::Point2d(size, 0), c, 1,
           cv::LINE_AA);
  cv::line(img, p + cv::Point2d(0, -size), p + cv::Point2d(0, size), c, 1,
           cv::LINE_AA);
}

// Draws detections, reprojections and touches on img for one image: the
// eye's intrinsics and T_eye_board.
void DrawOverlay(const Observations& obs, const Calibration& cal,
                 const ColorIntrinsics& intrinsics,
                 const Rigid3& T_camera_board,
                 const std::vector<TargetPoint>& detected,
                 const std::vector<std::pair<int, Eigen::Vector2d>>& dots_px,
                 cv::Mat* image) {
  cv::Mat& img = *image;
  auto project = [&](const Eigen::Vector3d& p_board) {
    const Eigen::Vector3d p = T_camera_board * p_board;
    if (p.z() <= 1e-6) return Eigen::Vector2d(std::nan(""), std::nan(""));
    return ProjectPoints({p}, intrinsics)[0];
  };
  const cv::Scalar green(0, 200, 0), red(0, 0, 255);
  auto dot_board = [&](int i) {
    Eigen::Vector3d x = obs.board.dots[i].xyz;
    auto it = cal.dot_corrections.find(obs.board.dots[i].id);
    if (it != cal.dot_corrections.end()) x += it->second;
    return obs.board.SeenPoint(x);
  };

  // Detections.
  for (const auto& tp : detected)
    cv::circle(img, P(tp.px), 6, green, 1, cv::LINE_AA);
  for (const auto& [i, u] : dots_px)
    cv::circle(img, P(u), 5, green, 1, cv::LINE_AA);

  // Reprojections of the target and of every dot.
  std::vector<TargetPoint> model = detected;
  if (model.empty() && obs.board.target.IsMarker()) {
    const auto c = MarkerCornersInBoard(obs.board.marker.size);
    for (int k = 0; k < 4; ++k)
      model.push_back({k, c[k], Eigen::Vector2d::Zero()});
  }
  for (const auto& tp : model) Cross(img, project(tp.p_board), red, 5);
  for (size_t i = 0; i < obs.board.dots.size(); ++i) {
    const Eigen::Vector2d u = project(dot_board(static_cast<int>(i)));
    Cross(img, u, red, 5);
    if (Inside(img, u))
      cv::putText(img, std::to_string(obs.board.dots[i].id),
                  P(u) + cv::Point2d(7, -7), cv::FONT_HERSHEY_SIMPLEX, 0.35,
                  red, 1, cv::LINE_AA);
  }

  // Touches: board <- arm <- touch, projected; offset from the dot x10.
  std::vector<std::pair<std::string, cv::Scalar>> legend_arms;
  for (size_t a = 0; a < obs.arms.size(); ++a) {
    const auto& arm = obs.arms[a];
    const auto* est = cal.Find("board", arm.name);
    if (!est) continue;
    const cv::Scalar colour = ArmColour(a);
    bool drawn = false;  // the legend lists only arms with a touch drawn
    for (const auto& t : arm.touches) {
      Eigen::Vector3d ref;
      if (t.is_top) {
        if (!obs.board.top || !obs.board.top->xyz) continue;
        ref = *obs.board.top->xyz;
      } else {
        ref = dot_board(t.dot_index);
      }
      const Eigen::Vector3d x = est->T_parent_child * t.p_in_arm;
      const Eigen::Vector2d u = project(x);
      const Eigen::Vector2d u_ref = project(ref);
      const Eigen::Vector2d u_mag = project(ref + kMagnify * (x - ref));
      if (Inside(img, u_ref) && Inside(img, u_mag))
        cv::line(img, P(u_ref), P(u_mag), colour, 1, cv::LINE_AA);
      if (Inside(img, u)) {
        cv::rectangle(img, P(u) - cv::Point2d(2, 2), P(u) + cv::Point2d(2, 2),
                      colour, cv::FILLED, cv::LINE_AA);
        drawn = true;
      }
    }
    if (drawn) legend_arms.push_back({arm.name, colour});
  }

  // Legend: symbol, then text.
  struct Entry {
    int symbol;  // 0 circle, 1 cross, 2 square
    std::string text;
    cv::Scalar colour;
  };
  // Only what is drawn: the detected kinds of this view.
  const bool target_seen = !detected.empty();
  const bool dots_seen = !dots_px.empty();
  std::vector<Entry> lines;
  if (target_seen || dots_seen)
    lines.push_back({0,
                     std::string("detected (") +
                         (target_seen ? "target points" : "") +
                         (target_seen && dots_seen ? ", " : "") +
                         (dots_seen ? "dots" : "") + ")",
                     green});
  lines.push_back({1, "reprojected with the calibration", red});
  for (const auto& [name, c] : legend_arms)
    lines.push_back({2, name + " touches (line: offset x10)", c});
  const int h = 15 * static_cast<int>(lines.size()) + 8;
  cv::Mat roi =
      img(cv::Rect(0, 0, std::min(img.cols, 250), std::min(img.rows, h)));
  roi *= 0.3;  // darken behind the text
  for (size_t k = 0; k < lines.size(); ++k) {
    const cv::Point2d c(12, 12 + 15 * static_cast<int>(k));
    const cv::Scalar colour =
        lines[k].colour == green ? cv::Scalar(80, 255, 80) : lines[k].colour;
    if (lines[k].symbol == 0) cv::circle(img, c, 5, colour, 1, cv::LINE_AA);
    if (lines[k].symbol == 1) Cross(img, {c.x, c.y}, colour, 5);
    if (lines[k].symbol == 2)
      cv::rectangle(img, c - cv::Point2d(3, 3), c + cv::Point2d(3, 3), colour,
                    cv::FILLED);
    cv::putText(img, lines[k].text, cv::Point(24, static_cast<int>(c.y) + 4),
                cv::FONT_HERSHEY_SIMPLEX, 0.38, colour, 1, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat RenderOverlay(const Session& session, const Observations& obs,
                      const Calibration& cal, size_t view_index) {
  return RenderOverlay(session, obs, cal, view_index, 0, false);
}

cv::Mat RenderOverlay(const Session& session, const Observations& obs,
                      const Calibration& cal, size_t view_index,
                      int camera_index, bool right_eye) {
  if (view_index >= obs.views.size() || view_index >= session.views.size())
    throw InputError("session.yaml", "views",
                     "the overlay needs view " + std::to_string(view_index) +
                         ", but the session has " +
                         std::to_string(session.views.size()) + " views");
  if (!obs.camera)
    throw InputError("session.yaml", "camera",
                     "the overlay needs a camera; this session has none");
  if (camera_index < 0 ||
      static_cast<size_t>(camera_index) > obs.more_cameras.size())
    throw InputError(
        "session.yaml", "cameras",
        "the overlay needs camera " + std::to_string(camera_index) +
            ", but the session has " +
            std::to_string(1 + obs.more_cameras.size()) + " cameras");
  // Camera k > 0 is read through its slice: one camera, named frames.
  const Observations slice =
      camera_index == 0
          ? Observations()
          : obs.CameraSlice(static_cast<size_t>(camera_index - 1));
  const Observations& cam_obs = camera_index == 0 ? obs : slice;
  const Camera& camera = *cam_obs.camera;
  if (right_eye && !camera.right)
    throw InputError("session.yaml", "cameras",
                     "the overlay of camera '" + camera.name +
                         "''s right eye needs a stereo camera");
  const View& session_view = session.views[view_index];
  const std::string prefix = "views[" + std::to_string(view_index) + "]";
  std::string rel, field;
  if (camera_index == 0) {
    rel = right_eye ? session_view.right : session_view.color;
    field = prefix + (right_eye ? ".right" : ".color");
  } else {
    const size_t k = static_cast<size_t>(camera_index - 1);
    if (k < session_view.more.size())
      rel = right_eye ? session_view.more[k].right : session_view.more[k].color;
    field =
        prefix + ".images." + camera.name + (right_eye ? ".right" : ".color");
  }
  const std::string yaml = (session.dir / "session.yaml").string();
  if (rel.empty())
    throw InputError(yaml, field,
                     "the overlay needs this image, but the view has none");
  const auto path = ResolveInsideSession(session.dir, rel, yaml, field);
  cv::Mat img;
  try {
    img = ToBgr8(ReadPngFile(path));
  } catch (const InputError& e) {
    throw InputError(yaml, field,
                     std::string("cannot read ") +
                         (right_eye ? "right-eye" : "colour") + " image '" +
                         path.string() + "'; expected a PNG (" + e.what() +
                         ")");
  }
  const ViewObservations& view = cam_obs.views[view_index];
  const Rig rig = Rig::Of(cam_obs);
  const auto pose = rig.CameraPose(cal, view);
  if (!pose)
    throw CalibrationError(
        "the calibration gives no pose of camera '" + camera.name +
        "' for view " + std::to_string(view_index) +
        " (it needs the camera's transform and, for a camera on an arm, the "
        "arm's base and the view's tip pose)");
  // The right eye: T_right_board = T_left_right^-1 * T_left_board, with the
  // calibration's T_left_right when it has one, else the session's.
  Rigid3 T_camera_board = pose->inverse();
  if (right_eye) {
    const FramePair eye = rig.RightEyeFrames();
    const auto* est = cal.Find(eye.parent, eye.child);
    const Rigid3 T_left_right =
        est ? est->T_parent_child : camera.right->T_left_right;
    T_camera_board = T_left_right.inverse() * T_camera_board;
  }
  const ColorIntrinsics& intrinsics =
      right_eye ? camera.right->color : camera.color;
  const std::vector<TargetPoint> detected =
      right_eye ? view.right_points : ImagePoints(obs.board, view);
  const std::vector<std::pair<int, Eigen::Vector2d>>& dots_px =
      right_eye ? view.right_dots_px : view.dots_px;
  DrawOverlay(obs, cal, intrinsics, T_camera_board, detected, dots_px, &img);
  return img;
}

}  // namespace touchcal
