#include "cli/settings.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "cli/common.h"
#include "repo_format/json_io.h"

namespace skl::cli {

namespace fs = std::filesystem;

const std::vector<SettingInfo>& setting_keys() {
  static const std::vector<SettingInfo> keys = {
      {"llm.provider", "SKL_LLM_PROVIDER", "openai (any OpenAI-compatible service), replay (answers from a cassette), record"},
      {"llm.base_url", "SKL_LLM_BASE_URL", "the service's base URL (default https://api.openai.com/v1)"},
      {"llm.model", "SKL_LLM_MODEL", "the chat model"},
      {"llm.embed_model", "SKL_EMBED_MODEL", "the embedding model (none: retrieval uses BM25)"},
      {"llm.api_key", "SKL_LLM_API_KEY", "the API key (also OPENAI_API_KEY); prefer the environment"},
      {"llm.cassette", "SKL_LLM_CASSETTE", "the cassette file of replay and record"},
      {"llm.timeout_sec", "SKL_LLM_TIMEOUT_SEC", "time limit of one attempt of a call (default 120)"},
      {"llm.connect_timeout_sec", nullptr, "time limit to connect (default 10)"},
      {"llm.max_attempts", nullptr, "attempts of a call, retries included (default 4)"},
      {"llm.price_input", nullptr, "USD per million prompt tokens, for skl eval's cost (default: none)"},
      {"llm.price_output", nullptr, "USD per million completion tokens, for skl eval's cost (default: none)"},
  };
  return keys;
}

std::string user_config_path() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  if (xdg && *xdg) return std::string(xdg) + "/skl/config.json";
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.config/skl/config.json";
}

std::string repo_config_path() {
  auto repo = open_repo();
  if (!repo) return "";
  return repo->git_dir() + "skl/config.json";
}

namespace {

const SettingInfo* find_key(const std::string& key) {
  for (const auto& k : setting_keys())
    if (key == k.key) return &k;
  return nullptr;
}

Error unknown_key(const std::string& key) {
  std::string known;
  for (const auto& k : setting_keys()) known += (known.empty() ? "" : ", ") + std::string(k.key);
  return Error::invalid("unknown setting '" + key + "'", "settings: " + known);
}

std::string defaults(const std::string& key) {
  if (key == "llm.provider") return "openai";
  if (key == "llm.base_url") return "https://api.openai.com/v1";
  if (key == "llm.timeout_sec") return "120";
  if (key == "llm.connect_timeout_sec") return "10";
  if (key == "llm.max_attempts") return "4";
  return "";
}

bool parse_number(const std::string& s, double& out) {
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && errno == 0 && end && *end == 0;
}

}  // namespace

Status check_setting(const std::string& key, const std::string& value) {
  if (!find_key(key)) return unknown_key(key);
  if (key == "llm.provider" && value != "openai" && value != "replay" && value != "record")
    return Error::invalid("llm.provider must be openai, replay or record, not '" + value + "'");
  if (key == "llm.base_url" && value.rfind("http://", 0) != 0 && value.rfind("https://", 0) != 0)
    return Error::invalid("llm.base_url must start with http:// or https://, not '" + value + "'");
  if (key == "llm.timeout_sec" || key == "llm.connect_timeout_sec") {
    double d;
    if (!parse_number(value, d) || !(d > 0) || d > 3600) return Error::invalid(key + " must be a number of seconds within (0, 3600], not '" + value + "'");
  }
  if (key == "llm.price_input" || key == "llm.price_output") {
    double d;
    if (!parse_number(value, d) || !(d >= 0) || d > 100000) return Error::invalid(key + " must be a number of USD per million tokens within [0, 100000], not '" + value + "'");
  }
  if (key == "llm.max_attempts") {
    double d;
    if (!parse_number(value, d) || d < 1 || d > 20 || d != static_cast<int>(d)) return Error::invalid(key + " must be a whole number from 1 to 20, not '" + value + "'");
  }
  return ok();
}

Result<std::map<std::string, std::string>> read_settings_file(const std::string& path) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (path.empty() || !fs::exists(path, ec)) return out;
  SKL_TRY(std::string text, read_input_file(path));
  SKL_TRY(format::Json j, format::parse_json(text, path));
  if (!j.is_object()) return Error::invalid(path + ": expected a JSON object of settings");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it->is_string()) return Error::invalid(path + ": $." + it.key() + ": expected a string");
    auto st = check_setting(it.key(), it->get<std::string>());
    if (!st) return Error{st.error().kind, path + ": " + st.error().message, st.error().hint};
    out[it.key()] = it->get<std::string>();
  }
  return out;
}

Status set_setting(const std::string& path, const std::string& key, const std::optional<std::string>& value) {
  if (!find_key(key)) return unknown_key(key);
  if (value) SKL_TRY_STATUS(check_setting(key, *value));
  SKL_TRY(auto current, read_settings_file(path));
  if (value) current[key] = *value;
  else current.erase(key);
  format::Json j = format::Json::object();
  for (const auto& [k, v] : current) j[k] = v;
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  // Atomically, and readable by the owner only: it may hold an API key.
  std::string tmp = path + ".tmp." + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return Error::environment("cannot write '" + path + "': " + std::strerror(errno));
  std::string text = format::canonical(j);
  bool good = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!good || ::rename(tmp.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    return Error::environment("cannot write '" + path + "': " + std::strerror(e));
  }
  return ok();
}

Result<std::map<std::string, SettingValue>> effective_settings() {
  std::string user = user_config_path(), repo = repo_config_path();
  SKL_TRY(auto user_values, read_settings_file(user));
  SKL_TRY(auto repo_values, read_settings_file(repo));
  std::map<std::string, SettingValue> out;
  for (const auto& k : setting_keys()) {
    SettingValue v{defaults(k.key), "default"};
    if (auto it = user_values.find(k.key); it != user_values.end()) v = {it->second, "user " + user};
    if (auto it = repo_values.find(k.key); it != repo_values.end()) v = {it->second, "repository " + repo};
    const char* env_name = k.env;
    const char* env = env_name ? std::getenv(env_name) : nullptr;
    if (std::string(k.key) == "llm.api_key" && !(env && *env)) {
      env_name = "OPENAI_API_KEY";
      env = std::getenv(env_name);
    }
    if (env && *env) {
      auto st = check_setting(k.key, env);
      if (!st) return Error{st.error().kind, std::string("$") + env_name + ": " + st.error().message, st.error().hint};
      v = {env, std::string("env ") + env_name};
    }
    out[k.key] = v;
  }
  return out;
}

Result<engine::LlmConfig> llm_config() {
  SKL_TRY(auto s, effective_settings());
  engine::LlmConfig c;
  c.provider = s["llm.provider"].value;
  c.base_url = s["llm.base_url"].value;
  while (!c.base_url.empty() && c.base_url.back() == '/') c.base_url.pop_back();
  c.model = s["llm.model"].value;
  c.embed_model = s["llm.embed_model"].value;
  c.api_key = s["llm.api_key"].value;
  c.cassette = s["llm.cassette"].value;
  c.timeout_sec = std::stod(s["llm.timeout_sec"].value);
  c.connect_timeout_sec = std::stod(s["llm.connect_timeout_sec"].value);
  c.max_attempts = std::stoi(s["llm.max_attempts"].value);
  if (!s["llm.price_input"].value.empty()) c.price_input = std::stod(s["llm.price_input"].value);
  if (!s["llm.price_output"].value.empty()) c.price_output = std::stod(s["llm.price_output"].value);
  return c;
}

std::string redact(const std::string& key, const std::string& value) {
  if (key != "llm.api_key" || value.empty()) return value;
  if (value.size() <= 8) return "****";
  return value.substr(0, 3) + "…" + value.substr(value.size() - 4);
}

}  // namespace skl::cli
