// Writing touchcal-session/1 (docs/session-format.md): the canonical YAML
// that SessionFromYaml reads back bit-identically.
#include <sstream>

#include "src/io/yaml_io.h"
#include "touchcal/file_util.h"
#include "touchcal/session.h"

namespace touchcal {

namespace fs = std::filesystem;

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
  using yaml_io::FormatDouble;
  using yaml_io::FormatQuaternion;
  using yaml_io::FormatString;
  using yaml_io::FormatVector3;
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
  if (s.camera) {
    const Camera& c = *s.camera;
    out << "camera:\n";
    out << "  name: " << FormatString(c.name) << "\n";
    out << "  mount: " << FormatString(c.mount) << "\n";
    if (c.target_pose_sigma)
      out << "  target_pose_sigma: {translation: "
          << FormatDouble(c.target_pose_sigma->translation)
          << ", rotation: " << FormatDouble(c.target_pose_sigma->rotation)
          << "}\n";
  }
  if (s.camera && s.camera->has_color) {
    const Camera& c = *s.camera;
    const ColorIntrinsics& k = c.color;
    out << "  color: {width: " << k.width << ", height: " << k.height
        << ", fx: " << FormatDouble(k.fx) << ", fy: " << FormatDouble(k.fy)
        << ", cx: " << FormatDouble(k.cx) << ", cy: " << FormatDouble(k.cy)
        << ",\n          distortion: [";
    for (size_t i = 0; i < 5; ++i) {
      out << (i ? ", " : "") << FormatDouble(k.distortion[i]);
    }
    out << "]}\n";
    const DepthModel& d = c.depth;
    out << "  depth: {scale: " << FormatDouble(d.scale)
        << ", aligned_to_color: " << (d.aligned_to_color ? "true" : "false")
        << ",\n          subpixel: " << FormatDouble(d.subpixel)
        << ", baseline: " << FormatDouble(d.baseline) << "}\n";
    out << "  corner_sigma_px: " << FormatDouble(c.corner_sigma_px) << "\n";
  }
  if (s.camera || !s.views.empty()) {
    out << "views:" << (s.views.empty() ? " []" : "") << "\n";
    for (const View& v : s.views) {
      const char* sep = "";
      out << "  - {";
      if (!v.color.empty()) {
        out << "color: " << FormatString(v.color);
        sep = ",\n     ";
      }
      if (!v.depth.empty()) out << ", depth: " << FormatString(v.depth);
      if (v.target_pose) {
        out << sep << "target_pose: {xyz: " << FormatVector3(v.target_pose->t)
            << ", quat_xyzw: " << FormatQuaternion(v.target_pose->q) << "}";
        sep = ",\n     ";
      }
      if (v.arm_pose) {
        out << sep << "arm_pose: {xyz: " << FormatVector3(v.arm_pose->t)
            << ", quat_xyzw: " << FormatQuaternion(v.arm_pose->q) << "}";
      }
      out << "}\n";
    }
  }
  return out.str();
}

void SaveSession(const Session& session, const fs::path& dir, bool overwrite) {
  WriteFileAtomic(dir / "session.yaml", SessionToYaml(session), overwrite);
}

}  // namespace touchcal
