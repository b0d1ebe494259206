// What `--force` may replace when the output is a folder (import-session,
// simulate-session): only a folder that touchcal itself wrote.
#pragma once

#include <filesystem>

namespace touchcal {

// OutputError (exit 2) unless folder is absent, empty, or holds only what
// touchcal writes into a session folder:
//   - session.yaml, which must parse as a touchcal session,
//   - the image files its views name (and the folders they are in; color/
//     and depth/ may be empty),
//   - ground_truth.yaml and observations.yaml (simulate-session),
//   - touchcal's own temporaries (IsTouchcalTemporaryName).
// Anything else (another file, a symbolic link, a FIFO, a session.yaml that
// is not a session) would be lost by the replacement: the error names it
// (the first few, and how many more). A folder that is a symbolic link or
// not a folder is refused too.
void CheckReplaceableOutputFolder(const std::filesystem::path& folder);

}  // namespace touchcal
