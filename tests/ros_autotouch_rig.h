// The ROS 1 autotouch tests' rig (ros_autotouch_test and
// ros_autotouch_quick_test): one simulated arm (sim-dvrk-arm), its autotouch,
// and the test process as the operator on the arm's topics, through a real ROS
// master on the loopback. The test process moves the simulated arm for the seed
// touches (move_cp to the true dot, as a teleoperated tip would rest
// there), presses COAG for them, and holds or releases the dead-man pedal.
// Each rig has its own topics (/<ARM>/..., its own pedals), so that rigs
// run side by side.
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/Joy.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "tests/ros_test_util.h"
#include "tests/test_util.h"
#include "touchcal/calibration.h"
#include "touchcal/plan.h"
#include "touchcal/session.h"

namespace touchcal {

inline double WallNow() {
  return std::chrono::duration<double>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

inline void Sleep(double s) {
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

inline std::filesystem::path Bin(const std::string& tool) {
  return std::filesystem::path(TOUCHCAL_BINARY_DIR) / "bin" / tool;
}

// The bundled simulated session as a flat board, and the same with 90
// degree, 1.5 mm divots (dots at the apexes; its camera views are those of
// the flat board, whose surface and marker are the same).
inline void MakeSessions(const std::filesystem::path& dir) {
  const std::filesystem::path src = std::filesystem::path(TOUCHCAL_SOURCE_DIR) /
                                    "datasets" / "paper-fixed-camera";
  for (const char* name : {"flat", "divot"})
    std::filesystem::copy(src, dir / name,
                          std::filesystem::copy_options::recursive);
  Session s = LoadSession(dir / "divot");
  s.board.divot = Divot{90.0, 0.0015};
  for (Dot& d : s.board.dots) d.xyz.z() = -0.0015;
  // (The arms' manual touches stay: each test replaces them.)
  SaveSession(s, dir / "divot", true);
}

// One simulated arm, its autotouch, and the operator's topics.
struct Rig {
  std::string arm;
  std::filesystem::path dir, plan, out, sim_log, at_log;
  Rigid3 T_arm_board;                   // truth
  std::map<int, Eigen::Vector3d> dots;  // true reference points, arm frame
  Eigen::Vector3d n;                    // board normal, arm frame
  pid_t sim = -1, at = -1;
  std::vector<std::string> at_argv;  // autotouch's command line
  ros::Publisher op_move, fault, coag, clutch;
  std::vector<ros::Subscriber> subs;
  std::mutex m;
  // autotouch's move_cp goals (wall receipt time, position), holds.
  std::vector<std::pair<double, Eigen::Vector3d>> moves;
  std::vector<double> holds;
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  int tips = 0;

  ~Rig() {
    for (pid_t p : {at, sim})
      if (p > 0) {
        ::kill(-p, SIGKILL);
        WaitFor(p, 5);
      }
  }
  std::string AtLog() const { return ReadText(at_log); }
  bool WaitLog(const std::string& text, double timeout) const {
    return WaitUntil([&] { return AtLog().find(text) != std::string::npos; },
                     timeout, 0.02);
  }
  Eigen::Vector3d Tip() {
    std::lock_guard<std::mutex> lock(m);
    return tip;
  }
  size_t Moves() {
    std::lock_guard<std::mutex> lock(m);
    return moves.size();
  }
  void Move(const Eigen::Vector3d& p) {
    geometry_msgs::PoseStamped msg;
    msg.header.stamp = ros::Time::now();
    msg.header.frame_id = "operator";
    msg.pose.position.x = p.x();
    msg.pose.position.y = p.y();
    msg.pose.position.z = p.z();
    msg.pose.orientation.w = 1;
    op_move.publish(msg);
  }
  void Pedal(const ros::Publisher& pub, bool pressed) {
    sensor_msgs::Joy j;
    j.header.stamp = ros::Time::now();
    j.buttons = {pressed ? 1 : 0};
    pub.publish(j);
  }
  // A touch by hand: above the dot, pressed 0.5 mm into it (the tip rests
  // on the surface, or in the divot), COAG held 0.3 s, lifted.
  void ManualTouch(const Eigen::Vector3d& p) {
    Move(p + 0.005 * n);
    Sleep(0.15);
    Move(p - 0.0005 * n);
    Sleep(0.15);
    Pedal(coag, true);
    Sleep(0.3);
    Pedal(coag, false);
    Sleep(0.05);
    Move(p + 0.005 * n);
    Sleep(0.1);
  }
  // The seeds (the plan's first 3 dots) with the operator's own errors,
  // then the motion waits for the dead-man pedal.
  void Seeds(const std::vector<int>& order) {
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    const Eigen::Vector3d err[3] = {3e-4 * u, -3e-4 * v, -2e-4 * u + 2e-4 * v};
    for (size_t k = 0; k < 3; ++k) {
      ASSERT_TRUE(WaitLog("touch dot " + std::to_string(order[k]) +
                              " by hand (seed " + std::to_string(k + 1),
                          10))
          << AtLog();
      ManualTouch(dots.at(order[k]) + err[k]);
    }
  }
};

// Every rig but the silent-topic one runs autotouch with a 0.3 s topic
// timeout: on this shared 2-core test machine a process is now and then not
// scheduled for ~100 ms, which the default 100 ms takes for a silent topic
// (the SILENT rig checks the default).
struct RigSpec {
  std::string arm, truth_arm = "PSM1", board = "flat";
  std::string topic_timeout = "0.3";
  std::vector<int> order = {0, 3, 5, 1, 2, 4, 6, 7};
  bool top = false;  // the plan's list ends with the top point
  // The test subscribes to /<ARM>/hold (false: nobody does, with
  // sim-dvrk-arm --no_hold).
  bool watch_hold = true;
  std::vector<std::string> sim_args, at_args;
};

class AutotouchRigTest : public RosMasterTest {
 protected:
  static void SetUpTestSuite() {
    RosMasterTest::SetUpTestSuite();
    if (!master_up_) return;
    StartTestNode("touchcal_autotouch_test");
    nh_ = new ros::NodeHandle;
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    data_ = new std::filesystem::path(scratch_->path() / "data");
    std::filesystem::create_directories(*data_);
    MakeSessions(*data_);
  }
  static void TearDownTestSuite() {
    if (spinner_) spinner_->stop();
    delete nh_;
    nh_ = nullptr;
    ros::shutdown();
    delete spinner_;
    delete data_;
    RosMasterTest::TearDownTestSuite();
  }

  // Starts sim-dvrk-arm and autotouch for spec.arm.
  static std::unique_ptr<Rig> StartRig(const RigSpec& spec,
                                       const std::filesystem::path& dir) {
    auto rig = std::make_unique<Rig>();
    Rig& r = *rig;
    r.arm = spec.arm;
    r.dir = dir / spec.arm;
    std::filesystem::create_directories(r.dir);
    const std::filesystem::path session_dir = *data_ / spec.board;
    const Session session = LoadSession(session_dir);
    const Calibration truth =
        LoadCalibration(session_dir / "ground_truth.yaml");
    r.T_arm_board =
        truth.Find("board", spec.truth_arm)->T_parent_child.inverse();
    r.n = r.T_arm_board.rotation().col(2);
    for (const Dot& d : session.board.dots) {
      Eigen::Vector3d p = d.xyz;
      if (truth.dot_corrections.count(d.id))
        p += truth.dot_corrections.at(d.id);
      r.dots[d.id] = r.T_arm_board * p;
    }
    Plan plan = PlanForSession(session);
    PlanArm pa;
    pa.name = spec.arm;
    pa.touch_sigma = 5e-4;
    for (int id : spec.order) pa.dots.push_back(PlannedTouch{false, id});
    if (spec.top) pa.dots.push_back(PlannedTouch{true, 0});
    plan.arms = {pa};
    plan.camera.mount = "fixed";
    plan.topics.touch_pedal = "/" + spec.arm + "/test/coag";
    r.plan = r.dir / "plan.yaml";
    WriteText(r.plan, PlanToYaml(plan));
    r.out = r.dir / "out";

    const std::string ns = "/" + spec.arm + "/";
    ros::NodeHandle& nh = *nh_;
    Rig* p = rig.get();
    r.subs.push_back(nh.subscribe<geometry_msgs::PoseStamped>(
        ns + "move_cp", 1000,
        [p](const geometry_msgs::PoseStamped::ConstPtr& m) {
          if (m->header.frame_id == "operator") return;
          const double t = WallNow();
          std::lock_guard<std::mutex> lock(p->m);
          p->moves.push_back(
              {t, Eigen::Vector3d(m->pose.position.x, m->pose.position.y,
                                  m->pose.position.z)});
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
    if (spec.watch_hold)
      r.subs.push_back(nh.subscribe<std_msgs::Empty>(
          ns + "hold", 100,
          [p](const std_msgs::Empty::ConstPtr&) {
            const double t = WallNow();
            std::lock_guard<std::mutex> lock(p->m);
            p->holds.push_back(t);
          },
          ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
    r.subs.push_back(nh.subscribe<geometry_msgs::PoseStamped>(
        ns + "measured_cp", 10,
        [p](const geometry_msgs::PoseStamped::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(p->m);
          p->tip = Eigen::Vector3d(m->pose.position.x, m->pose.position.y,
                                   m->pose.position.z);
          ++p->tips;
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
    r.op_move = nh.advertise<geometry_msgs::PoseStamped>(ns + "move_cp", 10);
    r.fault = nh.advertise<std_msgs::String>(ns + "sim/fault", 10);
    r.coag = nh.advertise<sensor_msgs::Joy>(plan.topics.touch_pedal, 10);
    r.clutch = nh.advertise<sensor_msgs::Joy>(ns + "test/clutch", 10);

    std::vector<std::string> sim = {Bin("sim-dvrk-arm").string(),
                                    "--session",
                                    session_dir.string(),
                                    "--arm",
                                    spec.arm,
                                    "--truth_arm",
                                    spec.truth_arm};
    sim.insert(sim.end(), spec.sim_args.begin(), spec.sim_args.end());
    r.sim_log = r.dir / "sim.log";
    r.sim = Spawn(sim, r.sim_log);
    EXPECT_TRUE(WaitUntil(
        [&] {
          std::lock_guard<std::mutex> lock(r.m);
          return r.tips > 0;
        },
        20))
        << ReadText(r.sim_log);
    std::vector<std::string> at = {Bin("autotouch").string(),
                                   "--plan",
                                   r.plan.string(),
                                   "--arm",
                                   spec.arm,
                                   "--output",
                                   r.out.string(),
                                   "--pedal_topic",
                                   ns + "test/clutch",
                                   "--topic_timeout",
                                   spec.topic_timeout};
    at.insert(at.end(), spec.at_args.begin(), spec.at_args.end());
    r.at_log = r.dir / "autotouch.log";
    r.at_argv = at;
    r.at = Spawn(at, r.at_log);
    EXPECT_TRUE(r.WaitLog("subscribed to", 20)) << r.AtLog();
    EXPECT_TRUE(WaitUntil(
        [&] {
          return r.coag.getNumSubscribers() > 0 &&
                 r.clutch.getNumSubscribers() > 0 &&
                 r.fault.getNumSubscribers() > 0;
        },
        20));
    Sleep(0.2);
    return rig;
  }

  static inline ros::NodeHandle* nh_ = nullptr;
  static inline ros::AsyncSpinner* spinner_ = nullptr;
  static inline std::filesystem::path* data_ = nullptr;
};

}  // namespace touchcal
