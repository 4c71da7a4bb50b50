// Shared by the fuzz targets (tests/fuzz/README.md): the input as text, a property check that
// stops the run, and a private scratch directory for the targets that need files.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>

#include "repo_format/records.h"

namespace skl::fuzz {

inline std::string_view text_of(const std::uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A broken property: libFuzzer reports the abort as a crash and saves the input.
[[noreturn]] inline void broken(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz property broken: %s\n%s\n", what, detail.c_str());
  std::abort();
}

#define SKL_FUZZ_REQUIRE(cond, detail)                             \
  do {                                                             \
    if (!(cond)) ::skl::fuzz::broken(#cond, std::string(detail)); \
  } while (0)

// A directory of this process's own, removed when it exits: on tmpfs when there is one, since the
// targets that need files write one per input.
inline const std::string& scratch_dir() {
  // Never destroyed: the exit handler below still needs it after static destructors have run.
  static const std::string& dir = *new std::string([] {
    std::string base = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : (getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    std::string tmpl = base + "/skl-fuzz-XXXXXX";
    if (!mkdtemp(tmpl.data())) {
      std::perror("mkdtemp");
      std::abort();
    }
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch_dir(), ec);
    });
    return tmpl;
  }());
  return dir;
}

// Appends an object to a scene the targets judge against (a zone is fixed, as scene specs make it).
inline void add_object(format::Scene& s, const char* id, const char* type, const char* color, std::array<double, 3> size,
                       std::array<double, 3> p) {
  format::SceneObject o;
  o.id = id;
  o.type = type;
  o.color = color;
  o.size = size;
  o.position = p;
  if (std::string(type) == "zone") o.category = "fixed";
  s.objects.push_back(o);
}

}  // namespace skl::fuzz
