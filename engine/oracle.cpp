#include "engine/oracle.h"

#include "sim/account.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>

namespace skl::engine {

namespace {

using format::Scene;
using format::SceneObject;

constexpr double k_pi = 3.14159265358979323846;
constexpr double k_table_z = -0.001;       // table top in W, m (as sim/relations.cpp)
constexpr double k_same_size_m = 0.001;    // sizes this close are equal: fallback matching, square footprints
constexpr double k_resting_tilt_deg = 20;  // a face (a cylinder's axis) within this of level rests on it

double deg_of(double rad) { return rad * 180 / k_pi; }

// ---- text -------------------------------------------------------------------------------------

// `v` with `decimals` decimals, never "-0.0".
std::string fixed(double v, int decimals) {
  if (std::abs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}
std::string mm(double m) { return fixed(m * 1000, 1) + " mm"; }
std::string signed_mm(double m) {
  std::string s = fixed(m * 1000, 1);
  return (s[0] == '-' ? s : "+" + s) + " mm";
}
std::string degrees(double d) { return fixed(d, 1) + "°"; }
// A number as a person would write it in a check: 0.612, 12.5, 1e-05.
std::string number_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

// Levenshtein distance, for "did you mean" suggestions.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// The candidate closest to `name`, if it is close enough to be a likely typo or a shortening
// ("tol" for "tol_deg").
std::string nearest(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::max<size_t>(2, name.size() / 3) + 1;
  for (const auto& c : candidates) {
    size_t d = edit_distance(name, c);
    if (d < best_d) best_d = d, best = c;
  }
  if (best.empty() && !name.empty())
    for (const auto& c : candidates)
      if (c.compare(0, name.size(), name) == 0) return c;
  return best;
}
std::string did_you_mean(const std::string& name, const std::vector<std::string>& candidates) {
  std::string n = nearest(name, candidates);
  return n.empty() ? "" : " (did you mean " + in_quotes(n) + "?)";
}

// ---- geometry ---------------------------------------------------------------------------------

using Mat3 = std::array<std::array<double, 3>, 3>;  // R_WO: column k is the object's axis k in W

Mat3 rotation_of(const SceneObject& o) {
  auto [x, y, z, w] = o.quaternion;
  double n = std::sqrt(x * x + y * y + z * z + w * w);
  if (n == 0) return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  x /= n, y /= n, z /= n, w /= n;
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
           {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
           {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}}};
}

// Angle of local axis k from vertical, either way up (a box upside down is still level), degrees.
double axis_tilt_deg(const Mat3& R, int k) { return deg_of(std::acos(std::min(1.0, std::abs(R[2][k])))); }
// Heading of local axis k projected on the table, degrees in (-180, 180].
double heading_deg(const Mat3& R, int k) { return deg_of(std::atan2(R[1][k], R[0][k])); }
int most_vertical_axis(const Mat3& R) {
  int up = 2;
  for (int k = 0; k < 3; ++k)
    if (std::abs(R[2][k]) > std::abs(R[2][up])) up = k;
  return up;
}

// Half the object's extent along world z, m: exact for boxes and elliptic cylinders in any pose.
double half_height(const SceneObject& o) {
  Mat3 R = rotation_of(o);
  if (o.type == "cylinder") {
    double rx = o.size[0] / 2, ry = o.size[1] / 2;
    return o.size[2] / 2 * std::abs(R[2][2]) + std::hypot(rx * R[2][0], ry * R[2][1]);
  }
  double h = 0;
  for (int k = 0; k < 3; ++k) h += o.size[k] / 2 * std::abs(R[2][k]);
  return h;
}
double bottom_z(const SceneObject& o) { return o.position[2] - half_height(o); }
double top_z(const SceneObject& o) { return o.position[2] + half_height(o); }

// How far the point (px, py) of W lies outside o's footprint, m (≤ 0: inside). The footprint is
// the oriented box seen from above through the face it rests on: the local axis nearest vertical
// is dropped and the other two bound a rectangle, or an ellipse for a cylinder standing upright.
double outside_footprint(const SceneObject& o, double px, double py) {
  Mat3 R = rotation_of(o);
  int up = most_vertical_axis(R);
  double dx = px - o.position[0], dy = py - o.position[1];
  std::array<double, 3> local{};  // the offset at the centre's height, in the object frame
  for (int k = 0; k < 3; ++k) local[k] = R[0][k] * dx + R[1][k] * dy;
  int i = (up + 1) % 3, j = (up + 2) % 3;
  double hi = o.size[i] / 2, hj = o.size[j] / 2;
  if (o.type == "cylinder" && up == 2) {
    double r = std::hypot(local[i] / hi, local[j] / hj);  // 1 on the rim
    return (r - 1) * std::min(hi, hj);                    // exact for a circle
  }
  double ex = std::abs(local[i]) - hi, ey = std::abs(local[j]) - hj;
  if (ex <= 0 && ey <= 0) return std::max(ex, ey);
  return std::hypot(std::max(ex, 0.0), std::max(ey, 0.0));
}

double distance_3d(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// How an object sits on the table, for the final-scene match.
struct Posture {
  bool resting = true;        // on a face (a cylinder: standing or lying), within k_resting_tilt_deg
  int up = 2;                 // the local axis nearest vertical (a lying cylinder: 0)
  double height_m = 0;        // the object's size along `up`: which face it rests on
  double yaw_deg = 0;         // heading of the footprint's reference axis
  double symmetry_deg = 360;  // the footprint repeats every 90° (square), 180° (rectangle), 360 = any yaw
  double z_tilt_deg = 0;      // local z axis from vertical, for the texts
};

Posture posture_of(const SceneObject& o) {
  Mat3 R = rotation_of(o);
  Posture p;
  p.z_tilt_deg = axis_tilt_deg(R, 2);
  if (o.type == "cylinder") {
    if (p.z_tilt_deg <= k_resting_tilt_deg) {  // standing: round footprint, any yaw
      p.height_m = o.size[2];
    } else if (p.z_tilt_deg >= 90 - k_resting_tilt_deg) {  // lying on its side: a rectangle along its axis
      p.up = 0;
      p.height_m = std::max(o.size[0], o.size[1]);
      p.yaw_deg = heading_deg(R, 2);
      p.symmetry_deg = 180;
    } else {
      p.resting = false;
    }
    return p;
  }
  p.up = most_vertical_axis(R);
  p.resting = axis_tilt_deg(R, p.up) <= k_resting_tilt_deg;
  p.height_m = o.size[p.up];
  int i = (p.up + 1) % 3, j = (p.up + 2) % 3;
  if (std::abs(o.size[i] - o.size[j]) <= k_same_size_m) {
    p.symmetry_deg = 90;
    p.yaw_deg = heading_deg(R, i);
  } else {
    p.symmetry_deg = 180;
    p.yaw_deg = heading_deg(R, o.size[i] > o.size[j] ? i : j);  // the long side
  }
  return p;
}

// The smallest rotation between two headings given the footprint's symmetry, degrees.
double yaw_difference(double a_deg, double b_deg, double symmetry_deg) {
  if (symmetry_deg >= 360) return 0;
  double d = std::fmod(std::abs(a_deg - b_deg), symmetry_deg);
  return std::min(d, symmetry_deg - d);
}

// ---- assignment -------------------------------------------------------------------------------

// The minimum-cost assignment of a square cost matrix: the column of each row. Hungarian algorithm
// with potentials, O(n³) (the classic formulation, 1-based inside with row/column 0 as sentinels).
std::vector<size_t> assign_min_cost(const std::vector<std::vector<double>>& cost) {
  size_t n = cost.size();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1), v(n + 1);
  std::vector<size_t> row_of(n + 1), way(n + 1);  // row_of[j]: the row assigned to column j (0 = none)
  for (size_t i = 1; i <= n; ++i) {
    row_of[0] = i;
    size_t j0 = 0;
    std::vector<double> min_v(n + 1, inf);
    std::vector<bool> used(n + 1, false);
    do {
      used[j0] = true;
      size_t i0 = row_of[j0], j1 = 0;
      double delta = inf;
      for (size_t j = 1; j <= n; ++j) {
        if (used[j]) continue;
        double cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
        if (cur < min_v[j]) min_v[j] = cur, way[j] = j0;
        if (min_v[j] < delta) delta = min_v[j], j1 = j;
      }
      for (size_t j = 0; j <= n; ++j) {
        if (used[j]) {
          u[row_of[j]] += delta;
          v[j] -= delta;
        } else {
          min_v[j] -= delta;
        }
      }
      j0 = j1;
    } while (row_of[j0] != 0);
    do {
      size_t j1 = way[j0];
      row_of[j0] = row_of[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<size_t> col_of(n);
  for (size_t j = 1; j <= n; ++j) col_of[row_of[j] - 1] = j - 1;
  return col_of;
}

// ---- final-scene match ------------------------------------------------------------------------

bool same_kind(const SceneObject& a, const SceneObject& b) {
  if (a.type != b.type || a.color != b.color) return false;
  for (int k = 0; k < 3; ++k)
    if (std::abs(a.size[k] - b.size[k]) > k_same_size_m) return false;
  return true;
}

// "block, red, 40 mm" or "block, 130 x 60 x 60 mm".
std::string kind_text(const SceneObject& o) {
  std::string s = o.type + (o.color.empty() ? "" : ", " + o.color) + ", ";
  auto d = [](double m) { return fixed(m * 1000, std::abs(m * 1000 - std::round(m * 1000)) < 1e-6 ? 0 : 1); };
  if (o.size[0] == o.size[1] && o.size[1] == o.size[2]) return s + d(o.size[0]) + " mm";
  return s + d(o.size[0]) + " x " + d(o.size[1]) + " x " + d(o.size[2]) + " mm";
}

// Compares one expected object with the actual one it was matched to. `badness` ranks failures for
// the verdict's reason: the largest error relative to its tolerance.
ObjectDiagnostic compare_object(const SceneObject& e, const SceneObject& a, const Tolerances& tol, double& badness) {
  ObjectDiagnostic d;
  d.id = e.id;
  d.matched = a.id;
  double dx = a.position[0] - e.position[0], dy = a.position[1] - e.position[1];
  double dz = a.position[2] - e.position[2];
  d.xy_error_mm = std::hypot(dx, dy) * 1000;
  d.z_error_mm = dz * 1000;
  badness = std::max(d.xy_error_mm / tol.xy_mm, std::abs(d.z_error_mm) / tol.z_mm);

  std::string text = e.id + (a.id == e.id ? "" : " (as " + a.id + ")") + ": " + fixed(d.xy_error_mm, 1) +
                     " mm from its expected place (x " + signed_mm(dx) + ", y " + signed_mm(dy) + ")";
  bool ok = d.xy_error_mm <= tol.xy_mm && std::abs(d.z_error_mm) <= tol.z_mm;

  Posture pe = posture_of(e), pa = posture_of(a);
  // The same footprint: a cylinder standing or lying as expected; a box on a face of the same
  // height (a cube on any face, a box upside down, a square beam rolled about its length).
  bool same_face = pe.resting && pa.resting &&
                   (e.type == "cylinder" ? pe.up == pa.up : std::abs(pe.height_m - pa.height_m) <= k_same_size_m);
  if (same_face) {
    d.yaw_error_deg = yaw_difference(pa.yaw_deg, pe.yaw_deg, pe.symmetry_deg);
    if (pe.symmetry_deg < 360) text += ", yaw " + degrees(d.yaw_error_deg);
    if (d.yaw_error_deg > tol.yaw_deg) ok = false, text += " (more than " + degrees(tol.yaw_deg) + ")";
    badness = std::max(badness, d.yaw_error_deg / tol.yaw_deg);
  } else if (pe.resting) {
    // Tipped over, or resting on another face: the footprint itself differs, so yaw is moot.
    ok = false;
    badness = std::max(badness, 1e6);
    bool expected_upright = pe.z_tilt_deg <= k_resting_tilt_deg;
    text += expected_upright
                ? ", tipped over (its z axis is " + degrees(pa.z_tilt_deg) + " from vertical, expected upright)"
                : ", rests on another face (its z axis is " + degrees(pa.z_tilt_deg) + " from vertical, expected " +
                      degrees(pe.z_tilt_deg) + ")";
  } else {
    // Expected leaning (propped against something): compare the directions of the z axes.
    Mat3 Re = rotation_of(e), Ra = rotation_of(a);
    double dot = std::abs(Re[0][2] * Ra[0][2] + Re[1][2] * Ra[1][2] + Re[2][2] * Ra[2][2]);
    d.yaw_error_deg = deg_of(std::acos(std::min(1.0, dot)));
    text += ", z axis " + degrees(d.yaw_error_deg) + " from its expected direction";
    if (d.yaw_error_deg > tol.yaw_deg) ok = false;
    badness = std::max(badness, d.yaw_error_deg / tol.yaw_deg);
  }
  if (std::abs(d.z_error_mm) > tol.z_mm) text += ", z " + signed_mm(dz) + " (on another layer)";
  d.ok = ok;
  d.text = text;
  return d;
}

// ---- check language: types and functions ------------------------------------------------------

enum class Type { number, boolean, string, object, sequence };

std::string type_text(Type t) {
  switch (t) {
    case Type::number: return "a number";
    case Type::boolean: return "true/false";
    case Type::string: return "a string";
    case Type::object: return "an object";
    case Type::sequence: return "a tuple or list";
  }
  return "a value";
}

enum class Param { object, zone, point, objects, number };

struct ParamSpec {
  const char* name;
  Param kind;
  std::optional<double> default_value;
};

struct FunctionSpec {
  const char* name;
  std::vector<ParamSpec> params;
  Type result;
  const char* usage;
};

const std::vector<FunctionSpec>& functions() {
  static const std::vector<FunctionSpec> k = {
      {"on", {{"a", Param::object, {}}, {"b", Param::object, {}}}, Type::boolean, "on(a, b)"},
      {"near",
       {{"a", Param::object, {}}, {"point", Param::point, {}}, {"tol", Param::number, 0.01}},
       Type::boolean,
       "near(a, point, tol=0.01)"},
      {"in_zone", {{"a", Param::object, {}}, {"zone", Param::zone, {}}}, Type::boolean, "in_zone(a, zone)"},
      {"stacked", {{"objects", Param::objects, {}}}, Type::boolean, "stacked([bottom, ..., top])"},
      {"grid",
       {{"objects", Param::objects, {}}, {"rows", Param::number, {}}, {"cols", Param::number, {}}, {"tol", Param::number, 0.02}},
       Type::boolean,
       "grid([a, b, ...], rows, cols, tol=0.02)"},
      {"left_of",
       {{"a", Param::object, {}}, {"b", Param::object, {}}, {"margin", Param::number, 0.0}},
       Type::boolean,
       "left_of(a, b, margin=0)"},
      {"right_of",
       {{"a", Param::object, {}}, {"b", Param::object, {}}, {"margin", Param::number, 0.0}},
       Type::boolean,
       "right_of(a, b, margin=0)"},
      {"in_front_of",
       {{"a", Param::object, {}}, {"b", Param::object, {}}, {"margin", Param::number, 0.0}},
       Type::boolean,
       "in_front_of(a, b, margin=0)"},
      {"behind",
       {{"a", Param::object, {}}, {"b", Param::object, {}}, {"margin", Param::number, 0.0}},
       Type::boolean,
       "behind(a, b, margin=0)"},
      {"upright",
       {{"a", Param::object, {}}, {"tol_deg", Param::number, 10.0}},
       Type::boolean,
       "upright(a, tol_deg=10)"},
      {"distance", {{"a", Param::object, {}}, {"b", Param::object, {}}}, Type::number, "distance(a, b)"},
      {"x", {{"a", Param::object, {}}}, Type::number, "x(a)"},
      {"y", {{"a", Param::object, {}}}, Type::number, "y(a)"},
      {"z", {{"a", Param::object, {}}}, Type::number, "z(a)"},
      {"yaw", {{"a", Param::object, {}}}, Type::number, "yaw(a)"},
      {"abs", {{"v", Param::number, {}}}, Type::number, "abs(v)"},
  };
  return k;
}

std::vector<std::string> function_names() {
  std::vector<std::string> names;
  for (const auto& f : functions()) names.push_back(f.name);
  names.push_back("obj");
  return names;
}

const FunctionSpec* find_function(const std::string& name) {
  for (const auto& f : functions())
    if (name == f.name) return &f;
  return nullptr;
}

// ---- check language: tokens -------------------------------------------------------------------

// Every problem in a check names the check and the 1-based column.
Error problem(const std::string& src, size_t at, const std::string& what, std::string hint = {}) {
  return Error::invalid("check \"" + src + "\", column " + std::to_string(at + 1) + ": " + what, std::move(hint));
}

struct Token {
  enum class Kind { number, string, name, op, end };
  Kind kind = Kind::end;
  std::string text;  // the name, the operator, the string's value
  double number = 0;
  size_t at = 0;  // offset in the source
  size_t end = 0;
};

std::string describe(const Token& t) {
  switch (t.kind) {
    case Token::Kind::end: return "the end of the check";
    case Token::Kind::string: return "a string";
    case Token::Kind::number: return "a number";
    default: return in_quotes(t.text);
  }
}

// Checks are short; the limits keep the recursive parser, binder and evaluator far from the end
// of the stack whatever a task file holds.
constexpr size_t k_max_check_chars = 10000;
constexpr int k_max_nesting = 100;

Result<std::vector<Token>> tokenize(const std::string& src) {
  if (src.size() > k_max_check_chars)
    return Error::invalid("a check is at most " + std::to_string(k_max_check_chars) + " characters, this one has " +
                          std::to_string(src.size()));
  std::vector<Token> out;
  size_t i = 0, n = src.size();
  auto is_name_start = [](char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; };
  auto is_digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  while (i < n) {
    char c = src[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    Token t;
    t.at = i;
    if (is_name_start(c)) {
      while (i < n && (is_name_start(src[i]) || is_digit(src[i]))) ++i;
      t.kind = Token::Kind::name;
      t.text = src.substr(t.at, i - t.at);
    } else if (is_digit(c) || (c == '.' && i + 1 < n && is_digit(src[i + 1]))) {
      while (i < n && is_digit(src[i])) ++i;
      if (i < n && src[i] == '.') {
        ++i;
        while (i < n && is_digit(src[i])) ++i;
      }
      if (i < n && (src[i] == 'e' || src[i] == 'E')) {
        size_t k = i + 1;
        if (k < n && (src[k] == '+' || src[k] == '-')) ++k;
        if (k < n && is_digit(src[k])) {
          i = k;
          while (i < n && is_digit(src[i])) ++i;
        }
      }
      if (i < n && is_name_start(src[i]))
        return problem(src, i, "unexpected " + in_quotes(std::string(1, src[i])) + " after a number");
      t.kind = Token::Kind::number;
      t.text = src.substr(t.at, i - t.at);
      t.number = std::strtod(t.text.c_str(), nullptr);
    } else if (c == '\'' || c == '"') {
      ++i;
      std::string value;
      for (;;) {
        if (i >= n) return problem(src, t.at, "unterminated string (no closing " + std::string(1, c) + ")");
        if (src[i] == c) break;
        if (src[i] == '\\' && i + 1 < n) {  // Python's common escapes; any other stays as written
          char e = src[i + 1];
          switch (e) {
            case 'n': value += '\n'; break;
            case 't': value += '\t'; break;
            case '\\':
            case '\'':
            case '"': value += e; break;
            default: value += std::string("\\") + e;
          }
          i += 2;
          continue;
        }
        value += src[i++];
      }
      ++i;
      t.kind = Token::Kind::string;
      t.text = value;
    } else {
      static const char* const two[] = {"<=", ">=", "==", "!="};
      t.kind = Token::Kind::op;
      for (const char* op : two)
        if (src.compare(i, 2, op) == 0) t.text = op;
      if (src.compare(i, 2, "&&") == 0) return problem(src, i, "'&&' is not Python; use 'and'");
      if (src.compare(i, 2, "||") == 0) return problem(src, i, "'||' is not Python; use 'or'");
      if (t.text.empty()) {
        if (std::string("()[],<>+-*/=").find(c) == std::string::npos)
          return problem(
              src, i,
              c == '!' ? "'!' is not Python; use 'not'" : "unexpected character " + in_quotes(std::string(1, c)));
        t.text = std::string(1, c);
      }
      i += t.text.size();
    }
    t.end = i;
    out.push_back(std::move(t));
  }
  Token end;
  end.at = end.end = n;
  out.push_back(end);
  return out;
}

// ---- check language: syntax tree --------------------------------------------------------------

struct Node {
  enum class Kind { number, string, boolean, tuple, list, call, unary, arith, compare, not_, and_, or_ };
  Kind kind = Kind::number;
  size_t begin = 0, end = 0;  // the source text [begin, end), for messages and explanations
  double number = 0;
  bool boolean = false;
  std::string text;         // a string's value, a function's name, an operator
  std::vector<Node> items;  // operands, elements, positional arguments
  // Keyword arguments in parallel vectors (a vector of pair<string, Node> would need Node complete):
  std::vector<Node> keywords;              // their values
  std::vector<std::string> keyword_names;  // their names
  std::vector<size_t> keyword_at;          // where each name starts
  // Filled by the binder, in place (args point into this node, so a bound tree is never copied):
  int object = -1;          // an object argument: its index in the scene
  std::vector<Node*> args;  // a call: one per parameter (into items or keywords), null for a default
};

class Parser {
 public:
  Parser(const std::string& src, std::vector<Token> tokens) : m_src(src), m_tokens(std::move(tokens)) {}

  Result<Node> parse() {
    SKL_TRY(Node n, or_expr());
    if (peek().kind != Token::Kind::end)
      return problem(m_src, peek().at, "unexpected " + describe(peek()) + " after the end of the expression");
    return n;
  }

 private:
  const Token& peek(size_t ahead = 0) const { return m_tokens[std::min(m_pos + ahead, m_tokens.size() - 1)]; }
  bool is_op(const char* op, size_t ahead = 0) const {
    return peek(ahead).kind == Token::Kind::op && peek(ahead).text == op;
  }
  bool is_keyword(const char* word) const { return peek().kind == Token::Kind::name && peek().text == word; }
  size_t last_end() const { return m_pos ? m_tokens[m_pos - 1].end : 0; }

  Node binary(Node::Kind kind, std::string op, Node lhs, Node rhs) {
    Node n;
    n.kind = kind;
    n.text = std::move(op);
    n.begin = lhs.begin;
    n.end = rhs.end;
    n.items.push_back(std::move(lhs));
    n.items.push_back(std::move(rhs));
    return n;
  }

  // Counts the parser's recursion (parentheses, arguments, 'not not …', '- - …').
  struct Nesting {
    explicit Nesting(int& depth) : m_depth(++depth) {}
    ~Nesting() { --m_depth; }
    int& m_depth;
  };
  Status enter(size_t at) {
    if (m_depth > k_max_nesting)
      return problem(m_src, at, "the check nests deeper than " + std::to_string(k_max_nesting) + " levels");
    return ok();
  }

  Result<Node> or_expr() {
    Nesting guard(m_depth);
    SKL_TRY_STATUS(enter(peek().at));
    SKL_TRY(Node lhs, and_expr());
    while (is_keyword("or")) {
      ++m_pos;
      SKL_TRY(Node rhs, and_expr());
      lhs = binary(Node::Kind::or_, "or", std::move(lhs), std::move(rhs));
    }
    return lhs;
  }

  Result<Node> and_expr() {
    SKL_TRY(Node lhs, not_expr());
    while (is_keyword("and")) {
      ++m_pos;
      SKL_TRY(Node rhs, not_expr());
      lhs = binary(Node::Kind::and_, "and", std::move(lhs), std::move(rhs));
    }
    return lhs;
  }

  Result<Node> not_expr() {
    Nesting guard(m_depth);
    SKL_TRY_STATUS(enter(peek().at));
    if (!is_keyword("not")) return comparison();
    size_t at = peek().at;
    ++m_pos;
    SKL_TRY(Node operand, not_expr());
    Node n;
    n.kind = Node::Kind::not_;
    n.begin = at;
    n.end = operand.end;
    n.items.push_back(std::move(operand));
    return n;
  }

  bool at_comparison() const {
    for (const char* op : {"<", "<=", ">", ">=", "==", "!="})
      if (is_op(op)) return true;
    return false;
  }

  Result<Node> comparison() {
    SKL_TRY(Node lhs, sum());
    if (is_op("=")) return problem(m_src, peek().at, "'=' is an assignment; compare with '=='");
    if (!at_comparison()) return lhs;
    std::string op = peek().text;
    ++m_pos;
    SKL_TRY(Node rhs, sum());
    if (at_comparison())
      return problem(m_src, peek().at, "chained comparisons (a < b < c) are not supported; join two with 'and'");
    return binary(Node::Kind::compare, op, std::move(lhs), std::move(rhs));
  }

  Result<Node> sum() {
    SKL_TRY(Node lhs, term());
    while (is_op("+") || is_op("-")) {
      std::string op = peek().text;
      ++m_pos;
      SKL_TRY(Node rhs, term());
      lhs = binary(Node::Kind::arith, op, std::move(lhs), std::move(rhs));
    }
    return lhs;
  }

  Result<Node> term() {
    SKL_TRY(Node lhs, unary());
    while (is_op("*") || is_op("/")) {
      std::string op = peek().text;
      ++m_pos;
      SKL_TRY(Node rhs, unary());
      lhs = binary(Node::Kind::arith, op, std::move(lhs), std::move(rhs));
    }
    return lhs;
  }

  Result<Node> unary() {
    Nesting guard(m_depth);
    SKL_TRY_STATUS(enter(peek().at));
    if (!is_op("-") && !is_op("+")) return primary();
    Node n;
    n.kind = Node::Kind::unary;
    n.text = peek().text;
    n.begin = peek().at;
    ++m_pos;
    SKL_TRY(Node operand, unary());
    n.end = operand.end;
    n.items.push_back(std::move(operand));
    return n;
  }

  // Comma-separated expressions up to `close` (a trailing comma is allowed, as in Python).
  Status elements(Node& n, const char* close) {
    while (!is_op(close)) {
      SKL_TRY(Node item, or_expr());
      n.items.push_back(std::move(item));
      if (is_op(",")) {
        ++m_pos;
      } else if (!is_op(close)) {
        return problem(m_src, peek().at, "expected ',' or " + in_quotes(close) + " but found " + describe(peek()));
      }
    }
    ++m_pos;
    n.end = last_end();
    return ok();
  }

  Result<Node> primary() {
    const Token& t = peek();
    Node n;
    n.begin = t.at;
    n.end = t.end;
    switch (t.kind) {
      case Token::Kind::number:
        n.kind = Node::Kind::number;
        n.number = t.number;
        ++m_pos;
        return n;
      case Token::Kind::string:
        n.kind = Node::Kind::string;
        n.text = t.text;
        ++m_pos;
        return n;
      case Token::Kind::end: return problem(m_src, t.at, "the check ends where a value was expected");
      case Token::Kind::name: return name();
      case Token::Kind::op: break;
    }
    if (is_op("(")) {
      ++m_pos;
      if (is_op(")")) return problem(m_src, t.at, "an empty tuple is not a value");
      SKL_TRY(Node first, or_expr());
      if (is_op(")")) {  // parentheses around one expression
        ++m_pos;
        first.begin = n.begin;
        first.end = last_end();
        return first;
      }
      if (!is_op(",")) return problem(m_src, peek().at, "expected ',' or ')' but found " + describe(peek()));
      ++m_pos;
      n.kind = Node::Kind::tuple;
      n.items.push_back(std::move(first));
      SKL_TRY_STATUS(elements(n, ")"));
      return n;
    }
    if (is_op("[")) {
      ++m_pos;
      n.kind = Node::Kind::list;
      SKL_TRY_STATUS(elements(n, "]"));
      return n;
    }
    return problem(m_src, t.at, "expected a value but found " + describe(t));
  }

  Result<Node> name() {
    const Token& t = peek();
    Node n;
    n.begin = t.at;
    n.end = t.end;
    if (t.text == "True" || t.text == "False") {
      n.kind = Node::Kind::boolean;
      n.boolean = t.text == "True";
      ++m_pos;
      return n;
    }
    for (const char* word : {"and", "or", "not"})
      if (t.text == word) return problem(m_src, t.at, "expected a value but found " + in_quotes(word));
    if (!is_op("(", 1)) {
      if (find_function(t.text) || t.text == "obj")
        return problem(m_src, t.at, t.text + " is a function; call it, as " + t.text + "(...)");
      std::string near = did_you_mean(t.text, {"True", "False"});
      return problem(m_src, t.at,
                     "unknown name " + in_quotes(t.text) +
                         (near.empty() ? "; object ids are strings, as " + in_quotes(t.text) : near));
    }
    n.kind = Node::Kind::call;
    n.text = t.text;
    m_pos += 2;
    while (!is_op(")")) {
      if (peek().kind == Token::Kind::name && is_op("=", 1)) {
        size_t at = peek().at;
        std::string key = peek().text;
        m_pos += 2;
        SKL_TRY(Node value, or_expr());
        n.keywords.push_back(std::move(value));
        n.keyword_names.push_back(key);
        n.keyword_at.push_back(at);
      } else {
        size_t at = peek().at;
        SKL_TRY(Node value, or_expr());
        if (!n.keywords.empty()) return problem(m_src, at, "a positional argument cannot follow a keyword argument");
        n.items.push_back(std::move(value));
      }
      if (is_op(",")) {
        ++m_pos;
      } else if (!is_op(")")) {
        return problem(m_src, peek().at, "expected ',' or ')' but found " + describe(peek()));
      }
    }
    ++m_pos;
    n.end = last_end();
    return n;
  }

  const std::string& m_src;
  std::vector<Token> m_tokens;
  size_t m_pos = 0;
  int m_depth = 0;
};

// ---- check language: objects and binding ------------------------------------------------------

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The part of an id that names a kind of block ("green_cube_2" → cube), as sim/relations.cpp does.
bool id_has_part(const std::string& id, const std::string& part) {
  size_t start = 0;
  while (start <= id.size()) {
    size_t end = id.find('_', start);
    if (end == std::string::npos) end = id.size();
    if (id.compare(start, end - start, part) == 0 && end - start == part.size()) return true;
    start = end + 1;
  }
  return false;
}

// Resolves object references against a scene: ids, descriptions and obj(...) filters.
class ObjectResolver {
 public:
  explicit ObjectResolver(const Scene& scene) : m_scene(scene) {}

  // A string argument: an id, else a description such as "the blue block" or "red".
  Result<size_t> resolve(const std::string& s) const {
    for (size_t i = 0; i < m_scene.objects.size(); ++i)
      if (m_scene.objects[i].id == s) return i;
    std::string color, noun;
    std::vector<std::string> words;
    std::string word;
    for (char c : lower(s) + " ") {
      if (!std::isspace(static_cast<unsigned char>(c))) {
        word += c;
        continue;
      }
      if (!word.empty()) words.push_back(word);
      word.clear();
    }
    for (const auto& w : words) {
      if (w == "the" || w == "a" || w == "an") continue;
      if (is_color(w) && color.empty()) {
        color = w == "grey" ? "gray" : w;
      } else if (std::string n = noun_of(w); !n.empty() && noun.empty()) {
        noun = n;
      } else {
        return unknown(s);
      }
    }
    if (color.empty() && noun.empty()) return unknown(s);
    std::vector<size_t> found;
    for (size_t i = 0; i < m_scene.objects.size(); ++i) {
      const auto& o = m_scene.objects[i];
      if (!color.empty() && (o.color == "grey" ? "gray" : o.color) != color) continue;
      if (!noun.empty() && !noun_matches(o, noun)) continue;
      found.push_back(i);
    }
    return exactly_one(found, in_quotes(s));
  }

  // obj(id=..., color=..., type=...): every given field must match.
  Result<size_t> filter(const std::string& id, const std::string& color, const std::string& type,
                        const std::string& shown) const {
    if (!id.empty()) {
      auto r = resolve_id(id);
      if (!r) return r;
      const auto& o = m_scene.objects[r.value()];
      if ((!color.empty() && o.color != color) || (!type.empty() && !noun_matches(o, type)))
        return Error::invalid(shown + " does not match: " + id + " is " + kind_words(o));
      return r;
    }
    std::vector<size_t> found;
    for (size_t i = 0; i < m_scene.objects.size(); ++i) {
      const auto& o = m_scene.objects[i];
      if ((color.empty() || o.color == color) && (type.empty() || noun_matches(o, type))) found.push_back(i);
    }
    return exactly_one(found, shown);
  }

  Result<size_t> resolve_id(const std::string& id) const {
    for (size_t i = 0; i < m_scene.objects.size(); ++i)
      if (m_scene.objects[i].id == id) return i;
    return unknown(id);
  }

 private:
  static bool is_color(const std::string& w) {
    static const std::set<std::string> k = {"red",  "green", "blue", "yellow", "orange", "purple", "pink",
                                            "cyan", "brown", "gray", "grey",   "white",  "black"};
    return k.count(w) != 0;
  }
  // A noun of a description, singular: block, cube, beam, cylinder, zone; "object" matches any.
  static std::string noun_of(const std::string& w) {
    for (const char* n : {"block", "cube", "beam", "cylinder", "zone", "object"})
      if (w == n || w == std::string(n) + "s") return n;
    return "";
  }
  static bool noun_matches(const SceneObject& o, const std::string& noun) {
    if (noun == "object") return true;
    if (noun == "cube" || noun == "beam") return o.type == "block" && id_has_part(o.id, noun);
    return o.type == noun;
  }
  static std::string kind_words(const SceneObject& o) { return "a " + (o.color.empty() ? "" : o.color + " ") + o.type; }

  std::vector<std::string> ids() const {
    std::vector<std::string> out;
    for (const auto& o : m_scene.objects) out.push_back(o.id);
    return out;
  }
  std::string objects_hint() const {
    return m_scene.objects.empty() ? "the scene has no objects" : "the objects are " + join(ids(), ", ");
  }
  Error unknown(const std::string& s) const {
    return Error::invalid("no object " + in_quotes(s) + " in the scene" + did_you_mean(s, ids()), objects_hint());
  }
  Result<size_t> exactly_one(const std::vector<size_t>& found, const std::string& shown) const {
    if (found.size() == 1) return found[0];
    if (found.empty()) return Error::invalid("no object matches " + shown, objects_hint());
    std::vector<std::string> names;
    for (size_t i : found) names.push_back(m_scene.objects[i].id);
    return Error::invalid(shown + " is ambiguous: it matches " + join(names, ", "),
                          "name one by its id, as " + in_quotes(names[0]));
  }

  const Scene& m_scene;
};

// Type-checks a parsed check against a scene and resolves its object arguments, so every branch is
// checked before anything is evaluated (a typo behind an 'or' is still found).
class Binder {
 public:
  Binder(const std::string& src, const Scene& scene) : m_src(src), m_scene(scene), m_objects(scene) {}

  Status check(Node& root) {
    SKL_TRY(Type t, expr(root));
    if (t != Type::boolean)
      return problem(m_src, root.begin, "a check must be true or false, this is " + type_text(t),
                     "compare it, as in \"x('blue_block_1') > 0.5\"");
    return ok();
  }

 private:
  Error at(const Node& n, const std::string& what, std::string hint = {}) {
    return problem(m_src, n.begin, what, std::move(hint));
  }
  Error wrap(const Node& n, const Error& e) { return problem(m_src, n.begin, e.message, e.hint); }
  std::string source(const Node& n) const { return m_src.substr(n.begin, n.end - n.begin); }

  Result<Type> expr(Node& n) {
    switch (n.kind) {
      case Node::Kind::number: return Type::number;
      case Node::Kind::string: return Type::string;
      case Node::Kind::boolean: return Type::boolean;
      case Node::Kind::tuple:
      case Node::Kind::list:
        return at(n, "a tuple or list is only an argument: a point, as near(a, (0.5, 0.1)), or stacked([a, b])");
      case Node::Kind::unary: {
        SKL_TRY(Type t, expr(n.items[0]));
        if (t != Type::number) return at(n, in_quotes(n.text) + " needs a number, got " + type_text(t));
        return Type::number;
      }
      case Node::Kind::arith: {
        for (auto& item : n.items) {
          SKL_TRY(Type t, expr(item));
          if (t != Type::number) return at(item, in_quotes(n.text) + " needs numbers, got " + type_text(t));
        }
        return Type::number;
      }
      case Node::Kind::compare: {
        SKL_TRY(Type l, expr(n.items[0]));
        SKL_TRY(Type r, expr(n.items[1]));
        if (l != r) return at(n, "cannot compare " + type_text(l) + " with " + type_text(r));
        if (l != Type::number && n.text != "==" && n.text != "!=")
          return at(n, in_quotes(n.text) + " compares numbers, got " + type_text(l));
        return Type::boolean;
      }
      case Node::Kind::not_:
      case Node::Kind::and_:
      case Node::Kind::or_: {
        std::string op = n.kind == Node::Kind::not_ ? "not" : n.text;
        for (auto& item : n.items) {
          SKL_TRY(Type t, expr(item));
          if (t != Type::boolean) return at(item, in_quotes(op) + " needs true/false values, got " + type_text(t));
        }
        return Type::boolean;
      }
      case Node::Kind::call: return call(n);
    }
    return at(n, "unexpected expression");
  }

  Result<Type> call(Node& n) {
    if (n.text == "obj")
      return at(n, "obj(...) is an object, not a value; pass it to a function, as x(obj(id='blue_block_1'))");
    const FunctionSpec* f = find_function(n.text);
    if (!f)
      return at(n, "unknown function " + in_quotes(n.text) + did_you_mean(n.text, function_names()),
                "the functions are " + join(function_names(), ", "));
    const auto& params = f->params;
    if (n.items.size() > params.size())
      return at(n.items[params.size()], std::string(f->name) + "() takes " + std::to_string(params.size()) +
                                            " argument" + (params.size() == 1 ? "" : "s") + ", got " +
                                            std::to_string(n.items.size()) + ": " + f->usage);
    n.args.assign(params.size(), nullptr);
    for (size_t k = 0; k < n.items.size(); ++k) n.args[k] = &n.items[k];
    for (size_t k = 0; k < n.keywords.size(); ++k) {
      const std::string& key = n.keyword_names[k];
      Node& value = n.keywords[k];
      size_t p = 0;
      while (p < params.size() && key != params[p].name) ++p;
      if (p == params.size()) {
        std::vector<std::string> names;
        for (const auto& q : params) names.push_back(q.name);
        return problem(
            m_src, n.keyword_at[k],
            std::string(f->name) + "() has no argument " + in_quotes(key) + did_you_mean(key, names) + ": " + f->usage);
      }
      if (n.args[p])
        return problem(m_src, n.keyword_at[k], std::string(f->name) + "() got " + in_quotes(key) + " twice");
      n.args[p] = &value;
    }
    for (size_t p = 0; p < params.size(); ++p) {
      if (!n.args[p]) {
        if (!params[p].default_value)
          return at(n,
                    std::string(f->name) + "() is missing its argument " + in_quotes(params[p].name) + ": " + f->usage);
        continue;
      }
      Node& arg = *n.args[p];
      switch (params[p].kind) {
        case Param::object: SKL_TRY_STATUS(object(arg)); break;
        case Param::zone: {
          SKL_TRY_STATUS(object(arg));
          const auto& o = m_scene.objects[static_cast<size_t>(arg.object)];
          if (o.type != "zone")
            return at(arg, "the second argument of in_zone() must be a zone, " + o.id + " is a " + o.type);
          break;
        }
        case Param::point: SKL_TRY_STATUS(point(arg)); break;
        case Param::objects: SKL_TRY_STATUS(objects(arg, f->name)); break;
        case Param::number: {
          SKL_TRY(Type t, expr(arg));
          if (t != Type::number)
            return at(arg, std::string(f->name) + "()'s " + in_quotes(params[p].name) + " must be a number, got " +
                               type_text(t));
          break;
        }
      }
    }
    return f->result;
  }

  Status object(Node& n) {
    if (n.kind == Node::Kind::string) {
      auto r = m_objects.resolve(n.text);
      if (!r) return wrap(n, r.error());
      n.object = static_cast<int>(r.value());
      return ok();
    }
    if (n.kind == Node::Kind::call && n.text == "obj") return obj(n);
    SKL_TRY(Type t, expr(n));
    return at(
        n, "expected an object (an id such as 'blue_block_1', a description such as 'blue block', or obj(...)), got " +
               type_text(t));
  }

  Status obj(Node& n) {
    static const char* const fields[] = {"id", "color", "type"};
    std::map<std::string, std::string> given;
    if (n.items.size() > 3) return at(n.items[3], "obj() takes at most 3 arguments: obj(id=..., color=..., type=...)");
    auto take = [&](const std::string& key, const Node& value, size_t key_at) -> Status {
      if (value.kind != Node::Kind::string)
        return at(value, "obj()'s " + in_quotes(key) + " must be a string, as obj(" + key + "='blue')");
      if (given.count(key)) return problem(m_src, key_at, "obj() got " + in_quotes(key) + " twice");
      given[key] = value.text;
      return ok();
    };
    for (size_t k = 0; k < n.items.size(); ++k) SKL_TRY_STATUS(take(fields[k], n.items[k], n.items[k].begin));
    for (size_t k = 0; k < n.keywords.size(); ++k) {
      const std::string& key = n.keyword_names[k];
      if (key != "id" && key != "color" && key != "type")
        return problem(m_src, n.keyword_at[k],
                       "obj() has no argument " + in_quotes(key) + did_you_mean(key, {"id", "color", "type"}) +
                           ": obj(id=..., color=..., type=...)");
      SKL_TRY_STATUS(take(key, n.keywords[k], n.keyword_at[k]));
    }
    if (given.empty()) return at(n, "obj() needs at least one of id=, color=, type=");
    auto r = m_objects.filter(given["id"], given["color"], given["type"], source(n));
    if (!r) return wrap(n, r.error());
    n.object = static_cast<int>(r.value());
    return ok();
  }

  Status objects(Node& n, const std::string& f) {
    bool stack = f == "stacked";
    if (n.kind != Node::Kind::list && n.kind != Node::Kind::tuple)
      return at(n, stack ? "expected a list of objects, bottom first, as stacked(['red_block_1', 'blue_block_1'])"
                         : "expected a list of objects, as grid(['red_block_1', 'red_block_2'], 1, 2)");
    if (n.items.size() < 2) return at(n, f + "() needs at least two objects" + (stack ? ", bottom first" : ""));
    for (auto& item : n.items) SKL_TRY_STATUS(object(item));
    for (size_t i = 0; !stack && i < n.items.size(); ++i)
      for (size_t k = 0; k < i; ++k)
        if (n.items[i].object == n.items[k].object)
          return at(n.items[i], m_scene.objects[static_cast<size_t>(n.items[i].object)].id + " is named twice in " + f + "()");
    return ok();
  }

  Status point(Node& n) {
    if (n.kind != Node::Kind::list && n.kind != Node::Kind::tuple) return object(n);
    if (n.items.size() != 2 && n.items.size() != 3)
      return at(n, "a point is (x, y) or (x, y, z) in metres, got " + std::to_string(n.items.size()) + " coordinates");
    for (auto& item : n.items) {
      SKL_TRY(Type t, expr(item));
      if (t != Type::number) return at(item, "a point's coordinates are numbers, got " + type_text(t));
    }
    return ok();
  }

  const std::string& m_src;
  const Scene& m_scene;
  ObjectResolver m_objects;
};

// ---- check language: evaluation ---------------------------------------------------------------

struct Value {
  Type type = Type::boolean;
  double number = 0;
  bool boolean = false;
  std::string string;
  std::string why;  // a true/false value: "<expression> is false: <reason with numbers>"
};

Value number_value(double v) {
  Value r;
  r.type = Type::number;
  r.number = v;
  return r;
}

// Evaluates a bound tree. Evaluation cannot meet a type or object problem (the binder ruled them
// out); only arithmetic can fail (division by zero).
class Evaluator {
 public:
  Evaluator(const std::string& src, const Scene& scene, const Tolerances& tol)
      : m_src(src), m_scene(scene), m_tol(tol) {}

  Result<Value> eval(const Node& n) {
    switch (n.kind) {
      case Node::Kind::number: return number_value(n.number);
      case Node::Kind::string: {
        Value v;
        v.type = Type::string;
        v.string = n.text;
        return v;
      }
      case Node::Kind::boolean: return truth(n, n.boolean, "it is a constant");
      case Node::Kind::tuple:
      case Node::Kind::list: break;  // only arguments, read by the predicates themselves
      case Node::Kind::unary: {
        SKL_TRY(Value v, eval(n.items[0]));
        return number_value(n.text == "-" ? -v.number : v.number);
      }
      case Node::Kind::arith: {
        SKL_TRY(Value l, eval(n.items[0]));
        SKL_TRY(Value r, eval(n.items[1]));
        if (n.text == "+") return number_value(l.number + r.number);
        if (n.text == "-") return number_value(l.number - r.number);
        if (n.text == "*") return number_value(l.number * r.number);
        if (r.number == 0) return problem(m_src, n.items[1].begin, "division by zero");
        return number_value(l.number / r.number);
      }
      case Node::Kind::compare: return compare(n);
      case Node::Kind::not_: {
        SKL_TRY(Value v, eval(n.items[0]));
        v.boolean = !v.boolean;  // its explanation stays: why the operand is what it is
        return v;
      }
      case Node::Kind::and_:
      case Node::Kind::or_: {
        // Python's short circuit; the explanation is the deciding operand's, or all of them.
        bool is_and = n.kind == Node::Kind::and_;
        SKL_TRY(Value l, eval(n.items[0]));
        if (l.boolean != is_and) return l;
        SKL_TRY(Value r, eval(n.items[1]));
        if (r.boolean != is_and) return r;
        r.why = l.why + "; " + r.why;
        return r;
      }
      case Node::Kind::call: return call(n);
    }
    return problem(m_src, n.begin, "a tuple or list is not a value");
  }

 private:
  std::string source(const Node& n) const { return m_src.substr(n.begin, n.end - n.begin); }
  const SceneObject& object(const Node& n) const { return m_scene.objects.at(static_cast<size_t>(n.object)); }

  Value truth(const Node& n, bool value, const std::string& reason) const {
    Value v;
    v.boolean = value;
    v.why = source(n) + " is " + (value ? "true" : "false") + ": " + reason;
    return v;
  }

  Result<double> number_arg(const Node& call, size_t k) {
    if (!call.args[k]) return *find_function(call.text)->params[k].default_value;
    SKL_TRY(Value v, eval(*call.args[k]));
    return v.number;
  }

  Result<Value> compare(const Node& n) {
    SKL_TRY(Value l, eval(n.items[0]));
    SKL_TRY(Value r, eval(n.items[1]));
    const std::string& op = n.text;
    bool value = false;
    std::string lt, rt;
    if (l.type == Type::number) {
      value = op == "<"    ? l.number < r.number
              : op == "<=" ? l.number <= r.number
              : op == ">"  ? l.number > r.number
              : op == ">=" ? l.number >= r.number
              : op == "==" ? l.number == r.number
                           : l.number != r.number;
      lt = number_text(l.number), rt = number_text(r.number);
    } else if (l.type == Type::string) {
      value = (l.string == r.string) == (op == "==");
      lt = in_quotes(l.string), rt = in_quotes(r.string);
    } else {
      value = (l.boolean == r.boolean) == (op == "==");
      lt = l.boolean ? "True" : "False", rt = r.boolean ? "True" : "False";
    }
    return truth(n, value, lt + " " + op + " " + rt + (value ? "" : " does not hold"));
  }

  Result<Value> call(const Node& n) {
    const std::string& f = n.text;
    if (f == "x" || f == "y" || f == "z")
      return number_value(object(*n.args[0]).position[f == "x" ? 0 : f == "y" ? 1 : 2]);
    if (f == "yaw") return number_value(heading_deg(rotation_of(object(*n.args[0])), 0));
    if (f == "abs") {
      SKL_TRY(double v, number_arg(n, 0));
      return number_value(std::abs(v));
    }
    if (f == "distance") return number_value(distance_3d(object(*n.args[0]).position, object(*n.args[1]).position));
    if (f == "on") {
      std::string why;
      bool value = on(object(*n.args[0]), object(*n.args[1]), why);
      return truth(n, value, why);
    }
    if (f == "stacked") return stacked(n);
    if (f == "grid") return grid(n);
    if (f == "in_zone") return in_zone(n);
    if (f == "near") return near(n);
    if (f == "upright") return upright(n);
    return direction(n);
  }

  // a rests on b: a's bottom within tol.z of b's top, a's centre inside b's footprint.
  bool on(const SceneObject& a, const SceneObject& b, std::string& why) const {
    double bottom = bottom_z(a), top = top_z(b), gap = bottom - top;
    double outside = outside_footprint(b, a.position[0], a.position[1]);
    double tol_m = m_tol.z_mm / 1000;
    std::vector<std::string> reasons;
    if (std::abs(gap) > tol_m) {
      if (std::abs(bottom - k_table_z) <= tol_m)
        reasons.push_back(a.id + " rests on the table (bottom z " + mm(bottom) + "), " + b.id + "'s top is at " +
                          mm(top));
      else
        reasons.push_back(a.id + "'s bottom is at " + mm(bottom) + ", " + b.id + "'s top at " + mm(top) + " (" +
                          mm(std::abs(gap)) + " apart, more than " + mm(tol_m) + ")");
    }
    if (outside > 0) reasons.push_back(a.id + "'s centre is " + mm(outside) + " outside " + b.id + "'s footprint");
    if (reasons.empty()) {
      why = a.id + "'s bottom (" + mm(bottom) + ") is within " + mm(tol_m) + " of " + b.id + "'s top (" + mm(top) +
            ") and its centre is inside " + b.id + "'s footprint";
      return true;
    }
    why = join(reasons, "; ");
    return false;
  }

  Result<Value> stacked(const Node& n) {
    const auto& items = n.args[0]->items;
    std::string why;
    for (size_t k = 1; k < items.size(); ++k) {
      const SceneObject& upper = object(items[k]);
      const SceneObject& lower = object(items[k - 1]);
      if (!on(upper, lower, why)) return truth(n, false, upper.id + " is not on " + lower.id + ": " + why);
    }
    return truth(n, true, "each object rests on the one before it");
  }

  // The objects' centres on one axis, grouped: sorted, a new group wherever the next one is more
  // than tol further on, and no group spread over more than tol (else: no group count fits).
  static std::vector<std::vector<size_t>> lines_along(const std::vector<const SceneObject*>& objs, int axis, double tol,
                                                      bool& straight) {
    std::vector<size_t> order(objs.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return objs[a]->position[axis] < objs[b]->position[axis]; });
    std::vector<std::vector<size_t>> groups;
    straight = true;
    for (size_t i : order) {
      if (groups.empty() || objs[i]->position[axis] - objs[groups.back().back()]->position[axis] > tol) groups.emplace_back();
      else if (objs[i]->position[axis] - objs[groups.back().front()]->position[axis] > tol) straight = false;
      groups.back().push_back(i);
    }
    return groups;
  }

  // grid(objects, rows, cols): the centres form rows × cols cells, one object in each, in either
  // orientation: `rows` lines of `cols` objects sharing x (or y) within tol, and `cols` lines of
  // `rows` objects sharing the other coordinate.
  Result<Value> grid(const Node& n) {
    const auto& items = n.args[0]->items;
    SKL_TRY(double rows_v, number_arg(n, 1));
    SKL_TRY(double cols_v, number_arg(n, 2));
    SKL_TRY(double tol, number_arg(n, 3));
    if (rows_v < 1 || cols_v < 1 || rows_v != std::floor(rows_v) || cols_v != std::floor(cols_v) || rows_v > 1000 || cols_v > 1000)
      return problem(m_src, n.begin, "grid()'s rows and cols are whole numbers from 1, got " + number_text(rows_v) + " and " + number_text(cols_v));
    if (!(tol > 0)) return problem(m_src, n.begin, "grid()'s tol is a distance in metres above 0, got " + number_text(tol));
    size_t rows = static_cast<size_t>(rows_v), cols = static_cast<size_t>(cols_v);
    if (rows * cols != items.size())
      return problem(m_src, n.begin, "grid() of " + std::to_string(rows) + " × " + std::to_string(cols) + " needs " +
                                         std::to_string(rows * cols) + " objects, got " + std::to_string(items.size()));
    std::vector<const SceneObject*> objs;
    for (const auto& item : items) objs.push_back(&object(item));
    auto sizes = [](const std::vector<std::vector<size_t>>& g) {
      std::vector<std::string> s;
      for (const auto& line : g) s.push_back(std::to_string(line.size()));
      return join(s, ", ");
    };
    std::vector<std::string> tried;
    for (int axis : {0, 1}) {  // axis: the coordinate a row shares (0: rows run left to right)
      bool straight_r = true, straight_c = true;
      auto row_lines = lines_along(objs, axis, tol, straight_r);
      auto col_lines = lines_along(objs, 1 - axis, tol, straight_c);
      std::string name = axis == 0 ? "x" : "y", other = axis == 0 ? "y" : "x";
      bool fits = straight_r && straight_c && row_lines.size() == rows && col_lines.size() == cols;
      for (const auto& l : row_lines) fits = fits && l.size() == cols;
      for (const auto& l : col_lines) fits = fits && l.size() == rows;
      if (fits) {
        // One object per cell: no two share both a row and a column.
        std::vector<int> row_of(objs.size()), col_of(objs.size());
        for (size_t r = 0; r < row_lines.size(); ++r)
          for (size_t i : row_lines[r]) row_of[i] = static_cast<int>(r);
        for (size_t c = 0; c < col_lines.size(); ++c)
          for (size_t i : col_lines[c]) col_of[i] = static_cast<int>(c);
        std::set<std::pair<int, int>> cells;
        for (size_t i = 0; i < objs.size(); ++i) cells.insert({row_of[i], col_of[i]});
        if (cells.size() == objs.size()) {
          std::vector<std::string> at_v;
          for (const auto& l : row_lines) at_v.push_back(fixed(objs[l.front()]->position[axis], 3));
          return truth(n, true,
                       std::to_string(rows) + " rows of " + std::to_string(cols) + " at " + name + " " + join(at_v, ", ") +
                           ", each within " + mm(tol));
        }
      }
      tried.push_back("by " + name + (straight_r ? "" : " (a line spread over more than " + mm(tol) + ")") + ": " +
                      std::to_string(row_lines.size()) + " lines of " + sizes(row_lines) + ", by " + other + ": " +
                      std::to_string(col_lines.size()) + " lines of " + sizes(col_lines));
      if (rows == cols) break;  // a square grid reads the same either way
    }
    return truth(n, false,
                 "not " + std::to_string(rows) + " rows of " + std::to_string(cols) + " within " + mm(tol) + "; grouped " +
                     join(tried, "; grouped "));
  }

  Result<Value> in_zone(const Node& n) {
    const SceneObject& a = object(*n.args[0]);
    const SceneObject& zone = object(*n.args[1]);
    double outside = outside_footprint(zone, a.position[0], a.position[1]);
    if (outside <= 0)
      return truth(n, true, a.id + "'s centre is inside " + zone.id + ", " + mm(-outside) + " from its edge");
    return truth(n, false, a.id + "'s centre is " + mm(outside) + " outside " + zone.id);
  }

  Result<Value> near(const Node& n) {
    const SceneObject& a = object(*n.args[0]);
    const Node& p = *n.args[1];
    SKL_TRY(double tol, number_arg(n, 2));
    double d = 0;
    std::string where;
    if (p.object >= 0) {
      d = distance_3d(a.position, object(p).position);
      where = object(p).id;
    } else {
      std::array<double, 3> q{};
      for (size_t k = 0; k < p.items.size(); ++k) {
        SKL_TRY(Value v, eval(p.items[k]));
        q[k] = v.number;
      }
      if (p.items.size() == 2) q[2] = a.position[2];  // a 2-D point: the x-y distance
      d = distance_3d(a.position, q);
      where = source(p) + (p.items.size() == 2 ? " (in x-y)" : "");
    }
    bool value = d <= tol;
    return truth(n, value, a.id + " is " + mm(d) + " from " + where + (value ? ", within " : ", more than ") + mm(tol));
  }

  Result<Value> upright(const Node& n) {
    const SceneObject& a = object(*n.args[0]);
    SKL_TRY(double tol_deg, number_arg(n, 1));
    double tilt = axis_tilt_deg(rotation_of(a), 2);
    bool value = tilt <= tol_deg;
    return truth(n, value,
                 a.id + "'s z axis is " + degrees(tilt) + " from vertical" + (value ? ", within " : ", more than ") +
                     degrees(tol_deg));
  }

  // left_of, right_of, in_front_of, behind: compared on centres (left = smaller y, front = larger x).
  Result<Value> direction(const Node& n) {
    const SceneObject& a = object(*n.args[0]);
    const SceneObject& b = object(*n.args[1]);
    SKL_TRY(double margin, number_arg(n, 2));
    const std::string& f = n.text;
    int axis = f == "left_of" || f == "right_of" ? 1 : 0;
    // How far a is in the asked direction from b, m, and the words for either way.
    double sign = f == "right_of" || f == "in_front_of" ? 1 : -1;
    double d = sign * (a.position[axis] - b.position[axis]);
    std::string word = f == "left_of"       ? "left of"
                       : f == "right_of"    ? "right of"
                       : f == "in_front_of" ? "in front of"
                                            : "behind";
    std::string opposite = f == "left_of"       ? "right of"
                           : f == "right_of"    ? "left of"
                           : f == "in_front_of" ? "behind"
                                                : "in front of";
    std::string coords = std::string(" (") + (axis == 1 ? "y " : "x ") + signed_mm(a.position[axis]) + " vs " +
                         signed_mm(b.position[axis]) + ")";
    bool value = d > margin;
    std::string reason = a.id + " is " + (d >= 0 ? mm(d) + " " + word : mm(-d) + " " + opposite) + " " + b.id + coords;
    if (!value && margin > 0) reason += ", needs more than " + mm(margin) + " " + word;
    return truth(n, value, reason);
  }

  const std::string& m_src;
  const Scene& m_scene;
  const Tolerances& m_tol;
};

}  // namespace

Verdict match_final_scene(const format::Scene& expected, const format::Scene& actual, const Tolerances& tol) {
  Verdict v;
  auto find = [&](const std::string& id) -> const SceneObject* {
    for (const auto& o : actual.objects)
      if (o.id == id && o.type != "zone") return &o;
    return nullptr;
  };
  std::set<std::string> expected_ids;
  for (const auto& e : expected.objects) expected_ids.insert(e.id);

  // Expected objects without a namesake, and actual objects nobody claims by id: matched by kind.
  std::vector<const SceneObject*> orphans, leftovers;
  for (const auto& e : expected.objects)
    if (e.type != "zone" && !find(e.id)) orphans.push_back(&e);
  for (const auto& a : actual.objects)
    if (a.type != "zone" && !expected_ids.count(a.id)) leftovers.push_back(&a);
  std::map<const SceneObject*, const SceneObject*> partner;
  if (!orphans.empty() && !leftovers.empty()) {
    // A square matrix: padding rows (leftovers beyond the orphans) cost nothing; an impossible
    // pair costs more than every possible pair together, so the assignment matches as many
    // objects as it can and only then minimises the distance.
    size_t n = std::max(orphans.size(), leftovers.size());
    const double impossible = 1e6;  // m; the workspace is about 1 m across
    std::vector<std::vector<double>> cost(n, std::vector<double>(n, 0));
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < n; ++j) {
        if (i >= orphans.size()) continue;
        const SceneObject* e = orphans[i];
        const SceneObject* a = j < leftovers.size() ? leftovers[j] : nullptr;
        cost[i][j] = a && same_kind(*e, *a)
                         ? std::hypot(a->position[0] - e->position[0], a->position[1] - e->position[1])
                         : impossible;
      }
    std::vector<size_t> col = assign_min_cost(cost);
    for (size_t i = 0; i < orphans.size(); ++i)
      if (cost[i][col[i]] < impossible) partner[orphans[i]] = leftovers[col[i]];
  }

  double worst = -1;
  size_t failing = 0, matched = 0;
  for (const auto& e : expected.objects) {
    if (e.type == "zone") continue;  // zones are part of the table, never moved
    const SceneObject* a = find(e.id);
    if (!a && partner.count(&e)) a = partner[&e];
    ObjectDiagnostic d;
    double badness = 1e9;  // an unmatched object is the worst failure
    if (a) {
      d = compare_object(e, *a, tol, badness);
      ++matched;
    } else {
      d.id = e.id;
      d.ok = false;
      d.text = "no object matches " + e.id + " (" + kind_text(e) + ")";
    }
    if (!d.ok) {
      ++failing;
      if (badness > worst) worst = badness, v.reason = d.text;
    }
    v.objects.push_back(std::move(d));
  }
  v.pass = failing == 0;
  if (failing > 1) v.reason += " (and " + std::to_string(failing - 1) + " more object" + (failing > 2 ? "s" : "") + ")";
  if (v.pass)
    v.reason = v.objects.empty() ? "no objects to match"
                                 : "all " + std::to_string(matched) + " objects are where they were expected";
  return v;
}

Status validate_check(const std::string& expr, const format::Scene& scene) {
  SKL_TRY(auto tokens, tokenize(expr));
  SKL_TRY(Node root, Parser(expr, std::move(tokens)).parse());
  return Binder(expr, scene).check(root);
}

CheckResult evaluate_check(const std::string& expr, const format::Scene& final_scene, const Tolerances& tol) {
  CheckResult r;
  r.expr = expr;
  auto tokens = tokenize(expr);
  if (!tokens) return r.text = tokens.error().message, r;
  auto root = Parser(expr, std::move(tokens).value()).parse();
  if (!root) return r.text = root.error().message, r;
  if (Status st = Binder(expr, final_scene).check(*root); !st) return r.text = st.error().message, r;
  auto value = Evaluator(expr, final_scene, tol).eval(*root);
  if (!value) return r.text = value.error().message, r;
  r.ok = value->boolean;
  r.text = value->why;
  return r;
}

std::vector<std::string> collateral(const format::Scene& initial, const format::Scene& final_scene,
                                    const std::vector<std::string>& grasped, double threshold_mm) {
  std::vector<std::string> out;
  for (const auto& o : initial.objects) {
    if (o.type == "zone" || std::find(grasped.begin(), grasped.end(), o.id) != grasped.end()) continue;
    const SceneObject* f = nullptr;
    for (const auto& c : final_scene.objects)
      if (c.id == o.id) f = &c;
    if (!f) {
      out.push_back(o.id + " is missing from the final scene but was never grasped");
      continue;
    }
    double moved_mm = distance_3d(o.position, f->position) * 1000;
    if (moved_mm > threshold_mm) {
      // The account's words (sim/account.h): knocked over when it tilted, pushed otherwise.
      auto m = sim::move_of(o, *f, /*collateral=*/true);
      out.push_back((m ? sim::collateral_text(*m) : o.id + " moved " + fixed(moved_mm, 0) + " mm") + " but it was never grasped");
    }
  }
  return out;
}

Verdict judge(const std::vector<std::string>& checks, const format::Scene* expected, const format::Scene& initial,
              const format::Scene& final_scene, const std::vector<std::string>& grasped, const Tolerances& tol) {
  Verdict v;
  if (!checks.empty()) {
    v.pass = true;
    for (const auto& c : checks) {
      v.checks.push_back(evaluate_check(c, final_scene, tol));
      if (!v.checks.back().ok && v.pass) v.pass = false, v.reason = v.checks.back().text;
    }
    if (v.pass)
      v.reason = checks.size() == 1 ? "the check holds" : "all " + std::to_string(checks.size()) + " checks hold";
  } else if (expected) {
    v = match_final_scene(*expected, final_scene, tol);
  } else {
    v.reason = "the task has neither checks nor a recorded final scene to compare with";
  }
  v.collateral = collateral(initial, final_scene, grasped, tol.collateral_mm);
  return v;
}

}  // namespace skl::engine
