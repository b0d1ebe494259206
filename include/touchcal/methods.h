// The calibration methods, the robust losses of the joint problem, and the
// one table of their names (used by the tools' flags, compare-calibrations,
// study-accuracy and the files).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace touchcal {

enum class Method {
  kClosedForm,  // the seed paper's Algorithm 1 per tool
  kKabsch,      // Horn/Umeyama on the touched points
  kMono,        // dvrk_camera_registration: left-eye PnP, OpenCV Horaud
  kStereoTriangulation,  // both eyes triangulated, Kabsch per view
  kOpencvTsai,           // OpenCV hand-eye (arm-carried camera or board) ...
  kOpencvPark,
  kOpencvHoraud,
  kOpencvAndreff,
  kOpencvDaniilidis,
  kOpencvShah,  // ... and robot-world hand-eye
  kOpencvLi,
  kRefined,  // the joint problem, seeded by the closed form
};

struct MethodInfo {
  Method method;
  const char* name;      // "closed-form", "opencv-park", ...
  const char* hand_eye;  // OpenCV's name ("park"), or nullptr
  const char* summary;   // one line for --help and docs
};

// Every method, in the order tools list them.
const std::vector<MethodInfo>& MethodTable();
const MethodInfo& InfoOf(Method method);
std::string MethodName(Method method);
// The method of a name, or empty.
std::optional<Method> FindMethod(const std::string& name);
// The method of a name; InputError(file_for_errors, field) listing the
// names otherwise.
Method ParseMethod(const std::string& name, const std::string& field = "method",
                   const std::string& file_for_errors = "(options)");
// "refined, closed-form, kabsch, opencv-tsai, ..." (every name).
std::string MethodNameList();
// The OpenCV hand-eye methods (opencv-*): only with an arm link.
bool IsHandEye(Method method);
// Does the method place an arm-carried camera or board by a hand-eye on the
// views alone, never by the carrier's touches? The OpenCV methods and mono.
bool UsesViewsHandEye(Method method);

// What a session (or a simulated scenario) offers the methods.
struct MethodContext {
  bool arm_link = false;      // a camera or the board carried by an arm
  bool color_camera = false;  // a camera with colour images
  bool stereo = false;        // that camera has a right eye (Camera::right)
};
// The one applicability rule (AvailableSeedMethods, study-accuracy): the
// OpenCV methods need an arm link, mono a colour camera, stereo-triangulation
// a stereo camera; the others always apply.
bool MethodApplies(Method method, const MethodContext& context);

enum class Loss { kHuber, kCauchy, kSoftL1, kNone };
std::string LossName(Loss loss);  // "huber", "cauchy", "soft-l1", "none"
Loss ParseLoss(const std::string& name, const std::string& field = "loss",
               const std::string& file_for_errors = "(options)");

}  // namespace touchcal
