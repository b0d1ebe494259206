// Reduction of the recorded touches to measurements (ObserveArms) and small
// queries on Observations. The camera front end, Observe(), is in observe.cc.
#include "touchcal/observations.h"

#include <algorithm>
#include <cmath>

#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"

namespace touchcal {

namespace {

std::string SessionFileName(const Session& session) {
  return session.dir.empty() ? std::string("<in-memory session>")
                             : (session.dir / "session.yaml").string();
}

}  // namespace

std::vector<ArmObservations> ObserveArms(const Session& session) {
  std::vector<ArmObservations> result;
  result.reserve(session.arms.size());
  for (size_t a = 0; a < session.arms.size(); ++a) {
    const Arm& arm = session.arms[a];
    ArmObservations obs;
    obs.name = arm.name;
    obs.touch_sigma = arm.touch_sigma;
    for (size_t k = 0; k < arm.touches.size(); ++k) {
      const Touch& touch = arm.touches[k];
      const std::string field =
          "arms[" + std::to_string(a) + "].touches[" + std::to_string(k) + "]";
      // Sessions from LoadSession are valid already; these guard sessions
      // built in memory.
      if (touch.samples.empty()) {
        throw InputError(SessionFileName(session), field,
                         "has no readings; give xyz or samples");
      }
      TouchObservation t;
      t.is_top = touch.is_top;
      if (touch.is_top) {
        if (!session.board.top) {
          throw InputError(SessionFileName(session), field + ".dot",
                           "touches the top point but the board has none");
        }
      } else {
        t.dot_index = session.board.DotIndex(touch.dot);
        if (t.dot_index < 0) {
          throw InputError(
              SessionFileName(session), field + ".dot",
              "dot id " + std::to_string(touch.dot) + " is not on the board");
        }
      }
      t.p_in_arm = touch.Mean();
      if (!t.p_in_arm.allFinite()) {
        throw InputError(SessionFileName(session), field,
                         "has a non-finite reading; every number must be "
                         "finite");
      }
      t.num_samples = static_cast<int>(touch.samples.size());
      obs.touches.push_back(t);
    }
    result.push_back(std::move(obs));
  }
  return result;
}

std::vector<TargetPoint> ImagePoints(const Board& board,
                                     const ViewObservations& view) {
  if (!view.marker_found) return {};
  if (!board.target.IsMarker()) return view.target_points;
  const auto corners = MarkerCornersInBoard(board.marker.size);
  std::vector<TargetPoint> points(4);
  for (int k = 0; k < 4; ++k) points[k] = {k, corners[k], view.corners_px[k]};
  return points;
}

const ArmObservations* Observations::FindArm(const std::string& name) const {
  for (const ArmObservations& a : arms) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

int Observations::NumViewsWithMarker() const {
  int n = 0;
  for (const ViewObservations& v : views) n += v.marker_found ? 1 : 0;
  return n;
}

std::vector<double> DepthPointSigmas(const Camera& camera, const Rigid3& T_board_camera,
                                     const std::vector<Eigen::Vector3d>& points_in_camera) {
  const Eigen::Vector3d n_in_camera =
      T_board_camera.rotation().transpose() * Eigen::Vector3d::UnitZ();
  const double q2 = camera.depth.scale * camera.depth.scale / 12.0;  // quantisation
  std::vector<double> sigmas;
  sigmas.reserve(points_in_camera.size());
  for (const auto& p : points_in_camera) {
    const double sz = camera.depth.SigmaZ(p.z(), camera.color.fx);
    const double proj = std::max(std::abs(n_in_camera.dot(p)) / p.z(), 0.2);
    sigmas.push_back(std::sqrt(sz * sz + q2) * proj);
  }
  return sigmas;
}

}  // namespace touchcal
