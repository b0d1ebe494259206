// simulate-session: a realistic recorded session with ground truth.
//
//   simulate-session --scenario NAME|FILE --seed N --output DIR|FILE
//                    [--format session|rosbag|rosbag2] [--force] [--fast]
//                    [--list] [overrides...]
//
// Writes DIR/session.yaml, DIR/color/NNN.png, DIR/depth/NNN.png and
// DIR/ground_truth.yaml. With --fast nothing is rendered: DIR gets
// observations.yaml (the observation-level mode) and ground_truth.yaml.
// With --format rosbag, --output is FILE.bag: the session as a ROS 1 bag
// in the documented topics, with FILE.plan.yaml and
// FILE.ground_truth.yaml beside it (docs/recording.md; a stereo camera,
// e.g. --scenario endoscope-ecm, as a left/right pair with a camera_info
// per eye on the dVRK video topics). With --format
// rosbag2, --output is FILE.db3, FILE.mcap or a bag folder (--storage
// sqlite3|mcap), with the plan and ground truth beside it the same way.
// Scenarios and overrides: docs/simulator.md. Exit codes: docs/tools.md
// (0 ok, 2 usage or refused output, 3 invalid scenario, 1 internal error),
// via RunToolMain.
#include <gflags/gflags.h>

#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <string>

#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/output_folder.h"
#include "touchcal/simulator.h"
#include "touchcal/tool_main.h"
#ifdef TOUCHCAL_HAVE_ROS
#include "touchcal/ros_bag.h"
#endif
#ifdef TOUCHCAL_HAVE_ROSBAG2
#include "touchcal/rosbag2.h"
#endif

// The flag's help names every built-in scenario (what --list prints).
static const std::string kScenarioHelp = [] {
  std::string names;
  for (const std::string& n : touchcal::BuiltinScenarioNames())
    names += (names.empty() ? "" : ", ") + n;
  return "built-in scenario (" + names +
         "; --list prints them) or a "
         "scenario YAML file";
}();
DEFINE_string(scenario, "", kScenarioHelp.c_str());
DEFINE_uint64(seed, 1, "random seed; the same seed gives identical files");
DEFINE_string(output, "", "output folder");
DEFINE_bool(force, false,
            "replace an existing session folder (one that touchcal wrote)");
DEFINE_bool(fast, false,
            "observation-level mode: no images, writes observations.yaml");
DEFINE_bool(list, false, "list the built-in scenarios and exit");
DEFINE_string(format, "session",
              "session (a session folder) or rosbag (--output FILE.bag, "
              "with FILE.plan.yaml and FILE.ground_truth.yaml beside it) or "
              "rosbag2 (--output FILE.db3, FILE.mcap or a bag folder)");
DEFINE_string(storage, "sqlite3",
              "rosbag2 with a folder --output: sqlite3 (.db3) or mcap");
DEFINE_string(compression, "",
              "rosbag2, MCAP: chunk compression, '' (none), zstd or lz4");
DEFINE_string(
    pose_type, "mixed",
    "rosbag, rosbag2: arm messages PoseStamped (pose), TransformStamped "
    "(transform) or mixed (alternating by arm)");
// Overrides of the scenario (applied after it is loaded).
DEFINE_string(name, "", "session name");
DEFINE_double(touch_noise, -1,
              "every arm: actual touch noise, 1-sigma per axis (m); also the "
              "declared touch_sigma unless --touch_sigma is given");
DEFINE_double(touch_sigma, -1, "every arm: declared touch_sigma (m)");
DEFINE_int32(samples_per_touch, 0, "every arm: readings per contact");
DEFINE_int32(outliers, -1, "mis-touches of --outlier_arm");
DEFINE_string(outlier_arm, "", "arm of --outliers (default: the first arm)");
DEFINE_double(outlier_size, -1, "mis-touch displacement (m)");
DEFINE_int32(num_views, 0, "number of views");
DEFINE_string(correlated_depth, "",
              "true/false: the spatially correlated depth error field");
DEFINE_double(corner_noise_px, -1, "fast mode: corner noise (px)");
DEFINE_double(image_noise, -1, "colour noise, grey levels 1-sigma");
DEFINE_double(blur_sigma_px, -1, "optical blur (px)");
DEFINE_double(depth_scale, -1, "depth unit (m per unit)");
DEFINE_double(depth_hole_fraction, -1, "fraction of depth pixels lost");
DEFINE_string(distortion, "", "k1,k2,p1,p2,k3 of the colour camera");
DEFINE_int32(fast_depth_points, 0, "fast mode: depth points per view");
DEFINE_int32(supersample, 0, "anti-aliasing factor");

namespace {

using namespace touchcal;

bool Given(const char* flag) {
  return !gflags::GetCommandLineFlagInfoOrDie(flag).is_default;
}

// Scenario overrides from the command line; bad values are usage errors.
void ApplyFlags(Scenario* s) {
  auto usage = [](const std::string& msg) { throw UsageError(msg); };
  if (Given("name")) s->name = FLAGS_name;
  if (Given("touch_noise")) {
    if (FLAGS_touch_noise < 0) usage("--touch_noise: expected >= 0 (m)");
    for (SimArm& a : s->arms) {
      a.touch_noise = FLAGS_touch_noise;
      if (FLAGS_touch_noise > 0) a.touch_sigma = FLAGS_touch_noise;
    }
  }
  if (Given("touch_sigma"))
    for (SimArm& a : s->arms) a.touch_sigma = FLAGS_touch_sigma;
  if (Given("samples_per_touch"))
    for (SimArm& a : s->arms) a.samples_per_touch = FLAGS_samples_per_touch;
  if (Given("outlier_arm") && !Given("outliers") && !Given("outlier_size")) {
    usage(
        "--outlier_arm names the arm of --outliers / --outlier_size; give "
        "one of them too");
  }
  if (Given("outliers") || Given("outlier_size")) {
    if (s->arms.empty()) usage("--outliers: the scenario has no arms");
    SimArm* arm = &s->arms.front();
    if (Given("outlier_arm")) {
      arm = nullptr;
      for (SimArm& a : s->arms)
        if (a.name == FLAGS_outlier_arm) arm = &a;
      if (!arm) {
        std::string names;
        for (const SimArm& a : s->arms) names += " " + a.name;
        usage("--outlier_arm: no arm named '" + FLAGS_outlier_arm +
              "'; the scenario's arms:" + names);
      }
    }
    if (Given("outliers")) arm->outliers = FLAGS_outliers;
    if (Given("outlier_size")) arm->outlier_size = FLAGS_outlier_size;
  }
  if (Given("num_views")) s->num_views = FLAGS_num_views;
  if (Given("correlated_depth")) {
    if (FLAGS_correlated_depth == "true") {
      s->correlated_depth = true;
    } else if (FLAGS_correlated_depth == "false") {
      s->correlated_depth = false;
    } else {
      usage("--correlated_depth: expected true or false");
    }
  }
  if (Given("corner_noise_px")) s->corner_noise_px = FLAGS_corner_noise_px;
  if (Given("image_noise")) s->image_noise = FLAGS_image_noise;
  if (Given("blur_sigma_px")) s->blur_sigma_px = FLAGS_blur_sigma_px;
  if (Given("depth_scale")) s->camera.depth.scale = FLAGS_depth_scale;
  if (Given("depth_hole_fraction"))
    s->depth_hole_fraction = FLAGS_depth_hole_fraction;
  if (Given("fast_depth_points"))
    s->fast_depth_points = FLAGS_fast_depth_points;
  if (Given("supersample")) s->supersample = FLAGS_supersample;
  if (Given("distortion")) {
    std::stringstream in(FLAGS_distortion);
    std::string item;
    size_t i = 0;
    while (std::getline(in, item, ',')) {
      if (i >= 5) usage("--distortion: expected 5 numbers k1,k2,p1,p2,k3");
      try {
        size_t used = 0;
        s->camera.color.distortion[i] = std::stod(item, &used);
        if (used != item.size()) throw std::invalid_argument(item);
      } catch (const std::exception&) {
        usage("--distortion: '" + item + "' is not a number");
      }
      ++i;
    }
    if (i != 5) usage("--distortion: expected 5 numbers k1,k2,p1,p2,k3");
  }
  ValidateScenario(*s, "command line");
}

// An output folder that is not empty needs --force; checked before the
// (slow) simulation so that a refused run costs nothing.
void CheckOutputFolder(const std::filesystem::path& out) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec) &&
      !std::filesystem::is_directory(out, ec)) {
    throw OutputError("'" + out.string() +
                      "': exists and is not a folder; --output names the "
                      "folder to write the session into");
  }
  // The session folder may be new, its parent may not (a mistyped path is
  // refused, not created).
  CheckOutputFolderExists(out.filename().empty() ? out.parent_path() : out);
  if (std::filesystem::is_directory(out, ec) &&
      !std::filesystem::is_empty(out, ec)) {
    if (!FLAGS_force) {
      throw OutputError("output folder '" + out.string() +
                        "' is not empty; it was left untouched. Choose "
                        "another folder or use --force");
    }
    // --force replaces the whole folder: only one that touchcal wrote.
    if (!FLAGS_fast) CheckReplaceableOutputFolder(out);
  }
}

// The files --format rosbag writes: FILE.bag, FILE.plan.yaml,
// FILE.ground_truth.yaml.
std::filesystem::path Beside(const std::filesystem::path& bag,
                             const std::string& suffix) {
  std::filesystem::path p = bag;
  p.replace_extension();
  return p.string() + suffix;
}

Scenario LoadScenarioWithFlags();

int WriteBag(const std::filesystem::path& bag) {
#ifndef TOUCHCAL_HAVE_ROS
  (void)bag;
  throw UsageError(
      "--format rosbag: this touchcal was built without ROS 1 "
      "(install it with scripts/install-deps and rebuild)");
#else
  if (bag.extension() != ".bag")
    throw UsageError("--format rosbag: --output must name a FILE.bag");
  const auto plan = Beside(bag, ".plan.yaml");
  const auto truth = Beside(bag, ".ground_truth.yaml");
  for (const auto& f : {bag, plan, truth}) {
    CheckRegularFileOrAbsent(f);
    std::error_code ec;
    if (std::filesystem::exists(f, ec) && !FLAGS_force)
      throw OutputError("'" + f.string() +
                        "' exists; choose another --output or use --force");
  }
  const Scenario scenario = LoadScenarioWithFlags();
  std::mt19937 rng(static_cast<std::mt19937::result_type>(FLAGS_seed));
  const SimulatedSession sim = SimulateSession(scenario, rng);
  BagWriteOptions options;
  options.pose_type = FLAGS_pose_type;
  if (options.pose_type != "pose" && options.pose_type != "transform" &&
      options.pose_type != "mixed")
    throw UsageError("--pose_type: '" + FLAGS_pose_type +
                     "': expected pose, transform or mixed");
  WriteFileAtomic(truth, GroundTruthToYaml(sim.truth), true);
  if (sim.session.camera && sim.session.camera->IsStereo())
    WriteStereoSessionBag(sim.session, sim.color, sim.right, bag, plan,
                          options);
  else
    WriteSessionBag(sim.session, sim.color, sim.depth, bag, plan, options);
  std::cerr << "simulate-session: " << scenario.name << " (seed " << FLAGS_seed
            << "): " << sim.session.views.size() << " views, "
            << sim.session.arms.size() << " arms -> " << bag.string() << ", "
            << plan.string() << ", " << truth.string() << "\n";
  return kExitOk;
#endif
}

int WriteBag2(const std::filesystem::path& bag) {
#ifndef TOUCHCAL_HAVE_ROSBAG2
  (void)bag;
  throw UsageError(
      "--format rosbag2: this touchcal was built without SQLite "
      "3, zstd and lz4 (install them with scripts/install-deps "
      "and rebuild)");
#else
  Rosbag2WriteOptions options;
  options.storage = FLAGS_storage;
  options.compression = FLAGS_compression;
  options.pose_type = FLAGS_pose_type;
  if (options.storage != "sqlite3" && options.storage != "mcap")
    throw UsageError("--storage: '" + FLAGS_storage +
                     "': expected sqlite3 or mcap");
  if (!options.compression.empty() && options.compression != "zstd" &&
      options.compression != "lz4")
    throw UsageError("--compression: '" + FLAGS_compression +
                     "': expected zstd or lz4 (or empty)");
  if (options.pose_type != "pose" && options.pose_type != "transform" &&
      options.pose_type != "mixed")
    throw UsageError("--pose_type: '" + FLAGS_pose_type +
                     "': expected pose, transform or mixed");
  const auto plan = Beside(bag, ".plan.yaml");
  const auto truth = Beside(bag, ".ground_truth.yaml");
  std::error_code ec;
  if (std::filesystem::exists(bag, ec) && !FLAGS_force)
    throw OutputError("'" + bag.string() +
                      "' exists; choose another --output or use --force");
  if (std::filesystem::is_directory(bag, ec) &&
      !std::filesystem::exists(bag / "metadata.yaml", ec))
    throw OutputError("'" + bag.string() +
                      "' is a folder but not a rosbag2 bag; it was left "
                      "untouched");
  for (const auto& f : {plan, truth}) {
    CheckRegularFileOrAbsent(f);
    if (std::filesystem::exists(f, ec) && !FLAGS_force)
      throw OutputError("'" + f.string() +
                        "' exists; choose another --output or use --force");
  }
  const Scenario scenario = LoadScenarioWithFlags();
  std::mt19937 rng(static_cast<std::mt19937::result_type>(FLAGS_seed));
  const SimulatedSession sim = SimulateSession(scenario, rng);
  WriteFileAtomic(truth, GroundTruthToYaml(sim.truth), true);
  if (sim.session.camera && sim.session.camera->IsStereo())
    WriteStereoRosbag2(sim.session, sim.color, sim.right, bag, plan, options);
  else
    WriteRosbag2(sim.session, sim.color, sim.depth, bag, plan, options);
  std::cerr << "simulate-session: " << scenario.name << " (seed " << FLAGS_seed
            << "): " << sim.session.views.size() << " views, "
            << sim.session.arms.size() << " arms -> " << bag.string() << ", "
            << plan.string() << ", " << truth.string() << "\n";
  return kExitOk;
#endif
}

Scenario LoadScenarioWithFlags() {
  Scenario scenario = ResolveScenario(FLAGS_scenario);
  ApplyFlags(&scenario);
  // Valid but implausible values: most likely a unit mistake.
  for (const std::string& w : ScenarioWarnings(scenario, FLAGS_scenario)) {
    std::cerr << "simulate-session: warning: " << w << "\n";
  }
  // The bag writers know one camera (a stereo pair included): further
  // cameras are refused rather than silently dropped.
  if (FLAGS_format != "session" && !scenario.more_cameras.empty())
    throw UsageError("--format " + FLAGS_format + ": scenario '" +
                     scenario.name + "' has " +
                     std::to_string(scenario.more_cameras.size()) +
                     " extra camera(s) (more_cameras), which bags do not hold "
                     "yet (one camera or one stereo pair only); use --format "
                     "session");
  return scenario;
}

int Run(int argc, char** argv) {
  ParseToolFlags(
      "simulate-session --scenario NAME|FILE --seed N --output DIR|FILE "
      "[--format session|rosbag|rosbag2] [--force] [--fast] [--list]",
      &argc, &argv);
  if (FLAGS_list) {
    for (const std::string& n : BuiltinScenarioNames()) std::cout << n << "\n";
    return kExitOk;
  }
  if (FLAGS_scenario.empty()) {
    throw UsageError(
        "--scenario is required: a built-in name (--list) or a "
        "scenario YAML file");
  }
  if (FLAGS_output.empty()) {
    throw UsageError("--output is required: the folder to write into");
  }
  if (FLAGS_format != "session" && FLAGS_format != "rosbag" &&
      FLAGS_format != "rosbag2")
    throw UsageError("--format: '" + FLAGS_format +
                     "': expected session, rosbag or rosbag2");
  if (FLAGS_format != "session" && FLAGS_fast)
    throw UsageError("--format " + FLAGS_format +
                     " renders images; it cannot be --fast");
  const std::filesystem::path out = FLAGS_output;
  if (FLAGS_format == "rosbag") return WriteBag(out);
  if (FLAGS_format == "rosbag2") return WriteBag2(out);
  CheckOutputFolder(out);
  const Scenario scenario = LoadScenarioWithFlags();
  std::mt19937 rng(static_cast<std::mt19937::result_type>(FLAGS_seed));
  if (FLAGS_fast) {
    SimTruth truth;
    const Observations obs = SimulateObservations(scenario, rng, &truth);
    std::error_code ec;
    std::filesystem::create_directory(out, ec);  // its parent exists
    if (ec) {
      throw OutputError("'" + out.string() +
                        "': cannot create the folder: " + ec.message());
    }
    WriteFileAtomic(out / "observations.yaml", ObservationsToYaml(obs), true);
    WriteFileAtomic(out / "ground_truth.yaml", GroundTruthToYaml(truth), true);
    std::cerr << "simulate-session: " << scenario.name << " (seed "
              << FLAGS_seed << ", fast): " << obs.views.size() << " views, "
              << obs.arms.size() << " arms -> " << out.string() << "\n";
    return kExitOk;
  }
  const SimulatedSession sim = SimulateSession(scenario, rng);
  // Images first, session.yaml last: a folder with a session.yaml is
  // complete (WriteSimulatedSession).
  WriteSimulatedSession(sim, out, FLAGS_force);
  std::cerr << "simulate-session: " << scenario.name << " (seed " << FLAGS_seed
            << "): " << sim.session.views.size() << " views, "
            << sim.session.arms.size() << " arms -> " << out.string() << "\n";
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("simulate-session",
                               [&] { return Run(argc, argv); });
}
