#include "sim/colors.h"

#include <algorithm>
#include <cctype>
#include <utility>

namespace skl::sim {

namespace {
// cap_options (Ravens) palette, plus a few common names.
const std::vector<std::pair<std::string, Rgb>>& table() {
  static const std::vector<std::pair<std::string, Rgb>> t = {
      {"red", {255, 87, 89}},     {"green", {89, 169, 79}},   {"blue", {78, 121, 167}},
      {"yellow", {237, 201, 72}}, {"orange", {242, 142, 43}}, {"purple", {176, 122, 161}},
      {"pink", {255, 157, 167}},  {"cyan", {118, 183, 178}},  {"brown", {156, 117, 95}},
      {"gray", {186, 176, 172}},  {"white", {245, 245, 245}}, {"black", {40, 40, 40}},
  };
  return t;
}
}  // namespace

const std::vector<std::string>& color_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, rgb] : table()) n.push_back(name);
    return n;
  }();
  return names;
}

std::optional<Rgb> color_rgb(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "grey") lower = "gray";
  for (const auto& [n, rgb] : table())
    if (n == lower) return rgb;
  return std::nullopt;
}

}  // namespace skl::sim
