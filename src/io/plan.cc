// touchcal-plan/1 (include/touchcal/plan.h, docs/recording.md).
#include "touchcal/plan.h"

#include <yaml-cpp/yaml.h>

#include <set>
#include <sstream>

#include "src/io/session_internal.h"
#include "src/io/yaml_io.h"
#include "touchcal/errors.h"
#include "touchcal/limits.h"

namespace touchcal {

namespace fs = std::filesystem;
using yaml_io::Reader;

std::string PlannedTouch::Name() const {
  return is_top ? "top" : "dot " + std::to_string(dot);
}

std::string PlanTopics::Arm(const std::string& arm) const {
  auto it = arms.find(arm);
  return it != arms.end() ? it->second : "/" + arm + "/measured_cp";
}

size_t Plan::NumTouches() const {
  size_t n = 0;
  for (const auto& a : arms) n += a.dots.size();
  return n;
}

const PlanArm* Plan::FindArm(const std::string& name) const {
  for (const auto& a : arms)
    if (a.name == name) return &a;
  return nullptr;
}

namespace {

// A ROS graph resource name as a topic: '/'-separated tokens of letters,
// digits and '_', each starting with a letter (or '_' for private-ish
// names); absolute or relative. Checked here so that a typo such as
// "/PSM1 /measured_cp" is named in the plan, not as a missing topic later.
bool IsRosName(const std::string& s) {
  if (s.empty() || s == "/") return false;
  size_t i = s[0] == '/' ? 1 : 0;
  bool token_start = true;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '/') {
      if (token_start) return false;  // "//" or a trailing '/'
      token_start = true;
      continue;
    }
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
    const bool digit = c >= '0' && c <= '9';
    if (token_start && !(alpha || c == '_' || c == '~')) return false;
    if (!token_start && !(alpha || digit || c == '_')) return false;
    token_start = false;
  }
  return !token_start;
}

class PlanParser {
 public:
  explicit PlanParser(std::string file) : r_(std::move(file)) {}

  Plan Parse(const std::string& text) {
    const YAML::Node root = r_.Parse(text);
    if (!root.IsDefined() || root.IsNull())
      r_.Fail(root, "", "the file is empty; expected a touchcal-plan/1 map");
    r_.ExpectMap(root, "");
    Plan plan;
    const YAML::Node format =
        r_.Required(root, "", "format", "touchcal-plan/1");
    plan.format = r_.String(format, "format");
    const int minor = yaml_io::FormatMinorVersion(plan.format, "touchcal-plan");
    if (minor < 0)
      r_.Fail(format, "format",
              "'" + plan.format + "': this touchcal reads touchcal-plan/1");
    if (minor > 0)
      r_.WarnOnUnknownKeys("the file is " + plan.format +
                           ", newer than the touchcal-plan/1.0 that this "
                           "touchcal reads");
    plan.format = "touchcal-plan/1";
    r_.CheckKeys(root, "",
                 {"format", "name", "board", "camera", "arms", "topics"},
                 "a plan");
    // The board block through the session parser: the same checks and
    // messages as in a session.
    const BoardBlock block = BoardFromYaml(text, r_.file());
    plan.name = block.name;
    plan.board = block.board;
    if (Reader::Has(root, "camera")) ParseCamera(root["camera"], &plan);
    ParseArms(r_.Required(root, "", "arms",
                          "a list of {name, touch_sigma, dots} in the order "
                          "the arms touch"),
              &plan);
    if (Reader::Has(root, "topics")) ParseTopics(root["topics"], &plan);
    if (plan.camera.mount != "fixed" && !plan.FindArm(plan.camera.mount))
      r_.Fail(root["camera"]["mount"], "camera.mount",
              "'" + plan.camera.mount +
                  "' is not one of the plan's arms; list the arm that "
                  "carries the camera under arms (dots: [] if it touches "
                  "nothing), or say fixed");
    return plan;
  }

 private:
  void ParseCamera(const YAML::Node& node, Plan* plan) {
    r_.ExpectMap(node, "camera");
    r_.CheckKeys(node, "camera", {"name", "mount", "corner_sigma_px", "depth"},
                 "camera (the intrinsics come from the bag's camera_info)");
    PlanCamera& c = plan->camera;
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      const std::string field = "camera." + key;
      if (key == "name") {
        c.name = r_.String(kv.second, field);
      } else if (key == "mount") {
        c.mount = r_.String(kv.second, field);
        if (c.mount.empty())
          r_.Fail(kv.second, field, "is empty; say fixed or an arm's name");
      } else if (key == "corner_sigma_px") {
        c.corner_sigma_px =
            Sigma(kv.second, field, session_internal::kCornerSigma);
      } else if (key == "depth") {
        r_.ExpectMap(kv.second, field);
        r_.CheckKeys(kv.second, field, {"subpixel", "baseline"},
                     "camera.depth (the depth scale comes from the bag)");
        for (const auto& d : kv.second) {
          const std::string k = d.first.as<std::string>();
          if (k == "subpixel") {
            c.subpixel = Sigma(d.second, field + ".subpixel",
                               session_internal::kSubpixelSigma);
          } else if (k == "baseline") {
            c.baseline = Positive(d.second, field + ".baseline");
          }
        }
      }
    }
  }

  void ParseArms(const YAML::Node& node, Plan* plan) {
    r_.ExpectSequence(node, "arms");
    r_.AtMost(node, "arms", limits::kMaxArms, "arms");
    if (node.size() == 0)
      r_.Fail(node, "arms", "is empty; list the arms in the order they touch");
    std::set<std::string> names;
    for (size_t i = 0; i < node.size(); ++i) {
      const std::string path = yaml_io::Index("arms", i);
      const YAML::Node a = node[i];
      r_.ExpectMap(a, path);
      PlanArm arm;
      r_.CheckKeys(a, path, {"name", "touch_sigma", "dots"}, "an arm");
      arm.name =
          r_.String(r_.Required(a, path, "name", "the arm's name, e.g. PSM1"),
                    path + ".name");
      if (arm.name.empty() || !IsRosName(arm.name) ||
          arm.name.find('/') != std::string::npos)
        r_.Fail(a["name"], path + ".name",
                "'" + arm.name +
                    "' is not a usable arm name (letters, digits and _, "
                    "starting with a letter; it names /<ARM>/measured_cp)");
      if (!names.insert(arm.name).second)
        r_.Fail(a["name"], path + ".name",
                "'" + arm.name +
                    "' is listed twice; each arm once, with all its dots");
      if (Reader::Has(a, "touch_sigma"))
        arm.touch_sigma = Sigma(a["touch_sigma"], path + ".touch_sigma",
                                session_internal::kTouchSigma);
      const YAML::Node dots = r_.Required(
          a, path, "dots", "a list of dot ids and 'top' ([] for none)");
      r_.ExpectSequence(dots, path + ".dots");
      r_.AtMost(dots, path + ".dots", limits::kMaxTouchesPerArm,
                "touches per arm");
      std::set<std::string> seen;
      for (size_t k = 0; k < dots.size(); ++k) {
        const std::string field = yaml_io::Index(path + ".dots", k);
        PlannedTouch t;
        if (dots[k].IsScalar() && dots[k].Scalar() == "top") {
          t.is_top = true;
          if (!plan->board.top)
            r_.Fail(dots[k], field,
                    "'top', but the board has no top point; add board.top");
        } else {
          t.dot = DotId(dots[k], field);
          if (plan->board.DotIndex(t.dot) < 0) {
            std::ostringstream ids;
            for (size_t d = 0; d < plan->board.dots.size(); ++d)
              ids << (d ? ", " : "") << plan->board.dots[d].id;
            r_.Fail(dots[k], field,
                    "dot " + std::to_string(t.dot) +
                        " is not on the board (its dots: " + ids.str() +
                        (plan->board.top ? ", and top" : "") + ")");
          }
        }
        arm.dots.push_back(t);
        if (!t.is_top) seen.insert(std::to_string(t.dot));
      }
      // The session's rule, said at planning time: an arm that touches
      // needs 3 distinct dots (non-collinear: checked with the session).
      if (!arm.dots.empty() && seen.size() < 3)
        r_.Fail(dots, path + ".dots",
                arm.name + " touches " + std::to_string(seen.size()) +
                    " distinct dots; an arm that touches needs at least 3 "
                    "distinct, non-collinear dots (or dots: [] for none)");
      plan->arms.push_back(arm);
    }
  }

  void ParseTopics(const YAML::Node& node, Plan* plan) {
    r_.ExpectMap(node, "topics");
    r_.CheckKeys(node, "topics",
                 {"color", "depth", "camera_info", "right", "right_camera_info",
                  "touch_pedal", "view_pedal", "arms"},
                 "topics");
    PlanTopics& t = plan->topics;
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      const std::string field = "topics." + key;
      if (key == "arms") {
        r_.ExpectMap(kv.second, field);
        for (const auto& a : kv.second) {
          const std::string arm = a.first.as<std::string>();
          if (!plan->FindArm(arm))
            r_.Fail(a.first, field + "." + arm,
                    "'" + arm + "' is not one of the plan's arms");
          t.arms[arm] = Topic(a.second, field + "." + arm);
        }
        continue;
      }
      std::string* slot = key == "color"               ? &t.color
                          : key == "depth"             ? &t.depth
                          : key == "camera_info"       ? &t.camera_info
                          : key == "touch_pedal"       ? &t.touch_pedal
                          : key == "view_pedal"        ? &t.view_pedal
                          : key == "right"             ? &t.right
                          : key == "right_camera_info" ? &t.right_camera_info
                                                       : nullptr;
      if (slot) *slot = Topic(kv.second, field);
    }
    // One pedal for both would make every press a touch and a view.
    if (t.view_pedal == t.touch_pedal)
      r_.Fail(Reader::Has(node, "view_pedal") ? node["view_pedal"] : node,
              "topics.view_pedal",
              "is the touch pedal's topic too (" + t.touch_pedal +
                  "); give the view pedal its own topic (the dVRK's "
                  "camera pedal, /footpedals/camera)");
    // A stereo pair (the endoscope) records no depth image.
    if (t.IsStereo()) {
      if (Reader::Has(node, "depth"))
        r_.Fail(node["depth"], "topics.depth",
                "a stereo pair (topics.right) has no depth topic");
      t.depth.clear();
    }
    if (t.right.empty() != t.right_camera_info.empty())
      r_.Fail(node,
              t.right.empty() ? "topics.right" : "topics.right_camera_info",
              "a stereo pair needs both right and right_camera_info");
  }

  // A dot id (an integer); a word is a typo of top or not a dot at all.
  int DotId(const YAML::Node& node, const std::string& field) {
    if (node.IsScalar() &&
        node.Scalar().find_first_not_of("+-0123456789") != std::string::npos)
      r_.Fail(node, field,
              "'" + node.Scalar() +
                  "' is not a dot: expected a dot id (an integer) or top" +
                  yaml_io::DidYouMean(node.Scalar(), {"top"}));
    return r_.Int(node, field);
  }

  std::string Topic(const YAML::Node& node, const std::string& field) {
    const std::string s = r_.String(node, field);
    if (!IsRosName(s))
      r_.Fail(node, field,
              "'" + s + "' is not a ROS topic name (e.g. /PSM1/measured_cp)");
    return s;
  }

  double Positive(const YAML::Node& node, const std::string& field) {
    const double v = r_.Double(node, field);
    if (!(v > 0)) r_.Fail(node, field, "must be positive");
    return v;
  }

  double Sigma(const YAML::Node& node, const std::string& field,
               const session_internal::SigmaRange& range) {
    const double v = Positive(node, field);
    session_internal::CheckSigma(r_, node, field, v, range);
    return v;
  }

  Reader r_;
};

}  // namespace

Plan PlanFromYaml(const std::string& yaml, const std::string& file_for_errors) {
  PlanParser parser(file_for_errors);
  try {
    return parser.Parse(yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(file_for_errors, "",
                     std::string("unexpected YAML structure: ") + e.what());
  }
}

Plan LoadPlan(const fs::path& file) {
  const std::string text = yaml_io::ReadTextFile(
      file, "pass a touchcal-plan/1 file (docs/recording.md)");
  return PlanFromYaml(text, file.string());
}

std::string PlanToYaml(const Plan& plan) {
  using yaml_io::FormatDouble;
  using yaml_io::FormatString;
  std::ostringstream os;
  os << "format: touchcal-plan/1\n";
  if (!plan.name.empty()) os << "name: " << FormatString(plan.name) << "\n";
  os << BoardToYaml(plan.board);
  const PlanCamera& c = plan.camera;
  os << "camera: {name: " << FormatString(c.name)
     << ", mount: " << FormatString(c.mount)
     << ", corner_sigma_px: " << FormatDouble(c.corner_sigma_px)
     << ", depth: {subpixel: " << FormatDouble(c.subpixel)
     << ", baseline: " << FormatDouble(c.baseline) << "}}\n";
  os << "arms:\n";
  for (const auto& a : plan.arms) {
    os << "  - {name: " << FormatString(a.name)
       << ", touch_sigma: " << FormatDouble(a.touch_sigma) << ", dots: [";
    for (size_t k = 0; k < a.dots.size(); ++k)
      os << (k ? ", " : "")
         << (a.dots[k].is_top ? std::string("top")
                              : std::to_string(a.dots[k].dot));
    os << "]}\n";
  }
  const PlanTopics& t = plan.topics;
  os << "topics:\n";
  os << "  color: " << t.color << "\n";
  if (!t.depth.empty()) os << "  depth: " << t.depth << "\n";
  os << "  camera_info: " << t.camera_info << "\n";
  if (t.IsStereo()) {
    os << "  right: " << t.right << "\n";
    os << "  right_camera_info: " << t.right_camera_info << "\n";
  }
  os << "  touch_pedal: " << t.touch_pedal << "\n";
  os << "  view_pedal: " << t.view_pedal << "\n";
  if (!t.arms.empty()) {
    os << "  arms:\n";
    for (const auto& [arm, topic] : t.arms)
      os << "    " << arm << ": " << topic << "\n";
  }
  return os.str();
}

void PlanTopics::UseDvrkStereo() {
  color = "/jhu_daVinci/left/image_raw";
  camera_info = "/jhu_daVinci/left/camera_info";
  right = "/jhu_daVinci/right/image_raw";
  right_camera_info = "/jhu_daVinci/right/camera_info";
  depth.clear();
}

Plan PlanForSession(const Session& session) {
  Plan plan;
  plan.name = session.name;
  plan.board = session.board;
  if (session.camera) {
    plan.camera.name = session.camera->name;
    plan.camera.mount = session.camera->mount;
    plan.camera.corner_sigma_px = session.camera->corner_sigma_px;
    plan.camera.subpixel = session.camera->depth.subpixel;
    plan.camera.baseline = session.camera->depth.baseline;
    if (session.camera->IsStereo()) plan.topics.UseDvrkStereo();
  }
  for (const auto& a : session.arms) {
    PlanArm arm;
    arm.name = a.name;
    arm.touch_sigma = a.touch_sigma;
    for (const auto& t : a.touches) arm.dots.push_back({t.is_top, t.dot});
    plan.arms.push_back(arm);
  }
  return plan;
}

}  // namespace touchcal
