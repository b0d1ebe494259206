// Shared by the fuzz targets: a private scratch folder, and a failure that
// libFuzzer reports as a crash (and keeps the input of).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace touchcal::fuzz {

// A folder under the temp dir owned by this process, created once.
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() /
                   ("touchcal-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// A broken invariant: print why and abort, so that libFuzzer saves the input.
[[noreturn]] inline void Fail(const std::string& why,
                              const std::string& detail = "") {
  std::fprintf(stderr, "fuzz invariant broken: %s\n%s\n", why.c_str(),
               detail.c_str());
  std::abort();
}

}  // namespace touchcal::fuzz
