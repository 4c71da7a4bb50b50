// skl's settings (SPEC §7): LLM provider, base URL, models, API key, cassette, time limits.
// Sources, strongest first: the environment (SKL_LLM_BASE_URL, SKL_LLM_MODEL, SKL_LLM_API_KEY or
// OPENAI_API_KEY, SKL_EMBED_MODEL, SKL_LLM_PROVIDER, SKL_LLM_CASSETTE), the repository's
// .git/skl/config.json (local, never committed: it may hold a key), the user's
// $XDG_CONFIG_HOME/skl/config.json (default ~/.config/skl/config.json), then the defaults. Only
// cli/ reads these; the engine gets an engine::LlmConfig.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/llm.h"
#include "repo_format/result.h"

namespace skl::cli {

struct SettingInfo {
  const char* key;
  const char* env;  // environment variable, or nullptr
  const char* help;
};
// Every known key, in the order `skl config --list` prints them.
const std::vector<SettingInfo>& setting_keys();

struct SettingValue {
  std::string value;
  std::string origin;  // "env SKL_LLM_MODEL", "repository .git/skl/config.json", "user ~/...", "default"
};

// The user-level file and the repository-level file (empty when not in a repository).
std::string user_config_path();
std::string repo_config_path();

// Every key's effective value and where it comes from.
Result<std::map<std::string, SettingValue>> effective_settings();
// The LLM configuration from the effective settings.
Result<engine::LlmConfig> llm_config();

// Reads and writes one level's file ("user" or "repository"). Unknown keys are errors, as are
// values of the wrong form (numbers for timeouts, a known provider).
Result<std::map<std::string, std::string>> read_settings_file(const std::string& path);
Status set_setting(const std::string& path, const std::string& key, const std::optional<std::string>& value);
Status check_setting(const std::string& key, const std::string& value);

// "sk-…abcd" for display.
std::string redact(const std::string& key, const std::string& value);

}  // namespace skl::cli
