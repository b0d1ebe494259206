// A session -> a rosbag2 bag and its plan (include/touchcal/rosbag2.h), on
// the timeline of the ROS 1 writer (src/ros/bag_writer.cc): header stamps =
// receive times from 1700000000 s; camera_info first; each touch a pedal
// press held 1 s (TouchPressAt), its readings' poses evenly spread inside
// it; hover poses (the arm's first touch 2 cm up) at 50 Hz between
// touches; each view a view-pedal press, the colour frame 33 ms later, its
// depth 4 ms after it (a stereo pair: the right frame right_dt after it,
// with a camera_info per eye), an arm-carried camera's pose at the colour
// stamp and 10 ms either side.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "src/io/bag_streams.h"
#include "src/ros2/cdr.h"
#include "src/ros2/ros2_messages.h"
#include "src/ros2/storage.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/rosbag2.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

struct TopicCount {
  std::string type;
  size_t count = 0;
};

class Writer {
 public:
  Writer(ros2::StorageWriter* out, const Plan& plan,
         const Rosbag2WriteOptions& options)
      : out_(out), plan_(plan), options_(options) {}

  void Pose(size_t arm_index, double t, const Rigid3& T) {
    const std::string& name = plan_.arms[arm_index].name;
    const bool transform =
        options_.pose_type == "transform" ||
        (options_.pose_type == "mixed" && arm_index % 2 == 1);
    if (transform) {
      ros2::TransformStamped m = ros2::TransformMsg(T);
      m.header = Header(t, name + "_base");
      m.child_frame_id = name;
      Put(plan_.topics.Arm(name), ros2::kTransformStamped, t, ros2::Encode(m));
    } else {
      ros2::PoseStamped m = ros2::PoseMsg(T);
      m.header = Header(t, name + "_base");
      Put(plan_.topics.Arm(name), ros2::kPoseStamped, t, ros2::Encode(m));
    }
  }
  void Pedal(const std::string& topic, double t, bool pressed) {
    ros2::Joy m = ros2::JoyMsg(pressed);
    m.header = Header(t, "");
    Put(topic, ros2::kJoy, t, ros2::Encode(m));
  }
  void Image(const std::string& topic, double t, ros2::Image m) {
    m.header = Header(t, "camera_color_optical_frame");
    Put(topic, ros2::kImage, t, ros2::Encode(m));
  }
  void Info(const std::string& topic, double t, ros2::CameraInfo m) {
    m.header = Header(t, "camera_color_optical_frame");
    Put(topic, ros2::kCameraInfo, t, ros2::Encode(m));
  }
  // The camera_info of a single camera, or of both eyes of a stereo pair
  // (the right one right_dt later).
  void Infos(double t, const Camera& camera, double right_dt) {
    if (!camera.IsStereo())
      return Info(plan_.topics.camera_info, t,
                  ros2::CameraInfoMsg(camera.color));
    const StereoEyes eyes = StereoEyesOf(camera);
    Info(plan_.topics.camera_info, t,
         ros2::StereoCameraInfoMsg(camera.color, *eyes.left));
    Info(plan_.topics.right_camera_info, t + right_dt,
         ros2::StereoCameraInfoMsg(camera.right->color, *eyes.right));
  }

  const std::map<std::string, TopicCount>& counts() const { return counts_; }
  int64_t first() const { return first_; }
  int64_t last() const { return last_; }

 private:
  // Whole nanoseconds from an integer base: exact and monotonic.
  static int64_t Ns(double t) {
    return int64_t{1700000000} * 1000000000 +
           static_cast<int64_t>(std::llround(t * 1e9));
  }
  static ros2::Header Header(double t, const std::string& frame) {
    ros2::Header h;
    h.stamp = ros2::Time::FromNs(Ns(t));
    h.frame_id = frame;
    return h;
  }
  void Put(const std::string& topic, const char* type, double t,
           const std::vector<uint8_t>& data) {
    const int64_t ns = Ns(t);
    out_->Write(topic, type, ns, data);
    TopicCount& c = counts_[topic];
    c.type = type;
    ++c.count;
    first_ = std::min(first_, ns);
    last_ = std::max(last_, ns);
  }

  ros2::StorageWriter* out_;
  const Plan& plan_;
  const Rosbag2WriteOptions& options_;
  std::map<std::string, TopicCount> counts_;
  int64_t first_ = std::numeric_limits<int64_t>::max(), last_ = 0;
};

// The touches; returns the time the views start at.
double WriteTouches(Writer& w, const Session& session, const Plan& plan,
                    double right_dt) {
  w.Infos(0.0, *session.camera, right_dt);
  return WriteTouchTimeline(w, session, plan);
}

void WriteViews(Writer& w, const Session& session, const Plan& plan,
                const std::vector<cv::Mat>& color,
                const std::vector<cv::Mat>& depth,
                const std::vector<cv::Mat>& right, double right_dt, double t,
                const Rosbag2WriteOptions& options) {
  const std::string carrier =
      session.camera->IsFixed() ? std::string() : session.camera->mount;
  for (size_t v = 0; v < session.views.size(); ++v) {
    const double press = t;
    w.Pedal(plan.topics.view_pedal, press, true);
    w.Pedal(plan.topics.view_pedal, press + 0.1, false);
    const double tc = press + 0.033;
    if (!carrier.empty()) {
      size_t a = 0;
      while (a < plan.arms.size() && plan.arms[a].name != carrier) ++a;
      const Rigid3& T = *session.views[v].arm_pose;
      w.Pose(a, tc - 0.010, T);
      w.Pose(a, tc, T);
      w.Pose(a, tc + 0.010, T);
    }
    w.Image(plan.topics.color, tc,
            ros2::ColorMsg(color[v], options.color_encoding));
    if (session.camera->IsStereo())
      w.Image(plan.topics.right, tc + right_dt,
              ros2::ColorMsg(right[v], options.color_encoding));
    else
      w.Image(plan.topics.depth, tc + 0.004, ros2::DepthMsg16(depth[v]));
    w.Infos(tc, *session.camera, right_dt);
    t = press + 0.5;
  }
}

std::string MetadataYaml(const Writer& w, const std::string& storage,
                         const std::string& file) {
  size_t total = 0;
  for (const auto& [topic, c] : w.counts()) total += c.count;
  std::ostringstream os;
  os << "rosbag2_bagfile_information:\n"
     << "  version: 5\n"
     << "  storage_identifier: " << storage << "\n"
     << "  duration:\n    nanoseconds: " << (w.last() - w.first()) << "\n"
     << "  starting_time:\n    nanoseconds_since_epoch: " << w.first() << "\n"
     << "  message_count: " << total << "\n"
     << "  topics_with_message_count:\n";
  for (const auto& [topic, c] : w.counts())
    os << "    - topic_metadata:\n"
       << "        name: " << topic << "\n"
       << "        type: " << c.type << "\n"
       << "        serialization_format: cdr\n"
       << "        offered_qos_profiles: \"\"\n"
       << "      message_count: " << c.count << "\n";
  os << "  compression_format: \"\"\n"
     << "  compression_mode: \"\"\n"
     << "  relative_file_paths:\n    - " << file << "\n"
     << "  files:\n    - path: " << file << "\n"
     << "      starting_time:\n        nanoseconds_since_epoch: " << w.first()
     << "\n      duration:\n        nanoseconds: " << (w.last() - w.first())
     << "\n      message_count: " << total << "\n";
  return os.str();
}

// Both writers: depth for a measured-depth camera, right for a stereo pair
// (checked by the callers, CheckBagSession).
void WriteBag2(const Session& session, const std::vector<cv::Mat>& color,
               const std::vector<cv::Mat>& depth,
               const std::vector<cv::Mat>& right, double right_dt,
               const fs::path& bag, const fs::path& plan_file,
               const Rosbag2WriteOptions& options_in) {
  Rosbag2WriteOptions options = options_in;
  const std::string ext = bag.extension().string();
  const bool single = ext == ".db3" || ext == ".mcap";
  if (single) options.storage = ext == ".db3" ? "sqlite3" : "mcap";
  if (options.storage != "sqlite3" && options.storage != "mcap")
    throw std::invalid_argument("storage '" + options.storage +
                                "': expected sqlite3 or mcap");
  const Plan plan = PlanForSession(session);

  std::error_code ec;
  if (fs::is_directory(bag, ec) && !fs::exists(bag / "metadata.yaml", ec))
    throw OutputError("'" + bag.string() +
                      "' is a folder but not a rosbag2 bag (no "
                      "metadata.yaml); it was left untouched");
  const fs::path tmp =
      bag.parent_path() / ("." + bag.filename().string() + ".tmp");
  fs::remove_all(tmp, ec);
  try {
    const std::string file_name =
        bag.stem().string() + "_0" +
        (options.storage == "mcap" ? ".mcap" : ".db3");
    fs::path storage_file = tmp;
    if (!single) {
      fs::create_directories(tmp);
      storage_file = tmp / file_name;
    }
    std::unique_ptr<ros2::StorageWriter> out =
        options.storage == "mcap"
            ? ros2::CreateMcap(storage_file, options.compression)
            : ros2::CreateDb3(storage_file);
    Writer w(out.get(), plan, options);
    const double t = WriteTouches(w, session, plan, right_dt);
    WriteViews(w, session, plan, color, depth, right, right_dt, t, options);
    out->Close();
    out.reset();
    if (!single)
      WriteFileAtomic(tmp / "metadata.yaml",
                      MetadataYaml(w, options.storage, file_name), true);
    WriteFileAtomic(plan_file, PlanToYaml(plan), true);
    if (fs::exists(bag, ec)) fs::remove_all(bag, ec);
    fs::rename(tmp, bag, ec);
    if (ec)
      throw OutputError("cannot rename " + tmp.string() + " to " +
                        bag.string() + ": " + ec.message());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace

void WriteRosbag2(const Session& session, const std::vector<cv::Mat>& color,
                  const std::vector<cv::Mat>& depth, const fs::path& bag,
                  const fs::path& plan_file,
                  const Rosbag2WriteOptions& options) {
  CheckBagSession(session, false, options.pose_type, color.size(), depth.size(),
                  "WriteRosbag2", "WriteStereoRosbag2");
  WriteBag2(session, color, depth, {}, 0, bag, plan_file, options);
}

void WriteStereoRosbag2(const Session& session,
                        const std::vector<cv::Mat>& color,
                        const std::vector<cv::Mat>& right, const fs::path& bag,
                        const fs::path& plan_file,
                        const Rosbag2WriteOptions& options, double right_dt) {
  CheckBagSession(session, true, options.pose_type, color.size(), right.size(),
                  "WriteStereoRosbag2", "WriteRosbag2");
  WriteBag2(session, color, {}, right, right_dt, bag, plan_file, options);
}

}  // namespace touchcal
