// Decoded ROS 2 messages <-> touchcal types (src/ros2/ros2_messages.h).
// The rules and the error texts are those of src/ros/ros_messages.cc.
#include "src/ros2/ros2_messages.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "touchcal/errors.h"

namespace touchcal {
namespace ros2 {

namespace {

Rigid3 MakePose(const std::array<double, 3>& t, const std::array<double, 4>& r,
                const std::string& source, const std::string& topic) {
  for (double d : t)
    if (!std::isfinite(d))
      throw InputError(source, topic,
                       "a pose message holds a non-finite number");
  for (double d : r)
    if (!std::isfinite(d))
      throw InputError(source, topic,
                       "a pose message holds a non-finite number");
  const Eigen::Quaterniond q(r[3], r[0], r[1], r[2]);
  const double n = q.norm();
  if (std::abs(n - 1) > 1e-3)
    throw InputError(source, topic,
                     "a pose message's quaternion has norm " +
                         std::to_string(n) + "; expected a unit quaternion");
  return Rigid3(q, Eigen::Vector3d(t[0], t[1], t[2]));
}

void CheckImage(const Image& m, int bytes_per_pixel, const std::string& source,
                const std::string& topic) {
  if (m.width == 0 || m.height == 0)
    throw InputError(source, topic, "an image message is empty (0 x 0)");
  const uint64_t row = uint64_t{m.width} * bytes_per_pixel;
  if (m.step < row || m.data.size() < uint64_t{m.step} * m.height ||
      m.width > static_cast<uint32_t>(std::numeric_limits<int>::max()) ||
      m.height > static_cast<uint32_t>(std::numeric_limits<int>::max()))
    throw InputError(source, topic,
                     "an image message's data (" +
                         std::to_string(m.data.size()) + " bytes, step " +
                         std::to_string(m.step) + ") is too short for " +
                         std::to_string(m.width) + "x" +
                         std::to_string(m.height) + " " + m.encoding);
}

}  // namespace

Rigid3 PoseOf(const PoseStamped& m, const std::string& source,
              const std::string& topic) {
  return MakePose(m.position, m.orientation, source, topic);
}

Rigid3 PoseOf(const TransformStamped& m, const std::string& source,
              const std::string& topic) {
  return MakePose(m.translation, m.rotation, source, topic);
}

void CheckColorImage(const Image& m, const std::string& source,
                     const std::string& topic) {
  const bool rgb = m.encoding == "rgb8", bgr = m.encoding == "bgr8",
             mono = m.encoding == "mono8";
  if (!rgb && !bgr && !mono)
    throw InputError(source, topic,
                     "colour encoding '" + m.encoding +
                         "' is not supported; record rgb8, bgr8 or mono8 (the "
                         "RealSense wrapper's default is rgb8)");
  CheckImage(m, mono ? 1 : 3, source, topic);
}

cv::Mat ColorImageOf(const Image& m, const std::string& source,
                     const std::string& topic) {
  CheckColorImage(m, source, topic);
  const bool rgb = m.encoding == "rgb8", mono = m.encoding == "mono8";
  const cv::Mat wrapped(static_cast<int>(m.height), static_cast<int>(m.width),
                        mono ? CV_8UC1 : CV_8UC3,
                        const_cast<unsigned char*>(m.data.data()), m.step);
  cv::Mat out;
  if (rgb)
    cv::cvtColor(wrapped, out, cv::COLOR_RGB2BGR);
  else
    out = wrapped.clone();
  return out;
}

namespace {

// DepthImageOf; without keep, the checks, *scale and *invalid only (the
// rows converted into one scratch row, and 16UC1 not at all).
cv::Mat DepthPixels(const Image& m, const std::string& source,
                    const std::string& topic, double* scale, int* invalid,
                    bool keep) {
  *invalid = 0;
  const bool u16 = m.encoding == "16UC1" || m.encoding == "mono16";
  const bool f32 = m.encoding == "32FC1";
  if (!u16 && !f32)
    throw InputError(source, topic,
                     "depth encoding '" + m.encoding +
                         "' is not supported; record 16UC1 (mm) or 32FC1 (m)");
  CheckImage(m, u16 ? 2 : 4, source, topic);
  *scale = u16 ? 0.001 : kFloatDepthScale;
  if (!keep && u16) return cv::Mat();
  cv::Mat out(keep ? static_cast<int>(m.height) : 1, static_cast<int>(m.width),
              CV_16UC1);
  // Host byte order is little-endian here; a big-endian image is swapped.
  const bool swap = m.is_bigendian != 0;
  for (uint32_t r = 0; r < m.height; ++r) {
    const unsigned char* row = m.data.data() + static_cast<size_t>(r) * m.step;
    uint16_t* dst = out.ptr<uint16_t>(keep ? static_cast<int>(r) : 0);
    for (uint32_t c = 0; c < m.width; ++c) {
      if (u16) {
        unsigned char b[2] = {row[2 * c], row[2 * c + 1]};
        if (swap) std::swap(b[0], b[1]);
        uint16_t v;
        std::memcpy(&v, b, 2);
        dst[c] = v;
      } else {
        unsigned char b[4] = {row[4 * c], row[4 * c + 1], row[4 * c + 2],
                              row[4 * c + 3]};
        if (swap) {
          std::swap(b[0], b[3]);
          std::swap(b[1], b[2]);
        }
        float v;
        std::memcpy(&v, b, 4);
        const double units =
            std::isfinite(v) && v > 0 ? std::round(v / kFloatDepthScale) : 0.0;
        if (units <= 0 || units > 65535) {
          if (std::isfinite(v) && v > 0) ++*invalid;  // too far for 16 bits
          dst[c] = 0;
        } else {
          dst[c] = static_cast<uint16_t>(units);
        }
      }
    }
  }
  return keep ? out : cv::Mat();
}

}  // namespace

cv::Mat DepthImageOf(const Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid) {
  return DepthPixels(m, source, topic, scale, invalid, true);
}

void CheckDepthImage(const Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid) {
  DepthPixels(m, source, topic, scale, invalid, false);
}

ColorIntrinsics IntrinsicsOf(const CameraInfo& m, const std::string& source,
                             const std::string& topic) {
  ColorIntrinsics c;
  const bool size_ok =
      m.width > 0 && m.height > 0 &&
      m.width <= static_cast<uint32_t>(std::numeric_limits<int>::max()) &&
      m.height <= static_cast<uint32_t>(std::numeric_limits<int>::max());
  c.width = size_ok ? static_cast<int>(m.width) : 0;
  c.height = size_ok ? static_cast<int>(m.height) : 0;
  c.fx = m.k[0];
  c.fy = m.k[4];
  c.cx = m.k[2];
  c.cy = m.k[5];
  if (!size_ok || !(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) ||
      !std::isfinite(c.fy) || !std::isfinite(c.cx) || !std::isfinite(c.cy))
    throw InputError(source, topic,
                     "camera_info has no usable intrinsics (size " +
                         std::to_string(m.width) + "x" +
                         std::to_string(m.height) + ", fx " +
                         std::to_string(c.fx) + ", fy " + std::to_string(c.fy) +
                         "); is the camera calibrated?");
  const std::string& model = m.distortion_model;
  const auto& D = m.d;
  for (double d : D)
    if (!std::isfinite(d))
      throw InputError(source, topic,
                       "camera_info D holds a non-finite number");
  if (model == "plumb_bob" || (model.empty() && D.empty())) {
    if (!D.empty() && D.size() != 5)
      throw InputError(source, topic,
                       "plumb_bob with " + std::to_string(D.size()) +
                           " coefficients; expected 5 (k1 k2 p1 p2 k3)");
    for (size_t k = 0; k < D.size(); ++k) c.distortion[k] = D[k];
  } else if (model == "rational_polynomial") {
    if (D.size() != 8 && D.size() != 5)
      throw InputError(source, topic,
                       "rational_polynomial with " + std::to_string(D.size()) +
                           " coefficients; expected 8");
    for (size_t k = 5; k < D.size(); ++k)
      if (D[k] != 0)
        throw InputError(
            source, topic,
            "rational_polynomial with k4..k6 = " + std::to_string(D[5]) + ", " +
                std::to_string(D[6]) + ", " + std::to_string(D[7]) +
                ": touchcal-session/1 holds k1 k2 p1 p2 k3 only");
    for (size_t k = 0; k < 5; ++k) c.distortion[k] = D[k];
  } else {
    throw InputError(source, topic,
                     "distortion model '" + model +
                         "' is not supported; expected plumb_bob or "
                         "rational_polynomial");
  }
  return c;
}

PedalState PedalOf(const Joy& m) {
  if (m.buttons.empty()) return PedalState::kOther;
  if (m.buttons[0] == 1) return PedalState::kPressed;
  if (m.buttons[0] == 0) return PedalState::kReleased;
  return PedalState::kOther;
}

PoseStamped PoseMsg(const Rigid3& T) {
  PoseStamped m;
  m.position = {T.t.x(), T.t.y(), T.t.z()};
  m.orientation = {T.q.x(), T.q.y(), T.q.z(), T.q.w()};
  return m;
}

TransformStamped TransformMsg(const Rigid3& T) {
  TransformStamped m;
  m.translation = {T.t.x(), T.t.y(), T.t.z()};
  m.rotation = {T.q.x(), T.q.y(), T.q.z(), T.q.w()};
  return m;
}

Image ColorMsg(const cv::Mat& image, const std::string& encoding) {
  Image m;
  m.height = static_cast<uint32_t>(image.rows);
  m.width = static_cast<uint32_t>(image.cols);
  m.is_bigendian = 0;
  cv::Mat pixels;
  if (image.channels() == 1) {
    m.encoding = "mono8";
    pixels = image;
  } else if (encoding == "bgr8") {
    m.encoding = "bgr8";
    pixels = image;
  } else {
    m.encoding = "rgb8";
    cv::cvtColor(image, pixels, cv::COLOR_BGR2RGB);
  }
  m.step = static_cast<uint32_t>(image.cols * image.channels());
  m.data.resize(static_cast<size_t>(m.step) * m.height);
  for (int r = 0; r < image.rows; ++r)
    std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step, pixels.ptr(r),
                m.step);
  return m;
}

Image DepthMsg16(const cv::Mat& depth_mm) {
  Image m;
  m.height = static_cast<uint32_t>(depth_mm.rows);
  m.width = static_cast<uint32_t>(depth_mm.cols);
  m.encoding = "16UC1";
  m.is_bigendian = 0;
  m.step = static_cast<uint32_t>(depth_mm.cols * 2);
  m.data.resize(static_cast<size_t>(m.step) * m.height);
  for (int r = 0; r < depth_mm.rows; ++r)
    std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step,
                depth_mm.ptr(r), m.step);
  return m;
}

CameraInfo CameraInfoMsg(const ColorIntrinsics& c) {
  CameraInfo m;
  m.width = static_cast<uint32_t>(c.width);
  m.height = static_cast<uint32_t>(c.height);
  m.distortion_model = "plumb_bob";
  m.d.assign(c.distortion.begin(), c.distortion.end());
  m.k = {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1};
  m.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.p = {c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0};
  return m;
}

CameraInfo StereoCameraInfoMsg(const ColorIntrinsics& c,
                               const EyeRectification& e) {
  CameraInfo m = CameraInfoMsg(c);
  m.r = e.R;
  m.p = e.P;
  return m;
}

EyeRectification RectificationOf(const CameraInfo& m) {
  EyeRectification e;
  e.R = m.r;
  e.P = m.p;
  return e;
}

Joy JoyMsg(bool pressed) {
  Joy m;
  m.buttons = {pressed ? 1 : 0};
  return m;
}

}  // namespace ros2
}  // namespace touchcal
