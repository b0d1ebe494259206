// Writing touchcal-session/1 (docs/session-format.md): the canonical YAML
// that SessionFromYaml reads back bit-identically.
#include <sstream>

#include "src/io/yaml_io.h"
#include "touchcal/file_util.h"
#include "touchcal/session.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

using yaml_io::FormatDouble;
using yaml_io::FormatQuaternion;
using yaml_io::FormatString;
using yaml_io::FormatVector3;

std::string PoseYaml(const Rigid3& T) {
  return "{xyz: " + FormatVector3(T.t) +
         ", quat_xyzw: " + FormatQuaternion(T.q) + "}";
}

// {width, ..., distortion}; continuation lines indented by cont spaces.
std::string IntrinsicsYaml(const ColorIntrinsics& k, size_t cont) {
  std::ostringstream out;
  out << "{width: " << k.width << ", height: " << k.height
      << ", fx: " << FormatDouble(k.fx) << ", fy: " << FormatDouble(k.fy)
      << ", cx: " << FormatDouble(k.cx) << ", cy: " << FormatDouble(k.cy)
      << ",\n"
      << std::string(cont, ' ') << "distortion: [";
  for (size_t i = 0; i < 5; ++i) {
    out << (i ? ", " : "") << FormatDouble(k.distortion[i]);
  }
  out << "]}";
  return out.str();
}

// One camera's keys: the first line after first ("  " in camera:, "  - "
// in cameras:), the others after ind.
void WriteCamera(const Camera& c, const std::string& first,
                 const std::string& ind, std::ostringstream* o) {
  std::ostringstream& out = *o;
  out << first << "name: " << FormatString(c.name) << "\n";
  out << ind << "mount: " << FormatString(c.mount) << "\n";
  if (c.target_pose_sigma)
    out << ind << "target_pose_sigma: {translation: "
        << FormatDouble(c.target_pose_sigma->translation)
        << ", rotation: " << FormatDouble(c.target_pose_sigma->rotation)
        << "}\n";
  if (!c.has_color) return;
  const size_t cont = ind.size() + 8;  // under the first key of "color: {"
  out << ind << "color: " << IntrinsicsYaml(c.color, cont) << "\n";
  const DepthModel& d = c.depth;
  switch (c.depth_source) {
    case DepthSource::kMeasured:
      out << ind << "depth: {scale: " << FormatDouble(d.scale)
          << ", aligned_to_color: " << (d.aligned_to_color ? "true" : "false")
          << ",\n"
          << std::string(cont, ' ') << "subpixel: " << FormatDouble(d.subpixel)
          << ", baseline: " << FormatDouble(d.baseline) << "}\n";
      break;
    case DepthSource::kStereo:
      out << ind
          << "depth: {source: stereo, subpixel: " << FormatDouble(d.subpixel)
          << "}\n";
      break;
    case DepthSource::kNone:
      out << ind << "depth: {source: none}\n";
      break;
  }
  out << ind << "corner_sigma_px: " << FormatDouble(c.corner_sigma_px) << "\n";
  if (c.right) {
    const StereoPartner& r = *c.right;
    out << ind << "right:\n";
    out << ind << "  color: " << IntrinsicsYaml(r.color, cont + 2) << "\n";
    out << ind << "  T_left_right: {xyz: " << FormatVector3(r.T_left_right.t)
        << ", quat_xyzw: " << FormatQuaternion(r.T_left_right.q);
    if (r.covariance) {
      out << ",\n" << std::string(cont + 2, ' ') << "covariance: [";
      for (int i = 0; i < 36; ++i) {
        if (i && i % 6 == 0)
          out << ",\n" << std::string(cont + 15, ' ');
        else if (i)
          out << ", ";
        out << FormatDouble((*r.covariance)(i / 6, i % 6));
      }
      out << "]";
    }
    out << "}\n";
  }
}

std::string ImagesYaml(const ViewImages& im) {
  std::string out = "{color: " + FormatString(im.color);
  if (!im.right.empty()) out += ", right: " + FormatString(im.right);
  if (!im.depth.empty()) out += ", depth: " + FormatString(im.depth);
  return out + "}";
}

// A view of a cameras: session: its images per camera, then its poses.
void WriteListView(const Session& s, const View& v, std::ostringstream* o) {
  std::ostringstream& out = *o;
  const char* first = "  - ";
  if (!v.color.empty()) {
    out << first << "images:\n";
    first = "    ";
    out << "      " << FormatString(s.camera->name) << ": "
        << ImagesYaml({v.color, v.right, v.depth}) << "\n";
    for (size_t k = 0; k < s.more_cameras.size() && k < v.more.size(); ++k) {
      if (v.more[k].Empty()) continue;
      out << "      " << FormatString(s.more_cameras[k].name) << ": "
          << ImagesYaml(v.more[k]) << "\n";
    }
  }
  if (v.target_pose) {
    out << first << "target_pose: " << PoseYaml(*v.target_pose) << "\n";
    first = "    ";
  }
  if (v.arm_pose) {
    out << first << "arm_pose: " << PoseYaml(*v.arm_pose) << "\n";
    first = "    ";
  }
  if (std::string(first) == "  - ") out << "  - {}\n";
}

}  // namespace

std::string BoardToYaml(const Board& b) {
  using yaml_io::FormatDouble;
  using yaml_io::FormatString;
  using yaml_io::FormatVector3;
  std::ostringstream out;
  out << "board:\n";
  const Target& t = b.target;
  if (t.IsMarker()) {
    out << "  marker: {dictionary: " << FormatString(b.marker.dictionary)
        << ", id: " << b.marker.id << ", size: " << FormatDouble(b.marker.size)
        << "}\n";
  } else if (t.IsExternal()) {
    out << "  target: {type: external}\n";
  } else {
    out << "  target: {type: " << FormatString(t.type);
    const std::string counts =
        "[" + std::to_string(t.nx) + ", " + std::to_string(t.ny) + "]";
    if (t.type == "chessboard") {
      out << ", inner_corners: " << counts
          << ", square: " << FormatDouble(t.square);
    } else if (t.type == "charuco") {
      out << ", squares: " << counts << ", square: " << FormatDouble(t.square)
          << ", marker: " << FormatDouble(t.marker);
    } else {
      out << ", markers: " << counts << ", marker: " << FormatDouble(t.marker)
          << ", separation: " << FormatDouble(t.separation);
    }
    if (!t.dictionary.empty()) {
      out << ",\n           dictionary: " << FormatString(t.dictionary)
          << ", first_id: " << t.first_id;
    }
    out << "}\n";
  }
  if (b.mount != "fixed") out << "  mount: " << FormatString(b.mount) << "\n";
  out << "  dots:" << (b.dots.empty() ? " []" : "") << "\n";
  for (const Dot& d : b.dots) {
    out << "    - {id: " << d.id << ", xyz: " << FormatVector3(d.xyz) << "}\n";
  }
  if (b.top) {
    if (b.top->xyz) {
      out << "  top: {xyz: " << FormatVector3(*b.top->xyz) << "}\n";
    } else {
      out << "  top: {}\n";
    }
  }
  out << "  tolerance: {in_plane: " << FormatDouble(b.tolerance.in_plane)
      << ", flatness: " << FormatDouble(b.tolerance.flatness) << "}\n";
  if (b.divot) {
    out << "  divot: {cone_angle_deg: " << FormatDouble(b.divot->cone_angle_deg)
        << ", depth_m: " << FormatDouble(b.divot->depth_m) << "}\n";
  }
  return out.str();
}

std::string SessionToYaml(const Session& s) {
  std::ostringstream out;
  out << "format: " << FormatString(s.format) << "\n";
  out << "name: " << FormatString(s.name) << "\n";
  out << BoardToYaml(s.board);
  out << "arms:" << (s.arms.empty() ? " []" : "") << "\n";
  for (const Arm& a : s.arms) {
    out << "  - name: " << FormatString(a.name) << "\n";
    out << "    touch_sigma: " << FormatDouble(a.touch_sigma) << "\n";
    out << "    touches:" << (a.touches.empty() ? " []" : "") << "\n";
    for (const Touch& t : a.touches) {
      out << "      - {dot: "
          << (t.is_top ? std::string("top") : std::to_string(t.dot));
      if (t.samples.size() == 1) {
        out << ", xyz: " << FormatVector3(t.samples[0]);
      } else {
        out << ", samples: [";
        for (size_t k = 0; k < t.samples.size(); ++k) {
          out << (k ? ", " : "") << FormatVector3(t.samples[k]);
        }
        out << "]";
      }
      out << "}\n";
    }
  }
  const bool list = s.cameras_list || s.NeedsCamerasList();
  if (s.camera && !list) {
    out << "camera:\n";
    WriteCamera(*s.camera, "  ", "  ", &out);
  } else if (s.camera) {
    out << "cameras:\n";
    for (const Camera* c : s.Cameras()) WriteCamera(*c, "  - ", "    ", &out);
  }
  if (s.camera || !s.views.empty()) {
    out << "views:" << (s.views.empty() ? " []" : "") << "\n";
    for (const View& v : s.views) {
      if (list) {
        WriteListView(s, v, &out);
        continue;
      }
      const char* sep = "";
      out << "  - {";
      if (!v.color.empty()) {
        out << "color: " << FormatString(v.color);
        sep = ",\n     ";
      }
      if (!v.depth.empty()) out << ", depth: " << FormatString(v.depth);
      if (v.target_pose) {
        out << sep << "target_pose: " << PoseYaml(*v.target_pose);
        sep = ",\n     ";
      }
      if (v.arm_pose) out << sep << "arm_pose: " << PoseYaml(*v.arm_pose);
      out << "}\n";
    }
  }
  return out.str();
}

void SaveSession(const Session& session, const fs::path& dir, bool overwrite) {
  WriteFileAtomic(dir / "session.yaml", SessionToYaml(session), overwrite);
}

}  // namespace touchcal
