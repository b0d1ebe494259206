// The table of OpenCV's predefined dictionaries (touchcal/dictionaries.h).
#include "touchcal/dictionaries.h"

#include <utility>

#include "touchcal/errors.h"

namespace touchcal {

namespace {

const std::vector<std::pair<std::string, int>>& Table() {
  static const std::vector<std::pair<std::string, int>> kTable = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
  };
  return kTable;
}

}  // namespace

int ArucoDictionaryId(const std::string& name) {
  for (const auto& [n, id] : Table()) {
    if (n == name) return id;
  }
  return -1;
}

std::string ArucoDictionaryName(int id) {
  for (const auto& [n, i] : Table()) {
    if (i == id) return n;
  }
  return "";
}

const std::vector<std::string>& ArucoDictionaryNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const auto& entry : Table()) names.push_back(entry.first);
    return names;
  }();
  return kNames;
}

std::string UnknownDictionaryMessage(const std::string& name) {
  std::string names;
  for (const std::string& n : ArucoDictionaryNames()) {
    names += names.empty() ? "" : ", ";
    names += n;
  }
  return "'" + name +
         "' is not an OpenCV predefined dictionary; expected one of " + names;
}

cv::Ptr<cv::aruco::Dictionary> ArucoDictionary(const std::string& name,
                                               const std::string& file,
                                               const std::string& field) {
  const int id = ArucoDictionaryId(name);
  if (id < 0) throw InputError(file, field, UnknownDictionaryMessage(name));
  return cv::aruco::getPredefinedDictionary(id);
}

}  // namespace touchcal
