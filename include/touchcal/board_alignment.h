// Alignment of the marker pose from PnP onto the board plane seen in depth
// (the seed paper's alignment step). Shared by the camera front end and the
// simulator's fast observation-level mode, so both produce the same
// T_camera_board_aligned from the same inputs.
#pragma once

#include "touchcal/geometry.h"
#include "touchcal/observations.h"

namespace touchcal {

// Maths (all in the camera frame):
//   n, d    : the depth plane n . p + d = 0, oriented so that the camera
//             origin lies on its +n side (d > 0), because the board's +z
//             points towards the camera.
//   z'      = n
//   x'      = normalise(x_pnp - (x_pnp . n) n)   closest in-plane direction
//                                                to the PnP x axis
//   y'      = z' x x'
//   t'      = s * t_pnp, s = -d / (n . t_pnp)   marker centre slid along its
//                                                viewing ray onto the plane
// Returns T_camera_board with rotation [x' y' z'] and translation t'.
// Throws CalibrationError when the viewing ray is (nearly) parallel to the
// plane or the PnP x axis is (nearly) the plane normal.
Rigid3 AlignPoseToPlane(const Rigid3& T_camera_board_pnp,
                        const Plane& plane_in_camera);

}  // namespace touchcal
