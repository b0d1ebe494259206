// The stereo-triangulation baseline's per-view geometry (the mono baseline
// needs none of its own: the view's PnP pose). Both run through the seed
// methods' chain in closed_form.cc.
#include "touchcal/baselines.h"

#include <Eigen/QR>
#include <map>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"

namespace touchcal {

// DLT: each eye's projection P = [R | t] (left: [I | 0]) with the point's
// normalised coordinates (x, y) gives x (P_3 . X) = P_1 . X and
// y (P_3 . X) = P_2 . X for X = [p; 1], two rows (x P_3 - P_1) p =
// P_1,4 - x P_3,4 linear in p. Four rows, three unknowns: least squares.
Eigen::Vector3d TriangulateNormalized(const Eigen::Vector2d& left,
                                      const Eigen::Vector2d& right,
                                      const Rigid3& T_right_left) {
  const Eigen::Matrix3d R = T_right_left.rotation();
  const Eigen::Vector3d& t = T_right_left.t;
  Eigen::Matrix<double, 4, 3> A;
  Eigen::Vector4d b;
  A.row(0) << -1, 0, left.x();
  A.row(1) << 0, -1, left.y();
  b(0) = b(1) = 0;
  A.row(2) = right.x() * R.row(2) - R.row(0);
  A.row(3) = right.y() * R.row(2) - R.row(1);
  b(2) = t.x() - right.x() * t.z();
  b(3) = t.y() - right.y() * t.z();
  return A.colPivHouseholderQr().solve(b);
}

std::vector<StereoPoint> TriangulateView(const Board& board,
                                         const Camera& camera,
                                         const ViewObservations& view) {
  if (!camera.right) {
    throw InputError("", "camera.right",
                     "stereo triangulation needs a stereo camera (a right "
                     "eye); camera '" +
                         camera.name + "' has one eye");
  }
  // Pairs (label, board position, left pixel, right pixel).
  std::vector<std::string> labels;
  std::vector<Eigen::Vector3d> in_board;
  std::vector<Eigen::Vector2d> left_px, right_px;
  std::map<int, Eigen::Vector2d> right_by_id;
  for (const TargetPoint& p : view.right_points) right_by_id[p.id] = p.px;
  for (const TargetPoint& p : ImagePoints(board, view)) {
    const auto r = right_by_id.find(p.id);
    if (r == right_by_id.end() || !p.px.allFinite() || !r->second.allFinite())
      continue;
    labels.push_back("corner " + std::to_string(p.id));
    in_board.push_back(p.p_board);
    left_px.push_back(p.px);
    right_px.push_back(r->second);
  }
  std::map<int, Eigen::Vector2d> right_dots(view.right_dots_px.begin(),
                                            view.right_dots_px.end());
  for (const auto& [dot, px] : view.dots_px) {
    const auto r = right_dots.find(dot);
    if (r == right_dots.end() || dot < 0 ||
        dot >= static_cast<int>(board.dots.size()))
      continue;
    labels.push_back("dot " + std::to_string(dot));
    in_board.push_back(board.SeenPoint(board.dots[dot].xyz));
    left_px.push_back(px);
    right_px.push_back(r->second);
  }
  const std::vector<Eigen::Vector2d> left =
      UndistortToNormalized(left_px, camera.color);
  const std::vector<Eigen::Vector2d> right =
      UndistortToNormalized(right_px, camera.right->color);
  const Rigid3 T_right_left = camera.right->T_left_right.inverse();
  std::vector<StereoPoint> points;
  for (size_t i = 0; i < labels.size(); ++i)
    points.push_back({labels[i],
                      TriangulateNormalized(left[i], right[i], T_right_left),
                      in_board[i]});
  return points;
}

std::optional<Rigid3> StereoTriangulatedPose(const Board& board,
                                             const Camera& camera,
                                             const ViewObservations& view,
                                             std::vector<std::string>* why) {
  const std::vector<StereoPoint> points = TriangulateView(board, camera, view);
  if (points.size() < 3) {
    why->push_back(std::to_string(points.size()) +
                   " target points or dots seen in both eyes (stereo "
                   "triangulation needs 3)");
    return std::nullopt;
  }
  std::vector<Eigen::Vector3d> in_camera, in_board;
  for (const StereoPoint& p : points) {
    in_camera.push_back(p.in_camera);
    in_board.push_back(p.in_board);
  }
  try {
    return KabschRegistration(in_camera, in_board);
  } catch (const CalibrationError& e) {
    why->push_back(std::string("triangulated points: ") + e.what());
    return std::nullopt;
  }
}

}  // namespace touchcal
