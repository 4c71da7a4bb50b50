// skl config [--global] KEY [VALUE] | --unset KEY | --list: the LLM settings (cli/settings.h).
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/settings.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct ConfigOptions {
  std::string key, value;
  bool global = false, list = false, unset = false, json = false, show_key = false;
};

int run_config(const ConfigOptions& o) {
  if (o.list || o.key.empty()) {
    auto s = effective_settings();
    if (!s) return report(s.error());
    if (o.json) {
      format::Json j = format::Json::object();
      for (const auto& [k, v] : *s) j[k] = {{"value", o.show_key ? v.value : redact(k, v.value)}, {"origin", v.origin}};
      out_json(j);
      return 0;
    }
    std::string text;
    for (const auto& k : setting_keys()) {
      const SettingValue& v = s->at(k.key);
      std::string shown = o.show_key ? v.value : redact(k.key, v.value);
      text += std::string(k.key) + " = " + (shown.empty() ? "(unset)" : shown) + "    # " + v.origin + "\n";
    }
    out(text);
    return 0;
  }
  std::string path = o.global ? user_config_path() : repo_config_path();
  if (path.empty())
    return report(Error::invalid("not in a skl repository: repository settings need one", "use --global for your user settings"));
  if (o.unset) {
    if (!o.value.empty()) return report(Error::invalid("--unset takes a key only"));
    if (auto st = set_setting(path, o.key, std::nullopt); !st) return report(st.error());
    note("unset " + o.key + " in " + path);
    return 0;
  }
  if (o.value.empty()) {
    auto s = effective_settings();
    if (!s) return report(s.error());
    auto it = s->find(o.key);
    if (it == s->end()) return report(check_setting(o.key, "").error());
    if (o.json) {
      out_json({{"key", o.key}, {"value", o.show_key ? it->second.value : redact(o.key, it->second.value)},
                {"origin", it->second.origin}});
      return 0;
    }
    if (it->second.value.empty()) return 1;  // as git config: unset prints nothing, exit 1
    out((o.show_key ? it->second.value : redact(o.key, it->second.value)) + "\n");
    return 0;
  }
  if (auto st = set_setting(path, o.key, o.value); !st) return report(st.error());
  note("set " + o.key + " in " + path);
  return 0;
}

}  // namespace

void setup_config(CLI::App& app) {
  auto o = std::make_shared<ConfigOptions>();
  auto* cmd = add_command(app, "config", "Get and set skl's settings (the LLM service, models, key, cassette)", o, run_config);
  cmd->add_option("key", o->key, "A setting, e.g. llm.model");
  cmd->add_option("value", o->value, "Its new value");
  cmd->add_flag("--global", o->global, "The user's settings (~/.config/skl/config.json) instead of the repository's");
  cmd->add_flag("--list,-l", o->list, "Every setting, its value and where it comes from");
  cmd->add_flag("--unset", o->unset, "Remove the setting from the file");
  cmd->add_flag("--show-key", o->show_key, "Print the API key in full instead of redacted");
  cmd->add_flag("--json", o->json, "Print as JSON");
  cmd->footer(
      "\nThe environment wins over the repository's settings (.git/skl/config.json, never committed),\n"
      "which win over the user's ($XDG_CONFIG_HOME/skl/config.json). Settings: llm.provider,\n"
      "llm.base_url, llm.model, llm.embed_model, llm.api_key, llm.cassette, llm.timeout_sec,\n"
      "llm.connect_timeout_sec, llm.max_attempts. See docs/LLM.md.\n\n"
      "Examples:\n"
      "  skl config --global llm.base_url http://localhost:11434/v1\n"
      "  skl config llm.model llama3.1\n"
      "  skl config --list\n");
}

}  // namespace skl::cli
