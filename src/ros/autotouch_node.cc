// autotouch's node (src/ros/autotouch_node.h).
//
// One thread. Callbacks keep the latest arm signals (stamped with their
// receipt time, so that a clock offset between the dVRK's computer and this
// one does not matter) and the pedal states; the loop runs
// autotouch::Controller::Step at options.rate and publishes its commands.
// A release of the dead-man pedal is acted on in its callback: hold and
// move_cp to the measured pose go out at once, not at the next step.
#include "src/ros/autotouch_node.h"

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <std_msgs/Empty.h>
#include <topic_tools/shape_shifter.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <functional>
#include <iostream>
#include <optional>
#include <sstream>

#include "src/ros/crtk.h"
#include "src/ros/recorder.h"
#include "src/ros/ros_messages.h"
#include "touchcal/acquisition.h"
#include "touchcal/autotouch.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/live_feedback.h"
#include "touchcal/plan.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }

void Say(const std::string& line) { std::cerr << line << std::endl; }

// After move_cp has a subscriber, how long hold may take to get one (the
// arm's subscriptions connect one by one), s.
constexpr double kHoldGrace = 0.5;

std::string MmVec(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "[%.2f, %.2f, %.2f] mm", p.x() * 1e3,
                p.y() * 1e3, p.z() * 1e3);
  return buf;
}

std::string Fixed(double v, int digits) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The latest value of one arm topic and its receipt time.
template <typename T>
struct Latest {
  std::optional<T> value;
  double received = 0;
};

}  // namespace

void InitAutotouchNode(int* argc, char** argv) {
  ros::init(
      *argc, argv, "touchcal_autotouch",
      ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
}

int RunAutotouch(const AutotouchOptions& opt) {
  if (!(opt.rate >= 50 && opt.rate <= 1000))
    throw InputError("--rate", "", "expected 50 to 1000 Hz");
  // ---- 1. The plan's dots of this arm: the first 3 are the seeds.
  Plan plan = LoadPlan(opt.plan);
  const fs::path out = opt.output.lexically_normal();
  if (plan.name.empty()) plan.name = out.filename().string();
  const PlanArm* pa = plan.FindArm(opt.arm);
  if (!pa)
    throw InputError(opt.plan.string(), "arms",
                     "has no arm " + opt.arm + " (--arm)");
  std::vector<int> dots;  // journal slots index this list
  bool has_top = false;
  for (const PlannedTouch& t : pa->dots) {
    if (!t.is_top) dots.push_back(t.dot);
    has_top |= t.is_top;
  }
  if (has_top)
    Say("autotouch: the plan's top touch of " + opt.arm +
        " is skipped: autotouch touches board dots only (the top point is "
        "not on the board's plane); record it with record-session");
  constexpr size_t kSeeds = 3;
  if (dots.size() < kSeeds + 1)
    throw InputError(opt.plan.string(), "arms." + opt.arm + ".dots",
                     "lists " + std::to_string(dots.size()) +
                         " dots; autotouch needs 3 seed dots touched by hand "
                         "and at least one more");
  auto name_of = [&](size_t slot) {
    return "dot " + std::to_string(dots[slot]);
  };
  std::optional<Rigid3> T_arm_board_cal;
  if (!opt.calibration.empty()) {
    const Calibration cal = LoadCalibration(opt.calibration);
    const TransformEstimate* e = cal.Find("board", opt.arm);
    if (!e)
      throw InputError(opt.calibration.string(), "transforms",
                       "has no board -> " + opt.arm + " transform");
    T_arm_board_cal = e->T_parent_child.inverse();
  }

  // ---- 2. The journal (record-session's, slots = indices into dots).
  const fs::path journal_file = out / ".record" / "journal.yaml";
  const std::string plan_fp = PlanFingerprint(plan) + " arm " + opt.arm;
  // A dry run writes nothing: its journal stays in memory (--resume reads
  // the one on disk).
  RecordJournal journal;
  journal.plan_fingerprint = plan_fp;
  if (!opt.dry_run)
    journal = StartJournal(out, plan_fp, opt.plan, opt.resume, opt.force);
  else if (opt.resume)
    journal = LoadResumedJournal(journal_file, plan_fp, opt.plan);
  std::vector<bool> done(dots.size(), false);
  for (const JournalTouch& t : journal.touches) {
    if (t.arm != opt.arm || t.slot >= dots.size() ||
        t.touch.dot != dots[t.slot] || t.touch.is_top)
      throw InputError(journal_file.string(), "touches",
                       "a touch does not match the plan's dots of " + opt.arm);
    done[t.slot] = true;
  }
  auto save_journal = [&] {
    if (!opt.dry_run)
      WriteFileAtomic(journal_file, JournalToYaml(journal), true);
  };
  save_journal();

  // ---- 3. Subscriptions.
  crtk::RequireMaster();
  ros::NodeHandle nh;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const std::string ns = "/" + opt.arm + "/";
  const std::string measured_topic = plan.topics.Arm(opt.arm);
  const std::string setpoint_topic = ns + "setpoint_cp";
  const std::string js_topic = ns + "measured_js";
  std::exception_ptr failure;
  auto guarded = [&](auto body) {
    try {
      body();
    } catch (...) {
      if (!failure) failure = std::current_exception();
    }
  };
  auto now_s = [] { return ros::Time::now().toSec(); };
  RecordedStreams live;  // the seed touches' poses and presses
  live.source = "live";
  bool keep_poses = true;
  Latest<Rigid3> measured, setpoint;
  Latest<std::vector<double>> effort;
  std::optional<crtk::CpType> cp_type;
  bool pedal_held = false;
  double pedal_stamp = 0;
  ros::WallTime last_message = ros::WallTime::now();
  // Set once the motion may start (publishers exist, not a dry run).
  std::function<void(const char*)> stop_now;

  std::vector<ros::Subscriber> subs;
  subs.push_back(nh.subscribe<topic_tools::ShapeShifter>(
      measured_topic, 1000,
      [&](const topic_tools::ShapeShifter::ConstPtr& m) {
        guarded([&] {
          last_message = ros::WallTime::now();
          const double t = now_s();
          crtk::CpType type;
          StampedPose p =
              crtk::CpOf(*m, ros::Time(t), live.source, measured_topic, &type);
          if (!cp_type) cp_type = type;
          measured.value = p.T;
          measured.received = t;
          if (keep_poses) {
            if (live.start == 0) live.start = p.t;
            auto& poses = live.arm_poses[opt.arm];
            if (poses.empty() || p.t >= poses.back().t) poses.push_back(p);
          }
        });
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  subs.push_back(nh.subscribe<topic_tools::ShapeShifter>(
      setpoint_topic, 100,
      [&](const topic_tools::ShapeShifter::ConstPtr& m) {
        guarded([&] {
          const double t = now_s();
          setpoint.value =
              crtk::CpOf(*m, ros::Time(t), live.source, setpoint_topic).T;
          setpoint.received = t;
        });
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  subs.push_back(nh.subscribe<sensor_msgs::JointState>(
      js_topic, 100,
      [&](const sensor_msgs::JointState::ConstPtr& m) {
        effort.value = m->effort;
        effort.received = now_s();
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  subs.push_back(nh.subscribe<sensor_msgs::Joy>(
      opt.pedal_topic, 100,
      [&](const sensor_msgs::Joy::ConstPtr& m) {
        const rosmsg::PedalState s = rosmsg::PedalOf(*m);
        if (s == rosmsg::PedalState::kOther) return;
        const bool held = s == rosmsg::PedalState::kPressed;
        pedal_stamp = now_s();
        if (pedal_held && !held && stop_now)
          stop_now("dead-man pedal released");
        pedal_held = held;
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  subs.push_back(nh.subscribe<sensor_msgs::Joy>(
      plan.topics.touch_pedal, 100,
      [&](const sensor_msgs::Joy::ConstPtr& m) {
        const rosmsg::PedalState s = rosmsg::PedalOf(*m);
        if (s == rosmsg::PedalState::kOther || !keep_poses) return;
        const double t =
            rosmsg::StampOr(m->header.stamp, ros::Time::now()).toSec();
        live.touch_pedal.push_back({t, s == rosmsg::PedalState::kPressed});
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  Say("autotouch: subscribed to " + measured_topic + ", " + setpoint_topic +
      ", " + js_topic + ", " + opt.pedal_topic + " (dead-man) and " +
      plan.topics.touch_pedal + " (seed touches)");

  auto spin_for = [&](double seconds) {
    ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(seconds));
    if (failure) std::rethrow_exception(failure);
  };
  auto progress = [&] {
    size_t n = 0;
    for (bool d : done) n += d;
    return std::to_string(n) + " of " + std::to_string(dots.size()) +
           " dots of " + opt.arm + " touched";
  };
  const std::string resume_hint = "go on with: autotouch --plan " +
                                  opt.plan.string() + " --arm " + opt.arm +
                                  " --output " + out.string() + " --resume";
  auto stopped = [&](int sig) {
    Say("autotouch: stopped by signal " + std::to_string(sig) + "; " +
        progress() + "; " + resume_hint);
    return 128 + sig;
  };

  // ---- 4. The seed touches, by hand (record-session's pedal rules).
  PressTaker taker;
  std::string last_prompt;
  std::vector<Eigen::Vector3d> workspace_points;
  for (;;) {
    spin_for(0.01);
    if (g_signal) return stopped(g_signal);
    if (opt.timeout > 0 &&
        (ros::WallTime::now() - last_message).toSec() > opt.timeout)
      throw InputError("live", "--timeout",
                       "no message on " + measured_topic + " for " +
                           Fixed(opt.timeout, 1) + " s; " + progress() + "; " +
                           resume_hint);
    std::optional<size_t> slot;
    for (size_t k = 0; k < kSeeds && !slot; ++k)
      if (!done[k]) slot = k;
    const bool want_point =
        !slot && workspace_points.size() <
                     static_cast<size_t>(std::max(opt.workspace_points, 0));
    if (!slot && !want_point) break;
    const std::string prompt =
        slot ? opt.arm + ": touch " + name_of(*slot) + " by hand (seed " +
                   std::to_string(*slot + 1) + " of 3), press COAG"
             : opt.arm + ": move the tip to workspace point " +
                   std::to_string(workspace_points.size() + 1) + " of " +
                   std::to_string(opt.workspace_points) + ", press COAG";
    if (prompt != last_prompt) Say(prompt);
    last_prompt = prompt;
    const std::optional<PedalPress> press =
        taker.Pending(live.touch_pedal, live, plan.topics.touch_pedal);
    if (!press) continue;
    const auto& poses = live.arm_poses[opt.arm];
    if (!taker.Settled(*press, poses, ros::WallTime::now().toSec(), opt.grace))
      continue;
    taker.Use();
    Touch touch;
    touch.dot = slot ? dots[*slot] : -1;
    touch.samples = ReadingsInside(poses, *press);
    if (touch.samples.empty()) {
      Say("  no " + opt.arm + " reading inside the press at " +
          RelativeTime(live, press->press) +
          " (is measured_cp published?); press again");
      continue;
    }
    if (!slot) {
      workspace_points.push_back(touch.Mean());
      Say("  workspace point " + std::to_string(workspace_points.size()) +
          ": " + MmVec(touch.Mean()));
      continue;
    }
    journal.touches.push_back({*slot, opt.arm, touch, false});
    done[*slot] = true;
    save_journal();
    Say("  " + opt.arm + " " + name_of(*slot) + ": " +
        std::to_string(touch.samples.size()) + " readings, spread " +
        Fixed(TouchSpread(touch.samples) * 1e3, 2) + " mm");
  }
  keep_poses = false;
  live.arm_poses.clear();

  // ---- 5. The controller: seeds (and, resumed, the touches already made)
  // give the board estimate and the workspace.
  autotouch::Setup setup;
  setup.board = plan.board;
  setup.arm = opt.arm;
  setup.dots = dots;
  std::vector<FitTouch> fit;
  for (const JournalTouch& t : journal.touches) {
    setup.seed_touches.push_back(t.touch);
    FitTouch f;
    f.label = "dot " + std::to_string(t.touch.dot);
    f.p_arm = t.touch.Mean();
    f.in_model = true;
    f.p_board = plan.board.dots[plan.board.DotIndex(t.touch.dot)].xyz;
    fit.push_back(f);
  }
  const ArmFitFeedback seed_fit = FitArmTouches(fit);
  if (seed_fit.fitted)
    Say("  seed closed form: " + std::to_string(fit.size()) + " touches, RMS " +
        Fixed(seed_fit.rms * 1e3, 2) + " mm");
  setup.T_arm_board = T_arm_board_cal;
  setup.workspace_points = workspace_points;
  setup.limits.workspace_margin = opt.workspace_margin;
  setup.limits.topic_timeout = opt.topic_timeout;
  autotouch::Controller controller(setup);

  if (opt.dry_run) {
    size_t refused = 0;
    for (const autotouch::Goal& g : controller.PlannedGoals()) {
      Say("  " + g.dot + " " + g.kind + ": " + MmVec(g.pose.t) +
          (g.inside_workspace
               ? ""
               : "  OUTSIDE the workspace: refused (needs --workspace_margin " +
                     Fixed(std::ceil(g.needed_margin * 1e3) / 1e3, 3) + ")"));
      refused += !g.inside_workspace;
    }
    Say("autotouch: dry run: nothing sent, nothing written; " +
        (refused ? std::to_string(refused) +
                       " goals outside the workspace would be refused"
                 : std::string("every goal is inside the workspace")));
    ros::shutdown();
    return 0;
  }

  // ---- 6. Motion: the pose type of measured_cp for move_cp.
  while (!cp_type && !g_signal) spin_for(0.05);
  if (g_signal) return stopped(g_signal);
  const crtk::CpPublisher move(nh, ns + "move_cp", *cp_type);
  ros::Publisher hold = nh.advertise<std_msgs::Empty>(ns + "hold", 10);
  // move_cp is required; hold is optional (the dVRK 2.0 API does not list
  // it): a stop is always a move_cp to the measured pose, plus a hold when
  // the arm subscribes to one.
  const ros::WallTime wait_from = ros::WallTime::now();
  auto waited = [&] { return (ros::WallTime::now() - wait_from).toSec(); };
  while (move.Subscribers() == 0 ||
         (hold.getNumSubscribers() == 0 && waited() < kHoldGrace)) {
    if (move.Subscribers() == 0 && waited() > 3.0)
      throw InputError("live", ns + "move_cp",
                       "nobody subscribes to " + ns +
                           "move_cp after 3 s; is the arm's console running?");
    spin_for(0.02);
    if (g_signal) return stopped(g_signal);
  }
  Say(hold.getNumSubscribers() > 0
          ? "autotouch: a stop sends " + ns + "hold and " + ns +
                "move_cp to the measured pose"
          : "autotouch: nobody subscribes to " + ns + "hold: a stop sends " +
                ns + "move_cp to the measured pose");
  auto send_hold = [&](const Rigid3& at) {
    if (hold.getNumSubscribers() > 0) hold.publish(std_msgs::Empty());
    move.Publish(at, ros::Time::now());
  };
  stop_now = [&](const char* why) {
    if (measured.value) send_hold(*measured.value);
    Say(std::string("  ") + why + ": stop sent");
  };
  Say("autotouch: " + std::to_string(dots.size() - kSeeds) +
      " dots to touch; hold the dead-man pedal (" + opt.pedal_topic +
      ") to move, release it to stop");

  const ros::WallDuration period(1.0 / opt.rate);
  ros::WallTime next = ros::WallTime::now();
  size_t journaled = 0;
  const double run_start = now_s();
  for (;;) {
    next += period;
    for (;;) {
      const ros::WallDuration left = next - ros::WallTime::now();
      if (left <= ros::WallDuration(0)) break;
      spin_for(left.toSec());
    }
    // Late (this process was not scheduled): first take what arrived, so
    // that our own delay is not taken for a silent topic.
    spin_for(0.0);
    if (ros::WallTime::now() - next > ros::WallDuration(0.1))
      next = ros::WallTime::now();
    if (g_signal) {
      if (measured.value) send_hold(*measured.value);
      return stopped(g_signal);
    }
    if (!measured.value || !setpoint.value || !effort.value) continue;
    autotouch::Inputs in;
    in.now = now_s();
    in.measured_cp = *measured.value;
    in.setpoint_cp = *setpoint.value;
    in.joint_effort = *effort.value;
    in.pedal_held = pedal_held;
    in.stamp_measured_cp = measured.received;
    in.stamp_setpoint_cp = setpoint.received;
    in.stamp_measured_js = effort.received;
    in.stamp_pedal = pedal_stamp;
    const autotouch::Command cmd = controller.Step(in);
    using Kind = autotouch::Command::Kind;
    switch (cmd.kind) {
      case Kind::kNone:
        break;
      case Kind::kMoveCp:
        move.Publish(cmd.goal, ros::Time::now());
        break;
      case Kind::kHold:
        send_hold(cmd.goal);
        if (!cmd.message.empty()) Say("  " + cmd.message);
        break;
      case Kind::kFinished:
      case Kind::kAborted:
        send_hold(cmd.goal);
        break;
    }
    // Every new touch goes into the journal at once.
    const auto& records = controller.records();
    for (; journaled < records.size(); ++journaled) {
      const autotouch::TouchRecord& r = records[journaled];
      size_t slot = dots.size();
      for (size_t k = 0; k < dots.size(); ++k)
        if (dots[k] == r.touch.dot && !done[k]) {
          slot = k;
          break;
        }
      if (slot == dots.size()) continue;  // cannot happen: one per dot
      journal.touches.push_back({slot, opt.arm, r.touch, false});
      done[slot] = true;
      save_journal();
      Say("  " + opt.arm + " " + name_of(slot) + ": " +
          std::to_string(r.touch.samples.size()) + " readings, contact " +
          Fixed(r.contact_height * 1e3, 2) + " mm from the expected height, " +
          Fixed(in.now - r.start_time, 2) + " s from its rise");
    }
    if (cmd.kind == Kind::kAborted) {
      Say("  at the abort: measured_cp " + MmVec(in.measured_cp.t) +
          ", setpoint_cp " + MmVec(in.setpoint_cp.t));
      Say("autotouch: ABORTED: " + cmd.message +
          "; the arm was told to hold; " + progress() + " (kept in " +
          journal_file.string() + "); " + resume_hint);
      ros::shutdown();
      return kExitAborted;
    }
    if (cmd.kind == Kind::kFinished) break;
  }
  const double run_time = now_s() - run_start;
  for (const autotouch::TouchRecord& r : controller.records())
    Say("  dot " + std::to_string(r.touch.dot) + ": " +
        Fixed(r.end_time - r.start_time, 2) + " s (rise to retract)");
  const size_t autonomous = controller.records().size();
  Say("autotouch: " + std::to_string(autonomous) + " autonomous touches in " +
      Fixed(run_time, 1) + " s" +
      (autonomous ? " (" + Fixed(run_time / autonomous, 2) + " s per touch)"
                  : std::string()));
  for (auto& s : subs) s.shutdown();
  ros::shutdown();

  // ---- 7. The session: the plan's board, this arm's touches in plan order.
  AcquiredSession acquired;
  Session& session = acquired.session;
  session.name = plan.name;
  session.board = plan.board;
  Arm arm;
  arm.name = pa->name;
  arm.touch_sigma = pa->touch_sigma;
  for (size_t k = 0; k < dots.size(); ++k)
    for (const JournalTouch& jt : journal.touches)
      if (jt.slot == k) arm.touches.push_back(jt.touch);
  // A divot centres the tip: the touches' own scatter, not the plan's
  // hand-guided touch_sigma.
  if (const auto fit = autotouch::FitDivotTouchSigma(session.board, arm.touches,
                                                     pa->touch_sigma)) {
    arm.touch_sigma = fit->sigma;
    Say("autotouch: " + opt.arm + ": " + fit->note);
  }
  session.arms.push_back(arm);
  ValidateSession(session);
  const fs::path staging = CreateTemporaryFolderBeside(out, "autotouch");
  WriteAcquiredSession(acquired, staging, true);
  ReplaceFolderAtomic(staging, out);
  Say("autotouch: wrote " + out.string() + " (" + progress() + ")");
  return 0;
}

}  // namespace touchcal
