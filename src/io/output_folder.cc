#include "touchcal/output_folder.h"

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "touchcal/errors.h"
#include "touchcal/file_util.h"
#include "touchcal/session.h"

namespace touchcal {

namespace fs = std::filesystem;

namespace {

// At most this many unexpected entries are named in the error.
constexpr size_t kNamedEntries = 5;

std::string Generic(const fs::path& p) {
  return p.lexically_normal().generic_string();
}

}  // namespace

void CheckReplaceableOutputFolder(const fs::path& folder) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(folder, ec);
  if (ec || !fs::exists(st)) return;
  const std::string quoted = "'" + folder.string() + "'";
  if (fs::is_symlink(st) || !fs::is_directory(st)) {
    throw OutputError(quoted +
                      ": exists and is not a folder; refusing to replace it, "
                      "choose another output");
  }
  // The files touchcal writes into a session folder.
  std::set<std::string> allowed_files = {"ground_truth.yaml",
                                         "observations.yaml"};
  std::set<std::string> allowed_dirs = {"color", "depth"};
  const fs::path yaml = folder / "session.yaml";
  const fs::file_status yaml_st = fs::symlink_status(yaml, ec);
  if (fs::exists(yaml_st)) {
    std::string why;
    if (!fs::is_regular_file(yaml_st)) {
      why = "is not a regular file";
    } else {
      std::ifstream in(yaml, std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      if (!in && !in.eof()) {
        why = "cannot be read";
      } else {
        try {
          const Session s =
              SessionFromYaml(text.str(), folder, false, yaml.string());
          allowed_files.insert("session.yaml");
          for (const View& v : s.views) {
            // Every image of the view: the first camera's and the other
            // cameras' (a right eye, <camera>/color/...).
            std::vector<std::string> images = {v.color, v.depth, v.right};
            for (const ViewImages& im : v.more)
              images.insert(images.end(), {im.color, im.depth, im.right});
            for (const std::string& rel : images) {
              if (rel.empty()) continue;
              fs::path p = fs::path(rel).lexically_normal();
              if (p.is_absolute() || p.empty() || *p.begin() == "..") continue;
              allowed_files.insert(Generic(p));
              for (p = p.parent_path(); !p.empty(); p = p.parent_path()) {
                allowed_dirs.insert(Generic(p));
              }
            }
          }
        } catch (const InputError& e) {
          why = std::string("is not a touchcal session (") + e.what() + ")";
        }
      }
    }
    if (!why.empty()) {
      throw OutputError(quoted + ": its session.yaml " + why +
                        "; --force replaces only a session folder that "
                        "touchcal wrote, and this one would be lost. Choose "
                        "another output, or move the folder away.");
    }
  }
  std::vector<std::string> unexpected;
  size_t total = 0;
  fs::recursive_directory_iterator it(folder, fs::directory_options::none, ec),
      end;
  if (ec) {
    throw OutputError(quoted +
                      ": cannot list the folder to check what "
                      "--force would replace: " +
                      ec.message());
  }
  for (; it != end; it.increment(ec)) {
    if (ec) {
      throw OutputError(quoted +
                        ": cannot list the folder to check what "
                        "--force would replace: " +
                        ec.message());
    }
    const fs::path rel = it->path().lexically_relative(folder);
    const std::string name = Generic(rel);
    const fs::file_status est = it->symlink_status(ec);
    bool ok = false;
    if (IsTouchcalTemporaryName(rel.filename().string())) {
      ok = true;
      if (fs::is_directory(est)) it.disable_recursion_pending();
    } else if (fs::is_directory(est)) {
      ok = allowed_dirs.count(name) > 0;
      if (!ok) it.disable_recursion_pending();
    } else if (fs::is_regular_file(est)) {
      ok = allowed_files.count(name) > 0;
    }
    if (ok) continue;
    ++total;
    if (unexpected.size() < kNamedEntries) {
      unexpected.push_back(name + (fs::is_directory(est) ? "/" : ""));
    }
  }
  if (total == 0) return;
  std::string list;
  for (const std::string& u : unexpected) {
    list += (list.empty() ? "" : ", ") + u;
  }
  if (total > unexpected.size()) {
    list += " and " + std::to_string(total - unexpected.size()) + " more";
  }
  throw OutputError(
      quoted +
      ": --force replaces only a folder that touchcal wrote (a "
      "session.yaml and the images it names), but this one also holds " +
      list +
      ", which would be lost. Move them away, or choose another "
      "output.");
}

}  // namespace touchcal
