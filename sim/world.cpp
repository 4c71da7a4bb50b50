#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <set>

#include "sim/contact.h"
#include "sim/dynamics.h"

namespace skl::sim {

namespace {

constexpr double k_contact_tol = 1.5e-3;    // m: the cup "touches" within this of a surface
constexpr double k_touch_margin = 2e-3;     // m: bodies this close count as touching (wake together)
constexpr double k_collision_check_dt = 0.01;  // s: a motion's tick (waking, protective stops)
constexpr double k_wake_margin = 0.01;      // m: what the arm may reach within a tick wakes first
constexpr double k_step = 2e-4;             // s: the integrator's fixed step
constexpr double k_runaway_speed = 20;      // m/s: the watchdog
constexpr double k_lost_m = 20;             // m from the robot: the watchdog
constexpr double k_big = 1e300;
constexpr double k_link_friction = 0.5;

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
  std::vector<std::array<double, 3>> inertias;  // zeros: a uniform solid's
  std::vector<bool> zone, rigid;
  std::vector<Pose> X;          // X_WB now
  std::vector<Vec3> v, w;       // velocities (zero while asleep)
  // Arm.
  Joints q = home_joints();
  bool suction = false;
  int held = -1;
  Pose X_GH;                    // held object in the cup frame
  // Dynamics: the awake objects, their Simbody system and the contact model (every object, then
  // the arm's links).
  std::set<int> awake;
  ContactModel contact{ContactParams{k_table_top_z, k_default_friction}};
  std::unique_ptr<Island> island;
  std::vector<int> island_idx;
  std::vector<IslandBody> island_bodies;
  double island_t0 = 0;
  bool island_dirty = true;
  double rest_since = -1;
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

  // ---- the arm and the held object in the contact model -----------------------------------
  // Contact bodies: the scene's objects at their indices, then the arm's links (kinematic).
  int link_body(int k) const { return n() + k; }

  // Places the arm's links and the held object at joints `qq`; velocities by finite difference
  // with the joints `q2` a time `dt` later.
  void place_kinematic(const Joints& qq, const Joints& q2, double dt, std::vector<ContactBody>& bodies) const {
    auto caps = arm_contact_capsules(qq), caps2 = arm_contact_capsules(q2);
    for (size_t k = 0; k < caps.size(); ++k) {
      ContactBody& b = bodies[link_body(static_cast<int>(k))];
      b.a = caps[k].a, b.b = caps[k].b, b.r = caps[k].radius;
      Vec3 c = 0.5 * (b.a + b.b), c2 = 0.5 * (caps2[k].a + caps2[k].b);
      b.X = {c, {}};
      b.v = dt > 0 ? (c2 - c) / dt : Vec3{};
      Vec3 ax = normalized(b.b - b.a), ax2 = normalized(caps2[k].b - caps2[k].a);
      b.w = dt > 0 ? cross(ax, ax2) / dt : Vec3{};
    }
    if (held >= 0) {
      ContactBody& h = bodies[held];
      Pose X1 = forward_kinematics(qq) * X_GH, X2 = forward_kinematics(q2) * X_GH;
      h.X = X1;
      h.v = dt > 0 ? (X2.p - X1.p) / dt : Vec3{};
      Quat dq = normalized(X2.q * conjugate(X1.q));
      double ang = 2 * std::atan2(std::sqrt(dq.x * dq.x + dq.y * dq.y + dq.z * dq.z), dq.w);
      Vec3 axis = normalized(Vec3{dq.x, dq.y, dq.z});
      h.w = dt > 0 ? (ang / dt) * axis : Vec3{};
    }
  }
  // Which contact bodies take part now: awake objects, the held object and the arm's links.
  void sync_contact_bodies() {
    auto& bodies = contact.bodies();
    for (int i = 0; i < n(); ++i) {
      ContactBody& b = bodies[i];
      b.X = X[i], b.v = v[i], b.w = w[i];
      b.kinematic = i == held;
      b.active = !zone[i] && (i == held || awake.count(i) > 0);
    }
    place_kinematic(q, q, 0, bodies);
  }

  // Swept boxes of the arm's links and the held object between joints qa and qb.
  std::vector<Aabb> obstacle_boxes(const Joints& qa, const Joints& qb) const {
    std::vector<Aabb> out;
    auto ca = arm_contact_capsules(qa), cb = arm_contact_capsules(qb);
    for (size_t k = 0; k < ca.size(); ++k) {
      Aabb b{{k_big, k_big, k_big}, {-k_big, -k_big, -k_big}};
      for (const RenderCapsule* c : {&ca[k], &cb[k]})
        for (Vec3 p : {c->a, c->b})
          for (int d = 0; d < 3; ++d) b.lo[d] = std::min(b.lo[d], p[d] - c->radius), b.hi[d] = std::max(b.hi[d], p[d] + c->radius);
      out.push_back(b);
    }
    if (held >= 0) {
      Shape s = shapes[held];
      Aabb b1 = aabb_of(polytope_of(s, forward_kinematics(qa) * X_GH)), b2 = aabb_of(polytope_of(s, forward_kinematics(qb) * X_GH));
      for (int d = 0; d < 3; ++d) b1.lo[d] = std::min(b1.lo[d], b2.lo[d]), b1.hi[d] = std::max(b1.hi[d], b2.hi[d]);
      out.push_back(b1);
    }
    return out;
  }

  // Wakes the sleeping objects the arm or the held object may reach between qa and qb (and
  // what they touch). Returns whether any object is awake.
  bool wake_near_arm(const Joints& qa, const Joints& qb) {
    if (!settings.arm_contact) return !awake.empty();
    std::set<int> woken;
    for (const Aabb& ob : obstacle_boxes(qa, qb))
      for (int j = 0; j < n(); ++j)
        if (physical(j) && !awake.count(j) && overlaps(ob, box(j), k_wake_margin)) woken.insert(j);
    if (!woken.empty()) wake(woken);
    return !awake.empty();
  }

  void wake(const std::set<int>& seeds) {
    std::set<int> add;
    for (int i : seeds)
      if (physical(i) && !awake.count(i)) add.insert(i);
    if (add.empty()) return;
    for (int i : touching_closure(add))
      if (!awake.count(i)) awake.insert(i), island_dirty = true;
    rest_since = -1;
  }

  // Whether object i stands on the table on a face (three or more of its lowest vertices within
  // 1 micrometre of each other and of the table top, within 1 mm) with its centre above them.
  bool flat_on_table(int i) const {
    const Aabb& b = box(i);
    if (std::abs(b.lo.z - k_table_top_z) > 1e-3) return false;
    int low = 0;
    for (const Vec3& v : poly(i).vertices) low += v.z - b.lo.z < 1e-6;
    return low >= 3 && statically_supported(i);
  }

  // Whether object i is in static equilibrium where it is, taken as rigid: its centre of mass
  // lies over the convex hull of the points where it rests on the table or on objects below it
  // (within 1 mm). What is not wakes at the start and settles.
  bool statically_supported(int i) const {
    Pose lowered = X[i];
    lowered.p.z -= 1e-3;
    Hull h = hull_of(shapes[i], lowered);
    std::vector<Vec3> pts;
    for (const ContactPoint& c : manifold_table(h, k_table_top_z)) pts.push_back(c.p);
    for (int j = 0; j < n(); ++j) {
      if (j == i || !physical(j) || !overlaps(box(i), box(j), 2e-3)) continue;
      for (const ContactPoint& c : manifold(hull_of(shapes[j], X[j]), h))
        if (c.n.z > 0.7) pts.push_back(c.p);
    }
    if (pts.size() < 3) return false;
    // Inside the 2-D convex hull of the points: on the inner side of every hull edge.
    std::sort(pts.begin(), pts.end(), [](Vec3 a, Vec3 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
    auto turn = [](Vec3 o, Vec3 a, Vec3 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); };
    std::vector<Vec3> ring;  // Andrew's monotone chain, counter-clockwise
    for (const Vec3& p : pts) {
      while (ring.size() >= 2 && turn(ring[ring.size() - 2], ring.back(), p) <= 0) ring.pop_back();
      ring.push_back(p);
    }
    for (size_t k = pts.size() - 1, lower = ring.size() + 1; k-- > 0;) {
      while (ring.size() >= lower && turn(ring[ring.size() - 2], ring.back(), pts[k]) <= 0) ring.pop_back();
      ring.push_back(pts[k]);
    }
    ring.pop_back();
    if (ring.size() < 3) return false;
    Vec3 c = X[i].p;
    for (size_t k = 0; k < ring.size(); ++k)
      if (turn(ring[k], ring[(k + 1) % ring.size()], c) < 1e-9) return false;
    return true;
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

  // The hardest press the arm or the held object took from any contact over an integration.
  struct Peak {
    double force = 0;  // N
    int obstacle = -1, other = -2;  // contact body indices (other: -1 the table)
    Vec3 at;
    double depth = 0;  // m
    bool stop(const Settings& s, double max_depth) const { return force > s.protective_stop_force || depth > max_depth; }
  };
  Peak peak;

  // Integrates the awake objects from t to `until`, the arm following `path` (joints at a world
  // time; null: standing), rebuilding the Simbody system when the awake set changed. Afterwards
  // X, v, w of the awake objects are the integrated ones, and `peak` holds the hardest press.
  void integrate(double until, const std::function<Joints(double)>* path) {
    peak = {};
    if (awake.empty() && held < 0) {
      t = until;
      return;
    }
    auto& bodies = contact.bodies();
    if (island_dirty || !island) {
      // New awake set: a new Simbody system from the current states.
      for (auto it = awake.begin(); it != awake.end();) it = physical(*it) ? std::next(it) : awake.erase(it);
      island.reset();
      island_idx.assign(awake.begin(), awake.end());
      island_bodies.clear();
      for (int i : island_idx)
        island_bodies.push_back({shapes[i].kind == ShapeKind::cylinder, shapes[i].size.array(), masses[i], frictions[i],
                                 X[i].p.array(), X[i].q.array(), v[i].array(), w[i].array(), inertias[i]});
      sync_contact_bodies();
      contact.set_dynamic(island_idx);
      if (!island_idx.empty()) {
        island = std::make_unique<Island>(island_bodies, contact, k_step);
        ++stats.islands;
        stats.bodies_integrated += static_cast<long>(island_idx.size());
      }
      island_t0 = t;
      island_dirty = false;
    } else {
      sync_contact_bodies();
    }
    double t_base = island_t0;
    contact.set_kinematic_motion([this, path, t_base](double tt, std::vector<ContactBody>& bs) {
      if (!path) return;
      double now = t_base + tt;
      place_kinematic((*path)(now), (*path)(now + 1e-4), 1e-4, bs);
    });
    contact.set_observer([this](const std::vector<PairContact>& pairs) { observe(pairs); });
    if (island) {
      long before = island->steps();
      island->advance_to(until - island_t0);
      island->read(island_bodies);
      stats.steps += island->steps() - before;
      stats.dynamic_time += until - t;
      stats.body_time += static_cast<double>(island_idx.size()) * (until - t);
      for (size_t k = 0; k < island_idx.size(); ++k) {
        int i = island_idx[k];
        X[i] = {Vec3(island_bodies[k].p), normalized(Quat(island_bodies[k].q))};
        v[i] = Vec3(island_bodies[k].v), w[i] = Vec3(island_bodies[k].w);
      }
      t = island_t0 + island->time();
    } else {
      // Only the arm and what it holds: no object to integrate, but what they press is measured.
      if (path) place_kinematic((*path)(until), (*path)(until + 1e-4), 1e-4, bodies);
      contact.evaluate();
      observe(contact.pairs());
      t = until;
    }
    contact.set_kinematic_motion(nullptr);
    contact.set_observer(nullptr);
  }

  void observe(const std::vector<PairContact>& pairs) {
    for (const PairContact& pc : pairs) {
      auto kin = [&](int i) { return i >= 0 && contact.bodies()[i].kinematic; };
      int obstacle = kin(pc.b) ? pc.b : kin(pc.a) ? pc.a : -1;
      if (obstacle < 0) continue;
      // How hard the arm presses: the springs' force, not an impact's damping; and a contact
      // deeper than the model's springs hold (max_depth) is a press whatever the force.
      if (pc.elastic > peak.force || (pc.depth > contact.params().max_depth && pc.depth > peak.depth))
        peak = {std::max(peak.force, pc.elastic), obstacle, obstacle == pc.b ? pc.a : pc.b, pc.at, std::max(peak.depth, pc.depth)};
    }
  }

  std::string body_name(int i) const {
    if (i == -1) return "the table";
    if (i < n()) return "'" + ids[i] + "'";
    static const char* names[] = {"base", "upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3", "suction cup"};
    return "the arm's " + std::string(names[std::min(i - n(), 6)]);
  }

  // Bodies faster than this, or farther than k_lost_m from the robot, mean the integration has
  // failed: the primitive stops with an error naming them, rather than run on.
  Status watchdog(const std::string& what) {
    for (int i : awake) {
      if (norm(v[i]) > k_runaway_speed || !(norm(X[i].p) < k_lost_m) || !std::isfinite(norm(w[i]))) {
        std::string near;
        for (const PairContact& pc : contact.pairs())
          if (pc.a == i || pc.b == i) near += (near.empty() ? "" : ", ") + body_name(pc.a == i ? pc.b : pc.a);
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.1f m/s", norm(v[i]));
        return Error{ErrorKind::failed,
                     "the simulation of '" + ids[i] + "' failed during " + what + ": it reached " + buf +
                         (near.empty() ? std::string() : " in contact with " + near) + "; the rollout stops",
                     "report this scene: the simulator should resolve any contact in bounded time"};
      }
    }
    return ok();
  }

  // At rest: every awake object slower than the rest speeds. When that has lasted rest_time, the
  // awake set sleeps (if sleeping is on) and `true` is returned.
  bool rest_check() {
    double vmax = 0, wmax = 0;
    for (int i : awake) vmax = std::max(vmax, norm(v[i])), wmax = std::max(wmax, norm(w[i]));
    bool at_rest = vmax < settings.rest_speed && wmax < settings.rest_angular_speed;
    if (!at_rest) {
      rest_since = -1;
      return false;
    }
    if (rest_since < 0) rest_since = t;
    if (t - rest_since < settings.rest_time - 1e-9) return false;
    if (settings.sleeping) {
      for (int i : awake) v[i] = {}, w[i] = {};
      awake.clear();
      island.reset();
      island_dirty = true;
    }
    return true;
  }

  std::string moving_list() const {
    std::string moving;
    for (int i : awake)
      if (norm(v[i]) >= settings.rest_speed || norm(w[i]) >= settings.rest_angular_speed)
        moving += (moving.empty() ? "'" : ", '") + ids[i] + "'";
    return moving;
  }

  // Integrates with the arm standing for at most `max_time`, stopping at rest when `until_rest`.
  Status run_dynamics(const std::set<int>& seeds, double max_time, bool until_rest, const std::string& what) {
    wake(seeds);
    if (awake.empty()) return ok();
    double frame_dt = 1.0 / settings.record_hz;
    double t_end = t + max_time;
    while (true) {
      double target = std::min(next_frame_t, t_end);
      if (target <= t + 1e-12) target = std::min(t + frame_dt, t_end);
      integrate(target, nullptr);
      record_until(t);
      SKL_TRY_STATUS(watchdog(what));
      if (until_rest && rest_check()) break;
      if (awake.empty()) break;
      if (t >= t_end - 1e-9) {
        if (until_rest) {
          std::string moving = moving_list();
          if (!moving.empty()) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.1f s", max_time);
            warn("objects still moving after settling for " + std::string(buf) + ": " + moving);
          }
        }
        break;
      }
      wake_near_awake(frame_dt);
    }
    stats.sim_time = t;
    return ok();
  }

  // Wakes sleeping objects an awake one may reach before the next check.
  void wake_near_awake(double dt) {
    std::set<int> woken;
    for (int i : awake) {
      double reach = k_touch_margin + 2 * dt * norm(v[i]) + dt * dt * 9.81 + 2 * dt * norm(w[i]) * 0.5 * norm(shapes[i].size);
      for (int j = 0; j < n(); ++j)
        if (!awake.count(j) && physical(j) && overlaps(box(i), box(j), reach)) woken.insert(j);
    }
    if (!woken.empty()) wake(woken);
  }

  // Runs a motion of the arm: q(s) for s in [0, 1] over `duration`, with quintic timing. What the
  // arm and the held object reach is woken and simulated with them; a contact force beyond the
  // protective-stop limit stops the arm where it last was below it, with an error.
  Status run_motion(const std::function<Joints(double)>& path01, double duration, const std::string& what) {
    double t0 = t;
    // Motions last whole integrator steps, so every island steps on the same grid of world time
    // whenever it was built (with sleeping on or off, the same instants are integrated).
    long total = std::max(1L, static_cast<long>(std::ceil(duration / k_step - 1e-6)));
    duration = static_cast<double>(total) * k_step;
    long tick = std::max(1L, std::lround(std::min(1.0 / settings.record_hz, k_collision_check_dt) / k_step));
    double dt = static_cast<double>(tick) * k_step;
    std::function<Joints(double)> path = [&](double tt) { return path01(smooth((tt - t0) / duration)); };
    // Where the arm was at the start of each recent tick and the largest force it took in it: a
    // protective stop backs off to the last place where it pressed with less than a quarter of
    // the limit (as a controller stops and relieves the contact).
    std::vector<std::pair<Joints, double>> recent;
    for (long done = tick;; done += tick) {
      bool last = done >= total;
      double tb = t0 + static_cast<double>(std::min(done, total)) * k_step;
      Joints qa = q, qb = path(tb);
      if (wake_near_arm(qa, qb) || held >= 0) {
        integrate(tb, &path);
        if (settings.arm_contact && peak.stop(settings, contact.params().max_depth)) {
          Peak p = peak;
          // Stop, back off to where the contact was light, and let the scene settle.
          q = qa;
          for (auto it = recent.rbegin(); it != recent.rend(); ++it) {
            q = it->first;
            if (it->second < settings.protective_stop_force / 4) break;
          }
          update_held();
          record_until(t);
          auto settled = run_dynamics({}, settings.max_settle_time, true, what);
          stats.sim_time = t;
          char buf[160];
          std::snprintf(buf, sizeof buf, "%.0f N (limit %.0f N) at ", p.force, settings.protective_stop_force);
          std::string msg = "protective stop during " + what + ": " +
                            (p.obstacle == held ? "the held '" + ids[held] + "'" : body_name(p.obstacle)) + " pressed " +
                            body_name(p.other) + " with " + buf + fmt3(p.at);
          warn(msg);
          if (!settled) return settled;
          return Error{ErrorKind::failed, msg, "approach from above or stop short of the object"};
        }
        SKL_TRY_STATUS(watchdog(what));
        if (!awake.empty() && settings.sleeping) rest_check();
      } else {
        t = tb;
        peak = {};
      }
      recent.emplace_back(qa, peak.force);
      if (recent.size() > 20) recent.erase(recent.begin());
      q = qb;
      update_held();
      record_until(t);
      if (last) break;
      if (!awake.empty()) wake_near_awake(dt);
    }
    stats.sim_time = t;
    return ok();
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
    return run_motion(
        [&](double s) {
          double f = s * samples;
          int k = std::min(samples - 1, static_cast<int>(f));
          double u = f - k;
          Joints out;
          for (int j = 0; j < 6; ++j) out[j] = qs[k][j] + u * (qs[k + 1][j] - qs[k][j]);
          return out;
        },
        duration, what);
  }

  Status move_joint(const Pose& target, const std::string& what) {
    SKL_TRY(Joints goal, inverse_kinematics(target, q));
    Joints start = q;
    double dmax = 0;
    for (int j = 0; j < 6; ++j) dmax = std::max(dmax, std::abs(goal[j] - start[j]));
    if (dmax < 1e-12) return ok();
    double duration = std::max(0.1, k_quintic_peak * dmax / arm_params().max_joint_speed);
    return run_motion(
        [&](double s) {
          Joints out;
          for (int j = 0; j < 6; ++j) out[j] = start[j] + s * (goal[j] - start[j]);
          return out;
        },
        duration, what);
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
    // Neighbours that leaned on or touched it may move once it is gone: they wake with it.
    std::set<int> near = touching_closure({best});
    near.erase(best);
    awake.erase(best);
    held = best;
    island_dirty = true;
    if (std::find(grasped.begin(), grasped.end(), ids[best]) == grasped.end()) grasped.push_back(ids[best]);
    v[best] = {}, w[best] = {};
    X_GH = inverse(tool()) * X[best];
    wake(near);
    return best;
  }

  Status release() {
    suction = false;
    if (held < 0) return ok();
    int h = held;
    held = -1;
    island_dirty = true;
    return run_dynamics({h}, settings.max_settle_time, true, "the release of '" + ids[h] + "'");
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
    if (o.inertia) {
      const auto& mo = *o.inertia;
      for (size_t k = 0; k < 3; ++k)
        if (!(mo[k] > 0 && mo[k] <= 1e6 && mo[k] <= (mo[(k + 1) % 3] + mo[(k + 2) % 3]) * (1 + 1e-9)))
          return Error{ErrorKind::invalid, where + ": inertia must be three principal moments in (0, 1e6] kg m^2, each at most the sum of the other two", ""};
    }
    m.ids.push_back(o.id);
    m.shapes.push_back({o.type == "cylinder" ? ShapeKind::cylinder : ShapeKind::box, Vec3(o.size)});
    double volume_ratio = o.size[0] * o.size[1] * o.size[2] / (0.04 * 0.04 * 0.04);
    m.masses.push_back(o.mass ? *o.mass : k_default_block_mass * std::clamp(volume_ratio, 0.05, 20.0));
    m.frictions.push_back(o.friction ? *o.friction : k_default_friction);
    if (o.inertia) {
      // Contact stiffness follows the mass (sim/contact.h), so a body that turns much more easily
      // than a solid of its mass and shape would turn unstably at the fixed step: refused.
      const double m0 = m.masses.back();
      const Vec3 e(o.size);
      const double solid_min = o.type == "cylinder"
                                   ? m0 * std::min(e.x * e.x / 8, (3 * e.x * e.x / 4 + e.z * e.z) / 12)
                                   : m0 * std::min({e.y * e.y + e.z * e.z, e.x * e.x + e.z * e.z, e.x * e.x + e.y * e.y}) / 12;
      for (double moment : *o.inertia)
        if (moment < 0.5 * solid_min) {
          char buf[160];
          std::snprintf(buf, sizeof buf, ": inertia %g kg m^2 is under half the smallest moment of a solid of its mass and shape (%g)",
                        moment, solid_min);
          return Error{ErrorKind::invalid, where + buf, "leave inertia out for a solid's"};
        }
    }
    m.inertias.push_back(o.inertia ? *o.inertia : std::array<double, 3>{});
    m.zone.push_back(o.type == "zone");
    m.rigid.push_back(o.type != "zone" && o.category == "rigid");
    m.X.push_back({Vec3(o.position), normalized(q)});
    m.v.emplace_back();
    m.w.emplace_back();
  }
  m.shape_cache.resize(m.ids.size());
  m.traj.ids = m.ids;
  {
    std::vector<ContactBody> bodies;
    for (int i = 0; i < m.n(); ++i) {
      ContactBody b;
      b.shape = m.shapes[i], b.X = m.X[i], b.mass = m.masses[i], b.friction = m.frictions[i];
      b.active = false;
      bodies.push_back(b);
    }
    for (size_t k = 0; k < arm_capsules(m.q).size(); ++k) {
      ContactBody b;
      b.capsule = true, b.kinematic = true, b.friction = k_link_friction;
      b.no_table = k == 0;  // the base column stands on the table
      b.active = settings.arm_contact;
      bodies.push_back(b);
    }
    m.contact.set_bodies(std::move(bodies));
  }
  m.record_until(0);
  // A scene records where objects are, not how far their contacts are compressed under their
  // weight, and may hold objects that are not at rest at all (in the air, overlapping, stacked
  // off balance, recorded by another simulator). So the rollout starts from equilibrium, the same
  // with sleeping on and off: an object standing flat on the table (within 1 mm) and touching
  // nothing else is put exactly on it, where the contact's skin holds its weight (sim/contact.h);
  // everything else settles first, in the simulator.
  std::set<int> unsupported;
  for (int i = 0; i < m.n(); ++i) {
    if (!m.physical(i)) continue;
    if (m.touching_closure({i}).size() == 1 && m.flat_on_table(i)) {
      m.X[i].p.z -= m.box(i).lo.z - k_table_top_z;
      continue;
    }
    unsupported.insert(i);
  }
  if (!unsupported.empty()) {
    SKL_TRY_STATUS(m.run_dynamics(unsupported, settings.max_settle_time, true, "the settling of the initial scene"));
    // The rollout's clock and trajectory start after this settling.
    m.t = 0, m.next_frame_t = 0;
    m.traj.frames.clear();
    m.stats = {};
    m.record_until(0);
  }
  // Sleeping off: every object is integrated from the start, none ever put to sleep.
  if (!settings.sleeping) {
    std::set<int> all;
    for (int i = 0; i < m.n(); ++i) all.insert(i);
    m.wake(all);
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
Status World::release_end_effector() { return m_impl->release(); }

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
  if (m.held >= 0) SKL_TRY_STATUS(m.release());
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
  if (m.held >= 0) SKL_TRY_STATUS(m.release());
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
  SKL_TRY_STATUS(m.release());
  SKL_TRY_STATUS(m.move_line(place_above, "the retreat at " + fmt3(place_pose.p)));
  return true;
}

Status World::settle() {
  Impl& m = *m_impl;
  // Everything awake settles; sleeping bodies stay asleep (they have been at rest for a while).
  if (m.awake.empty()) return ok();
  return m.run_dynamics({}, m.settings.max_settle_time, true, "settling");
}

Status World::simulate_for(double duration, const std::vector<int>& wake) {
  Impl& m = *m_impl;
  std::set<int> all(wake.begin(), wake.end());
  if (wake.empty())
    for (int i = 0; i < m.n(); ++i) all.insert(i);
  return m.run_dynamics(all, duration, false, "a simulation");
}

}  // namespace skl::sim
