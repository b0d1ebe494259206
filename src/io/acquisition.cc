// Recorded streams -> session (include/touchcal/acquisition.h).
#include "touchcal/acquisition.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/output_folder.h"
#include "touchcal/png_io.h"

namespace touchcal {

namespace fs = std::filesystem;

std::string RelativeTime(const RecordedStreams& streams, double t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "t = %.3f s", t - streams.start);
  return buf;
}

namespace {

std::string Ms(double seconds) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f ms", seconds * 1e3);
  return buf;
}

[[noreturn]] void Fail(const RecordedStreams& s, const std::string& field,
                       const std::string& message) {
  throw InputError(s.source, field, message);
}

// Planned touch k (over all arms, in plan order).
struct PlannedSlot {
  size_t arm = 0;
  PlannedTouch touch;
};

std::vector<PlannedSlot> Slots(const Plan& plan) {
  std::vector<PlannedSlot> slots;
  for (size_t a = 0; a < plan.arms.size(); ++a)
    for (const auto& t : plan.arms[a].dots) slots.push_back({a, t});
  return slots;
}

}  // namespace

std::vector<PedalPress> PedalPresses(const std::vector<PedalEvent>& events,
                                     const RecordedStreams& streams,
                                     const std::string& topic) {
  std::vector<PedalPress> presses;
  bool down = false;
  double since = 0;
  for (const auto& e : events) {
    if (e.pressed && !down) {
      down = true;
      since = e.t;
    } else if (!e.pressed && down) {
      down = false;
      presses.push_back({since, e.t});
    }
  }
  if (down)
    Fail(streams, topic,
         "pressed at " + RelativeTime(streams, since) +
             " and never released before the recording ends; every press "
             "needs its release (record until the pedal is up)");
  return presses;
}

std::vector<Eigen::Vector3d> ReadingsInside(
    const std::vector<StampedPose>& poses, const PedalPress& press) {
  std::vector<Eigen::Vector3d> readings;
  for (const auto& p : poses)
    if (p.t >= press.press && p.t <= press.release) readings.push_back(p.T.t);
  return readings;
}

std::optional<Rigid3> PoseAt(const std::vector<StampedPose>& poses, double t,
                             double max_dt) {
  if (poses.empty()) return std::nullopt;
  // First message stamped at or after t.
  auto after = std::lower_bound(
      poses.begin(), poses.end(), t,
      [](const StampedPose& p, double time) { return p.t < time; });
  if (after != poses.end() && after->t == t) return after->T;
  const StampedPose* hi = after != poses.end() ? &*after : nullptr;
  const StampedPose* lo = after != poses.begin() ? &*(after - 1) : nullptr;
  const bool lo_ok = lo && t - lo->t <= max_dt;
  const bool hi_ok = hi && hi->t - t <= max_dt;
  if (lo_ok && hi_ok) {
    const double a = (t - lo->t) / (hi->t - lo->t);
    Eigen::Quaterniond qb = hi->T.q;
    if (lo->T.q.dot(qb) < 0) qb.coeffs() = -qb.coeffs();
    return Rigid3(lo->T.q.slerp(a, qb).normalized(),
                  (1 - a) * lo->T.t + a * hi->T.t);
  }
  if (lo_ok && (!hi_ok || t - lo->t <= hi->t - t)) return lo->T;
  if (hi_ok) return hi->T;
  return std::nullopt;
}

int NearestFrame(const std::vector<StampedImage>& frames, double t,
                 double max_dt) {
  int best = -1;
  double best_dt = max_dt;
  for (size_t i = 0; i < frames.size(); ++i) {
    const double dt = std::abs(frames[i].t - t);
    if (dt <= best_dt) {
      best_dt = dt;
      best = static_cast<int>(i);
    }
  }
  return best;
}

namespace {

// The first frame at or after t (frames in time order).
size_t FirstAtOrAfter(const std::vector<StampedImage>& f, double t) {
  return static_cast<size_t>(
      std::lower_bound(
          f.begin(), f.end(), t,
          [](const StampedImage& s, double v) { return s.t < v; }) -
      f.begin());
}

// The frames of one stream for nearest-stamp queries: a binary search when
// they are in time order, NearestFrame's scan otherwise.
class FrameTimes {
 public:
  explicit FrameTimes(const std::vector<StampedImage>& frames)
      : f_(frames),
        sorted_(std::is_sorted(
            frames.begin(), frames.end(),
            [](const auto& a, const auto& b) { return a.t < b.t; })) {}

  int Nearest(double t, double max_dt) const {
    return sorted_ ? NearestFrameInOrder(f_, t, max_dt)
                   : NearestFrame(f_, t, max_dt);
  }
  // The distance to the nearest frame; INFINITY without frames.
  double Gap(double t) const {
    double gap = INFINITY;
    if (!sorted_) {
      for (const auto& f : f_) gap = std::min(gap, std::abs(f.t - t));
      return gap;
    }
    const size_t i = FirstAtOrAfter(f_, t);
    if (i > 0) gap = std::abs(f_[i - 1].t - t);
    if (i < f_.size()) gap = std::min(gap, std::abs(f_[i].t - t));
    return gap;
  }
  // Where the frames at or after t may start.
  size_t From(double t) const { return sorted_ ? FirstAtOrAfter(f_, t) : 0; }

 private:
  const std::vector<StampedImage>& f_;
  bool sorted_;
};

}  // namespace

int NearestFrameInOrder(const std::vector<StampedImage>& f, double t,
                        double max_dt) {
  // |f - t| does not grow towards t from either side, so the nearest frame
  // is the last one before t or the first at or after it.
  const size_t i = FirstAtOrAfter(f, t);
  const double below = i > 0 ? std::abs(f[i - 1].t - t) : INFINITY;
  const double above = i < f.size() ? std::abs(f[i].t - t) : INFINITY;
  if (!(std::min(below, above) <= max_dt)) return -1;
  if (below < above) return static_cast<int>(i - 1);
  // The last frame as near as f[i] (NearestFrame's choice among ties).
  const auto end = std::partition_point(
      f.begin() + i, f.end(),
      [&](const StampedImage& s) { return std::abs(s.t - t) <= above; });
  return static_cast<int>(end - f.begin()) - 1;
}

int NearestDepth(const RecordedStreams& streams, double t, double max_dt) {
  return NearestFrame(streams.depth, t, max_dt);
}

Rigid3 StereoFromProjection(const EyeRectification& left,
                            const EyeRectification& right,
                            const std::string& source,
                            const std::string& left_topic,
                            const std::string& right_topic) {
  auto rotation = [&](const EyeRectification& e, const std::string& topic) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = e.R[3 * r + c];
    if (!R.allFinite() ||
        (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        R.determinant() < 0)
      throw InputError(source, topic + ".R",
                       "camera_info R is not a rotation (the rectification "
                       "of a stereo eye)");
    return R;
  };
  const Eigen::Matrix3d R_left = rotation(left, left_topic);
  const Eigen::Matrix3d R_right = rotation(right, right_topic);
  const auto& Pl = left.P;
  const auto& Pr = right.P;
  for (double v : Pl)
    if (!std::isfinite(v))
      throw InputError(source, left_topic + ".P",
                       "camera_info P holds a non-finite number");
  for (double v : Pr)
    if (!std::isfinite(v))
      throw InputError(source, right_topic + ".P",
                       "camera_info P holds a non-finite number");
  if (Pl[3] != 0 || Pl[7] != 0)
    throw InputError(source, left_topic + ".P",
                     "the left camera_info P has a translation (P[0][3] = " +
                         std::to_string(Pl[3]) +
                         ", P[1][3] = " + std::to_string(Pl[7]) +
                         "); the left eye must be the stereo reference (are "
                         "left and right swapped?)");
  if (!(Pr[0] > 0) || !(Pr[5] > 0))
    throw InputError(source, right_topic + ".P",
                     "the right camera_info P has no focal length (fx' " +
                         std::to_string(Pr[0]) + ", fy' " +
                         std::to_string(Pr[5]) +
                         "); is the stereo pair calibrated?");
  // P_right[0][3] = -fx' B, P_right[1][3] = -fy' By.
  if (Pr[3] > 0)
    throw InputError(
        source, right_topic + ".P",
        "the right camera_info P has P[0][3] = " + std::to_string(Pr[3]) +
            " > 0, a negative baseline (the right eye to the "
            "left of the left one): are left and right swapped? "
            "A stereo calibration writes -fx' * baseline there");
  const Eigen::Vector3d baseline(-Pr[3] / Pr[0], -Pr[7] / Pr[5], 0);
  if (baseline.norm() < 1e-6)
    throw InputError(source, right_topic + ".P",
                     "the right camera_info P has a zero baseline (P[0][3] = " +
                         std::to_string(Pr[3]) +
                         "); a stereo calibration writes -fx' * baseline "
                         "there");
  const Eigen::Matrix3d R = R_left.transpose() * R_right;
  return Rigid3(Eigen::Quaterniond(R).normalized(),
                R_left.transpose() * baseline);
}

AcquiredSession AssembleSession(const Plan& plan,
                                const RecordedStreams& streams,
                                const AcquireOptions& options) {
  AcquiredSession out;
  out.notes = streams.notes;
  Session& session = out.session;
  session.name = plan.name;
  session.board = plan.board;

  // ---- Touches: presses in plan order.
  const std::vector<PedalPress> presses =
      PedalPresses(streams.touch_pedal, streams, plan.topics.touch_pedal);
  const std::vector<PlannedSlot> slots = Slots(plan);
  if (presses.size() != slots.size()) {
    std::ostringstream os;
    os << presses.size() << " touch presses, but the plan has " << slots.size()
       << " touches, in the plan's order:";
    // The first kListed pairs: enough to see where they part; a plan of
    // hundreds of touches would otherwise give a message of as many lines.
    // Then the last pair, where the counts differ.
    constexpr size_t kListed = 10;
    const size_t n = std::max(presses.size(), slots.size());
    auto pair = [&](size_t k) {
      os << " (" << k + 1 << ") ";
      if (k < presses.size())
        os << "pressed " << RelativeTime(streams, presses[k].press) << " for "
           << Ms(presses[k].release - presses[k].press);
      else
        os << "(no press)";
      if (k < slots.size())
        os << " -> " << plan.arms[slots[k].arm].name << " "
           << slots[k].touch.Name();
      else
        os << " -> not in the plan";
    };
    for (size_t k = 0; k < std::min(n, kListed); ++k) {
      if (k) os << ";";
      pair(k);
    }
    if (n > kListed + 1)
      os << "; and " << n - kListed - 1 << " more; the last:";
    if (n > kListed) pair(n - 1);
    os << ". Record one press per planned touch, or fix the plan's dots "
          "lists";
    Fail(streams, plan.topics.touch_pedal, os.str());
  }
  for (const auto& pa : plan.arms) {
    Arm arm;
    arm.name = pa.name;
    arm.touch_sigma = pa.touch_sigma;
    session.arms.push_back(arm);
  }
  static const std::vector<StampedPose> kNone;
  for (size_t k = 0; k < slots.size(); ++k) {
    const PlanArm& pa = plan.arms[slots[k].arm];
    auto it = streams.arm_poses.find(pa.name);
    const auto& poses = it != streams.arm_poses.end() ? it->second : kNone;
    Touch touch;
    touch.is_top = slots[k].touch.is_top;
    touch.dot = slots[k].touch.dot;
    touch.samples = ReadingsInside(poses, presses[k]);
    if (touch.samples.empty())
      Fail(streams, plan.topics.Arm(pa.name),
           "touch press " + std::to_string(k + 1) + " (" + pa.name + " " +
               slots[k].touch.Name() + ", pressed " +
               RelativeTime(streams, presses[k].press) + " for " +
               Ms(presses[k].release - presses[k].press) + ") has no " +
               pa.name +
               " pose message stamped inside it; hold the pedal while the "
               "arm publishes measured_cp");
    session.arms[slots[k].arm].touches.push_back(touch);
  }

  // ---- Camera and views.
  if (!streams.intrinsics)
    Fail(streams, plan.topics.camera_info,
         "no camera_info message; the intrinsics come from the bag");
  Camera camera;
  camera.name = plan.camera.name;
  camera.mount = plan.camera.mount;
  camera.color = *streams.intrinsics;
  camera.depth.scale = streams.depth_scale;
  camera.depth.aligned_to_color = true;
  camera.depth.subpixel = plan.camera.subpixel;
  camera.depth.baseline = plan.camera.baseline;
  camera.corner_sigma_px = plan.camera.corner_sigma_px;
  const bool carried = camera.mount != "fixed";

  // The frame paired with each colour frame: depth, or the right eye.
  const bool stereo = plan.topics.IsStereo();
  const std::vector<StampedImage>& partner =
      stereo ? streams.right : streams.depth;
  const std::string& partner_topic =
      stereo ? plan.topics.right : plan.topics.depth;
  const std::string partner_word = stereo ? "right" : "depth";
  const std::string partner_hint =
      stereo ? "; record both eyes of the stereo pair"
             : "; record aligned depth with the colour stream";
  const FrameTimes partner_times(partner), color_times(streams.color);
  if (stereo) {
    if (!streams.right_intrinsics || !streams.T_left_right)
      Fail(streams, plan.topics.right_camera_info,
           "no right camera_info message; the stereo pair's right intrinsics "
           "and baseline come from the bag");
    camera.right = StereoPartner{*streams.right_intrinsics,
                                 *streams.T_left_right, std::nullopt};
    camera.depth_source = DepthSource::kNone;
    size_t unpaired = 0;
    for (const auto& c : streams.color)
      if (partner_times.Nearest(c.t, options.max_pair_dt) < 0) ++unpaired;
    if (unpaired > 0)
      out.notes.push_back(std::to_string(unpaired) + " of " +
                          std::to_string(streams.color.size()) +
                          " left frames have no right frame within " +
                          Ms(options.max_pair_dt) + " (unpaired, not used)");
  }
  std::vector<size_t> chosen;  // colour frame indices
  const std::vector<PedalPress> view_presses =
      PedalPresses(streams.view_pedal, streams, plan.topics.view_pedal);
  if (!view_presses.empty()) {
    for (size_t k = 0; k < view_presses.size(); ++k) {
      const double t = view_presses[k].press;
      std::optional<size_t> pick;
      double nearest = INFINITY;
      const size_t from = color_times.From(t);
      for (size_t i = from; i < streams.color.size(); ++i) {
        if (streams.color[i].t < t) continue;
        if (partner_times.Nearest(streams.color[i].t, options.max_pair_dt) >=
            0) {
          pick = i;
          break;
        }
        nearest = std::min(nearest, partner_times.Gap(streams.color[i].t));
      }
      if (!pick)
        Fail(streams, partner_topic,
             "view press " + std::to_string(k + 1) + " (" +
                 RelativeTime(streams, t) +
                 "): no colour frame at or after it has a " + partner_word +
                 " frame within " + Ms(options.max_pair_dt) +
                 (std::isfinite(nearest)
                      ? " (the closest pair is " + Ms(nearest) + " apart)"
                      : " (no " + partner_word + " frame after it)") +
                 partner_hint);
      if (!chosen.empty() && *pick == chosen.back())
        Fail(streams, plan.topics.view_pedal,
             "view presses " + std::to_string(k) + " and " +
                 std::to_string(k + 1) + " select the same colour frame (" +
                 RelativeTime(streams, streams.color[*pick].t) +
                 "); wait for a new frame between presses");
      chosen.push_back(*pick);
    }
  } else if (carried) {
    Fail(streams, plan.topics.view_pedal,
         "no view-pedal press, and the camera is carried by " + camera.mount +
             ": each view must be chosen with the pedal where the arm holds "
             "still");
  } else {
    std::vector<size_t> paired;
    for (size_t i = 0; i < streams.color.size(); ++i)
      if (partner_times.Nearest(streams.color[i].t, options.max_pair_dt) >= 0)
        paired.push_back(i);
    if (paired.empty())
      Fail(streams, partner_topic,
           "no colour frame has a " + partner_word + " frame within " +
               Ms(options.max_pair_dt) + partner_hint);
    const size_t n =
        std::min<size_t>(std::max(options.views, 1), paired.size());
    for (size_t k = 0; k < n; ++k) {
      const size_t j =
          n == 1 ? paired.size() / 2
                 : static_cast<size_t>(std::llround(
                       static_cast<double>(k) * (paired.size() - 1) / (n - 1)));
      chosen.push_back(paired[j]);
    }
    out.notes.push_back("no view-pedal press: took " + std::to_string(n) +
                        " of " + std::to_string(paired.size()) + " colour/" +
                        partner_word + " pairs, evenly spread");
  }

  for (size_t k = 0; k < chosen.size(); ++k) {
    const StampedImage& color_frame = streams.color[chosen[k]];
    const int d = partner_times.Nearest(color_frame.t, options.max_pair_dt);
    const StampedImage& other_frame = partner[d];
    const StampedImage color{color_frame.t, color_frame.Pixels()};
    const StampedImage other{other_frame.t, other_frame.Pixels()};
    if (color.image.cols != camera.color.width ||
        color.image.rows != camera.color.height)
      Fail(streams, plan.topics.color,
           "the colour frame at " + RelativeTime(streams, color.t) + " is " +
               std::to_string(color.image.cols) + "x" +
               std::to_string(color.image.rows) + ", camera_info says " +
               std::to_string(camera.color.width) + "x" +
               std::to_string(camera.color.height));
    if (stereo && (other.image.cols != camera.right->color.width ||
                   other.image.rows != camera.right->color.height))
      Fail(streams, partner_topic,
           "the right frame at " + RelativeTime(streams, other.t) + " is " +
               std::to_string(other.image.cols) + "x" +
               std::to_string(other.image.rows) + ", " +
               plan.topics.right_camera_info + " says " +
               std::to_string(camera.right->color.width) + "x" +
               std::to_string(camera.right->color.height));
    if (!stereo && other.image.size() != color.image.size())
      Fail(streams, plan.topics.depth,
           "the depth frame at " + RelativeTime(streams, other.t) + " is " +
               std::to_string(other.image.cols) + "x" +
               std::to_string(other.image.rows) + ", the colour frame " +
               std::to_string(color.image.cols) + "x" +
               std::to_string(color.image.rows) +
               "; record the depth aligned to colour "
               "(/camera/aligned_depth_to_color/image_raw)");
    View view;
    char name[32];
    std::snprintf(name, sizeof name, "%03zu.png", k);
    view.color = std::string("color/") + name;
    if (stereo)
      view.right = std::string("right/") + name;
    else
      view.depth = std::string("depth/") + name;
    if (carried) {
      auto it = streams.arm_poses.find(camera.mount);
      static const std::vector<StampedPose> kEmpty;
      const auto& poses = it != streams.arm_poses.end() ? it->second : kEmpty;
      view.arm_pose = PoseAt(poses, color.t, options.max_pose_dt);
      if (!view.arm_pose)
        Fail(streams, plan.topics.Arm(camera.mount),
             "view " + std::to_string(k + 1) + " (colour frame at " +
                 RelativeTime(streams, color.t) + "): no " + camera.mount +
                 " pose within " + Ms(options.max_pose_dt) +
                 " of it; the carrier's measured_cp must be recorded "
                 "throughout");
    }
    session.views.push_back(view);
    out.color.push_back(color.image);
    (stereo ? out.right : out.depth).push_back(other.image);
  }
  session.camera = camera;
  try {
    ValidateSession(session);
  } catch (const InputError& e) {
    Fail(streams, "",
         std::string("the recorded session is not valid: ") + e.what());
  }
  return out;
}

Session WriteAcquiredSession(const AcquiredSession& acquired,
                             const fs::path& output, bool overwrite) {
  std::error_code ec;
  fs::path out = output.lexically_normal();
  if (!out.empty() && out.filename().empty() && out.has_parent_path())
    out = out.parent_path();
  if (out.empty() || out.filename() == "." || out.filename() == "..")
    throw OutputError("output '" + output.string() +
                      "': expected the path of a session folder");
  const fs::path parent = out.has_parent_path() ? out.parent_path() : ".";
  CleanStaleTemporaries(parent);
  const auto status = fs::symlink_status(out, ec);
  if (fs::exists(status) &&
      (fs::is_symlink(status) || !fs::is_directory(out, ec)))
    throw OutputError("output " + out.string() + " exists and is not a folder");
  CheckOutputFolderExists(out);
  const bool existed = fs::exists(out, ec);
  if (existed && !fs::is_empty(out, ec)) {
    if (!overwrite)
      throw OutputError("output folder " + out.string() +
                        " is not empty; choose another folder or use --force");
    CheckReplaceableOutputFolder(out);
  }
  const fs::path tmp = CreateTemporaryFolderBeside(out, "acquire");
  try {
    fs::create_directories(tmp / "color", ec);
    if (!ec)
      fs::create_directories(tmp / (acquired.right.empty() ? "depth" : "right"),
                             ec);
    if (ec)
      throw OutputError("cannot create " + tmp.string() + ": " + ec.message());
    for (size_t i = 0; i < acquired.session.views.size(); ++i) {
      const View& v = acquired.session.views[i];
      if (!v.color.empty())
        WritePngFile(tmp / v.color, acquired.color[i], false);
      if (!v.depth.empty())
        WritePngFile(tmp / v.depth, acquired.depth[i], false);
      if (!v.right.empty())
        WritePngFile(tmp / v.right, acquired.right[i], false);
    }
    SaveSession(acquired.session, tmp, false);
    if (existed) CheckReplaceableOutputFolder(out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  ReplaceFolderAtomic(tmp, out);
  return LoadSession(out);
}

}  // namespace touchcal
