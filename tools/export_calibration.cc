// export-calibration: one transform of a calibration file as a dVRK console
// base-frame block, a dVRK Fixed SUJ file, a ROS static transform launch
// file, a URDF robot with one fixed joint or a xacro macro
// (docs/exports.md).
//
//   export-calibration --calibration FILE --format dvrk-json|suj-fixed|
//                      dvrk-ecm-tooltip|ros-launch|ros2-launch|urdf|urdf-xacro
//                      [--output FILE [--force]]
//                      [--parent FRAME --child FRAME]
//                      [--parent_name NAME] [--child_name NAME]
//                      [--dvrk_keys console|system] [--node_name NAME]
//                      [--robot_name NAME]
//                      [--current_tooltip_offset FILE.json] (dvrk-ecm-tooltip)
//
// Without --output the export goes to stdout. Exit codes: docs/tools.md
// (0 ok, 2 usage or refused output, 3 invalid input, 1 internal error), via
// RunToolMain.
#include <gflags/gflags.h>

#include <fstream>
#include <iostream>
#include <sstream>
#include <utility>

#include "touchcal/calibration.h"
#include "touchcal/errors.h"
#include "touchcal/exports.h"
#include "touchcal/file_util.h"
#include "touchcal/limits.h"
#include "touchcal/tool_main.h"

DEFINE_string(calibration, "", "a touchcal-calibration/1 file");
DEFINE_string(format, "",
              "dvrk-json, suj-fixed (dVRK Fixed SUJ), dvrk-ecm-tooltip (the "
              "ECM tooltip-offset of an ECM-held camera), ros-launch (ROS 1), "
              "ros2-launch (ROS 2 launch XML), urdf or urdf-xacro");
DEFINE_string(output, "", "file to write (default: stdout)");
DEFINE_bool(force, false, "overwrite an existing output file");
DEFINE_string(parent, "",
              "parent frame of the exported T_parent_child (default: the "
              "calibration's only transform)");
DEFINE_string(child, "", "child frame of the exported T_parent_child");
DEFINE_string(parent_name, "",
              "name written for the parent frame (dvrk-json: the "
              "reference-frame); default: the frame's name");
DEFINE_string(child_name, "", "name written for the child frame");
DEFINE_string(dvrk_keys, "console",
              "dvrk-json key spelling: console (base-frame, reference-frame) "
              "or system (base_frame, reference_frame)");
DEFINE_string(node_name, "",
              "ROS node / URDF joint name (default <parent>_to_<child>)");
DEFINE_string(current_tooltip_offset, "",
              "dvrk-ecm-tooltip: a JSON file {\"tooltip-offset\": [[4x4]]} "
              "with the scope's tooltip-offset the ECM tip was recorded with "
              "(default: the identity)");
DEFINE_string(robot_name, "",
              "urdf: the <robot> name; urdf-xacro: the macro name (default "
              "touchcal_<parent>_to_<child>)");

namespace {

using namespace touchcal;

int Run(int argc, char** argv) {
  ParseToolFlags(
      "export-calibration --calibration FILE --format "
      "dvrk-json|suj-fixed|dvrk-ecm-tooltip|ros-launch|ros2-launch|urdf|"
      "urdf-xacro [--output FILE [--force]] [--parent P --child C]",
      &argc, &argv);
  // "-" is stdout, as no --output.
  if (IsStdoutOutput(FLAGS_output)) FLAGS_output.clear();
  if (FLAGS_calibration.empty() || FLAGS_format.empty()) {
    throw UsageError(
        "--calibration and --format are required: export-calibration "
        "--calibration FILE --format "
        "dvrk-json|suj-fixed|ros-launch|ros2-launch|urdf|urdf-xacro");
  }
  const bool suj = FLAGS_format == "suj-fixed";
  const bool tooltip = FLAGS_format == "dvrk-ecm-tooltip";
  if (FLAGS_format != "dvrk-json" && !suj && !tooltip &&
      FLAGS_format != "ros-launch" && FLAGS_format != "ros2-launch" &&
      FLAGS_format != "urdf" && FLAGS_format != "urdf-xacro") {
    throw UsageError("--format: '" + FLAGS_format +
                     "' is not an export; expected dvrk-json, suj-fixed, "
                     "dvrk-ecm-tooltip, ros-launch, ros2-launch, urdf or "
                     "urdf-xacro");
  }
  if (FLAGS_dvrk_keys != "console" && FLAGS_dvrk_keys != "system") {
    throw UsageError("--dvrk_keys: '" + FLAGS_dvrk_keys +
                     "': expected console or system");
  }
  if (!tooltip && !FLAGS_current_tooltip_offset.empty()) {
    throw UsageError(
        "--current_tooltip_offset goes with --format "
        "dvrk-ecm-tooltip");
  }
  // suj-fixed, dvrk-ecm-tooltip: --parent and --child are each optional.
  if (!suj && !tooltip && FLAGS_parent.empty() != FLAGS_child.empty()) {
    throw UsageError("give both --parent and --child, or neither");
  }
  // A bad name is a bad option value (usage, exit 2), found before reading.
  for (const auto& [flag, value] : {std::pair<const char*, const std::string&>{
                                        "parent_name", FLAGS_parent_name},
                                    {"child_name", FLAGS_child_name}}) {
    if (value.empty()) continue;  // default: the frame's own name
    const std::string problem = FrameNameProblem(value);
    if (!problem.empty()) {
      throw UsageError(std::string("--") + flag + ": " + problem);
    }
  }
  if (FLAGS_output.empty() && FLAGS_force) {
    throw UsageError("--force without --output: nothing to overwrite");
  }
  // Refuse a bad output before reading anything; never replace the input.
  if (!FLAGS_output.empty()) {
    CheckToolOutput(FLAGS_output, {}, FLAGS_force, false, {FLAGS_calibration});
  }
  ExportOptions options;
  options.format = FLAGS_format;
  options.parent = FLAGS_parent;
  options.child = FLAGS_child;
  options.parent_name = FLAGS_parent_name;
  options.child_name = FLAGS_child_name;
  options.dvrk_keys =
      FLAGS_dvrk_keys == "system" ? DvrkKeys::kSystem : DvrkKeys::kConsole;
  options.node_name = FLAGS_node_name;
  options.robot_name = FLAGS_robot_name;
  if (!FLAGS_current_tooltip_offset.empty()) {
    options.current_tooltip_offset = DvrkTooltipOffsetFromJson(
        limits::ReadTextFile(FLAGS_current_tooltip_offset,
                             "--current_tooltip_offset takes a JSON "
                             "file {\"tooltip-offset\": [[4x4]]}"),
        FLAGS_current_tooltip_offset);
  }
  const Calibration calibration = LoadCalibration(FLAGS_calibration);
  // Which transform: without --parent/--child the calibration must hold
  // exactly one; choosing is the command line's job (a usage error).
  if (!suj && !tooltip && FLAGS_parent.empty() &&
      calibration.transforms.size() != 1) {
    std::string pairs;
    for (const TransformEstimate& e : calibration.transforms)
      pairs += (pairs.empty() ? "" : ", ") + e.parent + " -> " + e.child;
    throw UsageError(FLAGS_calibration + " has " +
                     std::to_string(calibration.transforms.size()) +
                     " transforms (" + pairs +
                     "); choose one with --parent and --child");
  }
  std::vector<std::string> notes;
  const std::string text =
      ExportCalibration(calibration, options, FLAGS_calibration, &notes);
  for (const std::string& n : notes)
    std::cerr << "export-calibration: note: " << n << "\n";
  if (suj) {
    for (const std::string& arm : SujFixedPlaceholders(calibration, options)) {
      std::cerr << "export-calibration: note: " << arm
                << " is not exported; its measured_cp is the identity (the "
                   "Fixed SUJ needs all four arms)\n";
    }
  }
  if (FLAGS_output.empty()) {
    std::cout << text << std::flush;
    if (!std::cout) throw OutputError("cannot write to stdout");
  } else {
    WriteFileAtomic(FLAGS_output, text, FLAGS_force);
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  return touchcal::RunToolMain("export-calibration",
                               [&] { return Run(argc, argv); });
}
