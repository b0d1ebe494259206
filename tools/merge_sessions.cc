// merge-sessions: the camera views of one session with the arms' touches of
// others, into a new session (docs/recording.md, section 11): e.g. the
// arm-only session autotouch writes with the views of the simulated session
// (or of a record-session recording of the same board).
//
//   merge-sessions --views SESSION --arms SESSION[,SESSION...] --output DIR
//                  [--name NAME] [--force]
//
// The result: the --views session's board, camera, views (images copied as
// color/NNN.png, depth/ or right/NNN.png) and arms, each arm of an --arms
// session replacing the arm of the same name (or added). Every --arms
// session must hold the same board. Exit codes: 0 written; 2 usage or a
// refused output; 3 a bad session, another board, or a camera list.
#include <gflags/gflags.h>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "touchcal/acquisition.h"
#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/session.h"
#include "touchcal/tool_main.h"

DEFINE_string(views, "", "the session whose board, camera and views to take");
DEFINE_string(arms, "",
              "comma-separated sessions whose arms (touches) to take; each "
              "replaces the arm of the same name");
DEFINE_string(output, "", "the session folder to write");
DEFINE_string(name, "", "the session name (default: the --views session's)");
DEFINE_bool(force, false, "replace a session folder at --output");

namespace touchcal {
namespace {

namespace fs = std::filesystem;

void CheckSameBoard(const Board& want, const Session& s) {
  bool same = want.dots.size() == s.board.dots.size() &&
              want.divot.has_value() == s.board.divot.has_value();
  for (size_t i = 0; same && i < want.dots.size(); ++i)
    same = want.dots[i].id == s.board.dots[i].id &&
           (want.dots[i].xyz - s.board.dots[i].xyz).norm() < 1e-9;
  if (!same)
    throw InputError((s.dir / "session.yaml").string(), "board",
                     "is not the board of --views " + FLAGS_views +
                         " (the dots' ids or positions, or the divots, "
                         "differ); merge sessions of one board");
}

void PutArm(const Arm& arm, Session* merged) {
  for (Arm& a : merged->arms)
    if (a.name == arm.name) {
      a = arm;
      return;
    }
  merged->arms.push_back(arm);
}

// The views session's images, renamed as WriteAcquiredSession writes them.
AcquiredSession WithImages(const Session& views, Session merged) {
  AcquiredSession out;
  for (size_t i = 0; i < merged.views.size(); ++i) {
    View& v = merged.views[i];
    char name[32];
    std::snprintf(name, sizeof name, "%03zu.png", i);
    out.color.push_back(LoadColorImage(views, i));
    v.color = std::string("color/") + name;
    if (!v.right.empty()) {
      out.right.push_back(LoadRightImage(views, i));
      v.right = std::string("right/") + name;
    }
    if (!v.depth.empty()) {
      out.depth.push_back(LoadDepthImage(views, i));
      v.depth = std::string("depth/") + name;
    }
  }
  out.session = std::move(merged);
  return out;
}

int Run() {
  if (FLAGS_views.empty() || FLAGS_arms.empty() || FLAGS_output.empty())
    throw UsageError(
        "--views, --arms and --output are required: merge-sessions --views "
        "SESSION --arms SESSION --output DIR");
  const Session views = LoadSession(FLAGS_views);
  if (!views.more_cameras.empty())
    throw InputError((views.dir / "session.yaml").string(), "cameras",
                     "a list of cameras is not merged; give a session of "
                     "one camera");
  Session merged = views;
  if (!FLAGS_name.empty()) merged.name = FLAGS_name;
  std::istringstream list(FLAGS_arms);
  for (std::string dir; std::getline(list, dir, ',');) {
    const Session arms = LoadSession(dir);
    CheckSameBoard(views.board, arms);
    for (const Arm& a : arms.arms) PutArm(a, &merged);
    CheckOutputOutsideSession(FLAGS_output, arms.dir);
  }
  CheckOutputOutsideSession(FLAGS_output, views.dir);
  ValidateSession(merged);
  const Session written = WriteAcquiredSession(WithImages(views, merged),
                                               FLAGS_output, FLAGS_force);
  std::cerr << "merge-sessions: wrote " << FLAGS_output << ": "
            << written.views.size() << " views of " << FLAGS_views << ", "
            << written.arms.size() << " arms" << std::endl;
  return 0;
}

}  // namespace
}  // namespace touchcal

int main(int argc, char** argv) {
  return touchcal::RunToolMain("merge-sessions", [&] {
    touchcal::ParseToolFlags(
        "merge-sessions --views SESSION --arms SESSION[,SESSION...] --output "
        "DIR [--name NAME] [--force]",
        &argc, &argv);
    return touchcal::Run();
  });
}
