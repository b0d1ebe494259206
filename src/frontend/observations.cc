// Reduction of the recorded touches to measurements (ObserveArms) and small
// queries on Observations. The camera front end, Observe(), is in observe.cc.
#include "touchcal/observations.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "touchcal/errors.h"
#include "touchcal/marker_detection.h"

namespace touchcal {

namespace {

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

TouchSelector ParseTouchSelector(const std::string& item,
                                 const std::string& source) {
  const char expected[] =
      "expected ARM:DOT_ID (a dot id of the board, e.g. PSM1:3) or ARM:top";
  const size_t colon = item.rfind(':');
  if (colon == std::string::npos) {
    throw InputError(source, item, std::string("no ':'; ") + expected);
  }
  TouchSelector sel;
  sel.arm = Trim(item.substr(0, colon));
  const std::string what = Trim(item.substr(colon + 1));
  if (sel.arm.empty())
    throw InputError(source, item, std::string("no arm name; ") + expected);
  if (what == "top") {
    sel.is_top = true;
    return sel;
  }
  if (what.empty() || what.size() > 9 ||
      !std::all_of(what.begin(), what.end(),
                   [](unsigned char c) { return std::isdigit(c) != 0; })) {
    throw InputError(source, item,
                     "'" + what + "' is not a dot id; " + expected);
  }
  sel.dot_id = std::stoi(what);
  return sel;
}

bool Matches(const TouchSelector& sel, const Board& board,
             const TouchObservation& t) {
  if (sel.is_top) return t.is_top;
  return !t.is_top && t.dot_index >= 0 &&
         t.dot_index < static_cast<int>(board.dots.size()) &&
         board.dots[t.dot_index].id == sel.dot_id;
}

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

std::string TouchSelector::ToString() const {
  return arm + ":" + (is_top ? std::string("top") : std::to_string(dot_id));
}

std::vector<TouchSelector> ParseTouchSelectors(const std::string& text,
                                               const std::string& source) {
  std::vector<TouchSelector> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    const std::string item = Trim(text.substr(start, end - start));
    if (!item.empty()) out.push_back(ParseTouchSelector(item, source));
    start = end + 1;
  }
  if (out.empty()) {
    throw InputError(source, "",
                     "no touch named; expected ARM:DOT_ID or ARM:top, "
                     "comma-separated");
  }
  return out;
}

void ExcludeTouches(Observations* obs,
                    const std::vector<TouchSelector>& selectors,
                    const std::string& source) {
  // Check every selector first: a failure leaves obs unchanged.
  for (const TouchSelector& sel : selectors) {
    const ArmObservations* arm = obs->FindArm(sel.arm);
    if (!arm) {
      std::string names;
      for (const ArmObservations& a : obs->arms)
        names += (names.empty() ? "" : ", ") + a.name;
      throw InputError(source, sel.ToString(),
                       "the session has no arm '" + sel.arm + "'" +
                           (names.empty() ? std::string("; it has no arms")
                                          : "; its arms are " + names));
    }
    const bool any = std::any_of(
        arm->touches.begin(), arm->touches.end(),
        [&](const TouchObservation& t) { return Matches(sel, obs->board, t); });
    if (!any) {
      std::set<int> ids;
      bool top = false;
      for (const TouchObservation& t : arm->touches) {
        if (t.is_top) {
          top = true;
        } else if (t.dot_index >= 0 &&
                   t.dot_index < static_cast<int>(obs->board.dots.size())) {
          ids.insert(obs->board.dots[t.dot_index].id);
        }
      }
      std::string touched;
      for (const int id : ids)
        touched += (touched.empty() ? "" : ", ") + std::to_string(id);
      if (top) touched += touched.empty() ? "top" : ", top";
      throw InputError(source, sel.ToString(),
                       "matches no touch; " + sel.arm + " touched " +
                           (touched.empty() ? std::string("nothing")
                                            : "dot ids " + touched));
    }
  }
  for (const TouchSelector& sel : selectors) {
    for (ArmObservations& arm : obs->arms) {
      if (arm.name != sel.arm) continue;
      auto& t = arm.touches;
      t.erase(std::remove_if(t.begin(), t.end(),
                             [&](const TouchObservation& x) {
                               return Matches(sel, obs->board, x);
                             }),
              t.end());
    }
    const std::string name = sel.ToString();
    if (std::find(obs->excluded_touches.begin(), obs->excluded_touches.end(),
                  name) == obs->excluded_touches.end())
      obs->excluded_touches.push_back(name);
  }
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

Observations Observations::CameraSlice(size_t k) const {
  if (k >= more_cameras.size())
    throw CalibrationError("camera " + std::to_string(k + 1) + " of " +
                           std::to_string(more_cameras.size() + 1) +
                           " does not exist");
  Observations slice;
  slice.board = board;
  slice.arms = arms;
  slice.camera = more_cameras[k].camera;
  slice.views = more_cameras[k].views;
  slice.camera_frame = more_cameras[k].camera.name;
  slice.excluded_touches = excluded_touches;
  return slice;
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
