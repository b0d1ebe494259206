// The simulator's ROS 1 bags (WriteSessionBag, simulate-session --format
// rosbag): each touch press lasts about 1 s, as docs/recording.md asks of
// an operator (it lasted 20 ms, one reading, before issue 25), and holds
// exactly the session's readings.
#include <gtest/gtest.h>

#include "tests/bag_press_util.h"
#include "tests/test_util.h"
#include "touchcal/plan.h"
#include "touchcal/ros_bag.h"

namespace touchcal {
namespace {

namespace fs = std::filesystem;

TEST(RosBagPresses, LastASecondAndHoldTheSessionsReadings) {
  TempDir dir;
  for (const char* name : {"paper-fixed-camera", "ecm-mounted"}) {
    SCOPED_TRACE(name);
    const Session s =
        LoadSession(fs::path(TOUCHCAL_SOURCE_DIR) / "datasets" / name);
    std::vector<cv::Mat> color, depth;
    for (size_t v = 0; v < s.views.size(); ++v) {
      color.push_back(LoadColorImage(s, v));
      depth.push_back(LoadDepthImage(s, v));
    }
    const fs::path bag = dir.path() / (std::string(name) + ".bag");
    const fs::path plan_file = dir.path() / (std::string(name) + ".plan.yaml");
    WriteSessionBag(s, color, depth, bag, plan_file);
    const Plan plan = LoadPlan(plan_file);
    ExpectOneSecondPresses(ReadBag(bag, plan), plan, s);
  }
}

}  // namespace
}  // namespace touchcal
