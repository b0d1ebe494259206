// The shared parts of the bag readers and writers (src/io/bag_streams.h).
#include "src/io/bag_streams.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "touchcal/errors.h"

namespace touchcal {

namespace {

std::string Join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

// Equal numbers, a NaN equal to a NaN (it is refused later, by name).
template <size_t N>
bool SameNumbers(const std::array<double, N>& a,
                 const std::array<double, N>& b) {
  for (size_t i = 0; i < N; ++i)
    if (a[i] != b[i] && !(std::isnan(a[i]) && std::isnan(b[i]))) return false;
  return true;
}

}  // namespace

std::map<std::string, TopicUse> PlanTopicUses(const Plan& plan,
                                              const BagMessageTypes& types) {
  std::map<std::string, TopicUse> wanted;
  const PlanTopics& t = plan.topics;
  for (const auto& a : plan.arms)
    wanted[t.Arm(a.name)] = {a.name + " poses",
                             {types.pose_stamped, types.transform_stamped}};
  wanted[t.touch_pedal] = {"the touch pedal", {types.joy}};
  wanted[t.view_pedal] = {"the view pedal", {types.joy}};
  wanted[t.color] = {"colour images", {types.image}};
  if (!t.depth.empty()) wanted[t.depth] = {"depth images", {types.image}};
  wanted[t.camera_info] = {"the colour camera_info", {types.camera_info}};
  if (t.IsStereo()) {
    wanted[t.right] = {"the right eye's images", {types.image}};
    wanted[t.right_camera_info] = {"the right eye's camera_info",
                                   {types.camera_info}};
  }
  return wanted;
}

void CheckBagTopics(const Plan& plan,
                    const std::map<std::string, TopicUse>& wanted,
                    const std::map<std::string, std::set<std::string>>& in_bag,
                    const std::string& source, const BagMessageTypes& types) {
  const PlanTopics& t = plan.topics;
  auto listing = [&] {
    std::ostringstream os;
    os << "the bag has " << in_bag.size() << " topics:";
    bool first = true;
    for (const auto& [topic, recorded] : in_bag)
      os << (std::exchange(first, false) ? " " : ", ") << topic << " ("
         << Join(std::vector<std::string>(recorded.begin(), recorded.end()),
                 ", ")
         << ")";
    return os.str();
  };
  for (const auto& [topic, use] : wanted) {
    auto it = in_bag.find(topic);
    if (it == in_bag.end()) {
      // An arm that touches nothing and does not carry the camera may be
      // absent; the view pedal may be absent (fixed camera: --views).
      const PlanArm* arm = nullptr;
      for (const auto& a : plan.arms)
        if (t.Arm(a.name) == topic) arm = &a;
      if (topic == t.view_pedal) continue;
      if (arm && arm->dots.empty() && plan.camera.mount != arm->name) continue;
      throw InputError(source, topic,
                       "missing: the plan needs " + use.what + " (" +
                           Join(use.types, " or ") + ") on " + topic + "; " +
                           listing() +
                           ". Name the topic in the plan's topics block if "
                           "it was recorded under another name");
    }
    for (const auto& type : it->second)
      if (std::find(use.types.begin(), use.types.end(), type) ==
          use.types.end())
        throw InputError(
            source, topic,
            "has messages of type " +
                (type.empty() ? std::string("(no schema)") : type) + "; " +
                use.what + " must be " + Join(use.types, " or ") +
                (type == types.compressed_image
                     ? " (record the raw image topic, not "
                       "the compressed one)"
                     : ""));
  }
}

double SecondsBetween(int64_t t, int64_t begin) {
  const __int128 d = static_cast<__int128>(t) - begin;
  int64_t sec = static_cast<int64_t>(d / 1000000000),
          nsec = static_cast<int64_t>(d % 1000000000);
  if (nsec < 0) {
    nsec += 1000000000;
    --sec;
  }
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

void AddCameraInfo(const Plan& plan, const std::string& source,
                   const std::string& topic, const ColorIntrinsics& c,
                   const EyeRectification& eye, RecordedStreams* streams,
                   StereoEyes* eyes) {
  const PlanTopics& t = plan.topics;
  const bool right = t.IsStereo() && topic == t.right_camera_info;
  std::optional<ColorIntrinsics>& slot =
      right ? streams->right_intrinsics : streams->intrinsics;
  if (slot && (slot->width != c.width || slot->height != c.height ||
               slot->fx != c.fx || slot->fy != c.fy || slot->cx != c.cx ||
               slot->cy != c.cy || slot->distortion != c.distortion))
    throw InputError(source, topic,
                     "the intrinsics change within the recording (a bag, or "
                     "a live recording since its journal); record one camera "
                     "setting per session");
  slot = c;
  if (!t.IsStereo()) return;
  std::optional<EyeRectification>& e = right ? eyes->right : eyes->left;
  if (e && (!SameNumbers(e->R, eye.R) || !SameNumbers(e->P, eye.P)))
    throw InputError(source, topic,
                     std::string("the stereo rectification (camera_info ") +
                         (!SameNumbers(e->R, eye.R) ? "R" : "P") +
                         ") changes within the recording, and with it the "
                         "stereo extrinsics; record one stereo calibration "
                         "per session");
  e = eye;
}

void FinishBagStreams(const Plan& plan, const StereoEyes& eyes,
                      int invalid_depth, RecordedStreams* s) {
  // The stereo extrinsics from the camera_infos of each eye (K, D, R and P
  // checked constant).
  if (eyes.left && eyes.right)
    s->T_left_right = StereoFromProjection(*eyes.left, *eyes.right, s->source,
                                           plan.topics.camera_info,
                                           plan.topics.right_camera_info);
  if (invalid_depth > 0)
    s->notes.push_back(std::to_string(invalid_depth) +
                       " 32FC1 depth readings beyond 6.55 m stored as 0 (no "
                       "reading)");
  auto by_time = [](const auto& a, const auto& b) { return a.t < b.t; };
  for (auto& [arm, poses] : s->arm_poses)
    std::stable_sort(poses.begin(), poses.end(), by_time);
  std::stable_sort(s->touch_pedal.begin(), s->touch_pedal.end(), by_time);
  std::stable_sort(s->view_pedal.begin(), s->view_pedal.end(), by_time);
  std::stable_sort(s->color.begin(), s->color.end(), by_time);
  std::stable_sort(s->depth.begin(), s->depth.end(), by_time);
  std::stable_sort(s->right.begin(), s->right.end(), by_time);
}

void CheckBagSession(const Session& session, bool stereo,
                     const std::string& pose_type, size_t colors, size_t frames,
                     const std::string& writer,
                     const std::string& other_writer) {
  if (pose_type != "pose" && pose_type != "transform" && pose_type != "mixed")
    throw std::invalid_argument("pose type '" + pose_type +
                                "': expected pose, transform or mixed");
  if (!session.camera)
    throw InputError(session.dir.string(), "camera",
                     "a bag needs a camera session (the importer reads the "
                     "intrinsics from camera_info)");
  if (session.camera->IsStereo() != stereo)
    throw InputError(session.dir.string(), "camera.right",
                     (stereo ? "not a stereo camera: write it with "
                             : "a stereo camera: write it with ") +
                         other_writer);
  if (!stereo && session.camera->depth.scale != 0.001)
    throw InputError(session.dir.string(), "camera.depth.scale",
                     "the bag writer stores 16UC1 depth in mm: scale must be "
                     "0.001");
  if (colors != session.views.size() || frames != session.views.size())
    throw std::invalid_argument(
        writer + (stereo ? ": one left and one right image per view"
                         : ": one colour and one depth image per view"));
}

StereoEyes StereoEyesOf(const Camera& camera) {
  const StereoPartner& r = *camera.right;
  const Eigen::Vector3d t = r.T_left_right.t;
  Eigen::Matrix3d R_left = Eigen::Matrix3d::Identity();
  if (t.z() != 0) {
    const Eigen::Vector2d xy = t.head<2>();
    const Eigen::Vector3d in_plane =
        xy.norm() > 0
            ? Eigen::Vector3d(xy.x(), xy.y(), 0) * (t.norm() / xy.norm())
            : Eigen::Vector3d(t.norm(), 0, 0);
    R_left = Eigen::Quaterniond::FromTwoVectors(t, in_plane).toRotationMatrix();
  }
  const Eigen::Matrix3d R_right = R_left * r.T_left_right.q.toRotationMatrix();
  const Eigen::Vector3d b = R_left * t;  // [B, By, ~0]
  auto eye = [](const ColorIntrinsics& c, const Eigen::Matrix3d& R, double p03,
                double p13) {
    EyeRectification e;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) e.R[3 * i + j] = R(i, j);
    e.P = {c.fx, 0, c.cx, p03, 0, c.fy, c.cy, p13, 0, 0, 1, 0};
    return e;
  };
  StereoEyes out;
  out.left = eye(camera.color, R_left, 0, 0);
  out.right = eye(r.color, R_right, -r.color.fx * b.x(), -r.color.fy * b.y());
  return out;
}

TouchPressTimes TouchPressAt(double press, size_t readings) {
  TouchPressTimes out;
  const double steps = static_cast<double>(readings + 1);
  const double duration = std::max(kTouchPressSeconds, 0.010 * steps);
  out.press = press;
  out.release = press + duration;
  for (size_t k = 1; k <= readings; ++k)
    out.readings.push_back(press + duration * static_cast<double>(k) / steps);
  return out;
}

}  // namespace touchcal
