// CDR (XCDR1) decoding and encoding of the ROS 2 messages (src/ros2/cdr.h).
#include "src/ros2/cdr.h"

#include <cstdio>
#include <cstring>
#include <type_traits>

#include "touchcal/errors.h"

namespace touchcal {
namespace ros2 {

Time Time::FromNs(int64_t ns) {
  Time t;
  int64_t sec = ns / 1000000000, rem = ns % 1000000000;
  if (rem < 0) {
    rem += 1000000000;
    --sec;
  }
  t.sec = static_cast<int32_t>(sec);
  t.nanosec = static_cast<uint32_t>(rem);
  return t;
}

namespace {

constexpr size_t kHeaderBytes = 4;

bool HostIsLittleEndian() {
  const uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// Bounds-checked reading; every error names the file, the topic, the
// message type, the field and the byte offset.
class Reader {
 public:
  Reader(const uint8_t* data, size_t size, const CdrContext& context,
         const char* type)
      : data_(data), size_(size), context_(context), type_(type) {
    if (size < kHeaderBytes)
      Fail("encapsulation header",
           "has " + std::to_string(size) +
               " bytes; a CDR message starts with a 4-byte header");
    if (data[0] != 0 || data[1] > 1) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "0x%02x%02x", data[0], data[1]);
      Fail("encapsulation header",
           std::string("is ") + buf +
               "; expected plain CDR, 0x0000 (big endian) or 0x0001 (little "
               "endian)");
    }
    swap_ = (data[1] == 1) != HostIsLittleEndian();
    pos_ = kHeaderBytes;
  }

  template <typename T>
  T Get(const char* field) {
    static_assert(std::is_arithmetic<T>::value, "primitive");
    Align(sizeof(T), field);
    Need(sizeof(T), field);
    unsigned char b[sizeof(T)];
    std::memcpy(b, data_ + pos_, sizeof(T));
    if (swap_)
      for (size_t i = 0; i < sizeof(T) / 2; ++i)
        std::swap(b[i], b[sizeof(T) - 1 - i]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }

  bool Bool(const char* field) {
    const uint8_t v = Get<uint8_t>(field);
    if (v > 1)
      Fail(field,
           "is a bool of value " + std::to_string(v) + "; expected 0 or 1");
    return v == 1;
  }

  std::string String(const char* field) {
    const uint32_t n = Get<uint32_t>(field);
    if (n == 0) return {};  // some writers send an empty string as length 0
    Need(n, field, "a string of " + std::to_string(n) + " bytes");
    if (data_[pos_ + n - 1] != 0)
      Fail(field, "is a string without its terminating NUL byte");
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n - 1);
    pos_ += n;
    return s;
  }

  // A sequence's element count, checked against the bytes left.
  uint32_t Count(const char* field, size_t element_size) {
    const uint32_t n = Get<uint32_t>(field);
    if (n == 0) return 0;
    const size_t pad = Padding(element_size);
    const size_t left = size_ - pos_;
    if (pad > left || (left - pad) / element_size < n)
      Fail(field, "is a sequence of " + std::to_string(n) + " elements of " +
                      std::to_string(element_size) + " bytes, but only " +
                      std::to_string(left) + " bytes are left");
    return n;
  }

  template <typename T>
  std::vector<T> Sequence(const char* field) {
    const uint32_t n = Count(field, sizeof(T));
    std::vector<T> v;
    v.reserve(n);
    for (uint32_t i = 0; i < n; ++i) v.push_back(Get<T>(field));
    return v;
  }

  std::vector<uint8_t> Bytes(const char* field) {
    const uint32_t n = Count(field, 1);
    std::vector<uint8_t> v(data_ + pos_, data_ + pos_ + n);
    pos_ += n;
    return v;
  }

  template <typename T, size_t N>
  void Array(std::array<T, N>* a, const char* field) {
    for (auto& x : *a) x = Get<T>(field);
  }

  Header GetHeader() {
    Header h;
    h.stamp.sec = Get<int32_t>("header.stamp.sec");
    h.stamp.nanosec = Get<uint32_t>("header.stamp.nanosec");
    if (h.stamp.nanosec >= 1000000000u)
      Fail("header.stamp.nanosec",
           "is " + std::to_string(h.stamp.nanosec) + "; expected < 1e9");
    h.frame_id = String("header.frame_id");
    return h;
  }

 private:
  size_t Padding(size_t n) const {
    const size_t rel = pos_ - kHeaderBytes;
    return (n - rel % n) % n;
  }
  void Align(size_t n, const char* field) {
    const size_t pad = Padding(n);
    Need(pad, field, "alignment padding");
    pos_ += pad;
  }
  void Need(size_t n, const char* field, const std::string& what = "") {
    if (n > size_ - pos_)
      Fail(field, "needs " + (what.empty() ? "" : what + ", ") +
                      std::to_string(n) + " bytes at byte " +
                      std::to_string(pos_) + ", but the message has " +
                      std::to_string(size_) +
                      " bytes (truncated, or a different message "
                      "definition?)");
  }
  [[noreturn]] void Fail(const std::string& field, const std::string& what) {
    throw InputError(context_.source, context_.topic,
                     std::string("a ") + type_ +
                         " message does not decode: " + field + " " + what);
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  bool swap_ = false;
  const CdrContext& context_;
  const char* type_;
};

class Writer {
 public:
  explicit Writer(bool big_endian) : swap_(big_endian == HostIsLittleEndian()) {
    out_ = {0, static_cast<uint8_t>(big_endian ? 0 : 1), 0, 0};
  }
  template <typename T>
  void Put(T v) {
    while ((out_.size() - kHeaderBytes) % sizeof(T)) out_.push_back(0);
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (swap_)
      for (size_t i = 0; i < sizeof(T) / 2; ++i)
        std::swap(b[i], b[sizeof(T) - 1 - i]);
    out_.insert(out_.end(), b, b + sizeof(T));
  }
  void String(const std::string& s) {
    Put(static_cast<uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  template <typename T>
  void Sequence(const std::vector<T>& v) {
    Put(static_cast<uint32_t>(v.size()));
    for (const T& x : v) Put(x);
  }
  void Bytes(const std::vector<uint8_t>& v) {
    Put(static_cast<uint32_t>(v.size()));
    out_.insert(out_.end(), v.begin(), v.end());
  }
  template <typename T, size_t N>
  void Array(const std::array<T, N>& a) {
    for (const T& x : a) Put(x);
  }
  void PutHeader(const Header& h) {
    Put(h.stamp.sec);
    Put(h.stamp.nanosec);
    String(h.frame_id);
  }
  std::vector<uint8_t> Done() {
    while (out_.size() % 4) out_.push_back(0);  // as rmw pads
    return std::move(out_);
  }

 private:
  bool swap_;
  std::vector<uint8_t> out_;
};

}  // namespace

PoseStamped DecodePoseStamped(const uint8_t* data, size_t size,
                              const CdrContext& context) {
  Reader r(data, size, context, kPoseStamped);
  PoseStamped m;
  m.header = r.GetHeader();
  r.Array(&m.position, "pose.position");
  r.Array(&m.orientation, "pose.orientation");
  return m;
}

TransformStamped DecodeTransformStamped(const uint8_t* data, size_t size,
                                        const CdrContext& context) {
  Reader r(data, size, context, kTransformStamped);
  TransformStamped m;
  m.header = r.GetHeader();
  m.child_frame_id = r.String("child_frame_id");
  r.Array(&m.translation, "transform.translation");
  r.Array(&m.rotation, "transform.rotation");
  return m;
}

Joy DecodeJoy(const uint8_t* data, size_t size, const CdrContext& context) {
  Reader r(data, size, context, kJoy);
  Joy m;
  m.header = r.GetHeader();
  m.axes = r.Sequence<float>("axes");
  m.buttons = r.Sequence<int32_t>("buttons");
  return m;
}

Image DecodeImage(const uint8_t* data, size_t size, const CdrContext& context) {
  Reader r(data, size, context, kImage);
  Image m;
  m.header = r.GetHeader();
  m.height = r.Get<uint32_t>("height");
  m.width = r.Get<uint32_t>("width");
  m.encoding = r.String("encoding");
  m.is_bigendian = r.Get<uint8_t>("is_bigendian");
  m.step = r.Get<uint32_t>("step");
  m.data = r.Bytes("data");
  return m;
}

CameraInfo DecodeCameraInfo(const uint8_t* data, size_t size,
                            const CdrContext& context) {
  Reader r(data, size, context, kCameraInfo);
  CameraInfo m;
  m.header = r.GetHeader();
  m.height = r.Get<uint32_t>("height");
  m.width = r.Get<uint32_t>("width");
  m.distortion_model = r.String("distortion_model");
  m.d = r.Sequence<double>("d");
  r.Array(&m.k, "k");
  r.Array(&m.r, "r");
  r.Array(&m.p, "p");
  m.binning_x = r.Get<uint32_t>("binning_x");
  m.binning_y = r.Get<uint32_t>("binning_y");
  m.roi.x_offset = r.Get<uint32_t>("roi.x_offset");
  m.roi.y_offset = r.Get<uint32_t>("roi.y_offset");
  m.roi.height = r.Get<uint32_t>("roi.height");
  m.roi.width = r.Get<uint32_t>("roi.width");
  m.roi.do_rectify = r.Bool("roi.do_rectify");
  return m;
}

std::vector<uint8_t> Encode(const PoseStamped& m, bool big_endian) {
  Writer w(big_endian);
  w.PutHeader(m.header);
  w.Array(m.position);
  w.Array(m.orientation);
  return w.Done();
}

std::vector<uint8_t> Encode(const TransformStamped& m, bool big_endian) {
  Writer w(big_endian);
  w.PutHeader(m.header);
  w.String(m.child_frame_id);
  w.Array(m.translation);
  w.Array(m.rotation);
  return w.Done();
}

std::vector<uint8_t> Encode(const Joy& m, bool big_endian) {
  Writer w(big_endian);
  w.PutHeader(m.header);
  w.Sequence(m.axes);
  w.Sequence(m.buttons);
  return w.Done();
}

std::vector<uint8_t> Encode(const Image& m, bool big_endian) {
  Writer w(big_endian);
  w.PutHeader(m.header);
  w.Put(m.height);
  w.Put(m.width);
  w.String(m.encoding);
  w.Put(m.is_bigendian);
  w.Put(m.step);
  w.Bytes(m.data);
  return w.Done();
}

std::vector<uint8_t> Encode(const CameraInfo& m, bool big_endian) {
  Writer w(big_endian);
  w.PutHeader(m.header);
  w.Put(m.height);
  w.Put(m.width);
  w.String(m.distortion_model);
  w.Sequence(m.d);
  w.Array(m.k);
  w.Array(m.r);
  w.Array(m.p);
  w.Put(m.binning_x);
  w.Put(m.binning_y);
  w.Put(m.roi.x_offset);
  w.Put(m.roi.y_offset);
  w.Put(m.roi.height);
  w.Put(m.roi.width);
  w.Put(static_cast<uint8_t>(m.roi.do_rectify ? 1 : 0));
  return w.Done();
}

}  // namespace ros2
}  // namespace touchcal
