// The rules from recorded streams to a session (include/touchcal/
// acquisition.h) and the plan format (include/touchcal/plan.h), without ROS.
#include "touchcal/acquisition.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <set>

#include "tests/test_util.h"
#include "touchcal/errors.h"
#include "touchcal/plan.h"

namespace touchcal {
namespace {

constexpr const char* kPlan = R"(format: touchcal-plan/1
name: bench
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
    - {id: 0, xyz: [0.05, 0.0, 0.0]}
    - {id: 1, xyz: [0.0, 0.05, 0.0]}
    - {id: 2, xyz: [-0.05, 0.0, 0.0]}
    - {id: 3, xyz: [0.0, -0.05, 0.0]}
  top: {xyz: [0.0, 0.0, 0.05]}
camera: {mount: fixed, corner_sigma_px: 0.4, depth: {subpixel: 0.1, baseline: 0.05}}
arms:
  - {name: PSM1, touch_sigma: 0.0005, dots: [0, 1, 2, top]}
  - {name: PSM2, dots: [1, 2, 3]}
)";

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Plan, ParsesEveryKeyAndRoundTrips) {
  const Plan p = PlanFromYaml(kPlan, "plan.yaml");
  EXPECT_EQ(p.name, "bench");
  ASSERT_EQ(p.arms.size(), 2u);
  EXPECT_EQ(p.arms[0].name, "PSM1");
  EXPECT_DOUBLE_EQ(p.arms[0].touch_sigma, 0.0005);
  EXPECT_DOUBLE_EQ(p.arms[1].touch_sigma, 1e-3);  // the session's default
  ASSERT_EQ(p.arms[0].dots.size(), 4u);
  EXPECT_TRUE(p.arms[0].dots[3].is_top);
  EXPECT_EQ(p.arms[1].dots[2].dot, 3);
  EXPECT_EQ(p.NumTouches(), 7u);
  EXPECT_DOUBLE_EQ(p.camera.corner_sigma_px, 0.4);
  EXPECT_DOUBLE_EQ(p.camera.subpixel, 0.1);
  EXPECT_EQ(p.topics.Arm("PSM2"), "/PSM2/measured_cp");
  EXPECT_EQ(p.topics.touch_pedal, "/footpedals/coag");
  EXPECT_EQ(p.topics.color, "/camera/color/image_raw");

  const Plan q = PlanFromYaml(PlanToYaml(p), "again.yaml");
  EXPECT_EQ(PlanToYaml(q), PlanToYaml(p));
  EXPECT_EQ(q.board.dots.size(), 4u);
}

TEST(Plan, TopicOverrides) {
  std::string yaml = kPlan;
  yaml += "topics: {color: /rs/color, arms: {PSM1: /PSM1/local/measured_cp}}\n";
  const Plan p = PlanFromYaml(yaml, "plan.yaml");
  EXPECT_EQ(p.topics.color, "/rs/color");
  EXPECT_EQ(p.topics.Arm("PSM1"), "/PSM1/local/measured_cp");
  EXPECT_EQ(p.topics.Arm("PSM2"), "/PSM2/measured_cp");
}

TEST(Plan, ErrorsNameTheFileAndField) {
  auto with = [](const std::string& from, const std::string& to) {
    std::string y = kPlan;
    const size_t at = y.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return y.replace(at, from.size(), to);
  };
  struct Case {
    std::string yaml, expect;
  } cases[] = {
      {with("dots: [1, 2, 3]", "dots: [1, 2, 9]"),
       "plan.yaml: arms[1].dots[2]: dot 9 is not on the board (its dots: 0, "
       "1, 2, 3, and top)"},
      {with("name: PSM2", "name: PSM1"),
       "arms[1].name: 'PSM1' is listed twice"},
      {with("mount: fixed", "mount: ECM"),
       "camera.mount: 'ECM' is not one of the plan's arms"},
      {with("touchcal-plan/1", "touchcal-plan/2"),
       "format: 'touchcal-plan/2': this touchcal reads touchcal-plan/1"},
      {with("name: bench", "nme: bench"),
       "nme: unknown key; did you mean name?"},
      // Issue 25: did-you-mean everywhere, the board's divot block, a typo
      // of top, one pedal for both, a second document, sigma ranges.
      {with("touch_sigma: 0.0005", "touch_sigam: 0.0005"),
       "plan.yaml: arms[0].touch_sigam: unknown key; did you mean "
       "touch_sigma? (an arm has name, touch_sigma and dots) (line 13)"},
      {with("  top: {xyz: [0.0, 0.0, 0.05]}\n",
            "  top: {xyz: [0.0, 0.0, 0.05]}\n"
            "  divot: {cone_angle_deg: 90, depht_m: 0.0025}\n"),
       "board.divot.depht_m: unknown key; did you mean depth_m?"},
      {with("dots: [0, 1, 2, top]", "dots: [0, 1, 2, tpo]"),
       "arms[0].dots[3]: 'tpo' is not a dot: expected a dot id (an integer) "
       "or top; did you mean top?"},
      {kPlan + std::string("topics: {view_pedal: /footpedals/coag}\n"),
       "topics.view_pedal: is the touch pedal's topic too (/footpedals/coag)"},
      {kPlan + std::string("topics: {touch_pedal: /pedal, view_pedal: "
                           "/pedal}\n"),
       "topics.view_pedal: is the touch pedal's topic too (/pedal)"},
      {kPlan + std::string("topics: {view_pedl: /footpedals/cam}\n"),
       "topics.view_pedl: unknown key; did you mean view_pedal?"},
      {kPlan + std::string("---\nformat: touchcal-plan/1\n"),
       "plan.yaml: holds a second YAML document (after a '---' line)"},
      {with("touch_sigma: 0.0005", "touch_sigma: 1e-300"),
       "arms[0].touch_sigma: is 1e-300 m, outside the plausible range of a "
       "1-sigma"},
      {with("subpixel: 0.1", "subpixel: 1e300"),
       "camera.depth.subpixel: is 1e+300 px, outside the plausible range"},
      {with("corner_sigma_px: 0.4", "corner_sgima_px: 0.4"),
       "camera.corner_sgima_px: unknown key; did you mean corner_sigma_px?"},
      {with("touch_sigma: 0.0005", "touch_sigma: -1"),
       "arms[0].touch_sigma: must be positive"},
      {with("dots: [1, 2, 3]", "dots: [1, 2, 2, top]"),
       "arms[1].dots: PSM2 touches 2 distinct dots; an arm that touches needs "
       "at least 3"},
      {kPlan + std::string("topics: {color: 'camera color'}\n"),
       "topics.color: 'camera color' is not a ROS topic name"},
      {kPlan + std::string("topics: {arms: {ECM: /ECM/measured_cp}}\n"),
       "topics.arms.ECM: 'ECM' is not one of the plan's arms"},
      {with("arms:\n  - {name: PSM1, touch_sigma: 0.0005, dots: [0, 1, 2, "
            "top]}\n"
            "  - {name: PSM2, dots: [1, 2, 3]}\n",
            "arms: []\n"),
       "arms: is empty"},
  };
  for (const auto& c : cases) {
    const std::string e = ErrorOf([&] { PlanFromYaml(c.yaml, "plan.yaml"); });
    EXPECT_NE(e.find(c.expect), std::string::npos)
        << e << " / expected: " << c.expect;
  }
  // A board error comes from the session parser, with the plan's name.
  const std::string e = ErrorOf(
      [&] { PlanFromYaml(with("size: 0.03", "size: -0.03"), "plan.yaml"); });
  EXPECT_NE(e.find("plan.yaml: board.marker.size"), std::string::npos) << e;
}

// A plan is held to the session's limits (issue 25, R9): a million dots
// are refused before they are parsed into touches, with a short message.
TEST(Plan, HeldToTheSessionLimits) {
  std::string dots = "[0, 1, 2";
  for (int k = 0; k < 10001; ++k) dots += ", 3";
  std::string yaml = kPlan;
  yaml.replace(yaml.find("[1, 2, 3]"), 9, dots + "]");
  const std::string e = ErrorOf([&] { PlanFromYaml(yaml, "plan.yaml"); });
  EXPECT_NE(e.find("plan.yaml: arms[1].dots: has 10004 entries, more than "
                   "the limit of 10000 touches per arm"),
            std::string::npos)
      << e.substr(0, 300);
  EXPECT_LT(e.size(), 300u);
  std::string arms = "arms:\n";
  for (int a = 0; a < 33; ++a)
    arms += "  - {name: A" + std::to_string(a) + ", dots: []}\n";
  yaml = kPlan;
  yaml.replace(yaml.find("arms:\n"), std::string::npos, arms);
  EXPECT_NE(ErrorOf([&] {
              PlanFromYaml(yaml, "plan.yaml");
            }).find("arms: has 33 entries, more than the limit of 32 arms"),
            std::string::npos);
}

// A newer minor version of the plan format: unknown keys are warnings.
TEST(Plan, NewerMinorVersionWarns) {
  std::string yaml = kPlan;
  yaml.replace(yaml.find("touchcal-plan/1"), 15, "touchcal-plan/1.2");
  yaml += "operator: someone\n";
  WarningCollector collect;
  const std::vector<std::string>& warnings = collect.warnings;
  Plan p;
  EXPECT_NO_THROW(p = PlanFromYaml(yaml, "plan.yaml"));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("plan.yaml: operator: unknown key"),
            std::string::npos)
      << warnings[0];
  EXPECT_EQ(p.format, "touchcal-plan/1");
  EXPECT_EQ(PlanToYaml(p), PlanToYaml(PlanFromYaml(kPlan, "plan.yaml")));
}

// The plans of the fuzz corpus (two written by scripts/session-to-bag, the
// independent writer) parse, except the one named bad-.
TEST(Plan, CorpusPlansParse) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(
           std::filesystem::path(TOUCHCAL_SOURCE_DIR) / "fuzz" / "corpus" /
           "plan_yaml_fuzzer")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("bad-", 0) == 0) {
      EXPECT_THROW(LoadPlan(e.path()), InputError) << name;
    } else {
      EXPECT_NO_THROW(LoadPlan(e.path())) << name;
      ++n;
    }
  }
  EXPECT_GE(n, 3);
}

// ---- The assembly rules --------------------------------------------------

cv::Mat Grey(int v) { return cv::Mat(480, 640, CV_8UC1, cv::Scalar(v)); }
cv::Mat Depth(int v) { return cv::Mat(480, 640, CV_16UC1, cv::Scalar(v)); }

// Two arms touching in plan order, each reading 5 mm apart, three views.
RecordedStreams Streams(const Plan& plan) {
  RecordedStreams s;
  s.source = "test.bag";
  double t = 1;
  for (const auto& arm : plan.arms) {
    auto& poses = s.arm_poses[arm.name];
    poses.push_back({t - 0.5, Rigid3(Eigen::Quaterniond::Identity(),
                                     Eigen::Vector3d(9, 9, 9))});  // hover
    for (size_t k = 0; k < arm.dots.size(); ++k) {
      s.touch_pedal.push_back({t, true});
      for (int r = 1; r <= 3; ++r)
        poses.push_back(
            {t + 0.01 * r, Rigid3(Eigen::Quaterniond::Identity(),
                                  Eigen::Vector3d(k, r * 0.005, 0))});
      s.touch_pedal.push_back({t + 0.04, false});
      t += 1;
    }
  }
  for (int v = 0; v < 3; ++v) {
    s.view_pedal.push_back({t, true});
    s.view_pedal.push_back({t + 0.1, false});
    s.color.push_back({t - 0.05, Grey(1)});  // before the press
    s.color.push_back({t + 0.03, Grey(10 + v)});
    s.depth.push_back({t + 0.045, Depth(100 + v)});  // 15 ms after
    t += 1;
  }
  ColorIntrinsics c;
  s.intrinsics = c;
  return s;
}

// Streams without view presses and frames (a fixed camera's, to fill).
RecordedStreams FixedCameraStreams(const Plan& plan) {
  RecordedStreams s = Streams(plan);
  s.view_pedal.clear();
  s.color.clear();
  s.depth.clear();
  return s;
}

TEST(Acquisition, TouchesAndViewsFollowThePlan) {
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  const AcquiredSession a = AssembleSession(plan, Streams(plan));
  ASSERT_EQ(a.session.arms.size(), 2u);
  const Arm& psm1 = a.session.arms[0];
  ASSERT_EQ(psm1.touches.size(), 4u);
  EXPECT_EQ(psm1.touches[1].dot, 1);
  EXPECT_TRUE(psm1.touches[3].is_top);
  ASSERT_EQ(psm1.touches[0].samples.size(), 3u);  // the hover is outside
  EXPECT_DOUBLE_EQ(psm1.touches[0].samples[2].y(), 0.015);
  EXPECT_DOUBLE_EQ(a.session.arms[1].touches[2].samples[0].x(), 2.0);
  EXPECT_EQ(a.session.arms[1].touch_sigma, 1e-3);
  ASSERT_EQ(a.session.views.size(), 3u);
  // The frame after the press (not the one before it), with its depth.
  for (int v = 0; v < 3; ++v) {
    EXPECT_EQ(a.color[v].at<uint8_t>(0, 0), 10 + v);
    EXPECT_EQ(a.depth[v].at<uint16_t>(0, 0), 100 + v);
  }
  EXPECT_EQ(a.session.views[2].color, "color/002.png");
  EXPECT_EQ(a.session.camera->corner_sigma_px, 0.4);
  EXPECT_EQ(a.session.camera->depth.scale, 0.001);
}

TEST(Acquisition, PressCountMismatchListsEveryPress) {
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  RecordedStreams s = Streams(plan);
  s.touch_pedal.push_back({100, true});
  s.touch_pedal.push_back({100.5, false});
  const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
  EXPECT_NE(e.find("test.bag: /footpedals/coag: 8 touch presses, but the "
                   "plan has 7 touches"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(1) pressed t = 1.000 s for 40.0 ms -> PSM1 dot 0"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(4) pressed t = 4.000 s for 40.0 ms -> PSM1 top"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(8) pressed t = 100.000 s for 500.0 ms -> not in the plan"),
            std::string::npos)
      << e;
}

// A long plan lists its first 10 presses and says how many more (issue 25,
// U10: one missing press of 27 listed all 27).
TEST(Acquisition, PressCountMismatchListsTheFirstTen) {
  std::string yaml = kPlan;
  yaml.replace(yaml.find("[1, 2, 3]"), 9,
               "[1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]");
  const Plan plan = PlanFromYaml(yaml, "plan.yaml");
  RecordedStreams s = Streams(plan);
  s.touch_pedal.resize(s.touch_pedal.size() - 2);  // the last press missing
  const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
  EXPECT_NE(e.find("23 touch presses, but the plan has 24 touches"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("(10) pressed"), std::string::npos) << e;
  EXPECT_EQ(e.find("(11)"), std::string::npos) << e;
  EXPECT_NE(e.find("; and 13 more; the last: (24) (no press) -> "),
            std::string::npos)
      << e;
}

TEST(Acquisition, BadRecordingsAreNamed) {
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  {  // a press with no reading of its arm
    RecordedStreams s = Streams(plan);
    auto& p = s.arm_poses["PSM2"];
    p.erase(p.begin() + 7, p.begin() + 10);  // PSM2's third touch
    const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
    EXPECT_NE(e.find("/PSM2/measured_cp: touch press 7 (PSM2 dot 3"),
              std::string::npos)
        << e;
  }
  {  // never released
    RecordedStreams s = Streams(plan);
    s.touch_pedal.pop_back();
    const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
    EXPECT_NE(e.find("/footpedals/coag: pressed at t = 7.000 s and never "
                     "released"),
              std::string::npos)
        << e;
  }
  {  // no depth within 20 ms
    RecordedStreams s = Streams(plan);
    for (auto& d : s.depth) d.t += 0.02;  // 35 ms after the colour
    const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
    EXPECT_NE(e.find("view press 1 (t = 8.000 s): no colour frame at or after "
                     "it has a depth frame within 20.0 ms (the closest pair is "
                     "35.0 ms apart)"),
              std::string::npos)
        << e;
  }
  {  // no camera_info
    RecordedStreams s = Streams(plan);
    s.intrinsics.reset();
    const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
    EXPECT_NE(e.find("/camera/color/camera_info: no camera_info message"),
              std::string::npos)
        << e;
  }
  {  // depth not aligned to colour
    RecordedStreams s = Streams(plan);
    for (auto& d : s.depth)
      d.image = cv::Mat(720, 1280, CV_16UC1, cv::Scalar(1));
    const std::string e = ErrorOf([&] { AssembleSession(plan, s); });
    EXPECT_NE(e.find("is 1280x720, the colour frame 640x480"),
              std::string::npos)
        << e;
  }
}

TEST(Acquisition, WithoutViewPressesAFixedCameraTakesEvenlySpreadPairs) {
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  RecordedStreams s = FixedCameraStreams(plan);
  for (int i = 0; i < 10; ++i) {
    s.color.push_back({20.0 + i, Grey(i)});
    if (i != 4) s.depth.push_back({20.0 + i + 0.005, Depth(i)});  // 4: none
  }
  AcquireOptions o;
  o.views = 4;
  const AcquiredSession a = AssembleSession(plan, s, o);
  ASSERT_EQ(a.color.size(), 4u);
  // Pairs 0 1 2 3 5 6 7 8 9 (9 of them): indices 0, 3 (2.67), 5 (5.33), 8.
  const int expect[] = {0, 3, 6, 9};
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(a.color[k].at<uint8_t>(0, 0), expect[k]);
  EXPECT_EQ(a.depth[1].at<uint16_t>(0, 0), 3);
}

const char* kCarriedPlan = R"(format: touchcal-plan/1
board:
  marker: {dictionary: DICT_4X4_50, id: 0, size: 0.03}
  dots:
    - {id: 0, xyz: [0.05, 0.0, 0.0]}
    - {id: 1, xyz: [0.0, 0.05, 0.0]}
    - {id: 2, xyz: [-0.05, 0.0, 0.0]}
camera: {mount: ECM}
arms:
  - {name: PSM1, dots: [0, 1, 2]}
  - {name: ECM, dots: []}
)";

TEST(Acquisition, ArmCarriedCameraInterpolatesTheCarrierPose) {
  const Plan plan = PlanFromYaml(kCarriedPlan, "plan.yaml");
  RecordedStreams s = Streams(plan);
  auto& ecm = s.arm_poses["ECM"];
  ecm.clear();
  // Rotating about z by 0.1 rad per 10 ms and moving 1 mm per 10 ms.
  for (int i = 0; i < 1000; ++i) {
    const double t = 3 + 0.01 * i;
    ecm.push_back(
        {t, Rigid3::FromRotationVector(Eigen::Vector3d(0, 0, 0.1 * i),
                                       Eigen::Vector3d(0.001 * i, 0, 0))});
  }
  const AcquiredSession a = AssembleSession(plan, s);
  ASSERT_EQ(a.session.views.size(), 3u);
  // View 1 at t = 4.03 + ... : the colour stamps are 4.03, 5.03, 6.03 after
  // 3 touches at t = 1, 2, 3.
  for (int v = 0; v < 3; ++v) {
    const double tc = 4.03 + v;
    const double i = (tc - 3) / 0.01;
    const Rigid3& T = *a.session.views[v].arm_pose;
    EXPECT_NEAR(T.t.x(), 0.001 * i, 1e-12) << v;
    EXPECT_NEAR(T.rotation_vector().z(), std::remainder(0.1 * i, 2 * M_PI),
                1e-9)
        << v;
  }
  // Halfway between two messages: slerp gives the middle rotation.
  const auto mid = PoseAt(ecm, 3.005, 0.02);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->rotation_vector().z(), 0.05, 1e-12);
  EXPECT_NEAR(mid->t.x(), 0.0005, 1e-15);
  // Exact at a stamp; the nearest beyond the last message within max_dt;
  // none farther.
  EXPECT_EQ(PoseAt(ecm, 3.5, 0.02)->t, ecm[50].T.t);
  EXPECT_TRUE(PoseAt(ecm, ecm.back().t + 0.015, 0.02));
  EXPECT_FALSE(PoseAt(ecm, ecm.back().t + 0.025, 0.02));

  // A carrier pose more than 20 ms away from a view is an error.
  RecordedStreams gap = s;
  auto& g = gap.arm_poses["ECM"];
  g.erase(std::remove_if(
              g.begin(), g.end(),
              [](const StampedPose& p) { return p.t > 4.9 && p.t < 5.2; }),
          g.end());
  const std::string e = ErrorOf([&] { AssembleSession(plan, gap); });
  EXPECT_NE(e.find("/ECM/measured_cp: view 2 (colour frame at t = 5.030 s): no "
                   "ECM pose within 20.0 ms"),
            std::string::npos)
      << e;

  // No view press with a carried camera: an error, not a guess.
  RecordedStreams none = s;
  none.view_pedal.clear();
  const std::string e2 = ErrorOf([&] { AssembleSession(plan, none); });
  EXPECT_NE(e2.find("no view-pedal press, and the camera is carried by ECM"),
            std::string::npos)
      << e2;
}

TEST(Acquisition, WrittenAtomicallyAndLoadsBack) {
  TempDir dir;
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  const AcquiredSession a = AssembleSession(plan, Streams(plan));
  const auto out = dir.path() / "session";
  const Session loaded = WriteAcquiredSession(a, out, false);
  EXPECT_EQ(loaded.views.size(), 3u);
  EXPECT_EQ(LoadDepthImage(loaded, 2).at<uint16_t>(0, 0), 102);
  EXPECT_EQ(loaded.arms[0].touches[0].samples.size(), 3u);
  // Not over an existing session without overwrite; nothing else is there.
  EXPECT_THROW(WriteAcquiredSession(a, out, false), OutputError);
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

// Pairing colour and depth by nearest stamp: the binary search gives the
// scan's answer (the last of equally near frames), ties and all.
TEST(Acquisition, InOrderPairingAnswersAsTheScan) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> ms(0, 400);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<StampedImage> frames;
    const int n = trial % 10 == 0 ? trial / 10 : 40;  // 0 to 4, then 40
    for (int i = 0; i < n; ++i) frames.push_back({1e-3 * ms(rng), {}});
    std::sort(frames.begin(), frames.end(),
              [](const auto& a, const auto& b) { return a.t < b.t; });
    for (int q = 0; q < 200; ++q) {
      const double t = 1e-3 * (ms(rng) - 20) + (q % 3 == 0 ? 5e-4 : 0);
      for (double max_dt : {0.0, 0.002, 0.02, 1.0})
        ASSERT_EQ(NearestFrameInOrder(frames, t, max_dt),
                  NearestFrame(frames, t, max_dt))
            << "t " << t << " max_dt " << max_dt;
    }
  }
}

// 60000 colour and depth frames pair in O(N log N) (the scan of every
// depth frame per colour frame took minutes for 200k).
TEST(Acquisition, PairingManyFramesIsFast) {
  const Plan plan = PlanFromYaml(kPlan, "plan.yaml");
  RecordedStreams s = FixedCameraStreams(plan);
  const int n = 60000;
  const cv::Mat grey = Grey(0), depth = Depth(0);
  std::set<int> chosen;  // where AssembleSession must take the 4 views
  for (int k = 0; k < 4; ++k)
    chosen.insert(static_cast<int>(std::llround(k * (n - 1) / 3.0)));
  for (int i = 0; i < n; ++i) {
    const bool c = chosen.count(i) > 0;
    s.color.push_back({20.0 + 1e-3 * i, c ? Grey(1 + i % 250) : grey});
    s.depth.push_back({20.0 + 1e-3 * i + 4e-4, c ? Depth(1 + i) : depth});
  }
  AcquireOptions o;
  o.views = 4;
  const auto start = std::chrono::steady_clock::now();
  const AcquiredSession a = AssembleSession(plan, s, o);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_LT(seconds, 3.0);  // about 0.1 s (Release), 8.7 s before
  ASSERT_EQ(a.color.size(), 4u);
  int k = 0;
  for (int i : chosen) {
    EXPECT_EQ(a.color[k].at<uint8_t>(0, 0), 1 + i % 250);
    EXPECT_EQ(a.depth[k].at<uint16_t>(0, 0), 1 + i);
    ++k;
  }
  // A view press followed by many colour frames without depth: the
  // message names the closest pair, found as fast.
  s.view_pedal = {{50.0495, true}, {50.1, false}};
  s.depth.resize(30000);  // up to t = 49.9994 s
  const std::string e = ErrorOf([&] { AssembleSession(plan, s, o); });
  EXPECT_NE(e.find("view press 1 (t = 50.0"), std::string::npos) << e;
  EXPECT_NE(e.find("no colour frame at or after it has a depth frame within "
                   "20.0 ms (the closest pair is 50.6 ms apart)"),
            std::string::npos)
      << e;
  EXPECT_LT(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count(),
      6.0);  // about 0.2 s (Release), 18 s before
}

// A right camera_info P with P[0][3] > 0 puts the right eye to the left.
TEST(Acquisition, ANegativeStereoBaselineIsRefused) {
  EyeRectification left, right;
  left.P = {500, 0, 320, 0, 0, 500, 240, 0, 0, 0, 1, 0};
  right.P = left.P;
  right.P[3] = -500 * 0.005;
  const Rigid3 T = StereoFromProjection(left, right, "b.bag", "/l", "/r");
  EXPECT_NEAR(T.t.x(), 0.005, 1e-15);
  right.P[3] = 500 * 0.005;
  try {
    StereoFromProjection(left, right, "b.bag", "/l", "/r");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "b.bag");
    EXPECT_EQ(e.field(), "/r.P");
    EXPECT_NE(std::string(e.what()).find("P[0][3] = 2.500000 > 0, a negative "
                                         "baseline"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace touchcal
