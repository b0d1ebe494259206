// Autonomous touching (issue 17): a pure, time-stepped controller that
// touches the dots of a board with a dVRK arm through its CRTK signals,
// with no ROS in it. A ROS node (or a test) reads the arm's topics into
// Inputs, calls Step() at its own rate (e.g. 100 Hz-1 kHz) and publishes the
// returned Command (move_cp goal or hold). The controller never sleeps,
// never reads a clock and holds no thread: everything is in Inputs.
//
// Frames: everything is in the arm's base frame ("arm": the frame of
// /<ARM>/measured_cp), metres, seconds. T_arm_board maps board points into
// the arm frame; the board normal n = R_arm_board * z points out of the
// printed side, towards the side the arm comes from.
//
// Procedure, per dot of the plan that is not a seed dot (docs/recording.md):
//   rise    along n to approach_height above the dot's surface point
//           (if the tip is below that height), at <= approach_speed;
//   transit parallel to the board to the approach point (approach_height
//           above the dot along n), at <= approach_speed;
//   settle  settle_time at the approach point; the mean joint effort there is
//           the effort baseline of the descent;
//   descend along -n at <= descend_speed towards the dot, until contact:
//           (measured - setpoint) . n > contact_gap (the tip stopped, the
//           setpoint went on), or |effort - baseline| > contact_effort;
//   press   flat board: keep the setpoint where contact was found;
//           divot board: slide into the divot: every step the setpoint is
//           press_depth below the measured tip along n, under it laterally
//           (a gentle constant force), until the tip moved less than
//           slide_still over the last slide_window (the means of the
//           window's halves), at most slide_timeout; a tip then at or above
//           the estimated surface missed the divot (abort);
//   hold    hold_time of readings, hold_samples of them evenly spaced:
//           the touch (samples of measured_cp's position);
//   retract along n to approach_height above the surface at approach_speed;
// then the board estimate is re-registered (Kabsch) on every touch so far
// (seeds included), and the next dot is aimed with it.
//
// Safety (each a clear message):
//   - workspace: an axis-aligned box in the board frame of the seed
//     estimate around the board's dots (the registered board says where
//     they are), the seed touches and any extra workspace points, grown by
//     workspace_margin in plane, and along n from workspace_margin below
//     the lowest point to workspace_margin above max(highest point,
//     approach_height, retract_height). Before a dot is
//     started, its approach, contact, lowest (overtravel) and retract goals
//     are checked; any outside aborts the run (kAborted, "dot 5: the
//     approach goal ... is outside the workspace ...; it needs
//     --workspace-margin 0.013 (now 0.010)") before anything is sent for
//     it. Every interpolated goal is checked again before it is
//     returned.
//   - dead-man pedal: while !pedal_held no motion: the first Step() that
//     sees the pedal released returns kHold at the current measured pose;
//     later steps return kNone until the pedal is held again, when the
//     current dot restarts from its rise (readings of an interrupted touch
//     are dropped).
//   - aborts (kAborted, goal = the measured pose: send a hold):
//     contact more than early_contact above the expected height (an
//     obstacle); no contact overtravel past the dot; any of measured_cp,
//     setpoint_cp, measured_js older than topic_timeout (now - stamp);
//     |setpoint - measured| above tracking_error while moving freely
//     (rise, transit, settle, descend before contact, retract); a segment
//     that does not settle within settle_timeout.
//   After kAborted or kFinished every Step() returns kNone.
//
// The pedal topic is an event topic (the dVRK's footpedals publish on
// change only), so its stamp is not checked for staleness; pedal_held is
// the last state received.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "touchcal/geometry.h"
#include "touchcal/session.h"

namespace touchcal::autotouch {

// Every limit of the procedure. Lengths m, speeds m/s, times s.
struct Limits {
  double approach_height = 0.010;    // approach point above the dot's surface
  double approach_speed = 0.010;     // free motion (rise, transit, retract)
  double descend_speed = 0.002;      // descent along -n
  double retract_height = 0.010;     // after the touch, above the surface
  double settle_time = 0.10;         // at the approach point (effort baseline)
  double settle_tolerance = 3.0e-4;  // |measured - goal| to call a move done
  double settle_timeout = 1.0;       // after the setpoint arrived
  double hold_time = 0.30;           // readings of one touch
  int hold_samples = 6;              // readings averaged into the touch
  // Contact detection (either): the tip lags the setpoint along n by more
  // than contact_gap (free descent lags by descend_speed * the arm's delay,
  // ~0.02 mm), or the joint effort moved from its baseline by more than
  // contact_effort (the norm of the difference, in the units of
  // measured_js.effort: N for prismatic joints, N m for revolute ones).
  double contact_gap = 3.0e-4;
  double contact_effort = 0.25;
  // Divot boards: the press below the tip while sliding into the divot,
  // and when the slide is done.
  double press_depth = 8.0e-4;
  double slide_still = 3.0e-5;  // tip motion over slide_window, m
  double slide_window = 0.10;
  double slide_timeout = 2.0;
  // Aborts.
  double early_contact = 0.003;   // contact this far above the expected height
  double overtravel = 0.003;      // no contact this far below the dot
  double topic_timeout = 0.100;   // stalest accepted input stamp
  double tracking_error = 0.002;  // |setpoint - measured| in free motion
  double workspace_margin = 0.010;
};

// The largest workspace_margin autotouch's --workspace-margin accepts, m.
constexpr double kMaxWorkspaceMargin = 0.05;

// What the arm reported, as last received (times in seconds, one clock).
struct Inputs {
  double now = 0;
  Rigid3 measured_cp;                // /<ARM>/measured_cp
  Rigid3 setpoint_cp;                // /<ARM>/setpoint_cp
  std::vector<double> joint_effort;  // /<ARM>/measured_js effort
  bool pedal_held = false;           // dead-man pedal (/footpedals/clutch)
  double stamp_measured_cp = 0;      // header stamps (or receipt times)
  double stamp_setpoint_cp = 0;
  double stamp_measured_js = 0;
  double stamp_pedal = 0;  // last pedal event; not checked for staleness
};

struct Command {
  enum class Kind {
    kNone,      // nothing to send this step
    kMoveCp,    // send goal on /<ARM>/move_cp
    kHold,      // pedal released: hold (or move_cp to goal, the measured pose)
    kFinished,  // every dot touched (sent once); the arm rests at goal
    kAborted,   // safety stop (sent once): hold at goal; message says why
  };
  Kind kind = Kind::kNone;
  Rigid3 goal;          // pose in the arm frame (orientation: the tool's
                        // orientation when the run started)
  std::string message;  // kHold, kFinished, kAborted: for the operator
};

// The arm-frame poses a run would command for one dot (dry run).
struct Goal {
  std::string dot;   // "dot 5"
  std::string kind;  // "approach", "contact" (expected), "lowest", "retract"
  Rigid3 pose;
  bool inside_workspace = true;
  // The workspace_margin this goal needs to be inside, m (0: inside the
  // box of the dots and touches itself).
  double needed_margin = 0;
};

// One autonomous touch, for the session (touch) and the report.
struct TouchRecord {
  Touch touch;                // dot id + readings (arm frame), as recorded
  double contact_height = 0;  // measured tip above the expected reference
                              // point along n at contact, m
  double start_time = 0;      // the rise began
  double end_time = 0;        // the retract ended
  double max_effort = 0;      // largest |effort - baseline| while touching
};

struct Setup {
  Board board;      // dots in the board frame; board.divot for divot boards
  std::string arm;  // e.g. "PSM1" (messages only)
  // The dots to touch, in order (the plan's list for this arm; top-point
  // entries are left out by the caller). Seed dots in it are skipped.
  std::vector<int> dots;
  // The manual seed touches (dot id + samples in the arm frame), >= 3
  // non-collinear dots: the board pose in the arm frame comes from the
  // closed form on them. May be empty when T_arm_board is given.
  std::vector<Touch> seed_touches;
  std::optional<Rigid3> T_arm_board;  // e.g. from a camera calibration
  // Extra arm-frame points (tip positions the operator visited) that widen
  // the workspace box beyond the seed touches.
  std::vector<Eigen::Vector3d> workspace_points;
  // Also touch the seed dots autonomously, after the others (in the order
  // of dots), so that every dot has an autonomous touch.
  bool retouch_seeds = false;
  Limits limits;
};

// The touch_sigma a divot board's touches support (docs/autotouch.md,
// "touch_sigma on a divot board"). A divot centres the tip mechanically:
// its touches are ~0.03-0.1 mm from the apex, where the plan's touch_sigma
// describes a hand-guided touch (0.5-1 mm), and a session that kept the
// plan's value would claim a covariance ~100 times too large. Measured on
// the touches themselves: the board's apexes registered on the touch means
// (Kabsch, as the controller's re-registration), their residuals' RMS per
// axis with the fit's 6 dof removed, sqrt(sum |r|^2 / (3n - 6)); never
// below the readings' spread about their own touch's mean (one reading's
// noise, which touch_sigma describes), never above the plan's touch_sigma.
struct TouchSigmaFit {
  double sigma = 0;           // m per axis: what the session declares
  double fit_rms = 0;         // m per axis, about the registered apexes
  double reading_spread = 0;  // m per axis, readings about their touch mean
  int dof = 0;                // 3n - 6
  std::string note;           // for the operator (sigma, its source)
};

// nullopt (keep the plan's touch_sigma) for a flat board, or when the
// touches are on fewer than 4 distinct dots (the fit's dof would be <= 6),
// or when their dots are collinear. plan_sigma: the plan's touch_sigma, m.
std::optional<TouchSigmaFit> FitDivotTouchSigma(
    const Board& board, const std::vector<Touch>& touches, double plan_sigma);

class Controller {
 public:
  // Throws InputError (field named) for a dot the board lacks, a limit out of
  // range, no seed touches and no T_arm_board, or nothing to span the
  // workspace; CalibrationError when the seed touches are degenerate.
  explicit Controller(const Setup& setup);

  // One control step. Call at a steady rate with the latest inputs.
  Command Step(const Inputs& inputs);

  // Every goal a run would send (approach, contact, lowest, retract per dot)
  // from the current board estimate, without motion (--dry-run).
  std::vector<Goal> PlannedGoals() const;

  // The autonomous touches so far (seed touches not included).
  const std::vector<TouchRecord>& records() const { return records_; }
  // The same, as session touches (dot id + samples), in touch order.
  std::vector<Touch> touches() const;

  Rigid3 T_arm_board() const { return T_arm_board_; }  // current estimate
  bool finished() const { return phase_ == Phase::kDone; }
  bool aborted() const { return phase_ == Phase::kAborted; }
  const std::string& abort_message() const { return abort_message_; }
  // Index into Setup::dots of the dot being touched (dots().size() at the
  // end).
  size_t current() const { return current_; }
  const std::vector<int>& dots() const { return dots_; }

  // The workspace test (arm frame).
  bool InsideWorkspace(const Eigen::Vector3d& p_arm) const;
  // The margin the point needs to be inside the workspace, m.
  double NeededMargin(const Eigen::Vector3d& p_arm) const;

 private:
  enum class Phase {
    kWaitPedal,
    kRise,
    kTransit,
    kSettle,
    kDescend,
    kPress,
    kHold,
    kRetract,
    kPaused,
    kDone,
    kAborted
  };

  Eigen::Vector3d Normal() const;
  Eigen::Vector3d Reference(int dot) const;  // arm frame: the touched point
  Eigen::Vector3d Surface(int dot) const;    // on the board surface
  std::vector<Goal> GoalsFor(int dot) const;
  // "is outside the workspace (...); it needs --workspace-margin ..."
  std::string Refusal(const Eigen::Vector3d& p_arm) const;
  Command Abort(const Inputs& in, const std::string& why);
  Command Move(const Inputs& in, const Eigen::Vector3d& p, const char* what);
  // By value: callers pass the segment's own end as the new start.
  void StartSegment(const Inputs& in, Eigen::Vector3d from, Eigen::Vector3d to,
                    double speed);
  Eigen::Vector3d SegmentPoint(double now) const;
  bool SegmentArrived(double now) const;
  Command StartDot(const Inputs& in);
  void Reregister();
  std::string DotName(int dot) const;

  Setup setup_;
  std::vector<int> dots_;  // dots to touch (seeds removed)
  Rigid3 T_arm_board_;
  Rigid3 T_board_arm_seed_;            // the workspace box frame
  Eigen::Vector3d box_min_, box_max_;  // before the margin
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
  bool have_orientation_ = false;

  Phase phase_ = Phase::kWaitPedal;
  Phase resume_phase_ = Phase::kRise;
  size_t current_ = 0;
  std::string abort_message_;

  // The current straight segment of the setpoint.
  Eigen::Vector3d seg_from_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d seg_to_ = Eigen::Vector3d::Zero();
  double seg_start_ = 0, seg_duration_ = 0;
  double phase_start_ = 0;

  // Per touch.
  std::vector<double> effort_baseline_;
  int baseline_count_ = 0;
  Eigen::Vector3d press_setpoint_ = Eigen::Vector3d::Zero();
  std::vector<std::pair<double, Eigen::Vector3d>> slide_track_;
  TouchRecord record_;
  double next_sample_ = 0;

  std::vector<TouchRecord> records_;
  std::vector<std::pair<int, Eigen::Vector3d>> registered_;  // dot, p_arm
};

}  // namespace touchcal::autotouch
