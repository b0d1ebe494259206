// Input limits: the largest inputs touchcal accepts, checked before any
// large structure is built, so that a hostile or broken file is refused in
// bounded time and memory instead of exhausting the machine. Documented in
// docs/session-format.md ("Limits") and docs/robustness.md.
//
// Every limit is far above what a real recording needs: a session of the
// bundled kind has 3-50 views, 8-40 touches per arm, 1-5 samples per touch,
// a session.yaml of a few kB and 640x480 or 1280x720 images.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace touchcal::limits {

// Text inputs: session.yaml, calibration files, scenarios and the
// importers' YAML, XML, CSV and text files.
constexpr std::uintmax_t kMaxTextFileBytes = std::uintmax_t{16}
                                             << 20;  // 16 MiB
// Any one YAML scalar (a name, a path, a number), in bytes.
constexpr std::size_t kMaxStringBytes = 4096;
// Nesting of YAML collections (maps and sequences inside each other).
constexpr int kMaxYamlDepth = 64;
// YAML aliases (*name) in one file; touchcal never writes any.
constexpr std::size_t kMaxYamlAliases = 100;
// Entries of one YAML list or map, counted on the text before parsing: the
// parser's nodes take ~1 kB each (a plan of 10^6 dots took 1 GB before its
// limit of 10000 touches per arm could be checked). Ten times the largest
// list limit below.
constexpr std::size_t kMaxYamlEntries = 100000;

// Storage files of one rosbag2 bag folder (metadata.yaml's
// relative_file_paths; a split recording has one per --max-bag-size).
constexpr std::size_t kMaxBagStorageFiles = 1000;

// Session content.
constexpr std::size_t kMaxViews = 10000;
constexpr std::size_t kMaxArms = 32;
constexpr std::size_t kMaxCameras = 16;
constexpr std::size_t kMaxTouchesPerArm = 10000;
constexpr std::size_t kMaxSamplesPerTouch = 1000;

// Images. A session's images must be of its declared size; the declared
// size itself, and any image an importer reads (no size declared), is
// limited to kMaxImagePixels (50 Mpx) and kMaxImageSide per side.
constexpr std::uint64_t kMaxImagePixels = 50'000'000;
constexpr std::uint32_t kMaxImageSide = 32768;
constexpr std::uintmax_t kMaxImageFileBytes = std::uintmax_t{512}
                                              << 20;  // 512 MiB

// Depth points kept per view (a deterministic uniform subsample of the
// board's depth pixels). The refinement weighs a view's depth as at most
// RefineOptions::depth_effective_points (500) independent points, so more
// points add memory and time, not information.
constexpr std::size_t kMaxDepthPointsPerView = 8192;

// Longest piece of an input value quoted in a message.
constexpr std::size_t kMaxQuotedBytes = 60;

// value, or its first kMaxQuotedBytes bytes followed by
// "... (N bytes)"; control characters (NUL, newline, ...) shown as \xNN so
// that a message stays one line.
std::string QuotePrefix(const std::string& value,
                        std::size_t max_bytes = kMaxQuotedBytes);

// InputError(file) when the file is larger than max_bytes; what names the
// kind of file in the message ("text file", "image").
void CheckFileSize(const std::filesystem::path& file, std::uintmax_t max_bytes,
                   const std::string& what);

// The whole text file: an InputError naming it when it is missing, not a
// regular file (a FIFO, /dev/zero, a folder), larger than
// kMaxTextFileBytes or unreadable; how_to_fix ends the message of a missing
// or non-regular file. Every reader of a text input goes through it.
std::string ReadTextFile(
    const std::filesystem::path& file,
    const std::string& how_to_fix = "give a regular text file");

// Scans YAML text before it is parsed: InputError(file_for_errors) naming
// the line when a flow collection nests deeper than kMaxYamlDepth, when
// the block indentation is deeper than kMaxYamlDepth levels could need,
// when there are more than kMaxYamlAliases aliases, when one list or map
// has more than kMaxYamlEntries entries (flow entries between commas, block
// list entries "- "), or when a line is so long that a scalar on it exceeds
// kMaxStringBytes.
void CheckYamlText(const std::string& text, const std::string& file_for_errors);

}  // namespace touchcal::limits
