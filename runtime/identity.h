// A cheap fingerprint (stat calls only, no process started) of what rollouts run on: the
// skl-runtime executable and Debian's Python with numpy and scipy. A rebuilt runtime or an
// upgraded package changes it. Used by the persistent runtime's socket name and by skl test's
// cache key. Kept out of runtime.h so that what includes it does not recompile with it.
#pragma once

#include <string>

namespace skl::runtime {

// executable: skl-runtime; empty: find_runtime_executable(). Missing files count as absent.
std::string runtime_identity(const std::string& executable = "");

}  // namespace skl::runtime
