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
  kOpencvTsai,  // OpenCV hand-eye (arm-carried camera or board) ...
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
bool IsHandEye(Method method);

enum class Loss { kHuber, kCauchy, kSoftL1, kNone };
std::string LossName(Loss loss);  // "huber", "cauchy", "soft-l1", "none"
Loss ParseLoss(const std::string& name, const std::string& field = "loss",
               const std::string& file_for_errors = "(options)");

}  // namespace touchcal
