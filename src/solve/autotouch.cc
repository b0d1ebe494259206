// autotouch::Controller (include/touchcal/autotouch.h): the state machine
// of one autonomous touching run.
#include "touchcal/autotouch.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"

namespace touchcal::autotouch {
namespace {

std::string Mm(double m) {
  std::ostringstream out;
  out.precision(2);
  out << std::fixed << 1000.0 * m << " mm";
  return out.str();
}

std::string PointMm(const Eigen::Vector3d& p) {
  std::ostringstream out;
  out.precision(1);
  out << std::fixed << "[" << 1000 * p.x() << ", " << 1000 * p.y() << ", "
      << 1000 * p.z() << "] mm";
  return out.str();
}

std::string Ms(double s) {
  return std::to_string(static_cast<int>(std::round(1000 * s))) + " ms";
}

void CheckPositive(double v, const char* field) {
  if (!(v > 0) || !std::isfinite(v))
    throw InputError("autotouch", std::string("limits.") + field,
                     "must be a positive finite number");
}

}  // namespace

Controller::Controller(const Setup& setup) : setup_(setup) {
  const Limits& L = setup_.limits;
  for (auto [v, f] : std::vector<std::pair<double, const char*>>{
           {L.approach_height, "approach_height"},
           {L.approach_speed, "approach_speed"},
           {L.descend_speed, "descend_speed"},
           {L.retract_height, "retract_height"},
           {L.settle_time, "settle_time"},
           {L.settle_tolerance, "settle_tolerance"},
           {L.settle_timeout, "settle_timeout"},
           {L.hold_time, "hold_time"},
           {L.contact_gap, "contact_gap"},
           {L.contact_effort, "contact_effort"},
           {L.press_depth, "press_depth"},
           {L.slide_still, "slide_still"},
           {L.slide_window, "slide_window"},
           {L.slide_timeout, "slide_timeout"},
           {L.early_contact, "early_contact"},
           {L.overtravel, "overtravel"},
           {L.topic_timeout, "topic_timeout"},
           {L.tracking_error, "tracking_error"},
           {L.workspace_margin, "workspace_margin"}})
    CheckPositive(v, f);
  if (L.hold_samples < 1)
    throw InputError("autotouch", "limits.hold_samples", "must be >= 1");
  if (L.approach_speed > 0.010 || L.descend_speed > 0.002)
    throw InputError("autotouch", "limits",
                     "approach_speed must be <= 10 mm/s and descend_speed <= "
                     "2 mm/s (issue 17's safety limits)");

  const Board& board = setup_.board;
  std::vector<Eigen::Vector3d> seed_arm, seed_board;
  for (const Touch& t : setup_.seed_touches) {
    if (t.is_top) continue;
    const int idx = board.DotIndex(t.dot);
    if (idx < 0)
      throw InputError(
          "autotouch", "seed_touches",
          "dot " + std::to_string(t.dot) + " is not a dot of the board");
    seed_arm.push_back(t.Mean());
    seed_board.push_back(board.dots[idx].xyz);
    registered_.push_back({t.dot, t.Mean()});
  }
  for (int id : setup_.dots) {
    if (board.DotIndex(id) < 0)
      throw InputError(
          "autotouch", "dots",
          "dot " + std::to_string(id) + " is not a dot of the board");
    bool seeded = false;
    for (const auto& r : registered_) seeded |= r.first == id;
    if (!seeded) dots_.push_back(id);
  }
  if (setup_.retouch_seeds) {
    for (int id : setup_.dots) {
      bool seeded = false;
      for (const auto& r : registered_) seeded |= r.first == id;
      if (seeded) dots_.push_back(id);
    }
  }
  if (setup_.T_arm_board) {
    T_arm_board_ = *setup_.T_arm_board;
  } else {
    if (seed_arm.size() < 3)
      throw InputError("autotouch", "seed_touches",
                       "need 3 manual touches of non-collinear dots (have " +
                           std::to_string(seed_arm.size()) +
                           ") or a board pose from a calibration");
    // Collinear seeds leave the board's rotation about their line free.
    const Eigen::Vector3d a = seed_board[1] - seed_board[0];
    double best = 0;
    for (size_t i = 2; i < seed_board.size(); ++i)
      best = std::max(best, a.cross(seed_board[i] - seed_board[0]).norm());
    if (best < 1e-6)
      throw CalibrationError(setup_.arm +
                             ": the seed dots are collinear; touch three "
                             "dots that span the board");
    T_arm_board_ = KabschRegistration(seed_arm, seed_board).inverse();
  }

  // The workspace box, in the board frame of the first estimate: the
  // board's dots (once the board is registered, they say where it is), the
  // seed touches and the workspace points.
  T_board_arm_seed_ = T_arm_board_.inverse();
  std::vector<Eigen::Vector3d> span;
  for (const Dot& d : board.dots) span.push_back(d.xyz);
  for (const Eigen::Vector3d& p : seed_arm)
    span.push_back(T_board_arm_seed_ * p);
  for (const Eigen::Vector3d& p : setup_.workspace_points)
    span.push_back(T_board_arm_seed_ * p);
  if (span.empty())
    throw InputError("autotouch", "workspace_points",
                     "nothing spans the workspace: give the manual seed "
                     "touches or workspace points the operator visited");
  box_min_ = box_max_ = span.front();
  for (const Eigen::Vector3d& b : span) {
    box_min_ = box_min_.cwiseMin(b);
    box_max_ = box_max_.cwiseMax(b);
  }
  box_max_.z() =
      std::max(box_max_.z(), std::max(L.approach_height, L.retract_height));
}

double Controller::NeededMargin(const Eigen::Vector3d& p_arm) const {
  const Eigen::Vector3d b = T_board_arm_seed_ * p_arm;
  const Eigen::Vector3d below = box_min_ - b, above = b - box_max_;
  return std::max(0.0, below.cwiseMax(above).maxCoeff());
}

bool Controller::InsideWorkspace(const Eigen::Vector3d& p_arm) const {
  return NeededMargin(p_arm) <= setup_.limits.workspace_margin;
}

std::string Controller::Refusal(const Eigen::Vector3d& p_arm) const {
  const double need = NeededMargin(p_arm);
  char flag[96];
  std::snprintf(flag, sizeof flag, "needs --workspace_margin %.3f (now %.3f)",
                std::ceil(need * 1e3) / 1e3, setup_.limits.workspace_margin);
  std::string widen = flag;
  if (need > kMaxWorkspaceMargin)
    widen += ", more than its " + Mm(kMaxWorkspaceMargin) +
             " limit: widen the box with --workspace_points at the goal";
  return "is outside the workspace (the box of the board's dots and the "
         "manual touches plus the margin); it " +
         widen;
}

Eigen::Vector3d Controller::Normal() const {
  return T_arm_board_.rotation().col(2);
}

Eigen::Vector3d Controller::Reference(int dot) const {
  return T_arm_board_ * setup_.board.dots[setup_.board.DotIndex(dot)].xyz;
}

Eigen::Vector3d Controller::Surface(int dot) const {
  const double depth = setup_.board.divot ? setup_.board.divot->depth_m : 0.0;
  return Reference(dot) + depth * Normal();
}

std::string Controller::DotName(int dot) const {
  return "dot " + std::to_string(dot);
}

std::vector<Goal> Controller::GoalsFor(int dot) const {
  const Limits& L = setup_.limits;
  const Eigen::Vector3d n = Normal();
  const std::vector<std::pair<const char*, Eigen::Vector3d>> points = {
      {"approach", Surface(dot) + L.approach_height * n},
      {"contact", Reference(dot)},
      {"lowest", Reference(dot) - L.overtravel * n},
      {"retract", Surface(dot) + L.retract_height * n}};
  std::vector<Goal> goals;
  for (const auto& [kind, p] : points) {
    Goal g;
    g.dot = DotName(dot);
    g.kind = kind;
    g.pose = Rigid3(orientation_, p);
    g.inside_workspace = InsideWorkspace(p);
    g.needed_margin = NeededMargin(p);
    goals.push_back(g);
  }
  return goals;
}

std::vector<Goal> Controller::PlannedGoals() const {
  std::vector<Goal> all;
  for (size_t i = current_; i < dots_.size(); ++i) {
    const std::vector<Goal> g = GoalsFor(dots_[i]);
    all.insert(all.end(), g.begin(), g.end());
  }
  return all;
}

std::vector<Touch> Controller::touches() const {
  std::vector<Touch> out;
  for (const TouchRecord& r : records_) out.push_back(r.touch);
  return out;
}

Command Controller::Abort(const Inputs& in, const std::string& why) {
  phase_ = Phase::kAborted;
  abort_message_ = setup_.arm + ": " + why;
  Command c;
  c.kind = Command::Kind::kAborted;
  c.goal = in.measured_cp;
  c.message = abort_message_ + "; holding";
  return c;
}

Command Controller::Move(const Inputs& in, const Eigen::Vector3d& p,
                         const char* what) {
  if (!InsideWorkspace(p)) {
    const std::string name =
        current_ < dots_.size() ? DotName(dots_[current_]) : "the end";
    return Abort(in, name + ": the " + what + " goal " + PointMm(p) + " " +
                         Refusal(p) + "; refused");
  }
  Command c;
  c.kind = Command::Kind::kMoveCp;
  c.goal = Rigid3(orientation_, p);
  return c;
}

void Controller::StartSegment(const Inputs& in, Eigen::Vector3d from,
                              Eigen::Vector3d to, double speed) {
  seg_from_ = from;
  seg_to_ = to;
  seg_start_ = in.now;
  seg_duration_ = (to - from).norm() / speed;
  phase_start_ = in.now;
}

Eigen::Vector3d Controller::SegmentPoint(double now) const {
  if (seg_duration_ <= 0) return seg_to_;
  const double s = std::clamp((now - seg_start_) / seg_duration_, 0.0, 1.0);
  return seg_from_ + s * (seg_to_ - seg_from_);
}

bool Controller::SegmentArrived(double now) const {
  return now >= seg_start_ + seg_duration_;
}

Command Controller::StartDot(const Inputs& in) {
  if (current_ >= dots_.size()) {
    phase_ = Phase::kDone;
    Command c;
    c.kind = Command::Kind::kFinished;
    c.goal = in.measured_cp;
    c.message =
        setup_.arm + ": " + std::to_string(records_.size()) + " dots touched";
    return c;
  }
  const int dot = dots_[current_];
  for (const Goal& g : GoalsFor(dot)) {
    if (!g.inside_workspace)
      return Abort(in, g.dot + ": the " + g.kind + " goal " +
                           PointMm(g.pose.t) + " " + Refusal(g.pose.t) +
                           "; refused, nothing sent for it");
  }
  record_ = TouchRecord();
  record_.touch.dot = dot;
  record_.start_time = in.now;
  const Eigen::Vector3d p = in.measured_cp.t;
  const Eigen::Vector3d n = Normal();
  const double h = (p - Surface(dot)).dot(n);
  const double target = setup_.limits.approach_height;
  phase_ = Phase::kRise;
  StartSegment(in, p, p + std::max(0.0, target - h) * n,
               setup_.limits.approach_speed);
  return Move(in, SegmentPoint(in.now), "rise");
}

void Controller::Reregister() {
  if (registered_.size() < 3) return;
  std::vector<Eigen::Vector3d> arm, board;
  for (const auto& [dot, p] : registered_) {
    arm.push_back(p);
    board.push_back(setup_.board.dots[setup_.board.DotIndex(dot)].xyz);
  }
  T_arm_board_ = KabschRegistration(arm, board).inverse();
}

Command Controller::Step(const Inputs& in) {
  if (phase_ == Phase::kDone || phase_ == Phase::kAborted) return {};
  const Limits& L = setup_.limits;

  if (phase_ != Phase::kWaitPedal) {
    for (auto [stamp, topic] : std::vector<std::pair<double, const char*>>{
             {in.stamp_measured_cp, "measured_cp"},
             {in.stamp_setpoint_cp, "setpoint_cp"},
             {in.stamp_measured_js, "measured_js"}}) {
      if (in.now - stamp > L.topic_timeout)
        return Abort(in, std::string(topic) + " silent for " +
                             Ms(in.now - stamp) + " (limit " +
                             Ms(L.topic_timeout) + ")");
    }
  }

  if (!in.pedal_held) {
    if (phase_ == Phase::kWaitPedal || phase_ == Phase::kPaused) return {};
    if (phase_ == Phase::kRetract) {
      // The touch is recorded: resume with the next dot.
      records_.back().end_time = in.now;
      ++current_;
    }
    phase_ = Phase::kPaused;
    Command c;
    c.kind = Command::Kind::kHold;
    c.goal = in.measured_cp;
    c.message = setup_.arm +
                ": pedal released: holding; hold the pedal to "
                "resume " +
                (current_ < dots_.size() ? DotName(dots_[current_])
                                         : std::string("the run"));
    return c;
  }
  if (phase_ == Phase::kWaitPedal || phase_ == Phase::kPaused) {
    if (!have_orientation_) {
      orientation_ = in.measured_cp.q;
      have_orientation_ = true;
    }
    return StartDot(in);
  }

  const bool free_motion =
      phase_ == Phase::kRise || phase_ == Phase::kTransit ||
      phase_ == Phase::kSettle || phase_ == Phase::kDescend ||
      phase_ == Phase::kRetract;
  if (free_motion) {
    const double e = (in.setpoint_cp.t - in.measured_cp.t).norm();
    if (e > L.tracking_error)
      return Abort(in, "tracking error " + Mm(e) + " above " +
                           Mm(L.tracking_error) + " while moving freely (" +
                           DotName(dots_[current_]) + ")");
  }

  const int dot = dots_[current_];
  const Eigen::Vector3d n = Normal();
  auto effort_deviation = [&]() {
    if (in.joint_effort.size() != effort_baseline_.size()) return 0.0;
    double s = 0;
    for (size_t j = 0; j < in.joint_effort.size(); ++j)
      s += std::pow(in.joint_effort[j] - effort_baseline_[j], 2);
    return std::sqrt(s);
  };
  auto arrived_or_abort = [&](bool* arrived) -> std::optional<Command> {
    *arrived = false;
    if (!SegmentArrived(in.now)) return std::nullopt;
    if ((in.measured_cp.t - seg_to_).norm() < L.settle_tolerance) {
      *arrived = true;
    } else if (in.now - (seg_start_ + seg_duration_) > L.settle_timeout) {
      return Abort(in, DotName(dot) + ": the arm did not reach its goal " +
                           PointMm(seg_to_) + " within " +
                           Ms(L.settle_timeout));
    }
    return std::nullopt;
  };

  switch (phase_) {
    case Phase::kRise:
    case Phase::kTransit:
    case Phase::kRetract: {
      bool arrived = false;
      if (auto c = arrived_or_abort(&arrived)) return *c;
      if (!arrived) {
        const char* what = phase_ == Phase::kRise      ? "rise"
                           : phase_ == Phase::kTransit ? "approach"
                                                       : "retract";
        return Move(in, SegmentPoint(in.now), what);
      }
      if (phase_ == Phase::kRise) {
        phase_ = Phase::kTransit;
        StartSegment(in, seg_to_, Surface(dot) + L.approach_height * n,
                     L.approach_speed);
        return Move(in, SegmentPoint(in.now), "approach");
      }
      if (phase_ == Phase::kTransit) {
        phase_ = Phase::kSettle;
        phase_start_ = in.now;
        effort_baseline_.assign(in.joint_effort.size(), 0.0);
        baseline_count_ = 0;
        return Move(in, seg_to_, "approach");
      }
      // Retract done: the next dot.
      records_.back().end_time = in.now;
      ++current_;
      return StartDot(in);
    }
    case Phase::kSettle: {
      if (in.joint_effort.size() == effort_baseline_.size()) {
        ++baseline_count_;
        for (size_t j = 0; j < effort_baseline_.size(); ++j)
          effort_baseline_[j] +=
              (in.joint_effort[j] - effort_baseline_[j]) / baseline_count_;
      }
      if (in.now - phase_start_ < L.settle_time)
        return Move(in, seg_to_, "approach");
      phase_ = Phase::kDescend;
      StartSegment(in, seg_to_, Reference(dot) - L.overtravel * n,
                   L.descend_speed);
      return Move(in, SegmentPoint(in.now), "descent");
    }
    case Phase::kDescend: {
      const double gap = (in.measured_cp.t - in.setpoint_cp.t).dot(n);
      const double dev = effort_deviation();
      if (gap > L.contact_gap || dev > L.contact_effort) {
        const double h = (in.measured_cp.t - Reference(dot)).dot(n);
        const double expected =
            setup_.board.divot ? setup_.board.divot->depth_m : 0.0;
        if (h > expected + L.early_contact)
          return Abort(in, DotName(dot) + ": contact " + Mm(h - expected) +
                               " above the expected height (limit " +
                               Mm(L.early_contact) +
                               "): an obstacle, or the board is not where "
                               "the estimate puts it");
        record_.contact_height = h;
        press_setpoint_ = in.setpoint_cp.t;
        slide_track_.clear();
        phase_ = Phase::kPress;
        phase_start_ = in.now;
        return Move(in, press_setpoint_, "press");
      }
      if (SegmentArrived(in.now))
        return Abort(in, DotName(dot) + ": no contact " + Mm(L.overtravel) +
                             " past the expected height: the board is "
                             "lower than the estimate, or missing");
      return Move(in, SegmentPoint(in.now), "descent");
    }
    case Phase::kPress: {
      record_.max_effort = std::max(record_.max_effort, effort_deviation());
      if (!setup_.board.divot) {
        if (in.now - phase_start_ < L.settle_time)
          return Move(in, press_setpoint_, "press");
      } else {
        // Follow the tip laterally, press_depth below it: the cone's wall
        // pushes the tip towards the apex.
        const Eigen::Vector3d p = in.measured_cp.t;
        slide_track_.push_back({in.now, p});
        while (!slide_track_.empty() &&
               slide_track_.front().first < in.now - L.slide_window)
          slide_track_.erase(slide_track_.begin());
        bool still = false;
        if (in.now - phase_start_ >= L.slide_window &&
            slide_track_.size() >= 4) {
          // Mean of the window's first half against its second half
          // (averages the kinematic noise).
          const size_t half = slide_track_.size() / 2;
          Eigen::Vector3d a = Eigen::Vector3d::Zero(),
                          b = Eigen::Vector3d::Zero();
          for (size_t i = 0; i < half; ++i) a += slide_track_[i].second;
          for (size_t i = half; i < slide_track_.size(); ++i)
            b += slide_track_[i].second;
          a /= half;
          b /= slide_track_.size() - half;
          still = (a - b).norm() < L.slide_still;
        }
        if (!still && in.now - phase_start_ < L.slide_timeout) {
          press_setpoint_ = p - L.press_depth * n;
          return Move(in, press_setpoint_, "press");
        }
        const double h = (p - Reference(dot)).dot(n);
        if (h > setup_.board.divot->depth_m)
          return Abort(in, DotName(dot) + ": the tip rests " + Mm(h) +
                               " above the divot's apex: it missed the "
                               "divot (the estimate is off by more than "
                               "the divot's mouth)");
      }
      phase_ = Phase::kHold;
      phase_start_ = in.now;
      next_sample_ = in.now;
      return Move(in, press_setpoint_, "press");
    }
    case Phase::kHold: {
      record_.max_effort = std::max(record_.max_effort, effort_deviation());
      if (in.now >= next_sample_) {
        record_.touch.samples.push_back(in.measured_cp.t);
        next_sample_ += L.hold_time / L.hold_samples;
      }
      if (static_cast<int>(record_.touch.samples.size()) < L.hold_samples)
        return Move(in, press_setpoint_, "press");
      records_.push_back(record_);
      registered_.push_back({dot, record_.touch.Mean()});
      Reregister();
      const Eigen::Vector3d p = in.measured_cp.t;
      const double h = (p - Surface(dot)).dot(Normal());
      phase_ = Phase::kRetract;
      StartSegment(in, press_setpoint_, p + (L.retract_height - h) * Normal(),
                   L.approach_speed);
      return Move(in, SegmentPoint(in.now), "retract");
    }
    default:
      return {};
  }
}

namespace {

// Per-axis RMS of the readings about their touch's mean (k - 1 dof per
// axis for a touch of k readings); 0 when no touch has two readings.
double ReadingSpread(const std::vector<Touch>& touches) {
  double sum = 0;
  int dof = 0;
  for (const Touch& t : touches) {
    const Eigen::Vector3d m = t.Mean();
    for (const Eigen::Vector3d& s : t.samples) sum += (s - m).squaredNorm();
    dof += 3 * (static_cast<int>(t.samples.size()) - 1);
  }
  return dof > 0 ? std::sqrt(sum / dof) : 0.0;
}

}  // namespace

std::optional<TouchSigmaFit> FitDivotTouchSigma(
    const Board& board, const std::vector<Touch>& touches, double plan_sigma) {
  if (!board.divot) return std::nullopt;
  std::vector<Eigen::Vector3d> arm, apex;
  std::vector<int> distinct;
  for (const Touch& t : touches) {
    const int i = t.is_top ? -1 : board.DotIndex(t.dot);
    if (i < 0 || t.samples.empty()) continue;
    arm.push_back(t.Mean());
    apex.push_back(board.dots[i].xyz);
    if (std::find(distinct.begin(), distinct.end(), i) == distinct.end())
      distinct.push_back(i);
  }
  if (distinct.size() < 4) return std::nullopt;
  Rigid3 T_board_arm;
  try {
    T_board_arm = KabschRegistration(arm, apex);
  } catch (const CalibrationError&) {
    return std::nullopt;  // collinear dots
  }
  TouchSigmaFit fit;
  double sum = 0;
  for (size_t k = 0; k < arm.size(); ++k)
    sum += (T_board_arm * arm[k] - apex[k]).squaredNorm();
  fit.dof = 3 * static_cast<int>(arm.size()) - 6;
  fit.fit_rms = std::sqrt(sum / fit.dof);
  fit.reading_spread = ReadingSpread(touches);
  fit.sigma = std::min(plan_sigma, std::max(fit.fit_rms, fit.reading_spread));
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(3);
  os << "touch_sigma " << 1e3 * fit.sigma << " mm, measured on the divot "
     << "touches (RMS " << 1e3 * fit.fit_rms << " mm per axis about the "
     << "registered apexes on " << fit.dof << " dof, readings' spread "
     << 1e3 * fit.reading_spread << " mm";
  if (fit.sigma < plan_sigma)
    os << "), in place of the plan's " << 1e3 * plan_sigma << " mm";
  else
    os << "), capped at the plan's " << 1e3 * plan_sigma << " mm";
  fit.note = os.str();
  return fit;
}

}  // namespace touchcal::autotouch
