// Safe file output and session-relative paths.
//
// Outputs are never half-written: WriteFileAtomic writes a temporary file in
// the target folder and renames it over the target, so a reader sees either
// the old file or the complete new one. Inputs are never touched: tools check
// with CheckOutputOutsideSession() that their output does not land inside the
// recording they read.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace touchcal {

// Writes content to path atomically (temporary file in the same folder, then
// rename). The folder must exist: a missing one is an OutputError naming it
// (CheckOutputFolderExists), never created. Without overwrite, an existing
// path is an OutputError that names it and tells to use --force. Any I/O
// failure is an OutputError; the temporary file is removed.
// The target must be absent or a regular file: a symbolic link, FIFO,
// device, socket or folder is an OutputError (rename() would replace the
// node itself, e.g. the /dev/stdout link, with a regular file).
void WriteFileAtomic(const std::filesystem::path& path,
                     const std::string& content, bool overwrite);

// Several files that form one output (e.g. a report page and its PNG): every
// file is written to a temporary beside its target first; only when all of
// them are complete are they renamed in. A failure while writing (a full
// disk) leaves every target as it was; a failure while renaming puts back
// what was already renamed (the old file, kept as a hard link, or nothing).
// The same checks as WriteFileAtomic for each path.
void WriteFilesAtomic(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files,
    bool overwrite);

// OutputError when path exists and is not a regular file (a symbolic link,
// FIFO, device, socket or folder), naming what it is. Absent is fine.
void CheckRegularFileOrAbsent(const std::filesystem::path& path);

// Temporaries that a killed run leaves behind are removed by the next run
// that writes into the same folder. touchcal's temporaries are hidden and
// carry the writer's process id:
//   .NAME.tmp.PID.N         a file being written (WriteFileAtomic)
//   .NAME.KIND-tmp.PID.N    a folder being built (KIND: import, sim, ...)
//   .NAME.KIND-old.PID.N    the old folder during a swap without
//                           RENAME_EXCHANGE (ReplaceFolderAtomic)
// An entry is stale when process PID no longer exists (kill(PID, 0) fails
// with ESRCH). Stale entries are removed, except a "-old" folder whose NAME
// is missing: that is the only copy of the old output and is renamed back to
// NAME. Each folder is cleaned once per process; returns the number of
// entries removed or restored. Errors are ignored (best effort).
int CleanStaleTemporaries(const std::filesystem::path& folder);

// True when name (a file name without folder) has the form of one of
// touchcal's temporaries above (whatever the process).
bool IsTouchcalTemporaryName(const std::string& name);

// A new, empty, hidden folder beside target (".NAME.KIND-tmp.PID.N" in
// target's parent), to build a folder output in before ReplaceFolderAtomic.
// Cleans the parent's stale temporaries first. OutputError on failure.
std::filesystem::path CreateTemporaryFolderBeside(
    const std::filesystem::path& target, const std::string& kind);

// Puts the complete folder tmp (from CreateTemporaryFolderBeside) at target.
// When target does not exist: renameat2(RENAME_NOREPLACE). When it exists
// (the caller checked that it may be replaced): renameat2(RENAME_EXCHANGE),
// one atomic step, so that at every moment target is either the complete
// old folder or the complete new one; the old one (now at tmp) is removed
// afterwards. On file systems without RENAME_EXCHANGE the old folder is
// first renamed to ".NAME.KIND-old.PID.N", which CleanStaleTemporaries puts
// back if the run dies before the new one is in. OutputError on failure
// (tmp is removed, target left as it was).
void ReplaceFolderAtomic(const std::filesystem::path& tmp,
                         const std::filesystem::path& target);

// OutputError when the folder that output would be written into (its parent;
// "." for a bare name) does not exist or is not a folder, naming that
// folder. For a file output this is the file's folder; for a folder output
// (a session folder) it is the folder's parent: touchcal creates at most the
// last component of an output path, so a mistyped path is refused instead of
// silently creating a tree of folders.
void CheckOutputFolderExists(const std::filesystem::path& output);

// The path of a file named inside a session (relative to session_dir).
// Rejects, with an InputError naming file_for_errors and field: empty paths,
// absolute paths, and paths that leave session_dir lexically (../x) or
// through a symbolic link. Does not check that the file exists. An empty
// session_dir means the current folder.
std::filesystem::path ResolveInsideSession(
    const std::filesystem::path& session_dir, const std::string& relative,
    const std::string& file_for_errors, const std::string& field);

// True when path is session_dir itself or lies inside it (symbolic links
// resolved as far as the path exists).
bool IsInsideFolder(const std::filesystem::path& path,
                    const std::filesystem::path& folder);

// OutputError when output is inside the session folder: touchcal never writes
// into a recording unless the user asks for it explicitly.
void CheckOutputOutsideSession(const std::filesystem::path& output,
                               const std::filesystem::path& session_dir);

}  // namespace touchcal
