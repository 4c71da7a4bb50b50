#include "sim/scene_spec.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iterator>
#include <map>
#include <utility>
#include <vector>

#include "sim/colors.h"
#include "sim/math.h"
#include "sim/relations.h"
#include "sim/rng.h"

namespace skl::sim {

namespace {

constexpr int k_max_objects = 60;
constexpr double k_table_z = -0.001;  // table surface in W, m
// The region object footprints must stay in: the workspace less a 3 cm margin (m, in W).
constexpr double k_x_min = 0.25 + 0.03, k_x_max = 0.75 - 0.03;
constexpr double k_y_min = -0.5 + 0.03, k_y_max = 0.5 - 0.03;
constexpr double k_min_gap = 0.01;  // between the footprints of placed objects, m
constexpr int k_attempts_per_object = 400;
constexpr int k_layout_attempts = 25;

// ---- the vocabulary ---------------------------------------------------------------------------

struct Noun {
  const char* singular;
  const char* plural;
};
constexpr Noun k_nouns[] = {{"block", "blocks"}, {"cube", "cubes"}, {"beam", "beams"}, {"cylinder", "cylinders"}, {"zone", "zones"}};

struct SizeWord {
  const char* word;
  double scale;       // of blocks, cubes, beams and cylinders
  double zone_side_mm;
};
constexpr SizeWord k_sizes[] = {{"tiny", 0.5, 60}, {"small", 0.75, 80}, {"medium", 1.0, 120}, {"big", 1.25, 160}, {"large", 1.25, 160}};

constexpr const char* k_number_words[] = {"zero", "one", "two",   "three", "four",   "five",  "six",
                                          "seven", "eight", "nine", "ten",  "eleven", "twelve"};

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

std::string known_words_hint() {
  std::vector<std::string> nouns, sizes;
  for (const auto& n : k_nouns) nouns.push_back(n.singular);
  for (const auto& s : k_sizes) sizes.push_back(s.word);
  return "colours: " + join(color_names(), ", ") + "; sizes: " + join(sizes, ", ") + "; objects: " + join(nouns, ", ") +
         " (singular or plural)";
}

// Optimal string alignment distance (Levenshtein with transpositions).
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i)
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

// The known word nearest `word` (edit distance at most 2 and less than its length), or "".
std::string suggestion(const std::string& word) {
  std::vector<std::string> vocab;
  for (const auto& n : k_nouns) {
    vocab.push_back(n.singular);
    vocab.push_back(n.plural);
  }
  for (const auto& c : color_names()) vocab.push_back(c);
  vocab.push_back("grey");
  for (const auto& s : k_sizes) vocab.push_back(s.word);
  for (const auto* w : k_number_words) vocab.push_back(w);
  std::string best;
  size_t best_d = 3;
  for (const auto& v : vocab) {
    size_t d = edit_distance(word, v);
    if (d < best_d && d < word.size()) {
      best = v;
      best_d = d;
    }
  }
  return best;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A count word: digits, a number word, "a"/"an". Returns -1 when `w` is not one; digits beyond
// any sensible count saturate (the total is checked later).
long long count_of(const std::string& w) {
  if (w == "a" || w == "an") return 1;
  for (size_t i = 0; i < std::size(k_number_words); ++i)
    if (w == k_number_words[i]) return static_cast<long long>(i);
  if (w.empty() || !std::all_of(w.begin(), w.end(), [](unsigned char c) { return std::isdigit(c); })) return -1;
  long long n = 0;
  for (char c : w) n = std::min(n * 10 + (c - '0'), 1000000LL);
  return n;
}

// ---- parsing ----------------------------------------------------------------------------------

struct Item {
  std::vector<std::string> words;  // as written
  std::string text() const { return join(words, " "); }
};

struct Request {  // one parsed item
  long long count = 1;
  const SizeWord* size = nullptr;
  std::string color;  // canonical name, or empty
  std::string noun;   // singular
};

std::vector<Item> split_items(std::string_view spec) {
  std::vector<Item> items(1);
  std::string word;
  auto end_word = [&] {
    if (word.empty()) return;
    if (lower(word) == "and") {
      if (!items.back().words.empty()) items.emplace_back();
    } else {
      items.back().words.push_back(word);
    }
    word.clear();
  };
  for (char c : spec) {
    if (c == ',' || c == ';') {
      end_word();
      if (!items.back().words.empty()) items.emplace_back();
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      end_word();
    } else {
      word += c;
    }
  }
  end_word();
  if (items.back().words.empty()) items.pop_back();
  // A full stop ending the spec is not part of the last word.
  if (!items.empty()) {
    std::string& last = items.back().words.back();
    while (last.size() > 1 && last.back() == '.') last.pop_back();
  }
  return items;
}

Error parse_error(const std::string& what, size_t item_no, const Item& item, std::string hint) {
  return Error::invalid("cannot read the scene spec: " + what + " in item " + std::to_string(item_no) + " ('" + item.text() + "')",
                        std::move(hint));
}

Result<Request> parse_item(const Item& item, size_t item_no) {
  Request r;
  size_t i = 0;
  std::string first = lower(item.words[0]);
  if (long long n = count_of(first); n >= 0) {
    if (n == 0)
      return parse_error("a count of 0", item_no, item, "leave the item out, or give a count of at least 1");
    r.count = n;
    ++i;
  }
  bool have_noun = false;
  for (; i < item.words.size() && !have_noun; ++i) {
    const std::string& raw = item.words[i];
    std::string w = lower(raw);
    bool done = false;
    for (const auto& s : k_sizes)
      if (w == s.word) {
        if (r.size) return parse_error("two sizes ('" + std::string(r.size->word) + "' and '" + raw + "')", item_no, item, "give one size per item");
        r.size = &s;
        done = true;
      }
    if (done) continue;
    if (color_rgb(w)) {
      std::string c = w == "grey" ? "gray" : w;
      if (!r.color.empty()) return parse_error("two colours ('" + r.color + "' and '" + raw + "')", item_no, item, "give one colour per item");
      r.color = c;
      continue;
    }
    for (const auto& n : k_nouns)
      if (w == n.singular || w == n.plural) {
        r.noun = n.singular;
        have_noun = true;
      }
    if (have_noun) continue;
    if (count_of(w) >= 0)
      return parse_error("the count '" + raw + "' is not first", item_no, item, "write the count first, as in '3 red blocks'");
    std::string near = suggestion(w);
    return parse_error("unknown word '" + raw + "'", item_no, item,
                       (near.empty() ? std::string() : "did you mean '" + near + "'? ") + "known words: " + known_words_hint());
  }
  if (!have_noun)
    return parse_error("no object type", item_no, item,
                       "end each item with block(s), cube(s), beam(s), cylinder(s) or zone(s), as in '3 red blocks'");
  if (i < item.words.size())
    return parse_error("unexpected word '" + item.words[i] + "' after '" + item.words[i - 1] + "'", item_no, item,
                       "separate items with commas or 'and', as in '2 red blocks, 1 zone'");
  return r;
}

// ---- objects ----------------------------------------------------------------------------------

// To 0.1 mm, as the nearest double of the decimal (so the JSON shows 0.2405, not 0.24050000000000002).
double round_to_tenth_mm(double v) { return std::round(v * 1e4) / 1e4; }

format::SceneObject make_object(const Request& r, int n) {
  format::SceneObject o;
  o.id = (r.color.empty() ? "" : r.color + "_") + r.noun + "_" + std::to_string(n);
  o.color = r.color;
  double scale = r.size ? r.size->scale : 1.0;
  auto m = [&](double mm) { return std::round(mm * scale * 10) / 10000; };  // mm → m, to 0.1 mm
  if (r.noun == "zone") {
    double side = (r.size ? r.size->zone_side_mm : 120.0) / 1000;
    o.type = "zone";
    o.category = "fixed";
    o.size = {side, side, 0.001};
    o.position[2] = k_table_z + 0.0005;  // lies on the table top
    return o;
  }
  if (r.noun == "beam") {
    o.type = "block";
    o.size = {m(130), m(60), m(60)};
    o.mass = 0.15;
  } else {
    o.type = r.noun == "cylinder" ? "cylinder" : "block";
    o.size = {m(40), m(40), m(40)};
    o.mass = 0.1;
  }
  o.category = "rigid";
  o.position[2] = std::round((o.size[2] / 2 + k_table_z) * 1e7) / 1e7;  // resting on the table
  return o;
}

// Yaw range of an object's random orientation, degrees: a square footprint repeats every 90°.
double yaw_range_deg(const format::SceneObject& o) {
  if (o.type == "zone" || o.type == "cylinder") return 0;
  return o.size[0] == o.size[1] ? 90 : 180;
}

struct Placed {
  Footprint fp;
  double x, y, radius;  // centre and circumradius of the footprint, m
};

double circumradius(const Footprint& f, double x, double y) {
  double r = 0;
  for (const auto& p : f.polygon) r = std::max(r, std::hypot(p[0] - x, p[1] - y));
  return r;
}

// Places every object (x, y and yaw) or returns false when some object found no free spot.
bool try_layout(std::vector<format::SceneObject>& objects, const std::vector<size_t>& order, Rng& rng) {
  std::vector<Placed> placed;
  for (size_t idx : order) {
    format::SceneObject& o = objects[idx];
    bool ok = false;
    for (int attempt = 0; attempt < k_attempts_per_object && !ok; ++attempt) {
      double range = yaw_range_deg(o);
      double yaw_deg = range > 0 ? std::floor(rng.uniform() * range * 10) / 10 : 0;
      double c = std::cos(rad(yaw_deg)), s = std::sin(rad(yaw_deg));
      double hx = o.size[0] / 2, hy = o.size[1] / 2;
      double ex = std::abs(c) * hx + std::abs(s) * hy, ey = std::abs(s) * hx + std::abs(c) * hy;  // AABB half extents
      if (k_x_min + ex > k_x_max - ex || k_y_min + ey > k_y_max - ey) continue;  // too big at this yaw
      double x = round_to_tenth_mm(rng.uniform(k_x_min + ex, k_x_max - ex));
      double y = round_to_tenth_mm(rng.uniform(k_y_min + ey, k_y_max - ey));
      if (x - ex < k_x_min - 1e-9 || x + ex > k_x_max + 1e-9 || y - ey < k_y_min - 1e-9 || y + ey > k_y_max + 1e-9) continue;
      o.position[0] = x;
      o.position[1] = y;
      o.quaternion = yaw_deg == 0 ? std::array<double, 4>{0, 0, 0, 1} : quat_from_yaw(rad(yaw_deg)).array();
      Placed p{footprint_of(o), x, y, 0};
      p.radius = circumradius(p.fp, x, y);
      ok = true;
      for (const auto& q : placed) {
        if (std::hypot(p.x - q.x, p.y - q.y) > p.radius + q.radius + k_min_gap) continue;
        if (footprint_gap(p.fp, q.fp) < k_min_gap) {
          ok = false;
          break;
        }
      }
      if (ok) placed.push_back(std::move(p));
    }
    if (!ok) return false;
  }
  return true;
}

}  // namespace

Result<format::Scene> scene_from_spec(std::string_view spec, std::uint64_t seed) {
  std::vector<Item> items = split_items(spec);
  if (items.empty())
    return Error::invalid("the scene spec is empty", "describe the objects, as in '4 blue blocks, 1 red block, 1 zone'");
  std::vector<Request> requests;
  long long total = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    SKL_TRY(Request r, parse_item(items[i], i + 1));
    total += r.count;
    requests.push_back(std::move(r));
  }
  if (total > k_max_objects)
    return Error::invalid("the scene spec asks for " + std::to_string(total) + " objects; a scene may have at most " +
                              std::to_string(k_max_objects),
                          "use smaller counts");

  format::Scene scene;
  std::map<std::pair<std::string, std::string>, int> counters;  // (colour, noun) → objects so far
  for (const auto& r : requests)
    for (long long k = 0; k < r.count; ++k) scene.objects.push_back(make_object(r, ++counters[{r.color, r.noun}]));

  // Zones first, then the rest, each group the largest footprint first (easier to fit).
  std::vector<size_t> order(scene.objects.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto area = [&](size_t i) { return scene.objects[i].size[0] * scene.objects[i].size[1]; };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    bool za = scene.objects[a].type == "zone", zb = scene.objects[b].type == "zone";
    if (za != zb) return za;
    return area(a) > area(b);
  });
  Rng rng(seed);  // sim/rng.h: splitmix64, the same doubles on every platform
  for (int attempt = 0; attempt < k_layout_attempts; ++attempt)
    if (try_layout(scene.objects, order, rng)) return scene;
  return Error::failed("cannot place " + std::to_string(scene.objects.size()) +
                           " objects without overlap in the workspace; use fewer or smaller objects",
                       "the objects must fit in x 0.28..0.72 m, y -0.47..0.47 m, 1 cm apart; try 'small' objects or fewer of them");
}

bool looks_like_spec(std::string_view text) {
  // Items at commas, then at the word "and"; words at blanks.
  std::vector<std::vector<std::string>> items(1);
  std::string word;
  auto end_word = [&] {
    if (word.empty()) return;
    std::string lw = word;
    for (char& c : lw) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lw == "and") items.emplace_back();
    else items.back().push_back(word);
    word.clear();
  };
  for (char c : text) {
    if (c == ',') {
      end_word();
      items.emplace_back();
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      end_word();
    } else {
      word += c;
    }
  }
  end_word();
  bool any = false;
  for (const auto& item : items) {
    if (item.empty()) continue;
    any = true;
    if (item.size() > 4 || !std::isdigit(static_cast<unsigned char>(item.front().front()))) return false;
    for (char c : item.front())
      if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return any;
}

std::string spec_help() {
  return "A scene spec lists objects: items separated by commas or 'and', each\n"
         "  [COUNT] [SIZE] [COLOUR] OBJECT\n"
         "COUNT   1, 2, ..., one ... twelve, a, an (default 1; at most 60 objects in all)\n"
         "SIZE    tiny (x0.5), small (x0.75), medium (x1), big or large (x1.25)\n"
         "COLOUR  " + join(color_names(), ", ") + " (grey = gray; default none)\n"
         "OBJECT  block(s), cube(s): 4 cm cube, 0.1 kg; beam(s): 13 x 6 x 6 cm, 0.15 kg;\n"
         "        cylinder(s): 4 cm across, 4 cm tall, 0.1 kg;\n"
         "        zone(s): a flat 12 cm square on the table (tiny 6, small 8, big 16 cm)\n"
         "Objects rest on the table at random, 1 cm apart or more; the same spec and seed give the same scene.\n"
         "Ids: <colour>_<object>_<n> or <object>_<n>, as blue_block_1, green_cube_2, zone_1.\n";
}

}  // namespace skl::sim
