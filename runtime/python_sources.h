// Internal to runtime/: the Python sources of runtime/python/, compiled into skl-runtime (so no
// installed file can go missing or be edited behind skl's back). Generated: embed_python.cmake.
#pragma once

#include <vector>

namespace skl::runtime {

struct EmbeddedSource {
  const char* module;  // e.g. "utils.core_types"
  const char* file;    // e.g. "utils/core_types.py"
  const char* source;
  bool package;        // an __init__.py
};

// In load order: a module's imports come before it.
const std::vector<EmbeddedSource>& embedded_python_sources();

}  // namespace skl::runtime
