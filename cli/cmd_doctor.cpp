// skl doctor: is the configured LLM service usable? One tiny chat request and one embedding.
#include <csignal>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/settings.h"
#include "engine/llm.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct DoctorOptions {
  bool json = false;
};

void on_sigint(int) { engine::llm_interrupt_flag().store(true); }
bool interrupted() { return engine::llm_interrupt_flag().load(); }

int run_doctor(const DoctorOptions& o) {
  auto settings = effective_settings();
  if (!settings) return report(settings.error());
  auto config = llm_config();
  if (!config) return report(config.error());
  std::signal(SIGINT, on_sigint);
  format::Json j = {{"provider", config->provider}, {"base_url", config->base_url},
                    {"model", config->model},       {"embed_model", config->embed_model},
                    {"api_key", config->api_key.empty() ? "" : redact("llm.api_key", config->api_key)}};
  bool chat_ok = false, embed_ok = true;
  std::string hint;  // the first failing call's own advice
  std::string text;
  auto line = [&](const std::string& s) { text += s + "\n"; };
  line("provider     " + config->provider + (config->provider != "openai" ? " (cassette " + config->cassette + ")" : ""));
  line("base URL     " + config->base_url + "    # " + settings->at("llm.base_url").origin);
  line("API key      " + (config->api_key.empty() ? std::string("none (no Authorization header)")
                                                    : redact("llm.api_key", config->api_key) + "    # " + settings->at("llm.api_key").origin));
  auto client = engine::LlmClient::create(*config);
  if (!client) {
    j["chat"] = {{"ok", false}, {"problem", client.error().message}};
    line("chat         unusable: " + client.error().message);
  } else if (config->model.empty()) {
    j["chat"] = {{"ok", false}, {"problem", "no chat model configured"}};
    line("chat         unusable: no chat model configured (skl config llm.model NAME, or SKL_LLM_MODEL)");
  } else {
    engine::ChatRequest rq;
    rq.messages = {{"user", "Reply with the single word: ok"}};
    rq.max_tokens = 5;
    auto r = client->chat(rq);
    if (r) {
      chat_ok = true;
      char buf[160];
      std::snprintf(buf, sizeof buf, "ok, %.0f ms, %d attempt%s", r->call.latency_ms, r->call.attempts, r->call.attempts == 1 ? "" : "s");
      j["chat"] = {{"ok", true}, {"latency_ms", r->call.latency_ms}, {"attempts", r->call.attempts},
                   {"answer", r->choices.empty() ? "" : r->choices[0]}};
      line("chat         " + config->model + ": " + buf);
    } else if (interrupted()) {
      j["chat"] = {{"ok", false}, {"problem", "interrupted"}};
      line("chat         " + config->model + ": interrupted");
    } else {
      j["chat"] = {{"ok", false}, {"problem", r.error().message}};
      if (!r.error().hint.empty()) j["chat"]["hint"] = r.error().hint;
      line("chat         " + config->model + ": unusable: " + r.error().message);
      if (hint.empty()) hint = r.error().hint;
    }
  }
  if (interrupted()) {
    // Ctrl-C during the chat check: the embeddings were not checked, and nothing is known about them.
    j["embeddings"] = {{"ok", false}, {"problem", "not checked: interrupted"}};
    line("embeddings   not checked: interrupted");
  } else if (client && !config->embed_model.empty()) {
    auto r = client->embed({"ok"});
    if (r && !r->vectors.empty()) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "ok, %.0f ms, %d attempt%s, dimension %zu", r->call.latency_ms, r->call.attempts,
                    r->call.attempts == 1 ? "" : "s", r->vectors[0].size());
      j["embeddings"] = {{"ok", true}, {"latency_ms", r->call.latency_ms}, {"attempts", r->call.attempts},
                         {"dimension", r->vectors[0].size()}};
      line("embeddings   " + config->embed_model + ": " + buf);
    } else if (interrupted()) {
      j["embeddings"] = {{"ok", false}, {"problem", "interrupted"}};
      line("embeddings   " + config->embed_model + ": interrupted");
    } else {
      embed_ok = false;
      std::string why = r ? "no vector came back" : r.error().message;
      j["embeddings"] = {{"ok", false}, {"problem", why}};
      if (!r && !r.error().hint.empty()) {
        j["embeddings"]["hint"] = r.error().hint;
        if (hint.empty()) hint = r.error().hint;
      }
      line("embeddings   " + config->embed_model + ": unusable: " + why);
    }
  } else {
    j["embeddings"] = {{"ok", true}, {"skipped", "no embedding model: retrieval uses BM25"}};
    line("embeddings   none configured: retrieval uses BM25");
  }
  std::signal(SIGINT, SIG_DFL);
  if (o.json) out_json(j);
  else out(text);
  // Ctrl-C says nothing about the service: not "unusable" (exit 3), but interrupted, as skl search.
  if (interrupted()) return report(Error::failed("interrupted", "the check was stopped before it finished; run 'skl doctor' again"));
  if (!chat_ok || !embed_ok)
    return report(Error::environment(std::string("the LLM service is not usable") + (chat_ok ? " for embeddings" : ""),
                                     // The failing call's own advice first (a key, a model name), then the general one.
                                     (hint.empty() ? std::string() : hint + "; ") +
                                         "see docs/LLM.md; check llm.base_url, llm.model and the API key with 'skl config --list'"));
  return 0;
}

}  // namespace

void setup_doctor(CLI::App& app) {
  auto o = std::make_shared<DoctorOptions>();
  auto* cmd = add_command(app, "doctor", "Check the configured LLM service: one tiny chat request and one embedding", o, run_doctor);
  cmd->add_flag("--json", o->json, "Print the findings as JSON");
  cmd->footer("\nExit status: 0 usable, 3 unusable (the problem in plain words), 130 interrupted. Settings: skl config --list.\n");
}

}  // namespace skl::cli
