// A rosbag2 bag -> RecordedStreams (include/touchcal/rosbag2.h): the same
// checks, rules and messages as the ROS 1 reader (src/ros/bag_reader.cc),
// on the storage files (src/ros2/storage.h) and the CDR decoder
// (src/ros2/cdr.h).
#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "src/io/bag_streams.h"
#include "src/io/yaml_io.h"
#include "src/ros2/cdr.h"
#include "src/ros2/ros2_messages.h"
#include "src/ros2/storage.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"
#include "touchcal/rosbag2.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

const BagMessageTypes& Ros2Types() {
  static const BagMessageTypes types{
      ros2::kPoseStamped, ros2::kTransformStamped,
      ros2::kJoy,         ros2::kImage,
      ros2::kCameraInfo,  "sensor_msgs/msg/CompressedImage"};
  return types;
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

// One storage for the whole bag: the kinds of the files agree with each
// other (a .db3 and an .mcap are two copies of a recording, not two parts)
// and with storage_identifier when it is given.
void CheckOneStorage(const std::vector<StorageFile>& files,
                     const YAML::Node& id, const std::string& source,
                     const std::string& key) {
  auto name = [](Kind k) { return k == Kind::kDb3 ? "sqlite3" : "mcap"; };
  for (const StorageFile& f : files)
    if (f.kind != files[0].kind)
      throw InputError(source, key + ".relative_file_paths",
                       "names files of two storages, " +
                           std::string(name(files[0].kind)) + " (" +
                           files[0].path.filename().string() + ") and " +
                           name(f.kind) + " (" + f.path.filename().string() +
                           "): a bag is stored in one format (are they two "
                           "copies of one recording?)");
  if (!id) return;
  const std::string declared = id.as<std::string>();
  if (!declared.empty() && declared != name(files[0].kind))
    throw InputError(source, key + ".storage_identifier",
                     "is " + declared + ", but " +
                         files[0].path.filename().string() + " is stored as " +
                         name(files[0].kind));
}

// The storage file rel of the bag folder dir: inside it (also through
// links), a regular file, not one named before (also through another name
// or a link: seen holds device and inode).
StorageFile BagFile(const fs::path& dir, const fs::path& rel,
                    const std::string& source, const std::string& field,
                    std::set<std::pair<dev_t, ino_t>>* seen) {
  bool outside = rel.is_absolute() || rel.empty();
  for (const auto& part : rel)
    if (part == "..") outside = true;
  const fs::path p = dir / rel;
  std::error_code ec;
  const fs::path real = fs::canonical(p, ec);
  const fs::path real_dir = fs::canonical(dir);
  if (!ec && !outside) {
    const auto rel_real = real.lexically_relative(real_dir);
    outside = rel_real.empty() || *rel_real.begin() == "..";
  }
  if (outside)
    throw InputError(source, field,
                     "'" + rel.string() +
                         "' is not a path inside the bag folder (or it links "
                         "out of it)");
  if (!fs::is_regular_file(p, ec))
    throw InputError(
        source, field,
        "names " + rel.string() + ", which the bag folder does not have");
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0)
    throw InputError(source, field,
                     "names " + rel.string() + ", which cannot be read");
  if (!seen->insert({st.st_dev, st.st_ino}).second)
    throw InputError(source, field,
                     "names the storage file " + rel.string() +
                         " a second time (also through another name or a "
                         "link): each file of a bag is read once");
  return {p, KindOf(p)};
}

// The storage files of a bag folder, from its metadata.yaml (a text input:
// the limits of docs/session-format.md, "Limits").
std::vector<StorageFile> FromMetadata(const fs::path& dir) {
  const fs::path meta = dir / "metadata.yaml";
  const std::string source = meta.string();
  const YAML::Node root = yaml_io::Reader(source).Parse(
      yaml_io::ReadTextFile(meta, "a rosbag2 bag folder has a metadata.yaml"));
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
    const std::string field = key + ".relative_file_paths";
    const YAML::Node files = info["relative_file_paths"];
    if (!files || !files.IsSequence() || files.size() == 0)
      throw InputError(source, field,
                       "missing or empty: the bag names no storage file");
    if (files.size() > limits::kMaxBagStorageFiles)
      throw InputError(source, field,
                       "names " + std::to_string(files.size()) +
                           " storage files, more than the limit of " +
                           std::to_string(limits::kMaxBagStorageFiles) +
                           " (docs/robustness.md, \"Limits\")");
    std::vector<StorageFile> out;
    std::set<std::pair<dev_t, ino_t>> seen;
    for (const YAML::Node& f : files)
      out.push_back(BagFile(dir, f.as<std::string>(), source, field, &seen));
    CheckOneStorage(out, info["storage_identifier"], source, key);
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

template <typename T>
struct Timed {
  int64_t t;
  T value;
};

// The pixels of the image message that reader's visit is called with,
// decoded from the bag when the frame becomes a view (the message fetched
// again; reader keeps the file open).
std::function<cv::Mat()> LazyImage(
    const std::shared_ptr<ros2::StorageReader>& reader, const std::string& file,
    bool depth) {
  const ros2::MessageRef ref = reader->Current();
  return [reader, ref, file, depth] {
    cv::Mat out;
    reader->Fetch(ref, [&](const ros2::StorageTopic& st, int64_t,
                           const uint8_t* data, size_t size) {
      const auto m = ros2::DecodeImage(data, size, {file, st.name});
      double scale = 0;
      int invalid = 0;
      out = depth ? ros2::DepthImageOf(m, file, st.name, &scale, &invalid)
                  : ros2::ColorImageOf(m, file, st.name);
    });
    return out;
  };
}

}  // namespace

RecordedStreams ReadRosbag2(const fs::path& path, const Plan& plan) {
  const std::string source = path.string();
  const std::vector<StorageFile> files = StorageFiles(path);
  std::vector<std::shared_ptr<ros2::StorageReader>> readers;
  for (const StorageFile& f : files)
    readers.push_back(f.kind == Kind::kDb3 ? ros2::OpenDb3(f.path)
                                           : ros2::OpenMcap(f.path));
  RecordedStreams s;
  s.source = source;

  // What the plan needs from the bag.
  const PlanTopics& t = plan.topics;
  const std::map<std::string, TopicUse> wanted =
      PlanTopicUses(plan, Ros2Types());

  std::map<std::string, std::set<std::string>> in_bag;  // topic -> types
  for (size_t i = 0; i < readers.size(); ++i)
    for (const ros2::StorageTopic& topic : readers[i]->Topics()) {
      in_bag[topic.name].insert(topic.type);
      if (wanted.count(topic.name) && topic.serialization_format != "cdr")
        throw InputError(files[i].path.string(), topic.name,
                         "is serialized as '" + topic.serialization_format +
                             "'; touchcal reads cdr (the ROS 2 default)");
    }
  CheckBagTopics(plan, wanted, in_bag, source, Ros2Types());

  std::set<std::string> topics;
  for (const auto& [topic, use] : wanted) topics.insert(topic);
  std::map<std::string, std::string> arm_of_topic;
  for (const auto& a : plan.arms) arm_of_topic[t.Arm(a.name)] = a.name;

  // Times in ns until the bag's first timestamp is known.
  std::map<std::string, std::vector<Timed<Rigid3>>> poses;
  std::vector<Timed<bool>> touch, view;
  std::vector<Timed<std::function<cv::Mat()>>> color, depth, right;
  StereoEyes eyes;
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
      if (topic == t.color || (t.IsStereo() && topic == t.right)) {
        const auto m = ros2::DecodeImage(data, size, ctx);
        ros2::CheckColorImage(m, file, topic);
        (topic == t.color ? color : right)
            .push_back({stamp(m.header), LazyImage(readers[i], file, false)});
      }
      if (!t.depth.empty() && topic == t.depth) {
        const auto m = ros2::DecodeImage(data, size, ctx);
        double scale = 0;
        int invalid = 0;
        ros2::CheckDepthImage(m, file, topic, &scale, &invalid);
        if (depth_scale_set && scale != s.depth_scale)
          throw InputError(file, topic,
                           "the depth encoding changes within the bag (" +
                               m.encoding + " after another)");
        s.depth_scale = scale;
        depth_scale_set = true;
        invalid_depth += invalid;
        depth.push_back({stamp(m.header), LazyImage(readers[i], file, true)});
      }
      if (topic == t.camera_info ||
          (t.IsStereo() && topic == t.right_camera_info)) {
        const auto m = ros2::DecodeCameraInfo(data, size, ctx);
        AddCameraInfo(plan, file, topic, ros2::IntrinsicsOf(m, file, topic),
                      ros2::RectificationOf(m), &s, &eyes);
      }
    });
  }
  s.start = 0;
  for (const auto& [arm, list] : poses)
    for (const auto& p : list)
      s.arm_poses[arm].push_back({SecondsBetween(p.t, begin), p.value});
  for (const auto& e : touch)
    s.touch_pedal.push_back({SecondsBetween(e.t, begin), e.value});
  for (const auto& e : view)
    s.view_pedal.push_back({SecondsBetween(e.t, begin), e.value});
  for (const auto& c : color)
    s.color.push_back({SecondsBetween(c.t, begin), cv::Mat(), c.value});
  for (const auto& d : depth)
    s.depth.push_back({SecondsBetween(d.t, begin), cv::Mat(), d.value});
  for (const auto& r : right)
    s.right.push_back({SecondsBetween(r.t, begin), cv::Mat(), r.value});
  FinishBagStreams(plan, eyes, invalid_depth, &s);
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
