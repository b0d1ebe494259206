// OpenCV's hand-eye solvers as baselines for an arm-mounted camera.
//
// Frames per view i: the arm base A (e.g. ECM), its tip E_i, the camera C_i,
// the board B. Known: T_A_E(i) from the kinematics, T_C_B(i) from the
// marker. Unknown: X = T_E_C (hand-eye) and Z = T_B_A (board to arm base):
//     T_B_A * T_A_E(i) * X = T_B_C(i) = T_C_B(i)^-1.
// OpenCV names: gripper2base = T_A_E, target2cam = T_C_B, cam2gripper = X;
// robot-world form: world2cam = T_C_B, base2gripper = T_E_A,
// base2world = Z, gripper2cam = X^-1.
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <string>

#include "touchcal/closed_form.h"
#include "touchcal/errors.h"

namespace touchcal {
namespace {

struct NamedMethod {
  const char* name;
  bool robot_world;
  int id;
};

const NamedMethod kMethods[] = {
    {"tsai", false, cv::CALIB_HAND_EYE_TSAI},
    {"park", false, cv::CALIB_HAND_EYE_PARK},
    {"horaud", false, cv::CALIB_HAND_EYE_HORAUD},
    {"andreff", false, cv::CALIB_HAND_EYE_ANDREFF},
    {"daniilidis", false, cv::CALIB_HAND_EYE_DANIILIDIS},
    {"shah", true, cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH},
    {"li", true, cv::CALIB_ROBOT_WORLD_HAND_EYE_LI},
};

void Split(const Rigid3& T, std::vector<cv::Mat>* R, std::vector<cv::Mat>* t) {
  cv::Mat Rm, tm;
  const Eigen::Matrix3d Re = T.rotation();
  const Eigen::Vector3d te = T.t;
  cv::eigen2cv(Re, Rm);
  cv::eigen2cv(te, tm);
  R->push_back(Rm);
  t->push_back(tm);
}

Rigid3 Join(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::Mat R64, t64;
  R.convertTo(R64, CV_64F);
  t.convertTo(t64, CV_64F);
  cv::cv2eigen(R64, Re);
  cv::cv2eigen(t64.reshape(1, 3), te);
  // OpenCV's linear solvers may return a slightly non-orthonormal R.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      Re, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0)
    D(2, 2) = -1;
  return Rigid3(Eigen::Matrix3d(svd.matrixU() * D * svd.matrixV().transpose()),
                te);
}

}  // namespace

std::vector<std::string> HandEyeMethodNames() {
  std::vector<std::string> names;
  for (const auto& m : kMethods) names.push_back(m.name);
  return names;
}

HandEyeResult SolveHandEye(const std::vector<Rigid3>& T_arm_tip,
                           const std::vector<Rigid3>& T_camera_board,
                           const std::string& method) {
  const NamedMethod* chosen = nullptr;
  for (const auto& m : kMethods)
    if (method == m.name) chosen = &m;
  if (!chosen) {
    throw CalibrationError("hand-eye: unknown OpenCV method '" + method + "'");
  }
  if (T_arm_tip.size() != T_camera_board.size()) {
    throw CalibrationError(
        "hand-eye: arm poses and marker poses differ in "
        "number");
  }
  if (T_arm_tip.size() < 3) {
    throw CalibrationError("hand-eye (" + method +
                           "): needs at least 3 views with the marker "
                           "and an arm pose, got " +
                           std::to_string(T_arm_tip.size()));
  }
  HandEyeResult result;
  try {
    if (!chosen->robot_world) {
      std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
      for (size_t i = 0; i < T_arm_tip.size(); ++i) {
        Split(T_arm_tip[i], &R_g2b, &t_g2b);
        Split(T_camera_board[i], &R_t2c, &t_t2c);
      }
      cv::Mat R_c2g, t_c2g;
      cv::calibrateHandEye(
          R_g2b, t_g2b, R_t2c, t_t2c, R_c2g, t_c2g,
          static_cast<cv::HandEyeCalibrationMethod>(chosen->id));
      result.T_tip_camera = Join(R_c2g, t_c2g);
      // Z from the chain, averaged on SE(3): Z_i = T_B_C(i) X^-1 T_A_E(i)^-1.
      std::vector<Rigid3> Z;
      for (size_t i = 0; i < T_arm_tip.size(); ++i)
        Z.push_back(T_camera_board[i].inverse() *
                    result.T_tip_camera.inverse() * T_arm_tip[i].inverse());
      result.T_board_arm = AverageTransforms(Z);
    } else {
      std::vector<cv::Mat> R_w2c, t_w2c, R_b2g, t_b2g;
      for (size_t i = 0; i < T_arm_tip.size(); ++i) {
        Split(T_camera_board[i], &R_w2c, &t_w2c);
        Split(T_arm_tip[i].inverse(), &R_b2g, &t_b2g);
      }
      cv::Mat R_b2w, t_b2w, R_g2c, t_g2c;
      cv::calibrateRobotWorldHandEye(
          R_w2c, t_w2c, R_b2g, t_b2g, R_b2w, t_b2w, R_g2c, t_g2c,
          static_cast<cv::RobotWorldHandEyeCalibrationMethod>(chosen->id));
      result.T_board_arm = Join(R_b2w, t_b2w);
      result.T_tip_camera = Join(R_g2c, t_g2c).inverse();
    }
  } catch (const cv::Exception& e) {
    throw CalibrationError("hand-eye (" + method +
                           "): OpenCV failed: " + e.what());
  }
  if (!result.T_tip_camera.t.allFinite() ||
      !result.T_tip_camera.q.coeffs().allFinite() ||
      !result.T_board_arm.t.allFinite()) {
    throw CalibrationError("hand-eye (" + method +
                           "): no finite solution; the views need rotations "
                           "about at least two different axes");
  }
  return result;
}

}  // namespace touchcal
