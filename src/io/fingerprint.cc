// SessionFingerprint (include/touchcal/session.h): 64-bit FNV-1a over the
// canonical session YAML and the images' bytes. A fingerprint tells
// sessions apart; it is not a cryptographic hash.
#include <cstdint>
#include <cstdio>
#include <fstream>

#include "touchcal/errors.h"
#include "touchcal/session.h"

namespace touchcal {

namespace {

class Fnv1a64 {
 public:
  void Add(const char* data, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      hash_ ^= static_cast<unsigned char>(data[i]);
      hash_ *= 0x100000001b3ULL;
    }
  }
  void Add(const std::string& s) {
    Add(s.data(), s.size());
    const char separator = '\0';
    Add(&separator, 1);
  }
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 0xcbf29ce484222325ULL;
};

void AddFile(const std::filesystem::path& file, const std::string& field,
             Fnv1a64* h) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError(file.string(), field,
                     "cannot be read for the session fingerprint");
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof(buf));
    h->Add(buf, static_cast<size_t>(in.gcount()));
  }
}

}  // namespace

std::string SessionFingerprint(const Session& session) {
  Session canonical = session;
  canonical.name.clear();
  // The same session written as camera: or as a one-camera cameras: list
  // is the same data.
  canonical.cameras_list = false;
  Fnv1a64 h;
  h.Add(SessionToYaml(canonical));
  if (!session.dir.empty()) {
    for (size_t i = 0; i < session.views.size(); ++i) {
      const View& v = session.views[i];
      const std::string field = "views[" + std::to_string(i) + "]";
      if (!v.color.empty())
        AddFile(session.dir / v.color, field + ".color", &h);
      if (!v.depth.empty())
        AddFile(session.dir / v.depth, field + ".depth", &h);
      if (!v.right.empty())
        AddFile(session.dir / v.right, field + ".right", &h);
      for (size_t k = 0; k < v.more.size(); ++k) {
        const std::string images =
            field + ".images." + session.more_cameras[k].name;
        for (const std::string* image :
             {&v.more[k].color, &v.more[k].right, &v.more[k].depth})
          if (!image->empty()) AddFile(session.dir / *image, images, &h);
      }
    }
  }
  char out[32];
  std::snprintf(out, sizeof(out), "fnv1a64:%016llx",
                static_cast<unsigned long long>(h.value()));
  return out;
}

}  // namespace touchcal
