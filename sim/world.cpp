#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <set>

#include "sim/dynamics.h"

namespace skl::sim {

namespace {

constexpr double k_contact_tol = 1.5e-3;    // m: the cup "touches" within this of a surface
constexpr double k_touch_margin = 2e-3;     // m: bodies this close count as touching (wake together)
constexpr double k_collision_check_dt = 0.01;  // s between arm collision checks during a motion
constexpr double k_warn_penetration = 1e-3;    // m: held object pushing into another

std::string fmt3(Vec3 p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", p.x, p.y, p.z);
  return buf;
}

// Quintic time scaling: zero velocity and acceleration at both ends.
double smooth(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
}
constexpr double k_quintic_peak = 1.875;  // peak of d(smooth)/dtau

Quat slerp(Quat a, Quat b, double s) {
  double d = a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
  if (d < 0) b = {-b.x, -b.y, -b.z, -b.w}, d = -d;
  if (d > 0.9995) {
    return normalized(Quat{a.x + s * (b.x - a.x), a.y + s * (b.y - a.y), a.z + s * (b.z - a.z), a.w + s * (b.w - a.w)});
  }
  double th = std::acos(d), sa = std::sin((1 - s) * th) / std::sin(th), sb = std::sin(s * th) / std::sin(th);
  return normalized(Quat{sa * a.x + sb * b.x, sa * a.y + sb * b.y, sa * a.z + sb * b.z, sa * a.w + sb * b.w});
}

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, size_t n) {
    auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  void add(double d) { add(&d, sizeof d); }
  void add(Vec3 v) { add(v.x), add(v.y), add(v.z); }
  void add(Quat q) { add(q.x), add(q.y), add(q.z), add(q.w); }
};

}  // namespace

// Longer than any straight motion of a UR5-sized arm (its reach is under 1 m).
constexpr double k_max_line_m = 5.0;

struct World::Impl {
  Settings settings;
  format::Scene scene;  // the initial record
  std::vector<std::string> ids;
  // Per object (scene order).
  std::vector<Shape> shapes;
  std::vector<double> masses, frictions;
  std::vector<bool> zone, rigid;
  std::vector<Pose> X;          // X_WB now
  std::vector<Vec3> v, w;       // velocities (zero while asleep)
  // Arm.
  Joints q = home_joints();
  bool suction = false;
  int held = -1;
  Pose X_GH;                    // held object in the cup frame
  std::set<int> wake_after_motion;  // neighbours uncovered by a grasp
  double t = 0, next_frame_t = 0;
  Trajectory traj;
  SimStats stats;
  std::vector<std::string> warnings;
  std::vector<std::string> grasped;  // ids of objects grasped at some point, in first-grasp order

  Pose tool() const { return forward_kinematics(q); }
  // Shapes in W and their boxes, recomputed only when the body has moved (most bodies sleep
  // through most of a rollout, and every motion tick tests the arm against all of them).
  struct CachedShape {
    Pose X;
    Polytope poly;
    Aabb box;
    bool valid = false;
  };
  mutable std::vector<CachedShape> shape_cache;
  const CachedShape& cached(int i) const {
    CachedShape& c = shape_cache[i];
    if (!c.valid || !(c.X == X[i])) {
      c.X = X[i];
      c.poly = polytope_of(shapes[i], X[i]);
      c.box = aabb_of(c.poly);
      c.valid = true;
    }
    return c;
  }
  const Polytope& poly(int i) const { return cached(i).poly; }
  const Aabb& box(int i) const { return cached(i).box; }
  int n() const { return static_cast<int>(ids.size()); }
  bool physical(int i) const { return !zone[i] && i != held; }

  void warn(std::string msg) {
    if (std::find(warnings.begin(), warnings.end(), msg) == warnings.end()) warnings.push_back(std::move(msg));
  }

  void record_frame(double at) {
    TrajectoryFrame f;
    f.t = at;
    f.objects = X;
    f.joints = q;
    f.tool = tool();
    f.held = held;
    f.suction = suction;
    traj.frames.push_back(std::move(f));
  }
  // Records every frame tick up to and including `now` with the current state (called after the
  // state has advanced to `now`).
  void record_until(double now) {
    double dt = 1.0 / settings.record_hz;
    if (now < next_frame_t - 1e-12) return;
    record_frame(now);
    while (next_frame_t <= now + 1e-12) next_frame_t += dt;
  }

  void update_held() {
    if (held >= 0) X[held] = tool() * X_GH;
  }

  // ---- collisions of the arm and the held object (reported, not simulated) -----------------
  void check_collisions(const std::string& what) {
    if (!settings.check_arm_collisions) return;
    auto caps = arm_capsules(q);
    // The cup touches objects on purpose with its tip: its capsule stops one radius short.
    if (!caps.empty()) {
      RenderCapsule& cup = caps.back();
      Vec3 axis = normalized(cup.a - cup.b);
      cup.b = cup.b + cup.radius * axis + 1e-3 * axis;
    }
    for (int i = 0; i < n(); ++i) {
      if (!physical(i)) continue;
      const Polytope& p = poly(i);
      const Aabb& obox = box(i);
      for (size_t k = 0; k < caps.size(); ++k) {
        const RenderCapsule& c = caps[k];
        Aabb cb{{std::min(c.a.x, c.b.x) - c.radius, std::min(c.a.y, c.b.y) - c.radius, std::min(c.a.z, c.b.z) - c.radius},
                {std::max(c.a.x, c.b.x) + c.radius, std::max(c.a.y, c.b.y) + c.radius, std::max(c.a.z, c.b.z) + c.radius}};
        if (!overlaps(obox, cb)) continue;
        int samples = std::max(2, static_cast<int>(norm(c.b - c.a) / (0.5 * c.radius)) + 1);
        for (int s = 0; s <= samples; ++s) {
          Vec3 pt = c.a + (static_cast<double>(s) / samples) * (c.b - c.a);
          if (point_distance(p, pt) < c.radius - 1e-3) {
            static const char* names[] = {"base", "upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3", "cup"};
            warn("the arm's " + std::string(names[std::min<size_t>(k, 6)]) + " touched '" +
                 ids[i] + "' at " + fmt3(pt) + " during " + what + " (not simulated: the object did not move)");
            break;
          }
        }
      }
      if (held >= 0) {
        const Polytope& h = poly(held);
        if (overlaps(box(held), obox) && penetration(h, p) > k_warn_penetration)
          warn("the held '" + ids[held] + "' passed through '" + ids[i] + "' near " + fmt3(X[i].p) + " during " + what +
               " (not simulated: the object did not move)");
      }
    }
  }

  // Runs a kinematic motion: q(s) for s in [0, 1] over `duration`, with quintic timing.
  void run_motion(const std::function<Joints(double)>& path, double duration, const std::string& what) {
    double t0 = t, last_check = -1;
    double dt = std::min(1.0 / settings.record_hz, k_collision_check_dt);
    for (double el = dt; ; el += dt) {
      bool last = el >= duration - 1e-12;
      double tt = last ? duration : el;
      q = path(smooth(tt / duration));
      update_held();
      t = t0 + tt;
      if (tt - last_check >= k_collision_check_dt - 1e-12 || last) {
        check_collisions(what);
        last_check = tt;
      }
      record_until(t);
      if (last) break;
    }
    stats.sim_time = t;
    if (!wake_after_motion.empty()) {
      std::set<int> seeds;
      seeds.swap(wake_after_motion);
      run_dynamics(seeds, settings.max_settle_time, true);
    }
  }

  // ---- sleeping and waking -------------------------------------------------------------
  std::set<int> touching_closure(std::set<int> seeds) const {
    std::vector<int> stack(seeds.begin(), seeds.end());
    while (!stack.empty()) {
      int i = stack.back();
      stack.pop_back();
      for (int j = 0; j < n(); ++j) {
        if (seeds.count(j) || !physical(j)) continue;
        if (!overlaps(box(i), box(j), k_touch_margin)) continue;
        if (penetration(poly(i), poly(j)) > -k_touch_margin) seeds.insert(j), stack.push_back(j);
      }
    }
    return seeds;
  }

  // Integrates the awake set (grown as awake bodies come near sleeping ones) for at most
  // `max_time`, stopping at rest when `until_rest`. Everything is asleep afterwards.
  void run_dynamics(std::set<int> awake, double max_time, bool until_rest) {
    for (auto it = awake.begin(); it != awake.end();) it = physical(*it) ? std::next(it) : awake.erase(it);
    if (awake.empty()) return;
    awake = touching_closure(awake);
    double frame_dt = 1.0 / settings.record_hz;
    double t_start = t, rest_since = -1;
    bool done = false;
    while (!done) {
      std::vector<int> idx(awake.begin(), awake.end());
      std::vector<IslandBody> bodies;
      for (int i : idx)
        bodies.push_back({shapes[i].kind == ShapeKind::cylinder, shapes[i].size.array(), masses[i], frictions[i],
                          X[i].p.array(), X[i].q.array(), v[i].array(), w[i].array()});
      Island island(bodies, {k_table_top_z, k_default_friction});
      ++stats.islands;
      stats.bodies_integrated += static_cast<long>(idx.size());
      double island_t0 = t;
      bool rebuild = false;
      while (!done && !rebuild) {
        // Step to the next frame tick (or the end).
        double target = std::min(next_frame_t, t_start + max_time);
        if (target <= t + 1e-12) target = std::min(t + frame_dt, t_start + max_time);
        island.advance_to(target - island_t0);
        island.read(bodies);
        t = island_t0 + island.time();
        double vmax = 0, wmax = 0;
        for (size_t k = 0; k < idx.size(); ++k) {
          int i = idx[k];
          X[i] = {Vec3(bodies[k].p), normalized(Quat(bodies[k].q))};
          v[i] = Vec3(bodies[k].v), w[i] = Vec3(bodies[k].w);
          vmax = std::max(vmax, norm(v[i]));
          wmax = std::max(wmax, norm(w[i]));
        }
        record_until(t);
        if (t >= t_start + max_time - 1e-9) {
          if (until_rest && (vmax >= settings.rest_speed || wmax >= settings.rest_angular_speed)) {
            std::string moving;
            for (int i : idx)
              if (norm(v[i]) >= settings.rest_speed || norm(w[i]) >= settings.rest_angular_speed)
                moving += (moving.empty() ? "'" : ", '") + ids[i] + "'";
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.1f s", max_time);
            warn("objects still moving after settling for " + std::string(buf) + ": " + moving);
          }
          done = true;
          break;
        }
        if (until_rest) {
          bool at_rest = vmax < settings.rest_speed && wmax < settings.rest_angular_speed;
          if (!at_rest) rest_since = -1;
          else if (rest_since < 0) rest_since = t;
          if (at_rest && t - rest_since >= settings.rest_time - 1e-9) {
            done = true;
            break;
          }
        }
        // Wake sleeping bodies an awake one may reach before the next check.
        for (size_t k = 0; k < idx.size() && !rebuild; ++k) {
          double reach = k_touch_margin + 2 * frame_dt * norm(v[idx[k]]) + frame_dt * frame_dt * 9.81 +
                         2 * frame_dt * norm(w[idx[k]]) * 0.5 * norm(shapes[idx[k]].size);
          Aabb bk = box(idx[k]);
          for (int j = 0; j < n(); ++j) {
            if (awake.count(j) || !physical(j)) continue;
            if (overlaps(bk, box(j), reach)) {
              awake.insert(j);
              rebuild = true;
            }
          }
        }
      }
      stats.steps += island.steps();
      stats.dynamic_time += t - island_t0;
    }
    for (int i : awake) v[i] = {}, w[i] = {};
    stats.sim_time = t;
  }

  // ---- planning of motions (nothing moves until the whole motion is known to be feasible) -----
  Result<std::vector<Joints>> plan_line(const Pose& from, const Pose& to, int& samples) {
    double len = norm(to.p - from.p), ang = quat_angle(from.q, to.q);
    // No target this far can be reached, and the number of samples must fit an int (a line of
    // 1e300 m was undefined behaviour, found by fuzzing the world link).
    if (!(len <= k_max_line_m))
      return Error{ErrorKind::failed, "cannot move in a straight line from " + fmt3(from.p) + " to " + fmt3(to.p) +
                                          ": the target is out of the arm's reach", "give a pose within the workspace"};
    samples = std::max(2, static_cast<int>(std::max(len / 0.002, ang / 0.01)) + 1);
    std::vector<Joints> qs;
    Joints seed = q;
    for (int s = 0; s <= samples; ++s) {
      double u = static_cast<double>(s) / samples;
      Pose X{from.p + u * (to.p - from.p), slerp(from.q, to.q, u)};
      auto sol = inverse_kinematics(X, seed);
      if (!sol)
        return Error{sol.error().kind, "cannot move in a straight line from " + fmt3(from.p) + " to " + fmt3(to.p) +
                                           ": " + sol.error().message, sol.error().hint};
      for (int j = 0; j < 6; ++j)
        if (std::abs((*sol)[j] - seed[j]) > 0.3)
          return Error{ErrorKind::failed, "cannot move in a straight line from " + fmt3(from.p) + " to " + fmt3(to.p) +
                                              ": the arm would have to flip its joints near " + fmt3(X.p), "move in joint space instead"};
      qs.push_back(*sol);
      seed = *sol;
    }
    return qs;
  }

  Status move_line(const Pose& target, const std::string& what) {
    Pose from = tool();
    int samples = 0;
    SKL_TRY(auto qs, plan_line(from, target, samples));
    double len = norm(target.p - from.p), ang = quat_angle(from.q, target.q);
    double duration = std::max({k_quintic_peak * len / arm_params().max_tool_speed,
                                k_quintic_peak * ang / arm_params().max_joint_speed, 0.05});
    if (len < 1e-9 && ang < 1e-9) return ok();
    run_motion(
        [&](double s) {
          double f = s * samples;
          int k = std::min(samples - 1, static_cast<int>(f));
          double u = f - k;
          Joints out;
          for (int j = 0; j < 6; ++j) out[j] = qs[k][j] + u * (qs[k + 1][j] - qs[k][j]);
          return out;
        },
        duration, what);
    return ok();
  }

  Status move_joint(const Pose& target, const std::string& what) {
    SKL_TRY(Joints goal, inverse_kinematics(target, q));
    Joints start = q;
    double dmax = 0;
    for (int j = 0; j < 6; ++j) dmax = std::max(dmax, std::abs(goal[j] - start[j]));
    if (dmax < 1e-12) return ok();
    double duration = std::max(0.1, k_quintic_peak * dmax / arm_params().max_joint_speed);
    run_motion(
        [&](double s) {
          Joints out;
          for (int j = 0; j < 6; ++j) out[j] = start[j] + s * (goal[j] - start[j]);
          return out;
        },
        duration, what);
    return ok();
  }

  // What lies under the cup: distance along -z_W to the first surface, and what it is
  // (object index, -1 the table).
  std::pair<double, int> cast_down(Vec3 from) const {
    double best = from.z - k_table_top_z;
    int what = -1;
    for (int i = 0; i < n(); ++i) {
      if (i == held) continue;
      const Aabb& b = box(i);
      if (from.x < b.lo.x || from.x > b.hi.x || from.y < b.lo.y || from.y > b.hi.y || b.lo.z > from.z) continue;
      auto s = ray_hit(poly(i), from, {0, 0, -1});
      if (s && *s < best) best = *s, what = i;
    }
    return {best, what};
  }

  // How far the held object can be lowered before touching anything (zones are flat: ignored).
  double held_drop() const {
    const Polytope& h = poly(held);
    const Aabb& hb = box(held);
    double best = hb.lo.z - k_table_top_z;
    for (int i = 0; i < n(); ++i) {
      if (!physical(i)) continue;
      const Polytope& p = poly(i);
      const Aabb& pb = box(i);
      if (pb.hi.x < hb.lo.x || pb.lo.x > hb.hi.x || pb.hi.y < hb.lo.y || pb.lo.y > hb.hi.y) continue;
      auto d = drop_distance(h, p);
      if (d) best = std::min(best, *d);
    }
    return best;
  }

  std::string touched_name(int what) const {
    if (what < 0) return "the table";
    return "'" + ids[what] + "'" + (zone[what] ? " (a zone)" : !rigid[what] ? " (a fixed object)" : "");
  }

  std::optional<int> grasp() {
    suction = true;
    if (held >= 0) return held;
    Vec3 tip = tool().p;
    int best = -1;
    double best_d = k_contact_tol;
    for (int i = 0; i < n(); ++i) {
      if (!overlaps(box(i), Aabb{tip, tip}, k_contact_tol)) continue;
      double d = point_distance(poly(i), tip);
      if (d <= best_d) best_d = d, best = i;
    }
    if (best < 0) {
      if (tip.z - k_table_top_z <= k_contact_tol) warn("suction on at " + fmt3(tip) + ": the cup touches the table; nothing grasped");
      else warn("suction on at " + fmt3(tip) + ": the cup touches nothing; nothing grasped");
      return std::nullopt;
    }
    if (zone[best] || !rigid[best]) {
      warn("suction on at " + fmt3(tip) + ": the cup touches " + touched_name(best) + ", which cannot be grasped");
      return std::nullopt;
    }
    // Neighbours that leaned on or touched it may move once it is gone.
    std::set<int> near = touching_closure({best});
    near.erase(best);
    held = best;
    if (std::find(grasped.begin(), grasped.end(), ids[best]) == grasped.end()) grasped.push_back(ids[best]);
    v[best] = {}, w[best] = {};
    X_GH = inverse(tool()) * X[best];
    for (int j : near)
      if (j != held) wake_after_motion.insert(j);
    return best;
  }

  void release() {
    suction = false;
    if (held < 0) return;
    int h = held;
    held = -1;
    run_dynamics({h}, settings.max_settle_time, true);
  }
};

// ---- World ----------------------------------------------------------------------------------

World::World(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;
World::~World() = default;

Result<World> World::create(const format::Scene& scene, const Settings& settings) {
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.settings = settings;
  m.scene = scene;
  if (settings.record_hz < 30 || settings.record_hz > 1000)
    return Error{ErrorKind::invalid, "record rate must be within 30-1000 frames per second", ""};
  for (const auto& o : scene.objects) {
    std::string where = "object '" + o.id + "'";
    if (o.type != "block" && o.type != "cylinder" && o.type != "zone")
      return Error{ErrorKind::invalid, where + ": unknown type '" + o.type + "'", "types are block, cylinder and zone"};
    for (double s : o.size)
      if (!(s > 0) || s > 2) return Error{ErrorKind::invalid, where + ": each size must be within (0, 2] m", ""};
    Quat q(o.quaternion);
    double qn = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    if (std::abs(qn - 1) > 1e-6) return Error{ErrorKind::invalid, where + ": quaternion is not a unit quaternion", ""};
    for (double c : o.position)
      if (!std::isfinite(c) || std::abs(c) > 10) return Error{ErrorKind::invalid, where + ": position is not within 10 m of the robot", ""};
    if (o.mass && !(*o.mass > 0)) return Error{ErrorKind::invalid, where + ": mass must be > 0", ""};
    if (o.friction && !(*o.friction >= 0 && *o.friction <= 2))
      return Error{ErrorKind::invalid, where + ": friction must be within [0, 2]", ""};
    m.ids.push_back(o.id);
    m.shapes.push_back({o.type == "cylinder" ? ShapeKind::cylinder : ShapeKind::box, Vec3(o.size)});
    double volume_ratio = o.size[0] * o.size[1] * o.size[2] / (0.04 * 0.04 * 0.04);
    m.masses.push_back(o.mass ? *o.mass : k_default_block_mass * std::clamp(volume_ratio, 0.05, 20.0));
    m.frictions.push_back(o.friction ? *o.friction : k_default_friction);
    m.zone.push_back(o.type == "zone");
    m.rigid.push_back(o.type != "zone" && o.category == "rigid");
    m.X.push_back({Vec3(o.position), normalized(q)});
    m.v.emplace_back();
    m.w.emplace_back();
  }
  m.shape_cache.resize(m.ids.size());
  m.traj.ids = m.ids;
  m.record_until(0);
  // A scene may hold objects that are not resting (recorded in the air, or by another simulator):
  // those wake and settle before the rollout starts. Objects on the table or touching another
  // are taken as at rest where they are.
  std::set<int> unsupported;
  for (int i = 0; i < m.n(); ++i) {
    if (!m.physical(i)) continue;
    if (m.box(i).lo.z - k_table_top_z <= k_touch_margin) continue;
    if (m.touching_closure({i}).size() > 1) continue;
    unsupported.insert(i);
  }
  if (!unsupported.empty()) {
    m.run_dynamics(unsupported, settings.max_settle_time, true);
    // The rollout's clock and trajectory start after this settling.
    m.t = 0, m.next_frame_t = 0;
    m.traj.frames.clear();
    m.stats = {};
    m.record_until(0);
  }
  return World(std::move(impl));
}

const std::vector<std::string>& World::object_ids() const { return m_impl->ids; }
std::optional<int> World::find_object(const std::string& id) const {
  for (int i = 0; i < m_impl->n(); ++i)
    if (m_impl->ids[i] == id) return i;
  return std::nullopt;
}
const format::SceneObject& World::object(int i) const { return m_impl->scene.objects.at(i); }
Pose World::object_pose(int i) const { return m_impl->X.at(i); }
Pose World::object_pose_yaw(int i) const {
  Pose X = m_impl->X.at(i);
  return {X.p, quat_from_yaw(yaw_of(X.q))};
}
Aabb World::object_bbox(int i) const { return m_impl->box(i); }
Pose World::end_effector_pose() const { return m_impl->tool(); }
const Joints& World::joints() const { return m_impl->q; }
bool World::suction_on() const { return m_impl->suction; }
std::optional<int> World::held() const {
  return m_impl->held >= 0 ? std::optional<int>(m_impl->held) : std::nullopt;
}
double World::time() const { return m_impl->t; }
const Trajectory& World::trajectory() const { return m_impl->traj; }
const SimStats& World::stats() const { return m_impl->stats; }
const std::vector<std::string>& World::warnings() const { return m_impl->warnings; }
const std::vector<std::string>& World::grasped() const { return m_impl->grasped; }

format::Scene World::scene() const {
  format::Scene s = m_impl->scene;
  for (int i = 0; i < m_impl->n(); ++i) {
    s.objects[i].position = m_impl->X[i].p.array();
    s.objects[i].quaternion = m_impl->X[i].q.array();
  }
  return s;
}

std::uint64_t World::state_hash() const {
  Fnv f;
  const Impl& m = *m_impl;
  for (int i = 0; i < m.n(); ++i) f.add(m.X[i].p), f.add(m.X[i].q), f.add(m.v[i]), f.add(m.w[i]);
  for (double a : m.q) f.add(a);
  f.add(m.t);
  int flags[2] = {m.held, m.suction ? 1 : 0};
  f.add(flags, sizeof flags);
  return f.h;
}

Status World::move_end_effector_to(const Pose& X_WG, bool straight_line) {
  Pose target{X_WG.p, normalized(X_WG.q)};
  return straight_line ? m_impl->move_line(target, "a straight-line move to " + fmt3(target.p))
                       : m_impl->move_joint(target, "a move to " + fmt3(target.p));
}

std::optional<int> World::activate_end_effector() { return m_impl->grasp(); }
void World::release_end_effector() { m_impl->release(); }

int World::descend_until_contact() {
  Impl& m = *m_impl;
  Pose from = m.tool();
  auto [dist, what] = m.cast_down(from.p);
  // Reachable depth: stop where the arm can go no lower (IK fails), searching down in 1 cm steps.
  Pose to{from.p - Vec3{0, 0, dist}, from.q};
  auto moved = m.move_line(to, "a descent at " + fmt3(from.p));
  if (!moved) {
    m.warn("the cup could not descend from " + fmt3(from.p) + ": " + moved.error().message);
    return -2;
  }
  return what;
}

Result<bool> World::pick(int i) {
  Impl& m = *m_impl;
  if (i < 0 || i >= m.n()) return Error{ErrorKind::invalid, "no object with index " + std::to_string(i), ""};
  if (m.held >= 0) m.release();
  Pose X = object_pose_yaw(i);
  Aabb box = object_bbox(i);
  Vec3 top{X.p.x, X.p.y, box.hi.z};
  Pose above{top + Vec3{0, 0, m.settings.approach_height}, X.q};
  SKL_TRY_STATUS(m.move_joint(above, "the approach to '" + m.ids[i] + "'"));
  descend_until_contact();
  return activate_end_effector().has_value();
}

Result<bool> World::put_first_on_second(const Pose& pick_pose, const Pose& place_pose) {
  Impl& m = *m_impl;
  const double up = m.settings.approach_height;
  Pose pick_above = Pose{pick_pose.p, normalized(pick_pose.q)} * Pose{{0, 0, up}, {}};
  Pose place_above = Pose{place_pose.p, normalized(place_pose.q)} * Pose{{0, 0, up}, {}};
  // Check both ends before moving, so an unreachable pose changes nothing.
  SKL_TRY_STATUS(inverse_kinematics(pick_above, m.q));
  SKL_TRY_STATUS(inverse_kinematics(place_above, m.q));
  if (m.held >= 0) m.release();
  SKL_TRY_STATUS(m.move_joint(pick_above, "the move above the pick pose " + fmt3(pick_pose.p)));
  int touched = descend_until_contact();
  std::optional<int> got;
  if (touched >= -1) {
    got = m.grasp();
  }
  SKL_TRY_STATUS(m.move_line(pick_above, "the lift at " + fmt3(pick_pose.p)));
  if (!got) {
    m.suction = false;
    m.warn("put_first_on_second: nothing grasped at " + fmt3(pick_pose.p) + " (the cup touched " +
           (touched == -2 ? std::string("nothing") : m.touched_name(touched)) + ")");
    return false;
  }
  SKL_TRY_STATUS(m.move_joint(place_above, "the move above the place pose " + fmt3(place_pose.p)));
  double drop = m.held_drop() - m.settings.release_gap;
  Pose X_lower = m.tool();
  X_lower.p.z -= std::max(0.0, drop);
  if (auto st = m.move_line(X_lower, "the descent at " + fmt3(place_pose.p)); !st) {
    m.warn("put_first_on_second: could not lower '" + m.ids[m.held] + "' at " + fmt3(place_pose.p) + ": " + st.error().message +
           "; released from where it was");
  }
  m.release();
  SKL_TRY_STATUS(m.move_line(place_above, "the retreat at " + fmt3(place_pose.p)));
  return true;
}

void World::settle() {
  Impl& m = *m_impl;
  // Everything awake settles; sleeping bodies stay asleep (they are at rest by definition).
  std::set<int> awake;
  for (int i = 0; i < m.n(); ++i)
    if (m.physical(i) && (norm(m.v[i]) > 0 || norm(m.w[i]) > 0)) awake.insert(i);
  m.run_dynamics(awake, m.settings.max_settle_time, true);
}

void World::simulate_for(double duration, const std::vector<int>& wake) {
  Impl& m = *m_impl;
  std::set<int> all(wake.begin(), wake.end());
  if (wake.empty())
    for (int i = 0; i < m.n(); ++i) all.insert(i);
  m.run_dynamics(all, duration, false);
}

}  // namespace skl::sim
