// The workbench's static files, compiled in at build time (web/CMakeLists.txt): the page and its
// scripts from web/assets/, three.js and highlight.js from Debian's libjs-three and
// libjs-highlight.js. Served under /assets/NAME (the page itself at /).
#pragma once

#include <string_view>
#include <vector>

namespace skl::web {

struct WebAsset {
  std::string_view name, content;
};
const std::vector<WebAsset>& assets();         // web/assets/
const std::vector<WebAsset>& vendor_assets();  // from /usr/share/javascript, by their paths there

}  // namespace skl::web
