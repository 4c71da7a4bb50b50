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
  // USD per million prompt / completion tokens, for skl eval's cost; < 0: not configured.
  double price_input = -1, price_output = -1;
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
  // SHA-256 hex of "<endpoint>\n" + the canonical JSON (sorted keys) of the request body, e.g.
  // "chat/completions\n{…}": what replay matches on. The base URL and API key are not part of it.
  std::string request_fingerprint;
};

struct ChatResponse {
  std::vector<std::string> choices;  // one text per candidate, in order
  CallRecord call;
};

struct EmbeddingResponse {
  std::vector<std::vector<float>> vectors;  // one per input, in order
  CallRecord call;
};

// Set from a SIGINT handler (cli/): an ongoing call aborts within ~50 ms with ErrorKind::failed
// "interrupted", and nothing is committed. A call started while it is set fails at once; the engine
// never clears it (whoever set it does).
std::atomic<bool>& llm_interrupt_flag();

// One client per thread (it owns a libcurl handle and its connection cache).
//
// openai: HTTP with connect/total time limits per attempt; connection errors, timeouts, 429 and 5xx
// are retried up to max_attempts with exponential backoff and jitter (Retry-After honoured, capped
// at backoff_max_sec); other 4xx and malformed answers are not.
// replay: answers from the cassette, matching on request_fingerprint; requests recorded more than
// once are answered in recording order, the last answer repeating.
// record: openai, and each successful exchange appended to the cassette (one line, fsync'd).
class LlmClient {
 public:
  // Errors: invalid configuration (unknown provider, bad URL, no cassette named for replay/record,
  // a malformed cassette naming file and line); not_found when the replay cassette does not exist.
  static Result<LlmClient> create(const LlmConfig& config);
  LlmClient(LlmClient&&) noexcept;
  LlmClient& operator=(LlmClient&&) noexcept;
  ~LlmClient();

  // Every failure of the service is ErrorKind::environment (exit 3 in every command, skl(1) EXIT
  // STATUS): it cannot be reached, timeouts and 5xx after retries, 401 "the API key was refused by
  // <base>", 403, 404 model "model 'x' not found at <base>", 400 with the server's message, a
  // malformed answer (not JSON, wrong content type, no choices), a request not in the cassette
  // naming the closest recorded one, no model configured; each message distinct and plain.
  // ErrorKind::invalid only for what skl must not send (text that is not UTF-8, a base URL curl
  // cannot use);
  // ErrorKind::failed only for Ctrl-C ("interrupted"). Whether the answer's *content* is usable
  // (code, a header, a scene) is the caller's judgement, ErrorKind::failed there.
  // A server that ignores `n` may return fewer choices than asked for.
  Result<ChatResponse> chat(const ChatRequest& request);
  // Uses embed_model (ErrorKind::environment when empty); no inputs: no call, no vectors.
  Result<EmbeddingResponse> embed(const std::vector<std::string>& inputs);

  const LlmConfig& config() const;

 private:
  struct Impl;
  explicit LlmClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

}  // namespace skl::engine
