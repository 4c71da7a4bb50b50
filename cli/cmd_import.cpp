// skl import cap-options MEMORY_DIR [DIR]: a cap_options memory as a new skill repository
// (engine/import/cap_options.h, docs/IMPORT.md).
#include <filesystem>
#include <map>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/import/cap_options.h"
#include "runtime/runtime.h"

namespace skl::cli {
namespace {

struct ImportOptions {
  std::string memory, dir;
  bool json = false;
};

int run_import_cap(const ImportOptions& o) {
  namespace fs = std::filesystem;
  auto at_dir = [](std::string p) {
    if (globals().dir != "." && !p.empty() && p[0] != '/') p = globals().dir + "/" + p;
    return p;
  };
  engine::CapImportOptions io;
  io.memory_dir = at_dir(o.memory);
  std::string dir = o.dir;
  if (dir.empty()) {
    // Default: <memory folder's name>-skl beside the current directory's files, as git clone does.
    std::string base = fs::path(io.memory_dir).lexically_normal().filename().string();
    if (base.empty() || base == "." || base == "..") base = fs::absolute(io.memory_dir).lexically_normal().filename().string();
    dir = (base.empty() ? std::string("memory") : base) + "-skl";
  }
  io.repo_dir = at_dir(dir);
  io.progress = [&](const std::string& m) {
    if (!o.json) note(m);
  };
  if (!o.json) note("starting the Python runtime (pickles are read only in its sandbox)…");
  auto rt = runtime::Runtime::start();
  if (!rt) return report(rt.error());
  auto rep = engine::import_cap_options(io, *rt, op_context());
  if (!rep) return report(rep.error());
  if (o.json) {
    out_json(engine::to_json(*rep));
    return 0;
  }
  std::string t = "Imported " + std::to_string(rep->skills.size()) + " skills and " + std::to_string(rep->tasks) +
                  " tasks (" + std::to_string(rep->examples) + " examples) into " + rep->repo_dir + " in " +
                  std::to_string(rep->commits) + " commits\n";
  for (const auto& s : rep->skills) {
    t += "  " + s.name + ": " + std::to_string(s.versions) + (s.versions == 1 ? " version, " : " versions, ") +
         std::to_string(s.tasks) + (s.tasks == 1 ? " task" : " tasks") + "\n";
    for (const auto& c : s.conversions) t += "      converted: " + c + "\n";
  }
  if (!rep->primitives.empty()) {
    t += "core primitives (mapped to skl's):";
    for (const auto& p : rep->primitives) t += " " + p;
    t += "\n";
  }
  if (!rep->recovered.empty()) {
    t += "recovered from the memory folder's git history (deleted from the memory, deleted again last):\n";
    for (const auto& r : rep->recovered) t += "  " + r + "\n";
  }
  if (!rep->defects.empty()) {
    std::map<std::string, std::vector<const engine::CapDefect*>> by_kind;
    for (const auto& d : rep->defects) by_kind[d.kind].push_back(&d);
    t += "data defects (reported, not repaired; " + std::to_string(rep->known_bad) +
         " tasks are marked KNOWN-BAD, which the accept gate does not count):\n";
    for (const auto& [kind, list] : by_kind) {
      t += "  " + kind + " (" + std::to_string(list.size()) + "):\n";
      for (const auto* d : list) t += "    " + d->where + ": " + d->detail + "\n";
    }
  }
  t += "next: cd " + rep->repo_dir + " && skl log && skl test\n";
  out(t);
  return 0;
}

}  // namespace

void setup_import(CLI::App& app) {
  auto* cmd = app.add_subcommand("import", "Bring a library of another system into skl");
  cmd->require_subcommand(1);
  auto o = std::make_shared<ImportOptions>();
  auto* cap = add_command(*cmd, "cap-options", "Import a cap_options memory folder as a new repository", o,
                          run_import_cap);
  cap->add_option("MEMORY_DIR", o->memory, "The memory folder (holding skill_library/ and example_library/)")->required();
  cap->add_option("DIR", o->dir, "The repository to create (default: <memory folder's name>-skl)");
  cap->add_flag("--json", o->json, "Print the import report as JSON");
}

}  // namespace skl::cli
