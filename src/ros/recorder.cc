// record-session's node (src/ros/recorder.h).
//
// One thread: ros::spinOnce-style callbacks append to live streams (all
// poses and pedal events; the last few seconds of images), and the loop in
// RunRecorder turns them into touches and views with the importer's rules
// (acquisition.h). A decision waits until the streams it depends on have
// moved past it (a pose of the arm stamped after the release; a depth frame
// stamped 20 ms after the colour frame; a carrier pose at or after the
// colour stamp), or options.grace of wall time, so that messages of
// different topics arriving out of order give the importer's result.
#include "src/ros/recorder.h"

#include <poll.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Joy.h>
#include <topic_tools/shape_shifter.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "src/io/bag_streams.h"
#include "src/ros/crtk.h"
#include "src/ros/ros_messages.h"
#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/live_feedback.h"
#include "touchcal/output_folder.h"
#include "touchcal/plan.h"
#include "touchcal/png_io.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }

// Times for the operator, from the recording's start (this run's start on
// this computer's clock). Each topic's header stamps are mapped to this
// clock by the offset of its first message (receipt time - stamp), so that
// a bag played with its old stamps, zero stamps (receipt times) and another
// computer's clock all read alike.
class RecordingClock {
 public:
  explicit RecordingClock(double start) : start_(start) {}
  void Saw(const std::string& topic, double stamp, double received) {
    offsets_.emplace(topic, received - stamp);
  }
  std::string At(const std::string& topic, double stamp) const {
    const auto it = offsets_.find(topic);
    const double t = stamp + (it == offsets_.end() ? 0.0 : it->second) - start_;
    char buf[64];
    std::snprintf(buf, sizeof buf, "t = %.3f s", t);
    return buf;
  }

 private:
  double start_;
  std::map<std::string, double> offsets_;
};

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string Mm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", metres * 1e3);
  return buf;
}

struct Slot {
  size_t arm = 0;
  PlannedTouch touch;
};

std::vector<Slot> Slots(const Plan& plan) {
  std::vector<Slot> slots;
  for (size_t a = 0; a < plan.arms.size(); ++a)
    for (const auto& t : plan.arms[a].dots) slots.push_back({a, t});
  return slots;
}

void Say(const std::string& line) { std::cerr << line << std::endl; }

// The events up to and including the last release (PedalPresses then has
// no open press).
std::vector<PedalEvent> UpToLastRelease(const std::vector<PedalEvent>& e) {
  size_t n = e.size();
  while (n > 0 && e[n - 1].pressed) --n;
  return std::vector<PedalEvent>(e.begin(), e.begin() + n);
}

// stdin without blocking: a line, EOF, or nothing yet.
struct StdinLines {
  std::string buffer;
  bool eof = false;
  // 1 = a line in *line, 0 = nothing yet, -1 = end of input.
  int Poll(std::string* line) {
    if (eof) return -1;
    for (;;) {
      auto nl = buffer.find('\n');
      if (nl != std::string::npos) {
        *line = buffer.substr(0, nl);
        buffer.erase(0, nl + 1);
        return 1;
      }
      pollfd p{0, POLLIN, 0};
      if (::poll(&p, 1, 0) <= 0) return 0;
      char chunk[256];
      const ssize_t n = ::read(0, chunk, sizeof chunk);
      if (n <= 0) {
        eof = true;
        return -1;
      }
      buffer.append(chunk, n);
    }
  }
};

}  // namespace

std::string PlanFingerprint(const Plan& plan) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : PlanToYaml(plan)) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016llx",
                static_cast<unsigned long long>(h));
  return buf;
}

// ---- touch presses ----------------------------------------------------------

std::optional<PedalPress> PressTaker::Pending(
    const std::vector<PedalEvent>& events, const RecordedStreams& streams,
    const std::string& topic) const {
  const std::vector<PedalPress> presses =
      PedalPresses(UpToLastRelease(events), streams, topic);
  if (used_ >= presses.size()) return std::nullopt;
  return presses[used_];
}

bool PressTaker::Settled(const PedalPress& press,
                         const std::vector<StampedPose>& poses, double wall_now,
                         double grace) {
  if (!release_seen_) release_seen_ = wall_now;
  const bool moved_on = !poses.empty() && poses.back().t > press.release;
  return moved_on || wall_now - *release_seen_ >= grace;
}

void PressTaker::Use() {
  ++used_;
  release_seen_.reset();
}

// ---- journal ---------------------------------------------------------------

std::string JournalToYaml(const RecordJournal& j) {
  std::ostringstream os;
  os << "format: touchcal-record-journal/1\n";
  os << "plan_fingerprint: " << j.plan_fingerprint << "\n";
  os << "depth_scale: " << Num(j.depth_scale) << "\n";
  if (j.intrinsics) {
    const ColorIntrinsics& c = *j.intrinsics;
    os << "intrinsics: {width: " << c.width << ", height: " << c.height
       << ", fx: " << Num(c.fx) << ", fy: " << Num(c.fy)
       << ", cx: " << Num(c.cx) << ", cy: " << Num(c.cy) << ", distortion: [";
    for (size_t k = 0; k < 5; ++k)
      os << (k ? ", " : "") << Num(c.distortion[k]);
    os << "]}\n";
  }
  os << "touches:" << (j.touches.empty() ? " []" : "") << "\n";
  for (const auto& t : j.touches) {
    os << "  - {slot: " << t.slot << ", arm: \"" << t.arm << "\", dot: "
       << (t.touch.is_top ? std::string("top") : std::to_string(t.touch.dot))
       << ", kept_flagged: " << (t.kept_flagged ? "true" : "false")
       << ", samples: [";
    for (size_t s = 0; s < t.touch.samples.size(); ++s) {
      const auto& p = t.touch.samples[s];
      os << (s ? ", " : "") << "[" << Num(p.x()) << ", " << Num(p.y()) << ", "
         << Num(p.z()) << "]";
    }
    os << "]}\n";
  }
  os << "views:" << (j.views.empty() ? " []" : "") << "\n";
  for (const auto& v : j.views) {
    os << "  - {color: " << v.color << ", depth: " << v.depth
       << ", t: " << Num(v.t);
    if (v.arm_pose) {
      const Rigid3& T = *v.arm_pose;
      os << ", arm_pose: {xyz: [" << Num(T.t.x()) << ", " << Num(T.t.y())
         << ", " << Num(T.t.z()) << "], quat_xyzw: [" << Num(T.q.x()) << ", "
         << Num(T.q.y()) << ", " << Num(T.q.z()) << ", " << Num(T.q.w())
         << "]}";
    }
    os << "}\n";
  }
  return os.str();
}

RecordJournal JournalFromYaml(const std::string& yaml,
                              const std::string& file) {
  RecordJournal j;
  std::string field = "";
  try {
    const YAML::Node root = YAML::Load(yaml);
    field = "format";
    if (!root["format"] ||
        root["format"].as<std::string>() != "touchcal-record-journal/1")
      throw InputError(file, "format",
                       "expected touchcal-record-journal/1 (a journal of "
                       "record-session)");
    field = "plan_fingerprint";
    j.plan_fingerprint = root["plan_fingerprint"].as<std::string>();
    field = "depth_scale";
    j.depth_scale = root["depth_scale"].as<double>();
    if (root["intrinsics"]) {
      field = "intrinsics";
      const YAML::Node n = root["intrinsics"];
      ColorIntrinsics c;
      c.width = n["width"].as<int>();
      c.height = n["height"].as<int>();
      c.fx = n["fx"].as<double>();
      c.fy = n["fy"].as<double>();
      c.cx = n["cx"].as<double>();
      c.cy = n["cy"].as<double>();
      for (size_t k = 0; k < 5; ++k)
        c.distortion[k] = n["distortion"][k].as<double>();
      j.intrinsics = c;
    }
    size_t i = 0;
    for (const auto& n : root["touches"]) {
      field = "touches[" + std::to_string(i++) + "]";
      JournalTouch t;
      t.slot = n["slot"].as<size_t>();
      t.arm = n["arm"].as<std::string>();
      const std::string dot = n["dot"].as<std::string>();
      t.touch.is_top = dot == "top";
      if (!t.touch.is_top) t.touch.dot = n["dot"].as<int>();
      t.kept_flagged = n["kept_flagged"].as<bool>();
      for (const auto& s : n["samples"])
        t.touch.samples.emplace_back(s[0].as<double>(), s[1].as<double>(),
                                     s[2].as<double>());
      if (t.touch.samples.empty())
        throw InputError(file, field, "a touch without samples");
      j.touches.push_back(t);
    }
    i = 0;
    for (const auto& n : root["views"]) {
      field = "views[" + std::to_string(i++) + "]";
      JournalView v;
      v.color = n["color"].as<std::string>();
      v.depth = n["depth"].as<std::string>();
      v.t = n["t"].as<double>();
      if (n["arm_pose"]) {
        const YAML::Node p = n["arm_pose"];
        const Eigen::Quaterniond q(
            p["quat_xyzw"][3].as<double>(), p["quat_xyzw"][0].as<double>(),
            p["quat_xyzw"][1].as<double>(), p["quat_xyzw"][2].as<double>());
        Rigid3 T;
        T.q = q;  // as recorded (no renormalisation: exact round trip)
        T.t =
            Eigen::Vector3d(p["xyz"][0].as<double>(), p["xyz"][1].as<double>(),
                            p["xyz"][2].as<double>());
        v.arm_pose = T;
      }
      j.views.push_back(v);
    }
  } catch (const YAML::Exception& e) {
    throw InputError(file, field,
                     std::string("malformed journal: ") + e.what());
  }
  return j;
}

RecordJournal LoadJournal(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw InputError(file.string(), "",
                     "no journal: nothing to resume (record-session without "
                     "--resume starts a recording)");
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return JournalFromYaml(text.str(), file.string());
}

RecordJournal LoadResumedJournal(const fs::path& journal_file,
                                 const std::string& plan_fp,
                                 const fs::path& plan_file) {
  RecordJournal journal = LoadJournal(journal_file);
  if (journal.plan_fingerprint != plan_fp)
    throw InputError(journal_file.string(), "plan_fingerprint",
                     "the journal was recorded with another plan than " +
                         plan_file.string() +
                         "; resume with the same plan file");
  return journal;
}

RecordJournal StartJournal(const fs::path& out, const std::string& plan_fp,
                           const fs::path& plan_file, bool resume, bool force) {
  const fs::path record = out / ".record";
  const fs::path journal_file = record / "journal.yaml";
  RecordJournal journal;
  std::error_code ec;
  if (resume) {
    journal = LoadResumedJournal(journal_file, plan_fp, plan_file);
  } else {
    CheckOutputFolderExists(out);
    if (fs::exists(out, ec) && !fs::is_empty(out, ec)) {
      if (fs::exists(journal_file, ec) && !force)
        throw OutputError("output folder " + out.string() +
                          " holds an unfinished recording (.record/); go on "
                          "with --resume, or start over with --force");
      if (!force)
        throw OutputError(
            "output folder " + out.string() +
            " is not empty; choose another folder or use --force");
      fs::remove_all(record, ec);
      CheckReplaceableOutputFolder(out);
    }
    journal.plan_fingerprint = plan_fp;
  }
  fs::create_directories(record / "color", ec);
  if (!ec) fs::create_directories(record / "depth", ec);
  if (!ec) fs::create_directories(record / "right", ec);
  if (ec)
    throw OutputError("cannot create " + record.string() + ": " + ec.message());
  return journal;
}

void InitRecorderNode(int* argc, char** argv) {
  ros::init(
      *argc, argv, "touchcal_record_session",
      ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
}

// ---- the node
// ----------------------------------------------------------------

int RunRecorder(const RecorderOptions& opt) {
  // ---- 1. Plan, output folder, journal.
  Plan plan = LoadPlan(opt.plan);
  // A stereo pair (the dVRK endoscope): the right eye takes the depth
  // stream's part (pairing, journal, view files), as in AssembleSession.
  const bool stereo = plan.topics.IsStereo();
  const fs::path out = opt.output.lexically_normal();
  if (plan.name.empty()) plan.name = out.filename().string();
  const std::vector<Slot> slots = Slots(plan);
  const bool carried = plan.camera.mount != "fixed";
  const std::string& carrier = plan.camera.mount;
  const fs::path record = out / ".record";
  const fs::path journal_file = record / "journal.yaml";
  const std::string plan_fp = PlanFingerprint(plan);
  std::vector<cv::Mat> view_color, view_depth;  // depth: or the right eye
  std::error_code ec;
  RecordJournal journal =
      StartJournal(out, plan_fp, opt.plan, opt.resume, opt.force);
  if (opt.resume) {
    for (const auto& t : journal.touches)
      if (t.slot >= slots.size() || plan.arms[slots[t.slot].arm].name != t.arm)
        throw InputError(journal_file.string(), "touches",
                         "a touch does not match the plan's touches");
    for (const auto& v : journal.views) {
      view_color.push_back(ReadPngFile(record / v.color));
      view_depth.push_back(ReadPngFile(record / v.depth));
    }
  }

  RecordedStreams live;
  live.source = "live";
  if (journal.intrinsics) live.intrinsics = journal.intrinsics;
  live.depth_scale = journal.depth_scale;
  auto save_journal = [&] {
    journal.intrinsics = live.intrinsics;
    journal.depth_scale = live.depth_scale;
    WriteFileAtomic(journal_file, JournalToYaml(journal), true);
  };
  save_journal();

  // ---- 2. The raw bag (written as FILE.bag.active, renamed when closed).
  rosbag::Bag bag;
  const bool want_bag = !opt.bag.empty();
  const fs::path bag_active = opt.bag.string() + ".active";
  if (want_bag) {
    CheckOutputFolderExists(opt.bag);
    CheckRegularFileOrAbsent(opt.bag);
    if (fs::exists(opt.bag, ec) && !opt.force)
      throw OutputError("--bag " + opt.bag.string() +
                        " exists; use --force or name another bag (with "
                        "--resume, e.g. PART2.bag)");
    try {
      bag.open(bag_active.string(), rosbag::bagmode::Write);
    } catch (const rosbag::BagException& e) {
      throw OutputError("cannot write " + bag_active.string() + ": " +
                        e.what());
    }
  }
  auto close_bag = [&] {
    if (!want_bag || !bag.isOpen()) return;
    bag.close();
    fs::rename(bag_active, opt.bag, ec);
  };

  // ---- 3. Subscriptions: callbacks fill the live streams.
  crtk::RequireMaster();
  ros::NodeHandle nh;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::exception_ptr failure;
  ros::WallTime last_message = ros::WallTime::now();
  RecordingClock times(ros::Time::now().toSec());
  auto stamp_of = [&](const std::string& topic, const ros::Time& stamp) {
    const ros::Time now = ros::Time::now();
    const double t = rosmsg::StampOr(stamp, now).toSec();
    if (live.start == 0) live.start = t;  // for relative times in messages
    times.Saw(topic, t, now.toSec());
    return t;
  };
  auto guarded = [&](const std::string& topic, auto body) {
    last_message = ros::WallTime::now();
    try {
      body();
    } catch (...) {
      if (!failure) failure = std::current_exception();
    }
    (void)topic;
  };
  std::vector<ros::Subscriber> subs;
  const PlanTopics& topics = plan.topics;
  for (const PlanArm& arm : plan.arms) {
    const std::string topic = topics.Arm(arm.name);
    const std::string name = arm.name;
    subs.push_back(nh.subscribe<topic_tools::ShapeShifter>(
        topic, 1000,
        [&, topic, name](const topic_tools::ShapeShifter::ConstPtr& msg) {
          guarded(topic, [&] {
            if (want_bag) bag.write(topic, ros::Time::now(), *msg);
            StampedPose p =
                crtk::CpOf(*msg, ros::Time::now(), live.source, topic);
            if (live.start == 0) live.start = p.t;
            auto& poses = live.arm_poses[name];
            if (!poses.empty() && p.t < poses.back().t) {
              // Out of order within a topic: keep the vector sorted.
              auto at = std::upper_bound(
                  poses.begin(), poses.end(), p.t,
                  [](double t, const StampedPose& q) { return t < q.t; });
              poses.insert(at, p);
            } else {
              poses.push_back(p);
            }
          });
        }));
  }
  for (const std::string* pedal : {&topics.touch_pedal, &topics.view_pedal}) {
    const std::string topic = *pedal;
    auto* events =
        pedal == &topics.touch_pedal ? &live.touch_pedal : &live.view_pedal;
    subs.push_back(nh.subscribe<sensor_msgs::Joy>(
        topic, 1000, [&, topic, events](const sensor_msgs::Joy::ConstPtr& m) {
          guarded(topic, [&] {
            if (want_bag) bag.write(topic, ros::Time::now(), *m);
            const auto state = rosmsg::PedalOf(*m);
            if (state == rosmsg::PedalState::kOther) return;
            events->push_back({stamp_of(topic, m->header.stamp),
                               state == rosmsg::PedalState::kPressed});
          });
        }));
  }
  subs.push_back(nh.subscribe<sensor_msgs::Image>(
      topics.color, 30, [&](const sensor_msgs::Image::ConstPtr& m) {
        guarded(topics.color, [&] {
          if (want_bag) bag.write(topics.color, ros::Time::now(), *m);
          live.color.push_back(
              {stamp_of(topics.color, m->header.stamp),
               rosmsg::ColorImageOf(*m, live.source, topics.color)});
        });
      }));
  if (stereo)
    subs.push_back(nh.subscribe<sensor_msgs::Image>(
        topics.right, 30, [&](const sensor_msgs::Image::ConstPtr& m) {
          guarded(topics.right, [&] {
            if (want_bag) bag.write(topics.right, ros::Time::now(), *m);
            live.right.push_back(
                {stamp_of(topics.right, m->header.stamp),
                 rosmsg::ColorImageOf(*m, live.source, topics.right)});
          });
        }));
  else
    subs.push_back(nh.subscribe<sensor_msgs::Image>(
        topics.depth, 30, [&](const sensor_msgs::Image::ConstPtr& m) {
          guarded(topics.depth, [&] {
            if (want_bag) bag.write(topics.depth, ros::Time::now(), *m);
            double scale = 0;
            int invalid = 0;
            cv::Mat d = rosmsg::DepthImageOf(*m, live.source, topics.depth,
                                             &scale, &invalid);
            live.depth_scale = scale;
            live.depth.push_back({stamp_of(topics.depth, m->header.stamp), d});
          });
        }));
  // camera_info of the camera (or of each eye: the stereo extrinsics as
  // soon as both eyes have sent one).
  StereoEyes eyes;
  std::vector<std::string> info_topics = {topics.camera_info};
  if (stereo) info_topics.push_back(topics.right_camera_info);
  for (const std::string& topic : info_topics)
    subs.push_back(nh.subscribe<sensor_msgs::CameraInfo>(
        topic, 10, [&, topic](const sensor_msgs::CameraInfo::ConstPtr& m) {
          guarded(topic, [&] {
            if (want_bag) bag.write(topic, ros::Time::now(), *m);
            AddCameraInfo(plan, live.source, topic,
                          rosmsg::IntrinsicsOf(*m, live.source, topic),
                          rosmsg::RectificationOf(*m), &live, &eyes);
            if (eyes.left && eyes.right && !live.T_left_right)
              live.T_left_right = StereoFromProjection(
                  *eyes.left, *eyes.right, live.source, topics.camera_info,
                  topics.right_camera_info);
          });
        }));
  Say("record-session: subscribed to " + std::to_string(subs.size()) +
      " topics; waiting for messages");

  // ---- 4. The loop: presses -> touches and views, feedback, prompts.
  const AcquireOptions rules;  // the importer's 20 ms pairing and pose rules
  std::vector<bool> done(slots.size(), false);
  std::set<size_t> kept_flagged;
  for (const auto& t : journal.touches) {
    done[t.slot] = true;
    if (t.kept_flagged) kept_flagged.insert(t.slot);
  }
  auto next_slot = [&]() -> std::optional<size_t> {
    for (size_t k = 0; k < slots.size(); ++k)
      if (!done[k]) return k;
    return std::nullopt;
  };
  auto touches_done = [&] { return journal.touches.size(); };
  const size_t views_wanted = static_cast<size_t>(std::max(opt.views, 1));
  PressTaker touch_taker;
  size_t view_presses_used = 0;
  std::optional<ros::WallTime> view_press_seen;
  double last_view_t = journal.views.empty() ? -1 : journal.views.back().t;
  std::string last_prompt;
  StdinLines input;
  std::optional<size_t> question;  // slot of a flagged touch awaiting answer
  ros::WallTime last_feedback_print(0, 0);
  double feedback_t = -1;  // stamp of the last frame evaluated
  bool last_marker_found = false;

  auto camera_now = [&]() -> std::optional<Camera> {
    if (!live.intrinsics) return std::nullopt;
    if (stereo && (!live.right_intrinsics || !live.T_left_right))
      return std::nullopt;
    Camera c;
    c.name = plan.camera.name;
    c.mount = plan.camera.mount;
    c.color = *live.intrinsics;
    if (stereo) {
      c.right = StereoPartner{*live.right_intrinsics, *live.T_left_right,
                              std::nullopt};
      c.depth_source = DepthSource::kNone;
    }
    c.depth.scale = live.depth_scale;
    c.depth.aligned_to_color = true;
    c.depth.subpixel = plan.camera.subpixel;
    c.depth.baseline = plan.camera.baseline;
    c.corner_sigma_px = plan.camera.corner_sigma_px;
    return c;
  };
  auto progress = [&] {
    return std::to_string(touches_done()) + " of " +
           std::to_string(slots.size()) + " touches and " +
           std::to_string(journal.views.size()) + " views recorded";
  };
  // The running closed form of an arm; returns the slot of the worst
  // touch over the threshold (not kept before), if any.
  auto arm_feedback = [&](size_t arm) -> std::optional<size_t> {
    const PlanArm& pa = plan.arms[arm];
    std::vector<FitTouch> fit;
    std::vector<size_t> fit_slots;
    for (const auto& jt : journal.touches) {
      if (slots[jt.slot].arm != arm) continue;
      FitTouch f;
      f.label = slots[jt.slot].touch.Name();
      f.p_arm = jt.touch.Mean();
      if (jt.touch.is_top) {
        f.in_model = plan.board.top && plan.board.top->xyz;
        if (f.in_model) f.p_board = *plan.board.top->xyz;
      } else {
        f.in_model = true;
        f.p_board = plan.board.dots[plan.board.DotIndex(jt.touch.dot)].xyz;
      }
      fit.push_back(f);
      fit_slots.push_back(jt.slot);
    }
    const ArmFitFeedback r = FitArmTouches(fit);
    if (!r.fitted) return std::nullopt;
    std::ostringstream os;
    os << "  " << pa.name << " closed-form residual (" << fit.size()
       << " touches, RMS " << Mm(r.rms) << "):";
    for (size_t i = 0; i < fit.size(); ++i)
      os << " " << fit[i].label << " "
         << (std::isnan(r.residuals[i]) ? std::string("-")
                                        : Mm(r.residuals[i]));
    Say(os.str());
    const double limit = TouchFlagThreshold(plan.board, pa.touch_sigma);
    std::optional<size_t> worst;
    double worst_r = limit;
    for (size_t i = 0; i < fit.size(); ++i)
      if (!std::isnan(r.residuals[i]) && r.residuals[i] > worst_r &&
          !kept_flagged.count(fit_slots[i])) {
        worst_r = r.residuals[i];
        worst = i;
      }
    if (!worst) return std::nullopt;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%s %s is %.1f mm off the board model (3 sigma = %.1f mm): "
                  "press r + Enter to redo it, Enter to keep",
                  pa.name.c_str(), fit[*worst].label.c_str(), worst_r * 1e3,
                  limit * 1e3);
    Say(buf);
    return fit_slots[*worst];
  };

  int stopped_by = 0;
  std::string stop_reason;
  for (;;) {
    ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.01));
    if (failure) {
      close_bag();
      std::rethrow_exception(failure);
    }
    if (g_signal) {
      stopped_by = g_signal;
      break;
    }
    if (opt.timeout > 0 &&
        (ros::WallTime::now() - last_message).toSec() > opt.timeout) {
      stop_reason = "no message for " + std::to_string(opt.timeout) + " s";
      break;
    }
    const ros::WallTime now = ros::WallTime::now();

    // A flagged touch: redo (r) or keep (Enter, or end of input).
    if (question) {
      std::string line;
      const int got = input.Poll(&line);
      if (got == 0) continue;
      const bool redo = got == 1 && line.find('r') != std::string::npos;
      const size_t slot = *question;
      question.reset();
      if (redo) {
        for (size_t i = 0; i < journal.touches.size(); ++i)
          if (journal.touches[i].slot == slot)
            journal.touches.erase(journal.touches.begin() + i);
        done[slot] = false;
        save_journal();
        Say("  dropped " + plan.arms[slots[slot].arm].name + " " +
            slots[slot].touch.Name() + "; touch it again");
      } else {
        kept_flagged.insert(slot);
        for (auto& jt : journal.touches)
          if (jt.slot == slot) jt.kept_flagged = true;
        save_journal();
        Say(got < 0 ? "  kept (stdin is not a terminal or at its end: "
                      "flagged touches are kept)"
                    : "  kept");
      }
      last_prompt.clear();
    }

    // Touch presses, in order; each waits for its arm's next pose.
    for (;;) {
      if (question) break;
      const std::optional<PedalPress> pending =
          touch_taker.Pending(live.touch_pedal, live, topics.touch_pedal);
      if (!pending) break;
      const PedalPress press = *pending;
      const std::optional<size_t> slot = next_slot();
      if (!slot) {
        Say("  touch press at " + times.At(topics.touch_pedal, press.press) +
            " ignored: every planned touch is recorded");
        touch_taker.Use();
        continue;
      }
      const PlanArm& pa = plan.arms[slots[*slot].arm];
      const auto& poses = live.arm_poses[pa.name];
      if (!touch_taker.Settled(press, poses, now.toSec(), opt.grace)) break;
      touch_taker.Use();
      Touch touch;
      touch.is_top = slots[*slot].touch.is_top;
      touch.dot = slots[*slot].touch.dot;
      touch.samples = ReadingsInside(poses, press);
      if (touch.samples.empty()) {
        Say("  no " + pa.name + " reading inside the press at " +
            times.At(topics.touch_pedal, press.press) +
            " (is measured_cp published?); press again");
        last_prompt.clear();
        continue;
      }
      journal.touches.push_back({*slot, pa.name, touch, false});
      done[*slot] = true;
      save_journal();
      Say("  " + pa.name + " " + slots[*slot].touch.Name() + ": " +
          std::to_string(touch.samples.size()) + " readings, spread " +
          Mm(TouchSpread(touch.samples)));
      question = arm_feedback(slots[*slot].arm);
      last_prompt.clear();
    }

    // View presses: the first colour frame at or after the press with a
    // depth frame within 20 ms (and, carried, the carrier's pose).
    const std::vector<PedalPress> view_presses =
        PedalPresses(UpToLastRelease(live.view_pedal), live, topics.view_pedal);
    while (!question && view_presses_used < view_presses.size()) {
      const double t = view_presses[view_presses_used].press;
      // A carried camera's views follow the touches: first settle every
      // touch press (and an open one).
      if (carried &&
          (touch_taker.Pending(live.touch_pedal, live, topics.touch_pedal) ||
           (!live.touch_pedal.empty() && live.touch_pedal.back().pressed)))
        break;
      if (journal.views.size() >= views_wanted || (carried && next_slot())) {
        Say("  view press at " + times.At(topics.view_pedal, t) + " ignored: " +
            (journal.views.size() >= views_wanted
                 ? std::string("every view is recorded")
                 : "the views of a camera on " + carrier +
                       " come after the touches"));
        ++view_presses_used;
        continue;
      }
      if (!view_press_seen) view_press_seen = now;
      const bool late = (now - *view_press_seen).toSec() >= opt.grace;
      const std::vector<StampedImage>& partner =
          stereo ? live.right : live.depth;
      const double depth_last = partner.empty() ? -1 : partner.back().t;
      std::optional<size_t> pick;
      bool wait = false;
      for (size_t i = 0; i < live.color.size() && !pick && !wait; ++i) {
        const double tc = live.color[i].t;
        if (tc < t || tc <= last_view_t) continue;
        const bool depth_complete = depth_last > tc + rules.max_pair_dt;
        if (!depth_complete && !late)
          wait = true;
        else if (NearestFrame(partner, tc, rules.max_pair_dt) >= 0)
          pick = i;
      }
      if (pick && carried && !late) {
        const auto& cp = live.arm_poses[carrier];
        if (cp.empty() || cp.back().t < live.color[*pick].t) wait = true;
      }
      if (!pick || wait) break;  // wait for frames (or the grace time)
      ++view_presses_used;
      view_press_seen.reset();
      const StampedImage& colour = live.color[*pick];
      const StampedImage& depth =
          partner[NearestFrame(partner, colour.t, rules.max_pair_dt)];
      JournalView v;
      v.t = colour.t;
      if (carried) {
        v.arm_pose =
            PoseAt(live.arm_poses[carrier], colour.t, rules.max_pose_dt);
        if (!v.arm_pose) {
          Say("  view press at " + times.At(topics.view_pedal, t) + ": no " +
              carrier + " pose within 20 ms of the colour frame; press again");
          last_prompt.clear();
          continue;
        }
      }
      const std::optional<ColorIntrinsics>& partner_info =
          stereo ? live.right_intrinsics : live.intrinsics;
      if (live.intrinsics &&
          (colour.image.cols != live.intrinsics->width ||
           colour.image.rows != live.intrinsics->height ||
           (partner_info && (depth.image.cols != partner_info->width ||
                             depth.image.rows != partner_info->height)))) {
        Say("  view press at " + times.At(topics.view_pedal, t) +
            (stereo ? ": a frame's size is not its camera_info's (left or "
                      "right eye)"
                    : ": the colour frame, depth frame and camera_info sizes "
                      "differ; record the depth aligned to colour"));
        continue;
      }
      char name[32];
      std::snprintf(name, sizeof name, "%03zu.png", journal.views.size());
      v.color = std::string("color/") + name;
      v.depth = std::string(stereo ? "right/" : "depth/") + name;
      WritePngFile(record / v.color, colour.image, true);
      WritePngFile(record / v.depth, depth.image, true);
      journal.views.push_back(v);
      view_color.push_back(colour.image);
      view_depth.push_back(depth.image);
      last_view_t = colour.t;
      save_journal();
      std::string fb = "(no camera_info yet)";
      if (const auto cam = camera_now())
        fb = EvaluateFrame(plan.board, *cam, colour.image,
                           stereo ? cv::Mat() : depth.image)
                 .Line();
      Say("  view " + std::to_string(journal.views.size()) + " of " +
          std::to_string(views_wanted) + " at " +
          times.At(topics.color, colour.t) + ": " + fb);
      last_prompt.clear();
    }

    // Per-frame feedback on the newest frame once its depth is in (or
    // cannot come any more), printed at most once a second (and when the
    // marker appears or disappears).
    if (!live.color.empty() && live.color.back().t > feedback_t) {
      const StampedImage& c = live.color.back();
      const int d = stereo ? -1 : NearestDepth(live, c.t, rules.max_pair_dt);
      const bool depth_done = stereo || d >= 0 ||
                              (!live.depth.empty() &&
                               live.depth.back().t > c.t + rules.max_pair_dt);
      const auto cam = camera_now();
      if (cam && depth_done) {
        feedback_t = c.t;
        const FrameFeedback fb =
            EvaluateFrame(plan.board, *cam, c.image,
                          d >= 0 ? live.depth[d].image : cv::Mat());
        if (fb.marker_found != last_marker_found ||
            (now - last_feedback_print).toSec() >= 1.0) {
          Say("  frame: " + fb.Line());
          last_feedback_print = now;
          last_marker_found = fb.marker_found;
        }
      }
    }

    // Images: keep the last 3 s (of stamps).
    auto prune = [](std::vector<StampedImage>* v) {
      if (v->empty()) return;
      const double keep_from = v->back().t - 3.0;
      size_t n = 0;
      while (n < v->size() && (*v)[n].t < keep_from) ++n;
      v->erase(v->begin(), v->begin() + n);
    };
    prune(&live.color);
    prune(&live.depth);
    prune(&live.right);

    if (question) continue;
    // Done, or the next prompt.
    const std::optional<size_t> slot = next_slot();
    if (!slot && journal.views.size() >= views_wanted && camera_now()) break;
    std::string prompt;
    if (slot)
      prompt = plan.arms[slots[*slot].arm].name + ": touch " +
               slots[*slot].touch.Name() + ", press COAG";
    else if (journal.views.size() < views_wanted)
      prompt = "press CAMERA for view " +
               std::to_string(journal.views.size() + 1) + " of " +
               std::to_string(views_wanted);
    else
      prompt = "waiting for camera_info on " + topics.camera_info +
               (stereo ? " and " + topics.right_camera_info : std::string());
    if (prompt != last_prompt) {
      Say(prompt);
      last_prompt = prompt;
    }
  }

  // ---- 5. Stopped: keep the journal. Complete: write the session.
  for (auto& s : subs) s.shutdown();
  close_bag();
  ros::shutdown();
  if (stopped_by || !stop_reason.empty()) {
    const std::string resume = "go on with: record-session --plan " +
                               opt.plan.string() + " --output " + out.string() +
                               " --resume";
    if (stopped_by) {
      Say(progress() + "; " + resume);
      return 128 + stopped_by;
    }
    throw InputError("live", "--timeout",
                     stop_reason + "; " + progress() + "; " + resume);
  }
  AcquiredSession acquired;
  Session& session = acquired.session;
  session.name = plan.name;
  session.board = plan.board;
  for (const PlanArm& pa : plan.arms) {
    Arm arm;
    arm.name = pa.name;
    arm.touch_sigma = pa.touch_sigma;
    session.arms.push_back(arm);
  }
  for (size_t k = 0; k < slots.size(); ++k)
    for (const auto& jt : journal.touches)
      if (jt.slot == k) session.arms[slots[k].arm].touches.push_back(jt.touch);
  session.camera = camera_now();
  for (size_t k = 0; k < journal.views.size(); ++k) {
    View view;
    char name[32];
    std::snprintf(name, sizeof name, "%03zu.png", k);
    view.color = std::string("color/") + name;
    (stereo ? view.right : view.depth) =
        std::string(stereo ? "right/" : "depth/") + name;
    view.arm_pose = journal.views[k].arm_pose;
    session.views.push_back(view);
  }
  acquired.color = view_color;
  (stereo ? acquired.right : acquired.depth) = view_depth;
  ValidateSession(session);
  // Written beside DIR, then swapped in: DIR holds either the journal or
  // the whole session at every moment.
  const fs::path staging = CreateTemporaryFolderBeside(out, "record");
  WriteAcquiredSession(acquired, staging, true);
  ReplaceFolderAtomic(staging, out);
  Say("record-session: wrote " + out.string() + " (" + progress() + ")" +
      (want_bag ? " and " + opt.bag.string() : std::string()));
  return 0;
}

}  // namespace touchcal
