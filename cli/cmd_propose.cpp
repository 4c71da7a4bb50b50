// skl propose "DESCRIPTION": a new skill whose header and docstring the LLM writes (header_generation
// prompt), shown with the similar skills that exist already; in a terminal the person accepts,
// refines in words (header_refinement), edits by hand or quits. skl propose --refine NAME "TEXT":
// a new header for an existing skill. skl propose NAME --header FILE: a header written by hand.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/settings.h"
#include "engine/llm.h"
#include "engine/retrieval.h"
#include "engine/skills.h"
#include "engine/tasks.h"
#include "prompts/answer.h"
#include "prompts/prompts.h"
#include "runtime/runtime.h"

namespace skl::cli {
namespace {

struct ProposeOptions {
  std::string text;  // the description; with --header the NAME; with --refine the change in words
  std::string header, message, name, refine;
  bool json = false, no_input = false;
};

// Exit code of a run stopped by Ctrl-C (128 + SIGINT, as shells and git report it).
constexpr int k_exit_interrupted = 130;

void on_sigint(int) { engine::llm_interrupt_flag().store(true); }
bool interrupted() { return engine::llm_interrupt_flag().load(); }

// The LLM client, the runtime that validates answers, and everything said so far (the transcript).
struct LlmSession {
  engine::LlmClient client;
  runtime::Runtime rt;
  engine::LlmProvenance provenance;
};

Result<LlmSession> start_session() {
  SKL_TRY(engine::LlmConfig config, llm_config());
  if (config.model.empty() && config.provider == "openai")
    return Error::environment("no LLM model is configured",
                              "set one with 'skl config llm.model NAME' or SKL_LLM_MODEL; check it with 'skl doctor'");
  SKL_TRY(engine::LlmClient client, engine::LlmClient::create(config));
  SKL_TRY(runtime::Runtime rt, runtime::Runtime::start());
  engine::LlmProvenance p;
  p.model = config.model;
  return LlmSession{std::move(client), std::move(rt), std::move(p)};
}

// A failed call, with what it means for the command: nothing was committed. The kind stays the
// engine's (engine/llm.h: the service's failures are ErrorKind::environment, exit 3, as in every
// other command that calls the LLM).
Error call_error(const Error& e) {
  Error out = e;
  out.message = "the LLM call failed: " + e.message + "; nothing was committed";
  if (out.hint.empty()) out.hint = "check the LLM settings with 'skl doctor'";
  return out;
}

Result<std::string> chat(LlmSession& s, engine::LlmStep& step, const std::vector<engine::ChatMessage>& messages) {
  engine::ChatRequest req;
  req.messages = messages;
  // Ctrl-C aborts the call (engine/llm.h); at the prompts it ends skl as usual. Nothing is
  // committed either way.
  auto previous = std::signal(SIGINT, on_sigint);
  auto r = s.client.chat(req);
  std::signal(SIGINT, previous);
  if (!r) return r.error();
  if (r->choices.empty()) return Error::environment("the model returned no answer");
  step.exchanges.push_back({messages, r->choices.front(), r->call});
  return r->choices.front();
}

// Renders `family`, asks the model, and validates the answer as a header (with the one automatic
// re-ask). The exchange is added to the session's transcript either way.
Result<prompts::ParsedHeader> ask_header(LlmSession& s, const std::string& family,
                                         const std::map<std::string, std::string>& values) {
  SKL_TRY(prompts::RenderedPrompt p, prompts::render(family, values));
  engine::LlmStep step;
  step.family = p.family;
  step.family_sha256 = p.family_sha256;
  step.rendered_sha256 = p.rendered_sha256;
  std::vector<engine::ChatMessage> messages;
  for (const auto& m : p.messages) messages.push_back({m.role, m.content});
  note("asking " + s.provenance.model + " (" + family + ")…");
  auto first = chat(s, step, messages);
  if (!first) return call_error(first.error());
  auto parsed = prompts::parse_header_with_one_reask(
      s.rt, *first, "", [&](const std::string& reask) -> Result<std::string> {
        note("the answer could not be used; asking once more");
        messages.push_back({"assistant", *first});
        messages.push_back({"user", reask});
        auto again = chat(s, step, messages);
        if (!again) return call_error(again.error());
        return *again;
      });
  if (parsed && !parsed->first_problems.empty()) step.reask_problems = prompts::describe(parsed->first_problems);
  s.provenance.steps.push_back(std::move(step));
  if (!parsed) {
    Error e = parsed.error();
    if (e.kind == ErrorKind::failed) {
      e.message += "; nothing was committed";
      e.hint = "ask again, describe the skill differently, or write the header yourself: 'skl propose NAME --header FILE'";
    }
    return e;
  }
  return parsed;
}

// Reports an error of the LLM part; Ctrl-C is its own exit code.
int report_llm(const Error& e) {
  if (interrupted()) {
    report(Error::failed("interrupted; nothing was committed"));
    return k_exit_interrupted;
  }
  return report(e);
}

// The header with its def renamed to `name` (when given).
std::string named(const prompts::ParsedHeader& h, const std::string& name) {
  return name.empty() || name == h.name ? h.header : engine::rename_def(h.header, h.name, name);
}

void print_result(const ProposeOptions& o, const std::string& name, const std::string& header,
                  const engine::CommitResult& r, const std::string& transcript, const std::string& model) {
  if (o.json) {
    out_json(format::Json{{"commit", r.commit},
                          {"subject", r.subject},
                          {"name", name},
                          {"header", header},
                          {"model", model},
                          {"transcript", transcript}});
    return;
  }
  out(header + "\n[" + short_oid(r.commit, 7) + "] " + r.subject + "\n");
}

// A line from the terminal; nullopt at end of input.
std::optional<std::string> ask_line(const std::string& prompt) {
  std::fflush(stdout);
  std::fprintf(stderr, "%s", prompt.c_str());
  std::fflush(stderr);
  std::string line;
  if (!std::getline(std::cin, line)) {
    std::fprintf(stderr, "\n");
    return std::nullopt;
  }
  return line;
}

// skl propose NAME --header FILE.
int run_propose_from_file(const ProposeOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto text = read_input_file(o.header);
  if (!text) return report(text.error());
  auto r = engine::propose_skill(*repo, o.text, *text, o.message);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"commit", r->commit}, {"subject", r->subject}});
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

// Shows the skills that look like the description, so the same skill is not learned twice.
Status show_similar(engine::Repo& repo, const std::string& description) {
  engine::RetrievalQuery q;
  q.text = description;
  q.tasks = false;
  q.skills = true;
  q.k = 5;
  SKL_TRY(engine::RetrievalResult res, engine::search(repo, q));
  bool first = true;
  for (const auto& h : res.skills) {
    char score[32];
    std::snprintf(score, sizeof score, "%.2f", h.score);
    std::string line = h.text + (h.detail.empty() ? "" : " — " + h.detail) + " (" + score + ")";
    note((first ? "similar skills: " : "                ") + line);
    first = false;
  }
  if (!first) note("hint: extend one of them with 'skl propose --refine NAME \"TEXT\"' instead of proposing a twin");
  return ok();
}

// skl propose "DESCRIPTION".
int run_propose_generate(const ProposeOptions& o) {
  if (!o.name.empty())
    if (auto st = format::check_skill_name(o.name); !st) return report(st.error());
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto skills = engine::skill_sources(*repo);
  if (!skills) return report(skills.error());
  for (const auto& s : *skills)
    if (!o.name.empty() && s.name == o.name)
      return report(Error::invalid("a skill named '" + o.name + "' already exists",
                                   "change its header with 'skl propose --refine " + o.name + " \"TEXT\"'"));
  // Before any call: the person may see that the skill exists already.
  if (auto st = show_similar(*repo, o.text); !st) return report(st.error());
  std::vector<std::string> headers;
  for (const auto& s : *skills)
    if (auto h = engine::skill_header(s.source, s.name)) headers.push_back(*h);

  auto session = start_session();
  if (!session) return report(session.error());
  auto parsed = ask_header(*session, "header_generation", {{"description", o.text}, {"skills", prompts::join_sources(headers)}});
  if (!parsed) return report_llm(parsed.error());
  std::string header = named(*parsed, o.name);
  std::string name = o.name.empty() ? parsed->name : o.name;
  std::string message = o.message.empty() ? o.text : o.message;
  std::string kept;  // the file an $EDITOR session left, removed once committed

  bool interactive = !o.no_input && ::isatty(STDIN_FILENO) == 1;
  while (interactive) {
    std::string shown = header + "\n";
    if (o.json) note(header);
    else out(shown);
    auto choice = ask_line("[a]ccept, [r]efine, [e]dit, [q]uit? ");
    std::string c = choice ? *choice : "q";
    while (!c.empty() && c.front() == ' ') c.erase(c.begin());
    if (c.empty()) continue;
    if (c[0] == 'a') break;
    if (c[0] == 'q') {
      note("nothing was committed");
      return 1;
    }
    if (c[0] == 'r') {
      auto words = ask_line("what should change? ");
      if (!words || words->find_first_not_of(" \t") == std::string::npos) continue;
      auto refined = ask_header(*session, "header_refinement",
                                {{"function_header", header}, {"refinement", *words}, {"prior_tasks", ""}});
      if (!refined) {
        if (interrupted()) return report_llm(refined.error());
        report(refined.error());
        continue;  // the header so far stays
      }
      header = refined->header;
      name = refined->name;
      continue;
    }
    if (c[0] == 'e') {
      auto edited = edit_in_editor(header, ".py", repo->git_dir() + "skl/propose/");
      if (!edited) {
        report(edited.error());
        continue;
      }
      if (!kept.empty() && kept != edited->path) std::filesystem::remove(kept);
      kept = edited->path;
      auto h = prompts::parse_header_answer(session->rt, edited->text, "");
      if (!h) return report(h.error());
      if (!h->ok()) {
        report(Error::invalid("the edited header cannot be used: " + prompts::describe(h->problems),
                              "your text is kept in " + kept));
        continue;
      }
      if (h->header != header) session->provenance.edited = true;
      header = h->header;
      name = h->name;
      continue;
    }
    warn("unknown choice '" + c + "'", "answer a, r, e or q");
  }

  std::string transcript;
  auto r = engine::propose_skill(*repo, name, header, message, &session->provenance, &transcript);
  if (!r) {
    Error e = r.error();
    if (o.name.empty() && e.message.find("already exists") != std::string::npos)
      e.hint = "choose another name with --name NAME";
    if (!kept.empty()) e.hint += (e.hint.empty() ? "" : "; ") + std::string("your text is kept in ") + kept;
    return report(e);
  }
  if (!kept.empty()) std::filesystem::remove(kept);
  print_warnings(*repo);
  if (interactive && !o.json) out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  else print_result(o, name, header, *r, transcript, session->provenance.model);
  return 0;
}

// skl propose --refine NAME "TEXT".
int run_propose_refine(const ProposeOptions& o) {
  if (auto st = format::check_skill_name(o.refine); !st) return report(st.error());
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto cur = engine::resolve_skill(*repo, {o.refine, ""});
  if (!cur) return report(cur.error());
  auto header = engine::skill_header(cur->source, cur->name);
  if (!header) return report(header.error());
  // The calls in the skill's accepted tasks must keep working: the prompt names them.
  std::vector<std::string> prior;
  auto tasks = engine::list_tasks(*repo);
  if (!tasks) return report(tasks.error());
  for (const auto& t : *tasks)
    if (t.task.skill_id == cur->id) prior.push_back(t.task.instruction);
  auto session = start_session();
  if (!session) return report(session.error());
  auto parsed = ask_header(*session, "header_refinement",
                           {{"function_header", *header}, {"refinement", o.text}, {"prior_tasks", prompts::bullet_list(prior)}});
  if (!parsed) return report_llm(parsed.error());
  std::string transcript;
  auto r = engine::refine_header(*repo, cur->name, parsed->header, o.message.empty() ? o.text : o.message, cur->source,
                                 &session->provenance, &transcript);
  if (!r) return report(r.error());
  print_warnings(*repo);
  print_result(o, cur->name, parsed->header, *r, transcript, session->provenance.model);
  return 0;
}

int run_propose(const ProposeOptions& o) {
  if (!o.header.empty()) return run_propose_from_file(o);
  bool blank = o.text.find_first_not_of(" \t\n") == std::string::npos;
  if (!o.refine.empty()) {
    if (blank)
      return report(Error::invalid("the refinement is empty",
                                   "say what should change: skl propose --refine " + o.refine + " \"add a gap parameter\""));
    return run_propose_refine(o);
  }
  if (blank)
    return report(Error::invalid("the description is empty", "say what the skill does: skl propose \"place one block next to another\""));
  return run_propose_generate(o);
}

}  // namespace

void setup_propose(CLI::App& app) {
  auto o = std::make_shared<ProposeOptions>();
  auto* cmd = add_command(app, "propose", "Propose a new skill: the LLM writes its header, or you do with --header", o,
                          run_propose);
  cmd->add_option("TEXT", o->text,
                  "What the new skill does; with --header, the skill's NAME; with --refine, the change in words")
      ->required()
      ->check(utf8_text());
  auto* header = cmd->add_option("--header", o->header, "Take the def line and docstring from FILE ('-' = stdin) instead of the LLM; TEXT is then the NAME")
                     ->type_name("FILE");
  auto* name = cmd->add_option("--name", o->name, "Name the new skill NAME instead of the name the LLM chose")->type_name("NAME");
  auto* refine = cmd->add_option("--refine", o->refine, "Change the header of the existing skill NAME as TEXT says (event refine-header)")
                     ->type_name("NAME");
  header->excludes(name)->excludes(refine);
  name->excludes(refine);
  cmd->add_option("-m,--message", o->message, "Why this skill is proposed (the commit body; default: TEXT)")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--no-input", o->no_input, "Commit the generated header without asking, even in a terminal");
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
  cmd->footer(
      "Without --header, the LLM configured with 'skl config' writes the header: the similar skills\n"
      "that exist are listed first; in a terminal you then [a]ccept, [r]efine in words, [e]dit in\n"
      "$EDITOR or [q]uit. The commit records Skl-Model and Skl-Prompt trailers and the whole\n"
      "exchange in transcripts/. Exit status: 0 committed, 1 unusable answers or quit, 2 bad input,\n"
      "3 the LLM service failed (nothing is committed), 130 interrupted.");
}

}  // namespace skl::cli
