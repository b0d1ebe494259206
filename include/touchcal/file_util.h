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

namespace touchcal {

// Writes content to path atomically (temporary file in the same folder, then
// rename). The folder must exist: a missing one is an OutputError naming it
// (CheckOutputFolderExists), never created. Without overwrite, an existing
// path is an OutputError that names it and tells to use --force. Any I/O
// failure is an OutputError; the temporary file is removed.
void WriteFileAtomic(const std::filesystem::path& path,
                     const std::string& content, bool overwrite);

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
