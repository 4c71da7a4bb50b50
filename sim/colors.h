// Named colours of scene objects (cap_options' palette) and their RGB for pictures.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace skl::sim {

struct Rgb {
  unsigned char r = 0, g = 0, b = 0;
  friend constexpr bool operator==(Rgb, Rgb) = default;
};

// The colour names skl knows, in a stable order.
const std::vector<std::string>& color_names();
// RGB of a named colour (case-insensitive), nullopt for an unknown name.
std::optional<Rgb> color_rgb(std::string_view name);
// The colour used for an object with no colour recorded.
constexpr Rgb k_default_object_rgb{170, 170, 170};

}  // namespace skl::sim
