// skl search "INSTRUCTION": the accepted tasks and skills retrieval would put in a prompt for this
// instruction, with each one's score, backend and reason (SPEC §7).
#include <csignal>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/settings.h"
#include "engine/llm.h"
#include "engine/retrieval.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct SearchOptions {
  std::string instruction, hint, branch;
  size_t k = 10;
  bool json = false, skills_only = false, tasks_only = false, bm25 = false;
};

// The configured embedding model (SKL_EMBED_MODEL or `skl config llm.embed_model`) as an embedding
// function, or nothing: BM25.
Result<std::optional<engine::Embedder>> configured_embedder() {
  SKL_TRY(engine::LlmConfig config, llm_config());
  if (config.embed_model.empty()) return std::optional<engine::Embedder>();
  SKL_TRY(engine::LlmClient client, engine::LlmClient::create(config));
  // The Embedder's std::function must be copyable and the client is move-only: shared.
  auto shared = std::make_shared<engine::LlmClient>(std::move(client));
  engine::Embedder e;
  e.model = config.embed_model;
  e.embed = [shared](const std::vector<std::string>& inputs) -> Result<std::vector<std::vector<float>>> {
    auto r = shared->embed(inputs);
    if (!r) return r.error();
    return std::move(r->vectors);
  };
  return std::optional<engine::Embedder>(std::move(e));
}

void on_sigint(int) { engine::llm_interrupt_flag().store(true); }

format::Json hit_json(const engine::RetrievalHit& h) {
  format::Json j = {{"kind", std::string(engine::to_string(h.kind))},
                    {"id", h.id},
                    {"score", h.score},
                    {"backend", h.backend},
                    {"forced", h.forced},
                    {"reason", h.reason}};
  if (h.kind == engine::RecordKind::task) {
    j["instruction"] = h.text;
    j["skill"] = h.detail;
    j["skill_id"] = h.skill_id;
  } else {
    j["name"] = h.text;
    j["description"] = h.detail;
  }
  return j;
}

std::string score_text(double score) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%7.3f", score);
  return buf;
}

void print_hits(std::string& text, const char* what, const std::vector<engine::RetrievalHit>& hits, size_t total,
                const std::string& branch, const std::string& backend) {
  bool c = globals().color_out;
  text += std::string(what) + ": ";
  if (hits.empty()) text += "no match among " + std::to_string(total) + " on " + branch + " (" + backend + ")\n";
  else text += std::to_string(hits.size()) + " of " + std::to_string(total) + " on " + branch + " (" + backend + ")\n";
  for (size_t i = 0; i < hits.size(); ++i) {
    const auto& h = hits[i];
    std::string rank = std::to_string(i + 1) + ".";
    rank.insert(0, rank.size() < 4 ? 4 - rank.size() : 0, ' ');
    text += rank + score_text(h.score) + "  ";
    if (h.kind == engine::RecordKind::task) {
      text += colored(h.id, "\033[33m", c) + "  " + h.text;
      if (!h.detail.empty()) text += "  [" + h.detail + "]";
    } else {
      text += colored(h.text, "\033[33m", c);
      if (!h.detail.empty()) text += "  " + h.detail;
    }
    text += "\n" + std::string(13, ' ') + (h.forced ? colored(h.reason, "\033[36m", c) : h.reason) + "\n";
  }
}

int run_search(const SearchOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  engine::RetrievalQuery q;
  q.text = o.instruction;
  q.hint = o.hint;
  q.k = o.k;
  q.tasks = !o.skills_only;
  q.skills = !o.tasks_only;
  std::optional<engine::Embedder> embedder;
  if (!o.bm25) {
    auto e = configured_embedder();
    if (!e) return report(e.error());
    embedder = std::move(*e);
  }
  // Ctrl-C during an embedding call aborts it cleanly; the vectors stored before stay cached.
  if (embedder) std::signal(SIGINT, on_sigint);
  auto res = engine::search(*repo, q, embedder, o.branch);
  if (embedder) std::signal(SIGINT, SIG_DFL);
  if (!res) {
    Error e = res.error();
    if (embedder) e.hint += (e.hint.empty() ? "" : "; or ") + std::string("search with BM25: 'skl search --bm25'");
    return report(e);
  }
  print_warnings(*repo);
  for (const auto& n : res->notes) warn(n);
  // A branch by its name; any other revision as the commit it names ("commit 1a2b3c4d5e").
  std::string branch = res->ref.rfind("refs/heads/", 0) == 0 ? res->ref.substr(11) : "commit " + res->ref.substr(7, 10);
  if (res->embedded)
    note("embedded " + std::to_string(res->embedded) + " record" + (res->embedded == 1 ? "" : "s") + " with " +
         embedder->model + " (stored in the index)");
  std::string backend = embedder ? res->backend + ": " + embedder->model : res->backend;
  if (o.json) {
    format::Json tasks = format::Json::array(), skills = format::Json::array();
    for (const auto& h : res->tasks) tasks.push_back(hit_json(h));
    for (const auto& h : res->skills) skills.push_back(hit_json(h));
    format::Json j = {{"branch", branch},        {"ref", res->ref},        {"backend", res->backend}, {"instruction", o.instruction},
                      {"hint", o.hint},          {"k", o.k},                {"tasks", tasks},
                      {"skills", skills},        {"notes", res->notes},     {"task_count", res->task_count},
                      {"skill_count", res->skill_count}, {"embedded", res->embedded},
                      {"model", embedder ? embedder->model : std::string()}};
    out_json(j);
    return 0;
  }
  std::string text;
  if (q.tasks) print_hits(text, "tasks", res->tasks, res->task_count, branch, backend);
  if (q.skills) print_hits(text, "skills", res->skills, res->skill_count, branch, backend);
  out(text);
  return 0;
}

}  // namespace

void setup_search(CLI::App& app) {
  auto o = std::make_shared<SearchOptions>();
  auto* cmd = add_command(app, "search", "Show the tasks and skills retrieval would pick for an instruction", o, run_search);
  cmd->add_option("INSTRUCTION", o->instruction, "The instruction to retrieve examples and skills for")->required()->check(utf8_text());
  cmd->add_option("-k,--top", o->k, "Show at most N tasks and N skills (default: 10)")
      ->type_name("N")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--hint", o->hint,
                  "Free text naming skills (\"use move_block\") or tasks (\"like the task where we stacked the red "
                  "blocks\"): these are always included")
      ->type_name("TEXT")
      ->check(utf8_text());
  cmd->add_option("--branch", o->branch, "Search this branch, or the commit any other revision names, instead of the current branch")
      ->type_name("REV");
  auto* skills_only = cmd->add_flag("--skills-only", o->skills_only, "Search the skills only");
  auto* tasks_only = cmd->add_flag("--tasks-only", o->tasks_only, "Search the accepted tasks only");
  skills_only->excludes(tasks_only);
  cmd->add_flag("--bm25", o->bm25, "Search with BM25 even when an embedding model is configured");
  cmd->add_flag("--json", o->json, "Print the result as one JSON object");
  cmd->footer(
      "Tasks are matched by instruction, skills by name and docstring: by the cosine of their\n"
      "embeddings when an embedding model is configured (SKL_EMBED_MODEL), else with BM25 (SQLite\n"
      "FTS5). Records named by --hint come first, marked forced; the rest are ranked by score.");
}

}  // namespace skl::cli
