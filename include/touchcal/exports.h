// Exports of a calibration for the people who use it (docs/exports.md):
// a dVRK console base-frame block (JSON), a ROS static transform launch
// snippet (ROS 1 or ROS 2 launch XML) and a URDF fixed joint. Each writer
// has a parser for the round trip.
//
// Every export carries one transform T_parent_child: it maps coordinates in
// the child frame into the parent frame, p_parent = T_parent_child p_child,
// i.e. it is the child's pose in the parent. Lengths are metres, angles
// radians, in every format.
//
// The camera-frame flip (dVRK only): touchcal's camera frame is OpenCV's
// optical frame (x right, y down, z forward). The dVRK follows Intuitive
// Surgical's convention for the camera (x left, y up, z forward, away from
// the viewer), as jhu-dvrk/dvrk_camera_registration's to_dvrk matrix does.
// The two differ by a rotation of pi about z:
//     p_dvrkcam = R_flip p_camera,   R_flip = diag(-1, -1, 1).
// A dVRK export whose parent is "camera" writes R_flip T_camera_child; one
// whose child is "camera" writes T_parent_camera R_flip. Chains that only
// pass through the camera are not flipped. ROS and URDF keep the optical
// frame (REP 103's *_optical_frame) and are never flipped.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/geometry.h"

namespace touchcal {

// A transform with its frame names, as written in an export.
struct NamedTransform {
  std::string parent;
  std::string child;
  Rigid3 T_parent_child;
};

// T_parent_child from a calibration: the stored transform, its inverse, or a
// chain of them (breadth-first through the transforms list). InputError
// naming file_for_errors when a frame is unknown or no chain joins them.
Rigid3 ResolveTransform(const Calibration& calibration,
                        const std::string& parent, const std::string& child,
                        const std::string& file_for_errors = "calibration");

// R_flip = diag(-1, -1, 1) as a transform: T_dvrkcam_camera (= its inverse).
Rigid3 DvrkCameraFlip();
// Applies the flip on the camera side(s) of T_parent_child (see above). The
// flip is its own inverse, so the same call undoes it.
Rigid3 ApplyDvrkCameraFlip(const Rigid3& T_parent_child, bool parent_is_camera,
                           bool child_is_camera);

// ----- dVRK console JSON
// ------------------------------------------------------

// Key spelling: "console" writes "base-frame" / "reference-frame" (console
// JSON files of dVRK 1.6 and later, and dvrk_camera_registration's output);
// "system" writes "base_frame" / "reference_frame" (the newer console and
// system.json schemas of sawIntuitiveResearchKit). Parsing accepts both.
enum class DvrkKeys { kConsole, kSystem };

struct DvrkBaseFrame {
  std::string reference_frame;  // the frame the arm's base is given in
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // T_ref_base
};

// {"base-frame": {"reference-frame": "...", "transform": [[4x4 row-major]]}}
// with metres; numbers written so that they read back exactly.
std::string DvrkBaseFrameToJson(const DvrkBaseFrame& frame,
                                DvrkKeys keys = DvrkKeys::kConsole);
// Parses a whole JSON object holding the block, or the bare
// "base-frame": {...} member as copy-pasted into a console file; // and /* */
// comments (allowed by the dVRK's JSON reader) are skipped. The rotation
// must be orthonormal within 1e-6 and the last row [0, 0, 0, 1].
DvrkBaseFrame DvrkBaseFrameFromJson(
    const std::string& text, const std::string& file_for_errors = "dvrk.json");

// ----- ROS static transform publisher ----------------------------------------

enum class RosVersion { kRos1, kRos2 };

// ROS 1: <node pkg="tf2_ros" type="static_transform_publisher" name=".."
//   args="x y z qx qy qz qw parent child"/> in a <launch> element.
// ROS 2 (launch XML): <node pkg="tf2_ros" exec="static_transform_publisher"
//   name=".." args="--x .. --y .. --z .. --qx .. --qy .. --qz .. --qw ..
//   --frame-id parent --child-frame-id child"/>.
// Both publish T_parent_child: the child's pose in the parent.
std::string RosStaticTransformLaunch(const NamedTransform& transform,
                                     RosVersion version,
                                     const std::string& node_name = "");
// Parses the first static_transform_publisher node of a launch file (ROS 1
// positional args with a quaternion or yaw pitch roll, and an optional
// period; ROS 2 named or positional args).
NamedTransform ParseRosStaticTransformLaunch(
    const std::string& text,
    const std::string& file_for_errors = "static_transform.launch");

// ----- URDF
// -------------------------------------------------------------------

// <joint name=".." type="fixed"><parent link=".."/><child link=".."/>
//   <origin xyz="x y z" rpy="roll pitch yaw"/></joint>: the child link's
// frame in the parent link's, rpy fixed-axis (R = Rz(yaw) Ry(pitch) Rx(roll)).
std::string UrdfFixedJoint(const NamedTransform& transform,
                           const std::string& joint_name = "");
// A complete URDF (what `check_urdf` accepts): an XML declaration and
// <robot name="robot_name"> holding <link name="parent"/>, <link
// name="child"/> and the UrdfFixedJoint above. The parent link is the tree's
// root. Default robot name: "touchcal_<parent>_to_<child>" (non-alphanumerics
// as '_'). InputError when parent and child have the same name.
std::string UrdfRobot(const NamedTransform& transform,
                      const std::string& joint_name = "",
                      const std::string& robot_name = "");
// A xacro file defining the macro
//   <xacro:macro name="MACRO" params="parent:=P child:=C">
// that expands to the same fixed joint between ${parent} and ${child} (the
// links themselves are the including robot's); MACRO defaults to
// "touchcal_<parent>_to_<child>". Use: <xacro:include filename=".."/>
// <xacro:MACRO/> or <xacro:MACRO parent="world" child="PSM1_base"/>.
std::string UrdfXacroMacro(const NamedTransform& transform,
                           const std::string& macro_name = "");
// Parses the first <joint> of a URDF snippet (or a whole URDF).
NamedTransform ParseUrdfFixedJoint(const std::string& text,
                                   const std::string& file_for_errors = "urdf");

// ----- dVRK Fixed SUJ (suj-fixed.json)
// ----------------------------------------
//
// The kinematic file of sawIntuitiveResearchKit's SUJ_Fixed
// (mtsIntuitiveResearchKitSUJFixed::Configure): {"arms": [{"name": "ECM",
// "measured_cp": [[4x4]]}, {"name": "PSM1", ...}, ...]}, exactly the four
// arms ECM, PSM1, PSM2, PSM3. Each "measured_cp" is T_cart_<arm>base, the
// arm's base in the SUJ's cart frame, metres. The console makes each PSM's
// base frame T_ECMtip_cart T_cart_PSMbase (T_ECMtip_cart from the ECM entry
// and the ECM's kinematics), so with the ECM entry the identity (cart =
// ECM base), a PSM's entry is T_ECM_PSM: what jhu-dvrk/dvrk_camera_
// registration writes (as {"name": .., "measured_cp": ..}) when an ECM
// holds the camera.
struct SujFixedArm {
  std::string name;  // ECM, PSM1, ...
  Eigen::Matrix4d measured_cp = Eigen::Matrix4d::Identity();
};
std::string SujFixedToJson(const std::vector<SujFixedArm>& arms);
// Parses a suj-fixed.json file (// and /* */ comments skipped): the "arms"
// array, each with a "name" and a rigid 4x4 "measured_cp". InputError
// naming the file and the field otherwise (unknown or repeated names, not
// four arms, a matrix that is not a rigid transform).
std::vector<SujFixedArm> SujFixedFromJson(
    const std::string& text,
    const std::string& file_for_errors = "suj-fixed.json");

// ----- dVRK ECM tooltip offset (an ECM-held camera) --------------------------
//
// The dVRK takes the ECM's tool-tip frame as the camera frame (in its
// convention, see the flip above): the PSMs are reported "with respect to the
// ECM tooltip (camera frame)", the ECM tip being `DH * tooltip-offset`, with
// the `tooltip-offset` 4x4 of the scope's ecm-*.json (sawIntuitiveResearchKit
// wiki, "Coordinate Systems": "`tooltip-offset` depends on type of scope").
// The ECM->camera registration in that form is the tooltip offset that makes
// the ECM tip the measured camera:
//     tooltip-offset' = tooltip-offset * T_ECMtip_camera * R_flip,
// T_ECMtip_camera from the calibration (its tip being the ECM's measured_cp
// with the current tooltip-offset). The Fixed SUJ's PSM entries T_ECM_PSM
// (suj-fixed) stay valid: they are in the ECM's base frame.
//
// {"tooltip-offset": [[4x4 row-major]]}, metres, numbers that read back
// exactly.
std::string DvrkTooltipOffsetToJson(const Eigen::Matrix4d& tooltip_offset);
// Parses a JSON object with a "tooltip-offset" member (or the bare member as
// pasted into an arm file; // and /* */ comments skipped); the matrix must be
// rigid (the checks of DvrkBaseFrameFromJson).
Eigen::Matrix4d DvrkTooltipOffsetFromJson(
    const std::string& text,
    const std::string& file_for_errors = "tooltip-offset.json");

// Fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll); rpy = [roll,
// pitch, yaw], pitch in [-pi/2, pi/2]. RotationToRpy stays exact near the
// gimbal lock (|pitch| = pi/2), where only roll - yaw (or roll + yaw) is
// determined and yaw is chosen from the first column.
Eigen::Vector3d RotationToRpy(const Eigen::Matrix3d& R);
Eigen::Matrix3d RpyToRotation(const Eigen::Vector3d& rpy);

// ----- the export-calibration tool
// --------------------------------------------

struct ExportOptions {
  // "dvrk-json", "ros-launch", "ros2-launch", "urdf", "urdf-xacro",
  // "suj-fixed", "dvrk-ecm-tooltip" (see ExportCalibration)
  std::string format;
  // Frames of the calibration; both empty: its only transform.
  std::string parent;
  std::string child;
  // Names written in the output (default: the frame names). For dvrk-json,
  // parent_name is the reference-frame.
  std::string parent_name;
  std::string child_name;
  DvrkKeys dvrk_keys = DvrkKeys::kConsole;
  std::string node_name;   // ROS node / URDF joint name; default
                           // "<parent>_to_<child>"
  std::string robot_name;  // urdf: <robot name>; urdf-xacro: the macro name
  // dvrk-ecm-tooltip: the scope's tooltip-offset the ECM tip was recorded
  // with (identity: none).
  Eigen::Matrix4d current_tooltip_offset = Eigen::Matrix4d::Identity();
};

// Why name cannot be a frame name in an export (empty, a space, a quote, a
// backslash or an XML character), or "" when it can. ExportCalibration
// refuses such names; export-calibration checks --parent_name and
// --child_name with it before reading anything (a usage error).
std::string FrameNameProblem(const std::string& name);

// The text of the export (InputError for a bad calibration or frame names,
// naming file_for_errors).
//
// dvrk-ecm-tooltip: the ECM tooltip offset above. parent is the arm's tip
// frame (default: the calibration's one <arm>_tip -> camera transform) and
// child "camera"; a calibration without an arm-carried camera (no
// T_<arm>_tip_camera) is an InputError.
//
// suj-fixed: parent is the SUJ reference, "ECM" or "camera" (default: ECM
// when the calibration has that frame, else camera). Each PSM1..PSM3 entry
// is T_parent_PSMi, with the dVRK camera flip when parent is "camera"
// (exactly the 4x4 of dvrk-json --parent camera --child PSMi; with an ECM
// the 4x4 of dvrk-json --parent ECM --child PSMi, unflipped). The ECM
// entry is the identity. child (with child_name one of PSM1..PSM3) exports
// one arm; without it, every PSM1..PSM3 frame of the calibration. Arms
// not exported are written as the identity (the file needs all four): see
// SujFixedPlaceholders.
//
// notes (when given) receives one line per convention the export applied
// that changes numbers, e.g. the dVRK camera flip of dvrk-json,
// suj-fixed with the camera reference and dvrk-ecm-tooltip; the tool prints
// them on stderr.
std::string ExportCalibration(
    const Calibration& calibration, const ExportOptions& options,
    const std::string& file_for_errors = "calibration",
    std::vector<std::string>* notes = nullptr);

// The SUJ arms that ExportCalibration(suj-fixed) writes as identity
// placeholders for these options (for the tool's notes).
std::vector<std::string> SujFixedPlaceholders(const Calibration& calibration,
                                              const ExportOptions& options);

}  // namespace touchcal
