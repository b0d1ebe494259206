// A rosbag2 bag -> RecordedStreams (include/touchcal/rosbag2.h): the same
// checks, rules and messages as the ROS 1 reader (src/ros/bag_reader.cc),
// on the storage files (src/ros2/storage.h) and the CDR decoder
// (src/ros2/cdr.h).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "src/ros2/cdr.h"
#include "src/ros2/ros2_messages.h"
#include "src/ros2/storage.h"
#include "touchcal/errors.h"
#include "touchcal/rosbag2.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

struct TopicUse {
  std::string what;                // "PSM1 poses", "colour images", ...
  std::vector<std::string> types;  // accepted
};

std::string Join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

enum class Kind { kDb3, kMcap };

struct StorageFile {
  fs::path path;
  Kind kind;
};

// What the first bytes say; the extension when they say nothing.
Kind KindOf(const fs::path& file) {
  char head[16] = {};
  std::ifstream in(file, std::ios::binary);
  in.read(head, sizeof head);
  const std::streamsize n = in.gcount();
  if (n >= 8 && std::memcmp(head, "\x89MCAP0\r\n", 8) == 0) return Kind::kMcap;
  if (n >= 16 && std::memcmp(head, "SQLite format 3", 16) == 0)
    return Kind::kDb3;
  if (file.extension() == ".mcap") return Kind::kMcap;
  if (file.extension() == ".db3") return Kind::kDb3;
  throw InputError(file.string(), "",
                   "is neither a rosbag2 .db3 (SQLite 3) nor an MCAP file");
}

// The storage files of a bag folder, from its metadata.yaml.
std::vector<StorageFile> FromMetadata(const fs::path& dir) {
  const fs::path meta = dir / "metadata.yaml";
  const std::string source = meta.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(source);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "", std::string("is not YAML: ") + e.what());
  }
  const std::string key = "rosbag2_bagfile_information";
  const YAML::Node info = root.IsMap() ? root[key] : YAML::Node();
  if (!info || !info.IsMap())
    throw InputError(source, key, "missing: not a rosbag2 metadata file");
  try {
    const std::string mode = info["compression_mode"]
                                 ? info["compression_mode"].as<std::string>()
                                 : "";
    if (!mode.empty() && mode != "NONE")
      throw InputError(
          source, key + ".compression_mode",
          "is " + mode + " (" +
              (info["compression_format"]
                   ? info["compression_format"].as<std::string>()
                   : std::string("?")) +
              "); touchcal reads bags without file or message compression "
              "(MCAP chunk compression is fine): convert it with `ros2 bag "
              "convert`");
    const YAML::Node files = info["relative_file_paths"];
    if (!files || !files.IsSequence() || files.size() == 0)
      throw InputError(source, key + ".relative_file_paths",
                       "missing or empty: the bag names no storage file");
    std::vector<StorageFile> out;
    for (const YAML::Node& f : files) {
      const fs::path rel = f.as<std::string>();
      bool outside = rel.is_absolute() || rel.empty();
      for (const auto& part : rel)
        if (part == "..") outside = true;
      if (outside)
        throw InputError(
            source, key + ".relative_file_paths",
            "'" + rel.string() + "' is not a path inside the bag folder");
      const fs::path p = dir / rel;
      std::error_code ec;
      if (!fs::is_regular_file(p, ec))
        throw InputError(
            source, key + ".relative_file_paths",
            "names " + rel.string() + ", which the bag folder does not have");
      out.push_back({p, KindOf(p)});
    }
    return out;
  } catch (const YAML::Exception& e) {
    throw InputError(source, key, std::string("malformed: ") + e.what());
  }
}

std::vector<StorageFile> StorageFiles(const fs::path& path) {
  const std::string source = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(source, "", "does not exist");
  if (fs::is_regular_file(path, ec)) return {{path, KindOf(path)}};
  if (!fs::is_directory(path, ec))
    throw InputError(source, "", "is not a regular file or a bag folder");
  if (fs::exists(path / "metadata.yaml", ec)) return FromMetadata(path);
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(path, ec))
    if (e.is_regular_file() &&
        (e.path().extension() == ".db3" || e.path().extension() == ".mcap"))
      found.push_back(e.path());
  if (found.size() != 1)
    throw InputError(source, "",
                     "is a folder without metadata.yaml and with " +
                         std::to_string(found.size()) +
                         " .db3 / .mcap files; expected a rosbag2 bag "
                         "folder or one storage file");
  return {{found[0], KindOf(found[0])}};
}

// Seconds from begin to t (ns), as ros::Duration::toSec would.
double Seconds(int64_t t, int64_t begin) {
  const int64_t d = t - begin;
  int64_t sec = d / 1000000000, nsec = d % 1000000000;
  if (nsec < 0) {
    nsec += 1000000000;
    --sec;
  }
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

template <typename T>
struct Timed {
  int64_t t;
  T value;
};

}  // namespace

RecordedStreams ReadRosbag2(const fs::path& path, const Plan& plan) {
  const std::string source = path.string();
  const std::vector<StorageFile> files = StorageFiles(path);
  std::vector<std::unique_ptr<ros2::StorageReader>> readers;
  for (const StorageFile& f : files)
    readers.push_back(f.kind == Kind::kDb3 ? ros2::OpenDb3(f.path)
                                           : ros2::OpenMcap(f.path));
  RecordedStreams s;
  s.source = source;

  // What the plan needs from the bag.
  std::map<std::string, TopicUse> wanted;
  const PlanTopics& t = plan.topics;
  for (const auto& a : plan.arms)
    wanted[t.Arm(a.name)] = {a.name + " poses",
                             {ros2::kPoseStamped, ros2::kTransformStamped}};
  wanted[t.touch_pedal] = {"the touch pedal", {ros2::kJoy}};
  wanted[t.view_pedal] = {"the view pedal", {ros2::kJoy}};
  wanted[t.color] = {"colour images", {ros2::kImage}};
  wanted[t.depth] = {"depth images", {ros2::kImage}};
  wanted[t.camera_info] = {"the colour camera_info", {ros2::kCameraInfo}};

  std::map<std::string, std::set<std::string>> in_bag;  // topic -> types
  for (size_t i = 0; i < readers.size(); ++i)
    for (const ros2::StorageTopic& topic : readers[i]->Topics()) {
      in_bag[topic.name].insert(topic.type);
      if (wanted.count(topic.name) && topic.serialization_format != "cdr")
        throw InputError(files[i].path.string(), topic.name,
                         "is serialized as '" + topic.serialization_format +
                             "'; touchcal reads cdr (the ROS 2 default)");
    }
  auto listing = [&] {
    std::ostringstream os;
    os << "the bag has " << in_bag.size() << " topics:";
    bool first = true;
    for (const auto& [topic, types] : in_bag)
      os << (std::exchange(first, false) ? " " : ", ") << topic << " ("
         << Join(std::vector<std::string>(types.begin(), types.end()), ", ")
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
                (type == "sensor_msgs/msg/CompressedImage"
                     ? " (record the raw image topic, not "
                       "the compressed one)"
                     : ""));
  }

  std::set<std::string> topics;
  for (const auto& [topic, use] : wanted) topics.insert(topic);
  std::map<std::string, std::string> arm_of_topic;
  for (const auto& a : plan.arms) arm_of_topic[t.Arm(a.name)] = a.name;

  // Times in ns until the bag's first timestamp is known.
  std::map<std::string, std::vector<Timed<Rigid3>>> poses;
  std::vector<Timed<bool>> touch, view;
  std::vector<Timed<cv::Mat>> color, depth;
  int64_t begin = std::numeric_limits<int64_t>::max();
  int invalid_depth = 0;
  bool depth_scale_set = false;
  for (size_t i = 0; i < readers.size(); ++i) {
    const std::string file = files[i].path.string();
    readers[i]->Visit(topics, [&](const ros2::StorageTopic& st,
                                  int64_t received, const uint8_t* data,
                                  size_t size) {
      const std::string& topic = st.name;
      const ros2::CdrContext ctx{file, topic};
      begin = std::min(begin, received);
      auto stamp = [&](const ros2::Header& h) {
        return h.stamp.IsZero() ? received : h.stamp.Ns();
      };
      auto arm = arm_of_topic.find(topic);
      if (arm != arm_of_topic.end()) {
        if (st.type == ros2::kPoseStamped) {
          const auto m = ros2::DecodePoseStamped(data, size, ctx);
          poses[arm->second].push_back(
              {stamp(m.header), ros2::PoseOf(m, file, topic)});
        } else {
          const auto m = ros2::DecodeTransformStamped(data, size, ctx);
          poses[arm->second].push_back(
              {stamp(m.header), ros2::PoseOf(m, file, topic)});
        }
      }
      if (topic == t.touch_pedal || topic == t.view_pedal) {
        const auto m = ros2::DecodeJoy(data, size, ctx);
        const auto state = ros2::PedalOf(m);
        if (state != ros2::PedalState::kOther)
          (topic == t.touch_pedal ? touch : view)
              .push_back(
                  {stamp(m.header), state == ros2::PedalState::kPressed});
      }
      if (topic == t.color) {
        const auto m = ros2::DecodeImage(data, size, ctx);
        color.push_back({stamp(m.header), ros2::ColorImageOf(m, file, topic)});
      }
      if (topic == t.depth) {
        const auto m = ros2::DecodeImage(data, size, ctx);
        double scale = 0;
        int invalid = 0;
        cv::Mat d = ros2::DepthImageOf(m, file, topic, &scale, &invalid);
        if (depth_scale_set && scale != s.depth_scale)
          throw InputError(file, topic,
                           "the depth encoding changes within the bag (" +
                               m.encoding + " after another)");
        s.depth_scale = scale;
        depth_scale_set = true;
        invalid_depth += invalid;
        depth.push_back({stamp(m.header), d});
      }
      if (topic == t.camera_info) {
        const auto m = ros2::DecodeCameraInfo(data, size, ctx);
        const ColorIntrinsics c = ros2::IntrinsicsOf(m, file, topic);
        if (s.intrinsics &&
            (s.intrinsics->width != c.width || s.intrinsics->fx != c.fx ||
             s.intrinsics->fy != c.fy || s.intrinsics->cx != c.cx ||
             s.intrinsics->cy != c.cy ||
             s.intrinsics->distortion != c.distortion))
          throw InputError(file, topic,
                           "the intrinsics change within the bag; record one "
                           "camera setting per session");
        s.intrinsics = c;
      }
    });
  }
  if (invalid_depth > 0)
    s.notes.push_back(std::to_string(invalid_depth) +
                      " 32FC1 depth readings beyond 6.55 m stored as 0 (no "
                      "reading)");
  s.start = 0;
  for (const auto& [arm, list] : poses)
    for (const auto& p : list)
      s.arm_poses[arm].push_back({Seconds(p.t, begin), p.value});
  for (const auto& e : touch)
    s.touch_pedal.push_back({Seconds(e.t, begin), e.value});
  for (const auto& e : view)
    s.view_pedal.push_back({Seconds(e.t, begin), e.value});
  for (const auto& c : color) s.color.push_back({Seconds(c.t, begin), c.value});
  for (const auto& d : depth) s.depth.push_back({Seconds(d.t, begin), d.value});

  auto by_time = [](const auto& a, const auto& b) { return a.t < b.t; };
  for (auto& [arm, list] : s.arm_poses)
    std::stable_sort(list.begin(), list.end(), by_time);
  std::stable_sort(s.touch_pedal.begin(), s.touch_pedal.end(), by_time);
  std::stable_sort(s.view_pedal.begin(), s.view_pedal.end(), by_time);
  std::stable_sort(s.color.begin(), s.color.end(), by_time);
  std::stable_sort(s.depth.begin(), s.depth.end(), by_time);
  return s;
}

AcquiredSession ImportRosbag2(const fs::path& bag, const Plan& plan,
                              const AcquireOptions& options) {
  Plan p = plan;
  if (p.name.empty()) {
    fs::path b = bag;
    if (!b.has_filename()) b = b.parent_path();  // "dir/"
    p.name = fs::is_directory(b) ? b.filename().string() : b.stem().string();
  }
  return AssembleSession(p, ReadRosbag2(bag, p), options);
}

}  // namespace touchcal
