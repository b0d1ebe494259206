#include "touchcal/methods.h"

#include "touchcal/errors.h"

namespace touchcal {

const std::vector<MethodInfo>& MethodTable() {
  static const std::vector<MethodInfo> kTable = {
      {Method::kRefined, "refined", nullptr,
       "the joint problem (touches, target points, depth, board) seeded by the "
       "closed form"},
      {Method::kClosedForm, "closed-form", nullptr,
       "the seed paper's closed form per tool, averaged over views"},
      {Method::kKabsch, "kabsch", nullptr,
       "Horn/Umeyama registration of the touched points"},
      {Method::kMono, "mono", nullptr,
       "dvrk_camera_registration's baseline: left-eye marker PnP (IPPE), "
       "OpenCV Horaud hand-eye on an arm"},
      {Method::kStereoTriangulation, "stereo-triangulation", nullptr,
       "both eyes' points triangulated and registered (Kabsch) per view, then "
       "the closed form's chain"},
      {Method::kOpencvTsai, "opencv-tsai", "tsai",
       "OpenCV calibrateHandEye, Tsai-Lenz"},
      {Method::kOpencvPark, "opencv-park", "park",
       "OpenCV calibrateHandEye, Park-Martin"},
      {Method::kOpencvHoraud, "opencv-horaud", "horaud",
       "OpenCV calibrateHandEye, Horaud"},
      {Method::kOpencvAndreff, "opencv-andreff", "andreff",
       "OpenCV calibrateHandEye, Andreff"},
      {Method::kOpencvDaniilidis, "opencv-daniilidis", "daniilidis",
       "OpenCV calibrateHandEye, Daniilidis"},
      {Method::kOpencvShah, "opencv-shah", "shah",
       "OpenCV calibrateRobotWorldHandEye, Shah"},
      {Method::kOpencvLi, "opencv-li", "li",
       "OpenCV calibrateRobotWorldHandEye, Li"},
  };
  return kTable;
}

const MethodInfo& InfoOf(Method method) {
  for (const auto& m : MethodTable())
    if (m.method == method) return m;
  return MethodTable().front();
}

std::string MethodName(Method method) { return InfoOf(method).name; }

std::optional<Method> FindMethod(const std::string& name) {
  for (const auto& m : MethodTable())
    if (name == m.name) return m.method;
  return std::nullopt;
}

std::string MethodNameList() {
  std::string s;
  for (const auto& m : MethodTable())
    s += (s.empty() ? "" : ", ") + std::string(m.name);
  return s;
}

Method ParseMethod(const std::string& name, const std::string& field,
                   const std::string& file_for_errors) {
  if (auto m = FindMethod(name)) return *m;
  throw InputError(
      file_for_errors, field,
      "unknown method '" + name + "'; expected one of " + MethodNameList());
}

bool IsHandEye(Method method) { return InfoOf(method).hand_eye != nullptr; }

bool UsesViewsHandEye(Method method) {
  return IsHandEye(method) || method == Method::kMono;
}

bool MethodApplies(Method method, const MethodContext& context) {
  if (IsHandEye(method)) return context.arm_link;
  if (method == Method::kMono) return context.color_camera;
  if (method == Method::kStereoTriangulation) return context.stereo;
  return true;
}

std::string LossName(Loss loss) {
  switch (loss) {
    case Loss::kHuber:
      return "huber";
    case Loss::kCauchy:
      return "cauchy";
    case Loss::kSoftL1:
      return "soft-l1";
    case Loss::kNone:
      return "none";
  }
  return "none";
}

Loss ParseLoss(const std::string& name, const std::string& field,
               const std::string& file_for_errors) {
  for (Loss l : {Loss::kHuber, Loss::kCauchy, Loss::kSoftL1, Loss::kNone})
    if (name == LossName(l)) return l;
  throw InputError(file_for_errors, field,
                   "unknown robust loss '" + name +
                       "'; expected huber, cauchy, soft-l1 or none");
}

}  // namespace touchcal
