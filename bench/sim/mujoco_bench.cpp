// MuJoCo 2.2.2 running the bench/sim workload (workload.h, README.md).
//
// The scene is MJCF generated in memory and loaded through a VFS (2.2.2 has no
// mj_loadXMLString). The tool is a mocap body; the suction weld is one disabled `weld` equality
// per cube, switched on at grasp with its relative pose written into eq_data. In 2.2.2 eq_active
// and eq_data live in mjModel, so each World owns its own mjModel and mutates it: that is how
// this MuJoCo version toggles constraints at run time.
//
// `--replay RECORDING` (replay.h) moves skl's recorded arm instead: each link a mocap body with a
// cylinder geom, the cup's weld the same kind of equality.
#include <mujoco/mujoco.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "replay.h"
#include "workload.h"

namespace {

using skl_bench::Vec3;

constexpr double k_dt = 0.002;  // s
// The suction weld's time constant: 2 steps, the stiffest MuJoCo allows. The default 0.02 s lets
// the held cube sag 1.7 mm under gravity.
constexpr double k_weld_timeconst = 2 * k_dt;  // s
// Contacts as stiff as MuJoCo allows too: with the default 0.02 s a 9-cube stack sinks 9 mm (1 mm
// a contact) and its top cube creeps 2 mm in 3 s, until the tenth cube lands off its centre and
// pushes it off (the stack10 replay); with 2 steps it sinks 2.5 mm and stands.
constexpr double k_contact_timeconst = 2 * k_dt;  // s

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
struct VfsDeleter {
  void operator()(mjVFS* v) const {
    mj_deleteVFS(v);
    delete v;
  }
};

// Compiles MJCF held in memory (2.2.2 has no mj_loadXMLString: a VFS with one file); throws.
mjModel* load_mjcf(const std::string& xml) {
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  const char* name = "skl_bench.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("mj_makeEmptyFileVFS failed");
  const int f = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[f], xml.data(), xml.size());
  char err[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof err);
  if (!m) throw std::runtime_error(std::string("mj_loadXML: ") + err);
  return m;
}

// The start of a model: options, sizes, contact defaults, and the table in the world body (left
// open). Elliptic cones with impratio 10: with the default pyramidal cone the top cube of the
// tower slides 2.5 mm off B right after release; elliptic/10 keeps it within 1 um at the same cost.
std::string mjcf_head(const char* model, int nconmax) {
  using namespace skl_bench;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "<mujoco model=\"%s\">\n"
                "  <option timestep=\"%g\" gravity=\"0 0 %g\" cone=\"elliptic\" impratio=\"10\"/>\n"
                "  <size nconmax=\"%d\" njmax=\"%d\"/>\n"
                "  <default><geom friction=\"%g 0.005 0.0001\" solref=\"%g 1\"/></default>\n"
                "  <worldbody>\n"
                "    <geom name=\"table\" type=\"plane\" pos=\"%g %g %g\" size=\"%g %g 0.01\"/>\n",
                model, k_dt, -k_gravity, nconmax, 3 * nconmax + 12, k_friction, k_contact_timeconst, k_table_centre.x,
                k_table_centre.y, k_table_top_z, k_table_half.x, k_table_half.y);
  return buf;
}

std::string make_mjcf(const skl_bench::Scene& scene) {
  using namespace skl_bench;
  std::string x;
  char buf[512];
  auto add = [&](const char* fmt, auto... args) {
    std::snprintf(buf, sizeof buf, fmt, args...);
    x += buf;
  };
  // Room for every contact (measured: at most 4 N + 5 contacts, 3 rows each with elliptic cones,
  // plus 6 for the weld), not much more: mjData holds njmax x njmax matrices. advance_to fails
  // if either fills up.
  x += mjcf_head("skl_bench", 6 * static_cast<int>(scene.objects.size()) + 40);
  add("    <body name=\"tool\" mocap=\"true\" pos=\"%.17g %.17g %.17g\">\n", k_tool_start.x,
      k_tool_start.y, k_tool_start.z);
  add("      <geom name=\"tip\" type=\"box\" pos=\"0 0 %g\" size=\"%g %g %g\" mass=\"0.01\"/>\n",
      k_tip_half.z, k_tip_half.x, k_tip_half.y, k_tip_half.z);
  add("    </body>\n");
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Vec3& p = scene.objects[i];
    add("    <body name=\"cube%zu\" pos=\"%.17g %.17g %.17g\"><freejoint/>"
        "<geom type=\"box\" size=\"%g %g %g\" mass=\"%g\"/></body>\n",
        i, p.x, p.y, p.z, k_cube_half, k_cube_half, k_cube_half, k_cube_mass);
  }
  add("  </worldbody>\n  <equality>\n");
  for (std::size_t i = 0; i < scene.objects.size(); ++i)
    add("    <weld name=\"hold%zu\" body1=\"tool\" body2=\"cube%zu\" active=\"false\" "
        "relpose=\"0 0 0 1 0 0 0\" solref=\"%g 1\"/>\n",
        i, i, k_weld_timeconst);
  add("  </equality>\n</mujoco>\n");
  return x;
}

class MujocoWorld final : public skl_bench::World {
 public:
  explicit MujocoWorld(const skl_bench::Scene& scene) : m_n(static_cast<int>(scene.objects.size())) {
    m_model.reset(load_mjcf(make_mjcf(scene)));
    m_data.reset(mj_makeData(m_model.get()));
    if (!m_data) throw std::runtime_error("mj_makeData failed");
    const mjModel* m = m_model.get();
    m_tool_body = mj_name2id(m, mjOBJ_BODY, "tool");
    m_tool_mocap = m->body_mocapid[m_tool_body];
    for (int i = 0; i < m_n; ++i) {
      const std::string b = "cube" + std::to_string(i), e = "hold" + std::to_string(i);
      const int body = mj_name2id(m, mjOBJ_BODY, b.c_str());
      m_cube_body.push_back(body);
      m_cube_qpos.push_back(m->jnt_qposadr[m->body_jntadr[body]]);
      m_cube_dof.push_back(m->jnt_dofadr[m->body_jntadr[body]]);
      m_weld.push_back(mj_name2id(m, mjOBJ_EQUALITY, e.c_str()));
    }
    mj_forward(m, m_data.get());
    m_segment = skl_bench::ToolSegment::hold(0, skl_bench::k_tool_start);
  }

  double time() const override { return m_data->time; }
  double control_period() const override { return std::max(skl_bench::k_guard_period, k_dt); }
  void set_tool_motion(const skl_bench::ToolSegment& seg) override { m_segment = seg; }

  void advance_to(double t) override {
    mjData* d = m_data.get();
    while (d->time < t - 1e-9) {
      // The mocap body is where the segment puts it at the end of this step.
      const Vec3 p = m_segment.position(d->time + k_dt);
      double* mp = d->mocap_pos + 3 * m_tool_mocap;
      mp[0] = p.x;
      mp[1] = p.y;
      mp[2] = p.z;
      mj_step(m_model.get(), d);
    }
    if (d->warning[mjWARN_CONTACTFULL].number > 0 || d->warning[mjWARN_CNSTRFULL].number > 0)
      throw std::runtime_error("MuJoCo ran out of contacts or constraint rows (raise nconmax/njmax)");
  }

  bool tool_touches(int obj) const override { return touching(obj, true); }
  bool object_touches_other(int obj) const override { return touching(obj, false); }

  void grasp(int obj) override {
    mjModel* m = m_model.get();
    const mjData* d = m_data.get();
    // weld body1 = tool, body2 = cube, anchor 0 (the cube's origin): relpose is the cube's pose
    // in the tool frame; the tool never rotates, so r = p_cube - p_tool and q = q_cube.
    const double* mp = d->mocap_pos + 3 * m_tool_mocap;
    const double* q = d->qpos + m_cube_qpos[obj];
    double* data = m->eq_data + mjNEQDATA * m_weld[obj];
    for (int k = 0; k < 3; ++k) data[k] = 0;
    for (int k = 0; k < 3; ++k) data[3 + k] = q[k] - mp[k];
    for (int k = 0; k < 4; ++k) data[6 + k] = q[3 + k];
    m->eq_active[m_weld[obj]] = 1;
  }
  void release(int obj) override { m_model->eq_active[m_weld[obj]] = 0; }

  Vec3 object_position(int obj) const override {
    const double* q = m_data->qpos + m_cube_qpos[obj];
    return {q[0], q[1], q[2]};
  }
  double max_object_speed() const override {
    double v2 = 0;
    for (int i = 0; i < m_n; ++i) {
      const double* v = m_data->qvel + m_cube_dof[i];  // free joint: linear velocity first, in W
      v2 = std::max(v2, v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    return std::sqrt(v2);
  }

 private:
  // Contacts of the last step involving cube `obj`: with the tool (with_tool) or with anything
  // but the tool.
  bool touching(int obj, bool with_tool) const {
    const mjModel* m = m_model.get();
    const mjData* d = m_data.get();
    const int body = m_cube_body[obj];
    for (int c = 0; c < d->ncon; ++c) {
      const int b1 = m->geom_bodyid[d->contact[c].geom1], b2 = m->geom_bodyid[d->contact[c].geom2];
      if (b1 != body && b2 != body) continue;
      const int other = b1 == body ? b2 : b1;
      if ((other == m_tool_body) == with_tool) return true;
    }
    return false;
  }

  int m_n;
  std::unique_ptr<mjModel, ModelDeleter> m_model;
  std::unique_ptr<mjData, DataDeleter> m_data;
  int m_tool_body = -1, m_tool_mocap = -1;
  std::vector<int> m_cube_body, m_cube_qpos, m_cube_dof, m_weld;
  skl_bench::ToolSegment m_segment;
};


// skl's recorded arm (replay.h) in MuJoCo: the links are mocap bodies with cylinder geoms (each
// link's radius and half length), moved to the recording's frame at the end of each step; the
// cubes and the table as above; the suction is a weld from the cup (the last link) to the cube,
// like the tool's. MuJoCo 2.2.2 integrates every cube at every step (it has no sleeping), so
// --awake changes nothing here.
//
// Contact filter, as skl's: a link touches cubes (link contype 2 against a cube's conaffinity
// 1|2), never the table or another link, and the held cube touches no link (its conaffinity drops
// to 1 while welded: skl holds it kinematically, and kinematic pairs have no contact there).
constexpr int k_cube_affinity = 3, k_held_affinity = 1;
std::string make_replay_mjcf(const skl_bench::Recording& rec) {
  using namespace skl_bench;
  std::string x;
  char buf[512];
  auto add = [&](const char* fmt, auto... args) {
    std::snprintf(buf, sizeof buf, fmt, args...);
    x += buf;
  };
  x += mjcf_head("skl_bench_replay", 6 * rec.objects() + 8 * rec.links() + 40);
  for (int k = 0; k < rec.links(); ++k) {
    const LinkPose& l = rec.frames[0].links[static_cast<size_t>(k)];
    add("    <body name=\"link%d\" mocap=\"true\" pos=\"%.17g %.17g %.17g\" quat=\"%.17g %.17g %.17g %.17g\">"
        "<geom type=\"cylinder\" size=\"%.17g %.17g\" mass=\"0.1\" contype=\"2\" conaffinity=\"0\"/></body>\n",
        k, l.p.x, l.p.y, l.p.z, l.q.w, l.q.x, l.q.y, l.q.z, rec.radius[static_cast<size_t>(k)],
        rec.half_length[static_cast<size_t>(k)]);
  }
  for (int i = 0; i < rec.objects(); ++i) {
    const Vec3& p = rec.initial[static_cast<size_t>(i)];
    add("    <body name=\"cube%d\" pos=\"%.17g %.17g %.17g\"><freejoint/>"
        "<geom type=\"box\" size=\"%g %g %g\" mass=\"%g\" contype=\"1\" conaffinity=\"%d\"/></body>\n",
        i, p.x, p.y, p.z, k_cube_half, k_cube_half, k_cube_half, k_cube_mass, k_cube_affinity);
  }
  add("  </worldbody>\n  <equality>\n");
  for (int i = 0; i < rec.objects(); ++i)
    add("    <weld name=\"hold%d\" body1=\"link%d\" body2=\"cube%d\" active=\"false\" "
        "relpose=\"0 0 0 1 0 0 0\" solref=\"%g 1\"/>\n",
        i, rec.links() - 1, i, k_weld_timeconst);
  add("  </equality>\n</mujoco>\n");
  return x;
}

class MujocoReplay final : public skl_bench::ReplayWorld {
 public:
  explicit MujocoReplay(const skl_bench::Recording& rec) : m_n(rec.objects()) {
    m_model.reset(load_mjcf(make_replay_mjcf(rec)));
    m_data.reset(mj_makeData(m_model.get()));
    if (!m_data) throw std::runtime_error("mj_makeData failed");
    const mjModel* m = m_model.get();
    for (int k = 0; k < rec.links(); ++k) {
      const int body = mj_name2id(m, mjOBJ_BODY, ("link" + std::to_string(k)).c_str());
      m_link_mocap.push_back(m->body_mocapid[body]);
    }
    for (int i = 0; i < m_n; ++i) {
      const int body = mj_name2id(m, mjOBJ_BODY, ("cube" + std::to_string(i)).c_str());
      m_cube_qpos.push_back(m->jnt_qposadr[m->body_jntadr[body]]);
      m_cube_geom.push_back(m->body_geomadr[body]);
      m_weld.push_back(mj_name2id(m, mjOBJ_EQUALITY, ("hold" + std::to_string(i)).c_str()));
    }
    mj_forward(m, m_data.get());
  }

  double step() const override { return k_dt; }
  void step_to(const std::vector<skl_bench::LinkPose>& links) override {
    mjData* d = m_data.get();
    for (size_t k = 0; k < links.size(); ++k) {
      double* p = d->mocap_pos + 3 * m_link_mocap[k];
      double* q = d->mocap_quat + 4 * m_link_mocap[k];
      const skl_bench::LinkPose& l = links[k];
      p[0] = l.p.x, p[1] = l.p.y, p[2] = l.p.z;
      q[0] = l.q.w, q[1] = l.q.x, q[2] = l.q.y, q[3] = l.q.z;
    }
    mj_step(m_model.get(), d);
    if (d->warning[mjWARN_CONTACTFULL].number > 0 || d->warning[mjWARN_CNSTRFULL].number > 0)
      throw std::runtime_error("MuJoCo ran out of contacts or constraint rows (raise nconmax/njmax)");
  }
  void grasp(int obj) override {
    // relpose: the cube's pose in the cup's frame (anchor 0, relpos 3, relquat 6 in eq_data).
    mjModel* m = m_model.get();
    const mjData* d = m_data.get();
    const double* pc = d->mocap_pos + 3 * m_link_mocap.back();
    const double* qc = d->mocap_quat + 4 * m_link_mocap.back();
    const double* q = d->qpos + m_cube_qpos[obj];
    double* data = m->eq_data + mjNEQDATA * m_weld[obj];
    double r_W[3] = {q[0] - pc[0], q[1] - pc[1], q[2] - pc[2]}, qc_inv[4];
    mju_negQuat(qc_inv, qc);
    for (int k = 0; k < 3; ++k) data[k] = 0;
    mju_rotVecQuat(data + 3, r_W, qc_inv);
    mju_mulQuat(data + 6, qc_inv, q + 3);
    m->eq_active[m_weld[obj]] = 1;
    m->geom_conaffinity[m_cube_geom[obj]] = k_held_affinity;
  }
  void release(int obj) override {
    m_model->eq_active[m_weld[obj]] = 0;
    m_model->geom_conaffinity[m_cube_geom[obj]] = k_cube_affinity;
  }
  Vec3 object_position(int obj) const override {
    const double* q = m_data->qpos + m_cube_qpos[obj];
    return {q[0], q[1], q[2]};
  }
  double body_seconds() const override { return m_n * m_data->time; }

 private:
  int m_n;
  std::unique_ptr<mjModel, ModelDeleter> m_model;
  std::unique_ptr<mjData, DataDeleter> m_data;
  std::vector<int> m_link_mocap, m_cube_qpos, m_cube_geom, m_weld;
};

}  // namespace

int main(int argc, char** argv) {
  if (skl_bench::wants_replay(argc, argv))
    return skl_bench::replay_main(argc, argv, "mujoco", [](const skl_bench::Recording& rec, bool) {
      return std::make_unique<MujocoReplay>(rec);
    });
  return skl_bench::bench_main(argc, argv, "mujoco", [](const skl_bench::Scene& scene) {
    return std::make_unique<MujocoWorld>(scene);
  });
}
