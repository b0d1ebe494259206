// OpenCV's predefined ArUco / AprilTag dictionaries by name: the one table
// of names that sessions, importers, the front end and the simulator use.
#pragma once

#include <opencv2/aruco.hpp>
#include <string>
#include <vector>

namespace touchcal {

// The cv::aruco::PREDEFINED_DICTIONARY_NAME of an OpenCV dictionary name
// ("DICT_4X4_50", ..., "DICT_APRILTAG_36h11"), or -1 if unknown.
int ArucoDictionaryId(const std::string& name);

// The name of a cv::aruco::PREDEFINED_DICTIONARY_NAME value, or "" if none.
std::string ArucoDictionaryName(int id);

// Every known name, in OpenCV's order.
const std::vector<std::string>& ArucoDictionaryNames();

// "'<name>' is not an OpenCV predefined dictionary; expected one of ...":
// the message for an unknown name.
std::string UnknownDictionaryMessage(const std::string& name);

// The dictionary of a known name; an unknown one is an InputError naming
// file and field.
cv::Ptr<cv::aruco::Dictionary> ArucoDictionary(const std::string& name,
                                               const std::string& file,
                                               const std::string& field);

}  // namespace touchcal
