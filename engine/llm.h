// The LLM client (SPEC §7): OpenAI-compatible chat completions and embeddings over libcurl, with
// time limits, retries and clear errors; and the replay/record providers for offline use. Plain
// data in and out: cli/ reads the environment and `skl config` and passes an LlmConfig.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "repo_format/result.h"

namespace skl::engine {

struct LlmConfig {
  std::string provider = "openai";  // openai | replay | record
  std::string base_url = "https://api.openai.com/v1";
  std::string api_key;               // empty: no Authorization header (Ollama, llama.cpp)
  std::string model;                 // chat model; empty is an error when chatting
  std::string embed_model;           // empty: no embeddings (retrieval uses BM25)
  std::string cassette;              // replay / record: the cassette file (JSON Lines)
  double connect_timeout_sec = 10;
  double timeout_sec = 120;          // whole call, per attempt
  int max_attempts = 4;              // the first try and three retries
  double backoff_base_sec = 0.5;     // 0.5, 1, 2 … (with jitter), or Retry-After when given
  double backoff_max_sec = 30;
  std::uint64_t jitter_seed = 0;     // seeded jitter (no global RNG); 0 = from the clock
};

struct ChatMessage {
  std::string role;  // system | user | assistant
  std::string content;
};

struct ChatRequest {
  std::vector<ChatMessage> messages;
  double temperature = 0;
  int n = 1;            // candidates
  int max_tokens = 0;   // 0: the server's default
};

struct Usage {
  std::int64_t prompt_tokens = 0, completion_tokens = 0, total_tokens = 0;
};

// What a call cost and how it went, recorded with the call (commit trailers, `skl doctor`).
struct CallRecord {
  std::string provider, base_url, model;
  double latency_ms = 0;  // the successful attempt
  int attempts = 0;
  Usage usage;
  std::string request_fingerprint;  // SHA-256 of the canonical request (what replay matches on)
};

struct ChatResponse {
  std::vector<std::string> choices;  // one text per candidate, in order
  CallRecord call;
};

struct EmbeddingResponse {
  std::vector<std::vector<float>> vectors;  // one per input, in order
  CallRecord call;
};

// Set from a SIGINT handler (cli/): an ongoing call aborts at once with ErrorKind::failed
// "interrupted", and nothing is committed.
std::atomic<bool>& llm_interrupt_flag();

class LlmClient {
 public:
  // Errors: invalid configuration (unknown provider, bad URL, missing cassette for replay).
  static Result<LlmClient> create(const LlmConfig& config);
  LlmClient(LlmClient&&) noexcept;
  LlmClient& operator=(LlmClient&&) noexcept;
  ~LlmClient();

  // Errors are ErrorKind::environment (cannot reach the service, timeouts after retries, 5xx
  // after retries) or ErrorKind::failed (401 "the API key was refused by <base>", 403, 404 model
  // "model 'x' not found at <base>", 400 with the server's message, a malformed answer, a request
  // not in the cassette naming the closest recorded one), each message distinct and plain.
  Result<ChatResponse> chat(const ChatRequest& request);
  Result<EmbeddingResponse> embed(const std::vector<std::string>& inputs);

  const LlmConfig& config() const;

 private:
  struct Impl;
  explicit LlmClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

}  // namespace skl::engine
