// import-session: a hand-eye recording of another tool -> a touchcal
// session folder (docs/importers.md).
//
//   import-session --format visp|industrial-calibration|csv --input DIR
//                  --mount camera-on-arm|target-on-arm --output SESSION_DIR
//                  [--arm NAME] [--force] [--name NAME] [--target SPEC|FILE]
//                  [--intrinsics FILE] [--tag_id ID]
//                  [--poses FILE.csv] [--images DIR] [--match auto|name|order]
//                  [--allow-outside-input]
//   import-session --format moveit|easy-handeye --input FILE
//                  --mount camera-on-arm|target-on-arm --output SESSION_DIR
//                  [--arm NAME] [--target_pose_sigma_mm X
//                  --target_pose_sigma_deg Y] (docs/pose-pairs.md)
//   import-session --format rosbag --input FILE.bag --plan PLAN.yaml
//                  --output SESSION_DIR [--views N] [--name NAME] [--force]
//                  [--stereo] [--color_topic T] [--camera_info_topic T]
//                  [--right_topic T] [--right_camera_info_topic T]
//                  (docs/recording.md)
//   import-session --format rosbag2 --input BAG_DIR|FILE.db3|FILE.mcap
//                  --plan PLAN.yaml --output SESSION_DIR [--views N]
//                  [--name NAME] [--force] [--stereo] [--color_topic T]
//                  [--camera_info_topic T] [--right_topic T]
//                  [--right_camera_info_topic T]   (ROS 2, docs/recording.md)
//
// Exit codes: docs/tools.md (0 ok, 2 usage or refused output, 3 invalid
// input, 1 internal error), via RunToolMain.
#include <gflags/gflags.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/importers.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"
#ifdef TOUCHCAL_HAVE_ROS
#include "touchcal/ros_bag.h"
#endif
#ifdef TOUCHCAL_HAVE_ROSBAG2
#include "touchcal/rosbag2.h"
#endif

DEFINE_string(format, "",
              "layout of the input: visp, industrial-calibration, csv, "
              "rosbag (a ROS 1 bag with --plan; docs/recording.md), "
              "rosbag2 (a ROS 2 bag folder, .db3 or .mcap with --plan), "
              "moveit, easy-handeye (pose pairs; docs/pose-pairs.md)");
DEFINE_double(target_pose_sigma_mm, 0,
              "moveit, easy-handeye: the detector's 1-sigma per axis of a "
              "target pose translation (mm; 0 = estimate it)");
DEFINE_double(target_pose_sigma_deg, 0,
              "moveit, easy-handeye: the detector's 1-sigma per axis of a "
              "target pose rotation (deg; 0 = estimate it)");
DEFINE_string(plan, "",
              "rosbag: the touchcal-plan/1 file (board, arms and their dots "
              "in touch order, camera mount, topics)");
DEFINE_bool(stereo, false,
            "rosbag, rosbag2: a stereo pair without depth, with the dVRK video "
            "pipeline's topics (/jhu_daVinci/left/image_raw + camera_info and "
            "the right equivalents); the --*_topic flags override them");
DEFINE_string(
    color_topic, "",
    "rosbag, rosbag2: the (left) colour image topic (default: the plan's)");
DEFINE_string(
    camera_info_topic, "",
    "rosbag, rosbag2: the (left) camera_info topic (default: the plan's)");
DEFINE_string(right_topic, "",
              "rosbag, rosbag2: the right eye's image topic of a stereo pair");
DEFINE_string(
    right_camera_info_topic, "",
    "rosbag, rosbag2: the right eye's camera_info topic of a stereo pair");
DEFINE_int32(views, 3,
             "rosbag, fixed camera, no view-pedal press in the bag: the "
             "number of colour/depth pairs to take, evenly spread");
DEFINE_string(input, "",
              "the recording's folder (industrial-calibration: "
              "the folder of cal_data.yaml, or the file)");
DEFINE_string(mount, "",
              "camera-on-arm (camera on the robot's tip, fixed target) or "
              "target-on-arm (target on the tip, fixed camera); "
              "industrial-calibration: default from static_camera");
DEFINE_string(output, "", "the session folder to create");
DEFINE_string(arm, "arm", "name of the robot in the session");
DEFINE_bool(force, false, "replace an existing session folder");
DEFINE_string(name, "", "session name (default: the input folder's name)");
DEFINE_string(target, "",
              "target spec (chessboard:9x6:0.0236, charuco:5x7:0.036:0.018:"
              "DICT_6X6_250, aruco-grid:4x3:0.0256:0.0066:DICT_4X4_250, "
              "marker:DICT_APRILTAG_36h11:auto:0.048) or a target YAML file; "
              "overrides the layout's own description");
DEFINE_string(intrinsics, "",
              "visp: the camera XML file; csv: a YAML file {width, height, "
              "fx, fy, cx, cy, distortion} (default DIR/intrinsics.yaml)");
DEFINE_int32(tag_id, -1,
             "marker id when the layout names a tag family but no id "
             "(default: the one id the images show)");
DEFINE_string(poses, "", "csv: the pose table (default DIR/poses.csv)");
DEFINE_string(images, "",
              "csv: the image folder (default DIR/images, else DIR)");
DEFINE_string(match, "auto",
              "csv: pair rows with images by the t in their names (name), "
              "in sorted order (order), or name if every row matches one "
              "image and order if none does (auto)");
DEFINE_bool(quiet, false, "no summary on stderr");
DEFINE_bool(allow_outside_input, false,
            "read files that the recording names or links to outside "
            "--input (absolute paths, '..', symbolic links); refused "
            "otherwise (also spelled --allow-outside-input)");

namespace {

using namespace touchcal;

// gflags spells flags with '_'; --allow-outside-input (and its --no form)
// is accepted as written in the issue and the docs. The rewritten
// arguments live as long as the process.
void AcceptDashedFlagNames(int argc, char** argv) {
  static std::vector<std::string> rewritten;
  rewritten.reserve(static_cast<size_t>(argc));
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--") break;
    for (const char* dashed :
         {"--allow-outside-input", "-allow-outside-input",
          "--noallow-outside-input", "-noallow-outside-input"}) {
      const std::string d = dashed;
      if (arg.compare(0, d.size(), d) == 0 &&
          (arg.size() == d.size() || arg[d.size()] == '=')) {
        std::string name = d;
        std::replace(name.begin() + 2, name.end(), '-', '_');
        rewritten.push_back(name + arg.substr(d.size()));
        argv[i] = rewritten.back().data();
        break;
      }
    }
  }
}

// --stereo and the topic flags over the plan's topics; the result is checked
// as a plan file would be (ROS names, both right topics or neither).
void ApplyTopicFlags(Plan* plan) {
  if (!FLAGS_stereo && FLAGS_color_topic.empty() &&
      FLAGS_camera_info_topic.empty() && FLAGS_right_topic.empty() &&
      FLAGS_right_camera_info_topic.empty())
    return;  // the plan as written
  PlanTopics& t = plan->topics;
  if (FLAGS_stereo) t.UseDvrkStereo();
  if (!FLAGS_color_topic.empty()) t.color = FLAGS_color_topic;
  if (!FLAGS_camera_info_topic.empty()) t.camera_info = FLAGS_camera_info_topic;
  if (!FLAGS_right_topic.empty()) t.right = FLAGS_right_topic;
  if (!FLAGS_right_camera_info_topic.empty())
    t.right_camera_info = FLAGS_right_camera_info_topic;
  if (t.right.empty() != t.right_camera_info.empty())
    throw UsageError(
        "--right_topic and --right_camera_info_topic: a stereo pair needs "
        "both (or --stereo for the dVRK defaults)");
  if (t.IsStereo()) t.depth.clear();  // a stereo pair records no depth
  try {
    *plan = PlanFromYaml(PlanToYaml(*plan), "the plan with the topic flags");
  } catch (const InputError& e) {
    throw UsageError(std::string("a topic flag: ") + e.what());
  }
}

// --format rosbag (ROS 1) and rosbag2 (a ROS 2 bag folder, .db3 or .mcap):
// a bag + its plan -> a session with touches, views and depth (or the right
// eye of a stereo pair), by the same rules (docs/recording.md).
int RunBagImport() {
  const bool ros2 = FLAGS_format == "rosbag2";
  if (FLAGS_plan.empty())
    throw UsageError("--format " + FLAGS_format +
                     " needs --plan PLAN.yaml (the board, the arms and "
                     "their dots in touch order: docs/recording.md)");
  if (FLAGS_views < 1) throw UsageError("--views: expected 1 or more");
#ifndef TOUCHCAL_HAVE_ROS
  if (!ros2)
    throw UsageError(
        "--format rosbag: this touchcal was built without ROS 1 (install "
        "it with scripts/install-deps and rebuild)");
#endif
#ifndef TOUCHCAL_HAVE_ROSBAG2
  if (ros2)
    throw UsageError(
        "--format rosbag2: this touchcal was built without SQLite 3, zstd and "
        "lz4 (install them with scripts/install-deps and rebuild)");
#endif
  std::error_code ec;
  if (!std::filesystem::is_directory(FLAGS_output, ec)) {
    CheckToolOutput(FLAGS_output, /*session_dir=*/{}, FLAGS_force,
                    /*allow_in_session=*/false, {FLAGS_input, FLAGS_plan});
  }
  Plan plan = LoadPlan(FLAGS_plan);
  if (!FLAGS_name.empty()) plan.name = FLAGS_name;
  ApplyTopicFlags(&plan);
  AcquireOptions options;
  options.views = FLAGS_views;
  // Everything is read and checked before anything is written.
  AcquiredSession acquired;
#ifdef TOUCHCAL_HAVE_ROSBAG2
  if (ros2) acquired = ImportRosbag2(FLAGS_input, plan, options);
#endif
#ifdef TOUCHCAL_HAVE_ROS
  if (!ros2) acquired = ImportBag(FLAGS_input, plan, options);
#endif
  const Session session =
      WriteAcquiredSession(acquired, FLAGS_output, FLAGS_force);
  if (!FLAGS_quiet) {
    size_t touches = 0, readings = 0;
    for (const auto& a : session.arms)
      for (const auto& t : a.touches) {
        ++touches;
        readings += t.samples.size();
      }
    const Camera& c = *session.camera;
    std::cerr << "imported " << touches << " touches (" << readings
              << " readings) of " << session.arms.size() << " arms and "
              << session.views.size() << " views into " << FLAGS_output
              << "\n  camera " << c.color.width << "x" << c.color.height
              << ", fx " << c.color.fx << ", fy " << c.color.fy << ", cx "
              << c.color.cx << ", cy " << c.color.cy;
    if (c.IsStereo())
      std::cerr << ", stereo baseline " << c.right->Baseline() * 1000
                << " mm, no depth";
    else
      std::cerr << ", depth scale " << c.depth.scale << " m";
    std::cerr << "; mount " << c.mount << "\n";
    for (const std::string& n : acquired.notes) std::cerr << "  " << n << "\n";
  }
  return kExitOk;
}

// --format moveit | easy-handeye: pose pairs -> a session without images.
int RunPosePairs() {
  if (FLAGS_mount.empty())
    throw UsageError("--mount is required for --format " + FLAGS_format +
                     ": camera-on-arm (eye-in-hand) or target-on-arm "
                     "(eye-to-hand)");
  if ((FLAGS_target_pose_sigma_mm > 0) != (FLAGS_target_pose_sigma_deg > 0) ||
      FLAGS_target_pose_sigma_mm < 0 || FLAGS_target_pose_sigma_deg < 0)
    throw UsageError(
        "--target_pose_sigma_mm and --target_pose_sigma_deg go together (both "
        "positive), or neither (the noise is then estimated)");
  std::error_code ec;
  if (!std::filesystem::is_directory(FLAGS_output, ec))
    CheckToolOutput(FLAGS_output, /*session_dir=*/{}, FLAGS_force,
                    /*allow_in_session=*/false, {FLAGS_input});
  PosePairImportOptions options;
  options.mount = FLAGS_mount;
  options.arm = FLAGS_arm;
  options.name = FLAGS_name;
  if (FLAGS_target_pose_sigma_mm > 0)
    options.target_pose_sigma =
        PoseSigma{FLAGS_target_pose_sigma_mm * 1e-3,
                  FLAGS_target_pose_sigma_deg * M_PI / 180};
  AcquiredSession a;
  a.session = FLAGS_format == "moveit"
                  ? ReadMoveItSamples(FLAGS_input, options)
                  : ReadEasyHandeyeSamples(FLAGS_input, options);
  const Session session = WriteAcquiredSession(a, FLAGS_output, FLAGS_force);
  if (!FLAGS_quiet)
    std::cerr << "imported " << session.views.size() << " pose pairs into "
              << FLAGS_output << " (" << FLAGS_mount << ", arm " << FLAGS_arm
              << ")\n";
  return kExitOk;
}

int Run(int argc, char** argv) {
  AcceptDashedFlagNames(argc, argv);
  ParseToolFlags(
      "import-session --format visp|industrial-calibration|csv --input DIR "
      "--mount camera-on-arm|target-on-arm --output SESSION_DIR [--arm NAME] "
      "[--force]\n  import-session --format rosbag --input FILE.bag --plan "
      "PLAN.yaml --output SESSION_DIR [--views N]\n  import-session --format "
      "rosbag2 --input BAG_DIR|FILE.db3|FILE.mcap --plan PLAN.yaml --output "
      "SESSION_DIR [--views N]",
      &argc, &argv);
  if (FLAGS_format.empty() || FLAGS_input.empty() || FLAGS_output.empty()) {
    throw UsageError(
        "--format, --input and --output are required: import-session "
        "--format visp|industrial-calibration|csv --input DIR --mount "
        "camera-on-arm|target-on-arm --output SESSION_DIR");
  }
  if (FLAGS_format == "rosbag" || FLAGS_format == "rosbag2")
    return RunBagImport();
  const bool pose_pairs =
      FLAGS_format == "moveit" || FLAGS_format == "easy-handeye";
  if (FLAGS_format != "visp" && FLAGS_format != "industrial-calibration" &&
      FLAGS_format != "csv" && !pose_pairs) {
    throw UsageError("--format: '" + FLAGS_format +
                     "' is not a layout; expected visp, "
                     "industrial-calibration, csv, rosbag, rosbag2, moveit "
                     "or easy-handeye");
  }
  if (!FLAGS_mount.empty() && FLAGS_mount != "camera-on-arm" &&
      FLAGS_mount != "target-on-arm") {
    throw UsageError("--mount: '" + FLAGS_mount +
                     "' is not a mount; expected camera-on-arm or "
                     "target-on-arm");
  }
  if (FLAGS_mount.empty() && FLAGS_format != "industrial-calibration") {
    throw UsageError("--mount is required for --format " + FLAGS_format +
                     ": camera-on-arm (eye-in-hand) or target-on-arm "
                     "(eye-to-hand)");
  }
  if (FLAGS_match != "auto" && FLAGS_match != "name" &&
      FLAGS_match != "order") {
    throw UsageError("--match: '" + FLAGS_match +
                     "' is not a rule; expected auto, name or order");
  }
  // Bad names are bad option values (usage, exit 2), as ImportSession
  // and the session format would refuse them.
  if (FLAGS_arm.empty()) {
    throw UsageError("--arm: is empty; name the robot, e.g. --arm PSM1");
  }
  if (FLAGS_arm == "board" || FLAGS_arm == "camera" || FLAGS_arm == "fixed") {
    throw UsageError("--arm: '" + FLAGS_arm +
                     "' is reserved (a frame or the camera mount); name the "
                     "robot, e.g. --arm PSM1");
  }
  if (FLAGS_tag_id < -1) {
    throw UsageError("--tag_id: expected a marker id (0 or more)");
  }
  if (pose_pairs) return RunPosePairs();
  ImportOptions options;
  options.format = FLAGS_format;
  options.input = FLAGS_input;
  options.mount = FLAGS_mount;
  options.arm = FLAGS_arm;
  options.name = FLAGS_name;
  options.target = FLAGS_target;
  options.intrinsics = FLAGS_intrinsics;
  if (FLAGS_tag_id >= 0) options.tag_id = FLAGS_tag_id;
  options.poses = FLAGS_poses;
  options.images = FLAGS_images;
  options.match = FLAGS_match;
  options.allow_outside_input = FLAGS_allow_outside_input;
  // The output is a folder. When nothing is there yet, or a file is, the
  // shared output check applies as for every tool (empty path, an existing
  // file without --force, the input itself); an existing folder is left to
  // ImportSession, which replaces only a touchcal session folder and only
  // with --force. ImportSession also refuses an output inside the input
  // (or containing it), all before it reads anything.
  std::error_code ec;
  if (!std::filesystem::is_directory(FLAGS_output, ec)) {
    CheckToolOutput(FLAGS_output, /*session_dir=*/{}, FLAGS_force,
                    /*allow_in_session=*/false, {FLAGS_input});
  }
  std::vector<std::string> notes;
  const Session session =
      ImportSession(options, FLAGS_output, FLAGS_force, &notes);
  if (!FLAGS_quiet) {
    const Camera& c = *session.camera;
    std::cerr << "imported " << session.views.size() << " views into "
              << FLAGS_output << "\n"
              << "  camera " << c.color.width << "x" << c.color.height
              << ", fx " << c.color.fx << ", fy " << c.color.fy << ", cx "
              << c.color.cx << ", cy " << c.color.cy << "; camera mount "
              << c.mount << ", board mount " << session.board.mount << "\n";
    const Target& t = session.board.target;
    auto mm = [](double m) {
      std::ostringstream s;
      s << m * 1000 << " mm";
      return s.str();
    };
    if (t.IsMarker()) {
      std::cerr << "  target: marker " << session.board.marker.dictionary
                << " id " << session.board.marker.id << ", "
                << mm(session.board.marker.size) << "\n";
    } else {
      std::cerr << "  target: " << t.type << " " << t.nx << "x" << t.ny;
      if (t.square > 0) std::cerr << ", square " << mm(t.square);
      if (t.marker > 0) std::cerr << ", marker " << mm(t.marker);
      if (t.separation > 0) std::cerr << ", gap " << mm(t.separation);
      if (!t.dictionary.empty()) std::cerr << ", " << t.dictionary;
      std::cerr << "\n";
    }
    for (const std::string& n : notes) std::cerr << "  " << n << "\n";
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("import-session",
                               [&] { return Run(argc, argv); });
}
