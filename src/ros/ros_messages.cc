// ROS 1 messages <-> touchcal types (src/ros/ros_messages.h).
#include "src/ros/ros_messages.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "touchcal/errors.h"

namespace touchcal {
namespace rosmsg {

ros::Time StampOr(const ros::Time& stamp, const ros::Time& fallback) {
  return stamp.isZero() ? fallback : stamp;
}

namespace {

Rigid3 MakePose(double x, double y, double z, double qx, double qy, double qz,
                double qw, const std::string& source,
                const std::string& topic) {
  const double v[] = {x, y, z, qx, qy, qz, qw};
  for (double d : v)
    if (!std::isfinite(d))
      throw InputError(source, topic,
                       "a pose message holds a non-finite number");
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (std::abs(n - 1) > 1e-3)
    throw InputError(source, topic,
                     "a pose message's quaternion has norm " +
                         std::to_string(n) + "; expected a unit quaternion");
  return Rigid3(q, Eigen::Vector3d(x, y, z));
}

void CheckImage(const sensor_msgs::Image& m, int bytes_per_pixel,
                const std::string& source, const std::string& topic) {
  if (m.width == 0 || m.height == 0)
    throw InputError(source, topic, "an image message is empty (0 x 0)");
  const size_t row = static_cast<size_t>(m.width) * bytes_per_pixel;
  if (m.step < row || m.data.size() < static_cast<size_t>(m.step) * m.height)
    throw InputError(source, topic,
                     "an image message's data (" +
                         std::to_string(m.data.size()) + " bytes, step " +
                         std::to_string(m.step) + ") is too short for " +
                         std::to_string(m.width) + "x" +
                         std::to_string(m.height) + " " + m.encoding);
}

// The fields of a ROS 1 serialized message (little endian, no padding),
// each length checked against the bytes left.
class Walker {
 public:
  Walker(const uint8_t* data, size_t size, const std::string& type,
         const std::string& source, const std::string& topic)
      : data_(data), size_(size), type_(type), source_(source), topic_(topic) {}

  void Skip(size_t n, const char* field) {
    if (n > size_ - pos_)
      Fail(field, "needs " + std::to_string(n) + " bytes, but only " +
                      std::to_string(size_ - pos_) + " are left");
    pos_ += n;
  }
  uint32_t U32(const char* field) {
    const size_t at = pos_;
    Skip(4, field);
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v |= uint32_t{data_[at + i]} << 8 * i;
    return v;
  }
  // A string or a variable-length array: a uint32 count of elements.
  void Array(const char* field, size_t element_size) {
    const uint32_t n = U32(field);
    const size_t left = size_ - pos_;
    if (left / element_size < n)
      Fail(field, "is an array of " + std::to_string(n) + " elements of " +
                      std::to_string(element_size) + " bytes, but only " +
                      std::to_string(left) + " bytes are left");
    pos_ += static_cast<size_t>(n) * element_size;
  }
  void Header() {
    Skip(12, "header (seq, stamp)");
    Array("header.frame_id", 1);
  }
  void End() {
    if (pos_ != size_)
      Fail("its last field", "ends at byte " + std::to_string(pos_) + " of " +
                                 std::to_string(size_));
  }

 private:
  [[noreturn]] void Fail(const char* field, const std::string& what) const {
    throw InputError(source_, topic_,
                     "a " + type_ + " message does not decode: " + field + " " +
                         what +
                         " (a damaged bag, or another message type recorded "
                         "under this one?)");
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  const std::string& type_;
  const std::string& source_;
  const std::string& topic_;
};

}  // namespace

void CheckSerialized(const std::string& type, const uint8_t* data, size_t size,
                     const std::string& source, const std::string& topic) {
  Walker w(data, size, type, source, topic);
  w.Header();
  if (type == kPoseStamped) {
    w.Skip(7 * 8, "pose");
  } else if (type == kTransformStamped) {
    w.Array("child_frame_id", 1);
    w.Skip(7 * 8, "transform");
  } else if (type == kJoy) {
    w.Array("axes", 4);
    w.Array("buttons", 4);
  } else if (type == kImage) {
    w.Skip(8, "height, width");
    w.Array("encoding", 1);
    w.Skip(5, "is_bigendian, step");
    w.Array("data", 1);
  } else if (type == kCameraInfo) {
    w.Skip(8, "height, width");
    w.Array("distortion_model", 1);
    w.Array("D", 8);
    w.Skip((9 + 9 + 12) * 8, "K, R, P");
    w.Skip(2 * 4 + 4 * 4 + 1, "binning, roi");
  } else {
    throw std::invalid_argument("CheckSerialized: type " + type);
  }
  w.End();
}

Rigid3 PoseOf(const geometry_msgs::Pose& p, const std::string& source,
              const std::string& topic) {
  return MakePose(p.position.x, p.position.y, p.position.z, p.orientation.x,
                  p.orientation.y, p.orientation.z, p.orientation.w, source,
                  topic);
}

Rigid3 PoseOf(const geometry_msgs::Transform& p, const std::string& source,
              const std::string& topic) {
  return MakePose(p.translation.x, p.translation.y, p.translation.z,
                  p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w,
                  source, topic);
}

void CheckColorImage(const sensor_msgs::Image& m, const std::string& source,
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

cv::Mat ColorImageOf(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic) {
  CheckColorImage(m, source, topic);
  const bool rgb = m.encoding == "rgb8", mono = m.encoding == "mono8";
  const cv::Mat wrapped(m.height, m.width, mono ? CV_8UC1 : CV_8UC3,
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
cv::Mat DepthPixels(const sensor_msgs::Image& m, const std::string& source,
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
  cv::Mat out(keep ? m.height : 1, m.width, CV_16UC1);
  // Host byte order is little-endian here; a big-endian message is swapped.
  const bool swap = m.is_bigendian != 0;
  for (uint32_t r = 0; r < m.height; ++r) {
    const unsigned char* row = m.data.data() + static_cast<size_t>(r) * m.step;
    uint16_t* dst = out.ptr<uint16_t>(keep ? r : 0);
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

cv::Mat DepthImageOf(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid) {
  return DepthPixels(m, source, topic, scale, invalid, true);
}

void CheckDepthImage(const sensor_msgs::Image& m, const std::string& source,
                     const std::string& topic, double* scale, int* invalid) {
  DepthPixels(m, source, topic, scale, invalid, false);
}

ColorIntrinsics IntrinsicsOf(const sensor_msgs::CameraInfo& m,
                             const std::string& source,
                             const std::string& topic) {
  ColorIntrinsics c;
  c.width = static_cast<int>(m.width);
  c.height = static_cast<int>(m.height);
  c.fx = m.K[0];
  c.fy = m.K[4];
  c.cx = m.K[2];
  c.cy = m.K[5];
  if (c.width <= 0 || c.height <= 0 || !(c.fx > 0) || !(c.fy > 0) ||
      !std::isfinite(c.cx) || !std::isfinite(c.cy))
    throw InputError(source, topic,
                     "camera_info has no usable intrinsics (size " +
                         std::to_string(m.width) + "x" +
                         std::to_string(m.height) + ", fx " +
                         std::to_string(c.fx) + ", fy " + std::to_string(c.fy) +
                         "); is the camera calibrated?");
  const std::string& model = m.distortion_model;
  const auto& D = m.D;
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

PedalState PedalOf(const sensor_msgs::Joy& m) {
  if (m.buttons.empty()) return PedalState::kOther;
  if (m.buttons[0] == 1) return PedalState::kPressed;
  if (m.buttons[0] == 0) return PedalState::kReleased;
  return PedalState::kOther;
}

geometry_msgs::Pose PoseMsg(const Rigid3& T) {
  geometry_msgs::Pose p;
  p.position.x = T.t.x();
  p.position.y = T.t.y();
  p.position.z = T.t.z();
  p.orientation.x = T.q.x();
  p.orientation.y = T.q.y();
  p.orientation.z = T.q.z();
  p.orientation.w = T.q.w();
  return p;
}

geometry_msgs::Transform TransformMsg(const Rigid3& T) {
  geometry_msgs::Transform p;
  p.translation.x = T.t.x();
  p.translation.y = T.t.y();
  p.translation.z = T.t.z();
  p.rotation.x = T.q.x();
  p.rotation.y = T.q.y();
  p.rotation.z = T.q.z();
  p.rotation.w = T.q.w();
  return p;
}

sensor_msgs::Image ColorMsg(const cv::Mat& image, const std::string& encoding) {
  sensor_msgs::Image m;
  m.height = image.rows;
  m.width = image.cols;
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
  m.step = image.cols * image.channels();
  m.data.resize(static_cast<size_t>(m.step) * m.height);
  for (int r = 0; r < image.rows; ++r)
    std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step, pixels.ptr(r),
                m.step);
  return m;
}

sensor_msgs::Image DepthMsg16(const cv::Mat& depth_mm) {
  sensor_msgs::Image m;
  m.height = depth_mm.rows;
  m.width = depth_mm.cols;
  m.encoding = "16UC1";
  m.is_bigendian = 0;
  m.step = depth_mm.cols * 2;
  m.data.resize(static_cast<size_t>(m.step) * m.height);
  for (int r = 0; r < depth_mm.rows; ++r)
    std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step,
                depth_mm.ptr(r), m.step);
  return m;
}

sensor_msgs::CameraInfo CameraInfoMsg(const ColorIntrinsics& c) {
  sensor_msgs::CameraInfo m;
  m.width = c.width;
  m.height = c.height;
  m.distortion_model = "plumb_bob";
  m.D.assign(c.distortion.begin(), c.distortion.end());
  m.K = {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1};
  m.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.P = {c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0};
  return m;
}

sensor_msgs::CameraInfo StereoCameraInfoMsg(const ColorIntrinsics& c,
                                            const EyeRectification& e) {
  sensor_msgs::CameraInfo m = CameraInfoMsg(c);
  std::copy(e.R.begin(), e.R.end(), m.R.begin());
  std::copy(e.P.begin(), e.P.end(), m.P.begin());
  return m;
}

EyeRectification RectificationOf(const sensor_msgs::CameraInfo& m) {
  EyeRectification e;
  for (size_t k = 0; k < 9; ++k) e.R[k] = m.R[k];
  for (size_t k = 0; k < 12; ++k) e.P[k] = m.P[k];
  return e;
}

sensor_msgs::Joy JoyMsg(bool pressed) {
  sensor_msgs::Joy m;
  m.buttons = {pressed ? 1 : 0};
  return m;
}

}  // namespace rosmsg
}  // namespace touchcal
