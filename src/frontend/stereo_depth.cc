// Dense stereo depth of the board region (depth.source stereo, issue 14):
// the pair rectified, OpenCV StereoSGBM on the board's rectified region over
// the disparity range the predicted pose allows, the valid disparities
// back-projected into the left eye's frame. The noise model is the one of
// every depth camera here (DepthModel::SigmaZ, the disparity model
// sigma_z = z^2 sigma_d / (f b)), with f the rectified focal length, chosen
// equal to the left eye's fx, and b the pair's baseline.
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "touchcal/marker_detection.h"
#include "touchcal/observations.h"

namespace touchcal {

Camera WithStereoDepthModel(const Camera& camera) {
  if (camera.depth_source != DepthSource::kStereo || !camera.right)
    return camera;
  Camera c = camera;
  c.depth.baseline = camera.right->Baseline();
  c.depth.scale = 0;  // computed depth has no depth units to quantise
  return c;
}

namespace {

// The rectification of a pair with a common rectified camera matrix K
// (focal fx of the left eye, principal point of cv::stereoRectify's P1):
// a point p of the left eye's frame is R_left * p in the rectified left
// frame, whose right partner sits at +b along the rectified x axis.
struct Rectification {
  cv::Matx33d R_left, R_right, K;
  double baseline = 0;
  bool horizontal = false;  // the right eye on the rectified +x side
};

Rectification Rectify(const Camera& camera) {
  const ColorIntrinsics& L = camera.color;
  const StereoPartner& right = *camera.right;
  // OpenCV's R, T map the first camera's frame into the second's:
  // T_right_left.
  const Rigid3 T_right_left = right.T_left_right.inverse();
  const Eigen::Matrix3d R_e = T_right_left.rotation();
  cv::Matx33d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = R_e(i, j);
  const cv::Vec3d T(T_right_left.t.x(), T_right_left.t.y(), T_right_left.t.z());
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(L.CameraMatrix(), L.DistortionCoeffs(),
                    right.color.CameraMatrix(), right.color.DistortionCoeffs(),
                    cv::Size(L.width, L.height), R, T, R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, 0);
  Rectification r;
  r.R_left = cv::Matx33d(R1);
  r.R_right = cv::Matx33d(R2);
  r.K = cv::Matx33d(L.fx, 0, P1.at<double>(0, 2), 0, L.fx, P1.at<double>(1, 2),
                    0, 0, 1);
  r.baseline = right.Baseline();
  // P2 = [f 0 cx f*Tx; ...]: a horizontal pair has Tx = -b (the right eye
  // at +x), a vertical one a non-zero P2(1, 3).
  r.horizontal =
      P2.at<double>(0, 3) < 0 &&
      std::abs(P2.at<double>(1, 3)) <= 1e-9 * std::abs(P2.at<double>(0, 3));
  return r;
}

cv::Mat RectifyImage(const cv::Mat& grey, const ColorIntrinsics& K,
                     const cv::Matx33d& R, const cv::Matx33d& K_rect) {
  cv::Mat map_x, map_y, out;
  cv::initUndistortRectifyMap(K.CameraMatrix(), K.DistortionCoeffs(),
                              cv::Mat(R), cv::Mat(K_rect), grey.size(),
                              CV_32FC1, map_x, map_y);
  cv::remap(grey, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  return out;
}

// Rectified row of a pixel of an eye with intrinsics c.
double RectifiedRow(const Eigen::Vector2d& px, const ColorIntrinsics& c,
                    const cv::Matx33d& R, const cv::Matx33d& K) {
  const Eigen::Vector2d n = UndistortToNormalized({px}, c)[0];
  const cv::Vec3d q = R * cv::Vec3d(n.x(), n.y(), 1.0);
  return K(1, 1) * q[1] / q[2] + K(1, 2);
}

// Median rectified row of the right eye's matches minus the left's (px).
double RowOffset(
    const Camera& camera, const Rectification& rect,
    const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matched) {
  if (matched.size() < 3) return 0;
  std::vector<double> dv;
  for (const auto& [left, right] : matched)
    dv.push_back(
        RectifiedRow(right, camera.right->color, rect.R_right, rect.K) -
        RectifiedRow(left, camera.color, rect.R_left, rect.K));
  std::nth_element(dv.begin(), dv.begin() + dv.size() / 2, dv.end());
  return dv[dv.size() / 2];
}

}  // namespace

std::vector<Eigen::Vector3d> StereoBoardDepthPoints(
    const cv::Mat& left_grey, const cv::Mat& right_grey, const Camera& camera,
    const Board& board, const Rigid3& T_camera_board,
    const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matched_px,
    const ObserveOptions& options, std::vector<std::string>* warnings) {
  if (!camera.right || left_grey.empty() || right_grey.empty()) return {};
  if (left_grey.type() != CV_8UC1 || right_grey.type() != CV_8UC1 ||
      left_grey.size() != cv::Size(camera.color.width, camera.color.height) ||
      right_grey.size() !=
          cv::Size(camera.right->color.width, camera.right->color.height)) {
    warnings->push_back(
        "stereo depth: the pair is not two 8-bit grey images of the eyes' "
        "sizes; no stereo depth");
    return {};
  }
  const Rectification rect = Rectify(camera);
  if (!rect.horizontal) {
    warnings->push_back(
        "stereo depth: the pair is not a left/right pair after rectification "
        "(T_left_right puts the right eye below, above or left of the left "
        "eye); no stereo depth");
    return {};
  }
  const std::vector<Eigen::Vector3d> rim =
      BoardRegionRim(board, T_camera_board, options);
  if (rim.empty()) return {};
  // The region and its disparities in the rectified left image, from the
  // rim and the board's centre.
  const double f = rect.K(0, 0), cx = rect.K(0, 2), cy = rect.K(1, 2);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  double d_min = 1e300, d_max = -1e300;
  std::vector<Eigen::Vector3d> samples = rim;
  samples.push_back(T_camera_board.t);
  for (const Eigen::Vector3d& p : samples) {
    const cv::Vec3d q = rect.R_left * cv::Vec3d(p.x(), p.y(), p.z());
    if (q[2] <= 0) return {};
    const double u = f * q[0] / q[2] + cx, v = f * q[1] / q[2] + cy;
    x0 = std::min(x0, u), x1 = std::max(x1, u);
    y0 = std::min(y0, v), y1 = std::max(y1, v);
    const double d = f * rect.baseline / q[2];
    d_min = std::min(d_min, d), d_max = std::max(d_max, d);
  }
  // Search margin: the predicted pose's error (PnP of a small marker, a few
  // per cent in range) and the board's tilt beyond the sampled rim.
  const double margin = 4.0 + 0.08 * d_max;
  const int min_disparity =
      std::max(0, static_cast<int>(std::floor(d_min - margin)));
  const int num_disparities =
      16 * static_cast<int>(std::ceil((d_max + margin - min_disparity) / 16.0));
  const int block = options.stereo_block_size;
  const int pad = block + 2;
  const int w = left_grey.cols, h = left_grey.rows;
  // The crop starts far enough left for the right image to hold every
  // candidate match of the region's leftmost pixel.
  const int cx0 = std::max(0, static_cast<int>(std::floor(x0)) - min_disparity -
                                  num_disparities - pad);
  const int cx1 = std::min(w - 1, static_cast<int>(std::ceil(x1)) + pad);
  const int cy0 = std::max(0, static_cast<int>(std::floor(y0)) - pad);
  const int cy1 = std::min(h - 1, static_cast<int>(std::ceil(y1)) + pad);
  if (cx1 - cx0 < 2 * pad || cy1 - cy0 < 2 * pad) {
    warnings->push_back(
        "stereo depth: the board region is outside the rectified images");
    return {};
  }
  const cv::Rect roi(cx0, cy0, cx1 - cx0 + 1, cy1 - cy0 + 1);
  const cv::Mat left_rect =
      RectifyImage(left_grey, camera.color, rect.R_left, rect.K)(roi);
  cv::Matx33d K_right = rect.K;
  K_right(1, 2) -= RowOffset(camera, rect, matched_px);
  const cv::Mat right_rect =
      RectifyImage(right_grey, camera.right->color, rect.R_right, K_right)(roi);

  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      min_disparity, num_disparities, block,
      /*P1=*/8 * block * block, /*P2=*/32 * block * block,
      /*disp12MaxDiff=*/1, /*preFilterCap=*/31, /*uniquenessRatio=*/10,
      /*speckleWindowSize=*/100, /*speckleRange=*/1, cv::StereoSGBM::MODE_SGBM);
  cv::Mat disparity;  // CV_16S, 1/16 px; invalid = (min_disparity - 1) * 16
  sgbm->compute(left_rect, right_rect, disparity);

  // Texture: the mean |d/dx| of the left image over the matching block. On
  // little texture (a white board) SGBM fills disparities in from the
  // smoothness term; they are biased by up to pixels and are dropped.
  cv::Mat gx, texture;
  cv::Sobel(left_rect, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  gx = cv::abs(gx);
  cv::boxFilter(gx, texture, CV_32F, cv::Size(block, block));
  const double min_texture = options.stereo_min_texture;
  const cv::Matx33d R_back = rect.R_left.t();
  std::vector<Eigen::Vector2d> rays;
  std::vector<double> z;
  for (int y = 0; y < disparity.rows; ++y) {
    const int16_t* row = disparity.ptr<int16_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const double d = row[x] / 16.0;
      if (texture.at<float>(y, x) < min_texture) continue;
      // Invalid, or at the ends of the search (a match clipped by it).
      if (!(d > min_disparity) || d >= min_disparity + num_disparities - 1)
        continue;
      const double Z = f * rect.baseline / d;
      const cv::Vec3d q((x + cx0 - cx) * Z / f, (y + cy0 - cy) * Z / f, Z);
      const cv::Vec3d p = R_back * q;
      if (p[2] <= 0) continue;
      rays.emplace_back(p[0] / p[2], p[1] / p[2]);
      z.push_back(p[2]);
    }
  }
  return SelectBoardRegionPoints(rays, z, board, T_camera_board, options);
}

}  // namespace touchcal
