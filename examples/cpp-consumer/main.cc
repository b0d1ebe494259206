// Calibrates a session with an installed touchcal and prints board <- PSM1
// (T_board_PSM1): its translation and quaternion as in the calibration file
// (xyz, quat_xyzw) and its 4x4 matrix, metres, 17 significant digits.
//
//   touchcal-consumer SESSION_DIR
#include <touchcal/errors.h>
#include <touchcal/pipeline.h>
#include <touchcal/session.h>
#include <touchcal/version.h>

#include <cstdio>
#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: touchcal-consumer SESSION_DIR\n";
    return 2;
  }
  try {
    const touchcal::Session session = touchcal::LoadSession(argv[1]);
    const touchcal::Calibration calibration =
        touchcal::CalibrateSession(session);
    const touchcal::TransformEstimate* t = calibration.Find("board", "PSM1");
    if (!t) {
      std::cerr << "touchcal-consumer: no board <- PSM1 in the result\n";
      return 4;
    }
    std::printf("touchcal %s\n", touchcal::VersionString().c_str());
    const touchcal::Rigid3& T = t->T_parent_child;
    std::printf("xyz: %.17g %.17g %.17g\n", T.t.x(), T.t.y(), T.t.z());
    std::printf("quat_xyzw: %.17g %.17g %.17g %.17g\n", T.q.x(), T.q.y(),
                T.q.z(), T.q.w());
    std::printf("T_board_PSM1:\n");
    const Eigen::Matrix4d m = T.matrix();
    for (int r = 0; r < 4; ++r)
      std::printf("%.17g %.17g %.17g %.17g\n", m(r, 0), m(r, 1), m(r, 2),
                  m(r, 3));
    return 0;
  } catch (const touchcal::InputError& e) {
    std::cerr << "touchcal-consumer: " << e.what() << "\n";
    return 3;
  } catch (const touchcal::CalibrationError& e) {
    std::cerr << "touchcal-consumer: " << e.what() << "\n";
    return 4;
  } catch (const std::exception& e) {
    std::cerr << "touchcal-consumer: " << e.what() << "\n";
    return 1;
  }
}
