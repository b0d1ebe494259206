// sim-dvrk-arm's node (src/ros/sim_arm_node.h): SimulatedArm stepped on
// the wall clock, its signals published as the dVRK's CRTK topics.
#include "src/ros/sim_arm_node.h"

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>
#include <topic_tools/shape_shifter.h>

#include <atomic>
#include <csignal>
#include <exception>
#include <iostream>
#include <optional>
#include <random>
#include <sstream>

#include "src/io/bag_streams.h"
#include "src/ros/crtk.h"
#include "src/ros/ros_messages.h"
#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"
#include "touchcal/sim_arm.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }

// The dVRK PSM's joint names (measured_js.name), for a readable echo.
const char* const kJointNames[] = {"outer_yaw",         "outer_pitch",
                                   "outer_insertion",   "outer_roll",
                                   "outer_wrist_pitch", "outer_wrist_yaw"};

// One step of the simulated operator (--operator_plan): at `at` s from its
// start, a teleoperated tip goal or a pedal change (COAG or the clutch).
struct OperatorStep {
  double at = 0;
  std::optional<Rigid3> move;
  enum class Pedal { kNone, kCoag, kClutch } pedal = Pedal::kNone;
  bool pressed = false;
};

// The seed touches as docs/recording.md asks of an operator: above each
// seed dot, pressed 0.5 mm into it, COAG held 1 s, lifted; then the
// dead-man pedal held.
std::vector<OperatorStep> OperatorScript(
    const std::vector<Eigen::Vector3d>& seeds, const Eigen::Vector3d& n,
    const Eigen::Quaterniond& q) {
  using Pedal = OperatorStep::Pedal;
  std::vector<OperatorStep> script;
  double t = 0;
  auto at = [&](double dt, OperatorStep step) {
    step.at = t;
    script.push_back(step);
    t += dt;
  };
  for (const Eigen::Vector3d& p : seeds) {
    at(0.6, {0, Rigid3(q, p + 0.005 * n)});
    at(0.4, {0, Rigid3(q, p - 0.0005 * n)});
    at(kTouchPressSeconds, {0, std::nullopt, Pedal::kCoag, true});
    at(0.2, {0, std::nullopt, Pedal::kCoag, false});
    at(0.4, {0, Rigid3(q, p + 0.005 * n)});
  }
  at(0, {0, std::nullopt, Pedal::kClutch, true});
  return script;
}

// The simulated operator (SimArmNodeOptions::operator_plan): its script
// starts once someone subscribes to both pedals it presses.
class SimOperator {
 public:
  SimOperator(const SimArmNodeOptions& opt, const Session& session,
              const SimulatedArmOptions& so, ros::NodeHandle& nh)
      : clutch_topic_(opt.clutch_topic) {
    const Plan plan = LoadPlan(opt.operator_plan);
    script_ =
        OperatorScript(Seeds(plan, opt, session, so),
                       so.T_arm_board.rotation().col(2), so.initial_pose.q);
    coag_ = nh.advertise<sensor_msgs::Joy>(plan.topics.touch_pedal, 10);
    clutch_ = nh.advertise<sensor_msgs::Joy>(opt.clutch_topic, 10, true);
  }

  void Step(const ros::WallTime& now, SimulatedArm* sim) {
    if (next_ >= script_.size() || !Started(now)) return;
    for (;
         next_ < script_.size() && (now - *start_).toSec() >= script_[next_].at;
         ++next_)
      Do(script_[next_], sim);
  }

 private:
  // The true arm-frame points of the first 3 dots of the arm's list.
  static std::vector<Eigen::Vector3d> Seeds(const Plan& plan,
                                            const SimArmNodeOptions& opt,
                                            const Session& session,
                                            const SimulatedArmOptions& so) {
    const PlanArm* pa = plan.FindArm(opt.arm);
    if (!pa)
      throw InputError(opt.operator_plan.string(), "arms",
                       "has no arm " + opt.arm + " (--arm)");
    std::vector<Eigen::Vector3d> seeds;
    for (const PlannedTouch& t : pa->dots) {
      const int k = t.is_top ? -1 : session.board.DotIndex(t.dot);
      if (k >= 0 && seeds.size() < 3)
        seeds.push_back(so.T_arm_board * so.dots[k]);
    }
    if (seeds.size() < 3)
      throw InputError(opt.operator_plan.string(), "arms." + opt.arm + ".dots",
                       "lists fewer than 3 dots of the session's board");
    return seeds;
  }

  bool Started(const ros::WallTime& now) {
    if (start_) return true;
    if (coag_.getNumSubscribers() == 0 || clutch_.getNumSubscribers() == 0)
      return false;
    start_ = now + ros::WallDuration(1.0);  // autotouch's arm topics too
    std::cerr << "sim-dvrk-arm: operator: touching the 3 seed dots"
              << std::endl;
    return true;
  }

  void Do(const OperatorStep& step, SimulatedArm* sim) {
    if (step.move) sim->MoveCp(*step.move);
    if (step.pedal == OperatorStep::Pedal::kNone) return;
    sensor_msgs::Joy j = rosmsg::JoyMsg(step.pressed);
    j.header.stamp = ros::Time::now();
    if (step.pedal == OperatorStep::Pedal::kCoag) {
      coag_.publish(j);
      return;
    }
    clutch_.publish(j);
    std::cerr << "sim-dvrk-arm: operator: dead-man pedal held on "
              << clutch_topic_ << std::endl;
  }

  std::string clutch_topic_;
  std::vector<OperatorStep> script_;
  ros::Publisher coag_, clutch_;
  std::optional<ros::WallTime> start_;
  size_t next_ = 0;
};

}  // namespace

void InitSimArmNode(int* argc, char** argv) {
  ros::init(
      *argc, argv, "touchcal_sim_dvrk_arm",
      ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
}

int RunSimArmNode(const SimArmNodeOptions& opt) {
  if (!(opt.rate >= 10 && opt.rate <= 2000))
    throw InputError("--rate", "", "expected 10 to 2000 Hz");
  const Session session = LoadSession(opt.session);
  const fs::path truth_file = session.dir / "ground_truth.yaml";
  const Calibration truth = LoadCalibration(truth_file);
  const std::string truth_arm = opt.truth_arm.empty() ? opt.arm : opt.truth_arm;
  const TransformEstimate* board_arm = truth.Find("board", truth_arm);
  if (!board_arm)
    throw InputError(truth_file.string(), "transforms",
                     "has no board -> " + truth_arm + " transform");
  SimulatedArmOptions so;
  so.T_arm_board = board_arm->T_parent_child.inverse();
  so.divot = session.board.divot;
  for (const Dot& d : session.board.dots) {
    Eigen::Vector3d p = d.xyz;
    const auto c = truth.dot_corrections.find(d.id);
    if (c != truth.dot_corrections.end()) p += c->second;
    so.dots.push_back(p);
  }
  so.report_delay = opt.latency;
  so.kinematic_noise = opt.kinematic_noise;
  if (opt.obstacle_dot >= 0) {
    const int k = session.board.DotIndex(opt.obstacle_dot);
    if (k < 0)
      throw InputError(
          "--obstacle_dot", "",
          "the board has no dot " + std::to_string(opt.obstacle_dot));
    so.obstacle_at = so.dots[k];
    so.obstacle_at.z() = 0;
    so.obstacle_height = opt.obstacle_height;
    so.obstacle_radius = opt.obstacle_radius;
  }
  so.initial_pose =
      Rigid3(so.T_arm_board.q,
             so.T_arm_board * Eigen::Vector3d(0, 0, opt.start_height));
  std::mt19937 rng(opt.seed);
  SimulatedArm sim(so, rng);
  const crtk::CpType type = crtk::ParseCpType(opt.cp_type, "--cp_type");

  crtk::RequireMaster();
  ros::NodeHandle nh;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const std::string ns = "/" + opt.arm + "/";
  const crtk::CpPublisher measured(nh, ns + "measured_cp", type);
  const crtk::CpPublisher setpoint(nh, ns + "setpoint_cp", type);
  ros::Publisher js =
      nh.advertise<sensor_msgs::JointState>(ns + "measured_js", 10);

  bool stalled = false;
  Rigid3 stalled_setpoint;
  bool silent_measured = false, silent_setpoint = false, silent_js = false;
  std::exception_ptr failure;
  auto guarded = [&](auto body) {
    try {
      body();
    } catch (...) {
      if (!failure) failure = std::current_exception();
    }
  };
  ros::Subscriber move_sub = nh.subscribe<topic_tools::ShapeShifter>(
      ns + "move_cp", 100,
      [&](const topic_tools::ShapeShifter::ConstPtr& m) {
        guarded([&] {
          const StampedPose p =
              crtk::CpOf(*m, ros::Time::now(), "live", ns + "move_cp");
          if (stalled)
            stalled_setpoint = p.T;
          else
            sim.MoveCp(p.T);
        });
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::Subscriber hold_sub;
  if (opt.hold)
    hold_sub = nh.subscribe<std_msgs::Empty>(
        ns + "hold", 10,
        [&](const std_msgs::Empty::ConstPtr&) {
          if (stalled)
            stalled_setpoint = sim.measured_cp();
          else
            sim.Hold();
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  ros::Subscriber fault_sub = nh.subscribe<std_msgs::String>(
      ns + "sim/fault", 10,
      [&](const std_msgs::String::ConstPtr& m) {
        std::istringstream is(m->data);
        std::string what, arg;
        is >> what >> arg;
        if (what == "stall") {
          stalled = true;
          stalled_setpoint = sim.setpoint_cp();
        } else if (what == "silence") {
          silent_measured |= arg == "measured_cp";
          silent_setpoint |= arg == "setpoint_cp";
          silent_js |= arg == "measured_js";
        } else if (what == "drop_board") {
          const double d = std::stod(arg);
          Rigid3 T = sim.options().T_arm_board;
          T.t -= d * (T.q * Eigen::Vector3d::UnitZ());
          sim.set_T_arm_board(T);
        } else if (what == "clear") {
          stalled = silent_measured = silent_setpoint = silent_js = false;
        }
        std::cerr << "sim-dvrk-arm: fault '" << m->data << "'" << std::endl;
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  std::optional<SimOperator> op;
  if (!opt.operator_plan.empty()) op.emplace(opt, session, so, nh);
  std::cerr << "sim-dvrk-arm: " << opt.arm << " at " << opt.rate
            << " Hz, board " << (so.divot ? "with divots" : "flat") << ", "
            << crtk::CpTypeName(type) << " on " << ns << "measured_cp"
            << (opt.hold ? "" : ", no hold topic") << std::endl;

  sensor_msgs::JointState jsm;
  for (const char* n : kJointNames) jsm.name.push_back(n);
  jsm.position.assign(jsm.name.size(), 0.0);
  const ros::WallDuration period(1.0 / opt.rate);
  ros::WallTime next = ros::WallTime::now();
  ros::WallTime last = next;
  while (!g_signal && ros::ok()) {
    next += period;
    for (;;) {
      const ros::WallDuration left = next - ros::WallTime::now();
      if (left <= ros::WallDuration(0)) break;
      ros::getGlobalCallbackQueue()->callAvailable(left);
    }
    if (failure) std::rethrow_exception(failure);
    const ros::WallTime now = ros::WallTime::now();
    // The arm integrates the wall time that passed (at most 50 ms, after a
    // stall of this process).
    const double dt = std::min((now - last).toSec(), 0.05);
    last = now;
    if (op) op->Step(now, &sim);
    if (!stalled) sim.Advance(dt);
    const ros::Time stamp = ros::Time::now();
    if (!silent_measured) measured.Publish(sim.measured_cp(), stamp);
    if (!silent_setpoint)
      setpoint.Publish(stalled ? stalled_setpoint : sim.setpoint_cp(), stamp);
    if (!silent_js) {
      jsm.header.stamp = stamp;
      jsm.effort = sim.joint_effort();
      jsm.effort.resize(jsm.name.size(), 0.0);
      js.publish(jsm);
    }
    if (now - next > ros::WallDuration(0.1)) next = now;  // fell behind
  }
  ros::shutdown();
  return 0;
}

}  // namespace touchcal
