// The LLM client against a real HTTP server on 127.0.0.1 (tests/support/llm_server.py) speaking the
// OpenAI protocol with scripted answers and injected faults; and the record/replay cassettes.
#include "engine/llm.h"

#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <thread>

#include "repo_format/json_io.h"
#include "tests/support/temp_dir.h"

extern char** environ;

namespace skl::engine {
namespace {

using format::Json;
using skl::testing::TempDir;
using Clock = std::chrono::steady_clock;

// The build passes absolute source paths, so __FILE__ finds the server next to this test.
const std::filesystem::path k_server_script =
    std::filesystem::path(__FILE__).parent_path().parent_path() / "support" / "llm_server.py";

// An independent SHA-256 (libcrypto's, which skl_engine links) to check the fingerprint definition.
std::string reference_sha256(const std::string& data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(data.data(), data.size(), md, &len, EVP_sha256(), nullptr);
  std::string out;
  char buf[3];
  for (unsigned int i = 0; i < len; ++i) {
    std::snprintf(buf, sizeof buf, "%02x", md[i]);
    out += buf;
  }
  return out;
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One scripted server process; stopped (SIGTERM, waited for) when it goes out of scope.
class LlmServer {
 public:
  LlmServer(const TempDir& dir, const std::string& name, const Json& script)
      : m_port_file(dir / (name + ".port")), m_log(dir / (name + ".log")) {
    const std::string script_path = dir / (name + ".json");
    skl::testing::write_file(script_path, script.dump(2));
    std::vector<std::string> args = {"/usr/bin/python3", k_server_script.string(), "--script", script_path,
                                     "--port",           "0",                      "--port-file", m_port_file,
                                     "--log",            m_log};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&m_pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("cannot start " + k_server_script.string());
    auto start = Clock::now();
    while (!std::filesystem::exists(m_port_file)) {
      int status = 0;
      if (waitpid(m_pid, &status, WNOHANG) == m_pid) {
        m_pid = -1;
        throw std::runtime_error("llm_server.py exited before listening");
      }
      if (seconds_since(start) > 10) throw std::runtime_error("llm_server.py did not start within 10 s");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    m_port = std::stoi(skl::testing::read_file(m_port_file));
  }
  ~LlmServer() { stop(); }
  LlmServer(const LlmServer&) = delete;
  LlmServer& operator=(const LlmServer&) = delete;

  void stop() {
    if (m_pid <= 0) return;
    ::kill(m_pid, SIGTERM);
    int status = 0;
    ::waitpid(m_pid, &status, 0);
    m_pid = -1;
  }
  int port() const { return m_port; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(m_port) + "/v1"; }

  // Every request the server saw, in order.
  std::vector<Json> requests() const {
    std::vector<Json> out;
    if (!std::filesystem::exists(m_log)) return out;
    std::istringstream in(skl::testing::read_file(m_log));
    std::string line;
    while (std::getline(in, line))
      if (!line.empty()) out.push_back(Json::parse(line));
    return out;
  }

 private:
  std::string m_port_file, m_log;
  pid_t m_pid = -1;
  int m_port = 0;
};

class LlmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ::setenv("NO_PROXY", "127.0.0.1,localhost", 1);  // a developer's proxy must not see loopback calls
    llm_interrupt_flag() = false;
  }
  void TearDown() override { llm_interrupt_flag() = false; }

  LlmServer& serve(const Json& script) {
    m_server = std::make_unique<LlmServer>(m_dir, "server" + std::to_string(++m_servers), script);
    return *m_server;
  }

  // Small time limits and backoff: the tests are about behaviour, not waiting.
  LlmConfig config() const {
    LlmConfig c;
    c.base_url = m_server ? m_server->base_url() : "http://127.0.0.1:9/v1";
    c.model = "test-model";
    c.embed_model = "test-embed";
    c.connect_timeout_sec = 2;
    c.timeout_sec = 5;
    c.max_attempts = 3;
    c.backoff_base_sec = 0.01;
    c.backoff_max_sec = 0.05;
    c.jitter_seed = 42;
    return c;
  }

  static LlmClient make(const LlmConfig& c) {
    auto r = LlmClient::create(c);
    if (!r) throw std::runtime_error("LlmClient::create: " + r.error().message);
    return std::move(r).value();
  }

  static ChatRequest ask(const std::string& text, double temperature = 0, int n = 1) {
    ChatRequest r;
    r.messages = {{"system", "You write Python skills for a robot."}, {"user", text}};
    r.temperature = temperature;
    r.n = n;
    return r;
  }

  std::vector<Json> requests() const { return m_server->requests(); }

  TempDir m_dir{"skl-llm"};
  std::unique_ptr<LlmServer> m_server;
  int m_servers = 0;
};

// ----- the success path ----------------------------------------------------------------------

TEST_F(LlmTest, ChatReturnsTheAnswerUsageLatencyAndFingerprint) {
  serve({{"api_key", "sk-test"},
         {"steps", {{{"content", "def f():\n    pass"},
                     {"usage", {{"prompt_tokens", 12}, {"completion_tokens", 5}, {"total_tokens", 17}}}}}}});
  LlmConfig c = config();
  c.api_key = "sk-test";
  LlmClient client = make(c);
  auto r = client.chat(ask("stack the red block"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->choices, std::vector<std::string>{"def f():\n    pass"});
  EXPECT_EQ(r->call.usage.prompt_tokens, 12);
  EXPECT_EQ(r->call.usage.completion_tokens, 5);
  EXPECT_EQ(r->call.usage.total_tokens, 17);
  EXPECT_EQ(r->call.attempts, 1);
  EXPECT_GT(r->call.latency_ms, 0);
  EXPECT_LT(r->call.latency_ms, 5000);
  EXPECT_EQ(r->call.provider, "openai");
  EXPECT_EQ(r->call.model, "test-model");
  EXPECT_EQ(r->call.base_url, m_server->base_url());

  auto log = requests();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0].at("path"), "/v1/chat/completions");
  EXPECT_EQ(log[0].at("headers").at("authorization"), "Bearer sk-test");
  EXPECT_EQ(log[0].at("headers").at("content-type"), "application/json");
  const Json& body = log[0].at("body");
  EXPECT_EQ(body.at("model"), "test-model");
  EXPECT_EQ(body.at("n"), 1);
  EXPECT_EQ(body.at("temperature"), 0.0);
  EXPECT_FALSE(body.contains("max_tokens"));  // 0: the server's default
  ASSERT_EQ(body.at("messages").size(), 2u);
  EXPECT_EQ(body.at("messages")[1], (Json{{"role", "user"}, {"content", "stack the red block"}}));

  // The fingerprint is SHA-256 of the endpoint and the canonical body, exactly as sent.
  EXPECT_EQ(r->call.request_fingerprint, reference_sha256("chat/completions\n" + format::canonical(body)));
}

TEST_F(LlmTest, SeveralCandidatesComeBackInOrder) {
  serve(Json::array({{{"contents", {"a", "b", "c"}}}}));
  LlmClient client = make(config());
  ChatRequest req = ask("three ways", 0.7, 3);
  req.max_tokens = 100;
  auto r = client.chat(req);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->choices, (std::vector<std::string>{"a", "b", "c"}));
  const Json body = requests().at(0).at("body");
  EXPECT_EQ(body.at("n"), 3);
  EXPECT_EQ(body.at("max_tokens"), 100);
  EXPECT_DOUBLE_EQ(body.at("temperature").get<double>(), 0.7);
}

TEST_F(LlmTest, NoAuthorizationHeaderWithoutAKey) {
  serve(Json::array({{{"content", "ok"}}}));
  LlmClient client = make(config());
  ASSERT_TRUE(client.chat(ask("hi")).ok());
  EXPECT_FALSE(requests().at(0).at("headers").contains("authorization"));
}

TEST_F(LlmTest, FingerprintDependsOnTheRequestOnly) {
  serve({{"default", {{"content", "ok"}}}});
  LlmClient client = make(config());
  auto a = client.chat(ask("same"));
  auto b = client.chat(ask("same"));
  auto c = client.chat(ask("same", 0.5));
  auto d = client.chat(ask("other"));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok() && d.ok());
  EXPECT_EQ(a->call.request_fingerprint.size(), 64u);
  EXPECT_EQ(a->call.request_fingerprint, b->call.request_fingerprint);
  EXPECT_NE(a->call.request_fingerprint, c->call.request_fingerprint);
  EXPECT_NE(a->call.request_fingerprint, d->call.request_fingerprint);
}

TEST_F(LlmTest, EmbeddingsOnePerInputWithTheDimension) {
  serve(Json::array({{{"dim", 16}}}));
  LlmClient client = make(config());
  auto r = client.embed({"stack the red block", "wave", "stack the red block"});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->vectors.size(), 3u);
  for (const auto& v : r->vectors) {
    ASSERT_EQ(v.size(), 16u);
    double norm = 0;
    for (float x : v) norm += double(x) * x;
    EXPECT_NEAR(std::sqrt(norm), 1.0, 1e-4);
  }
  EXPECT_EQ(r->vectors[0], r->vectors[2]);  // the same text, the same vector: in order
  EXPECT_NE(r->vectors[0], r->vectors[1]);
  EXPECT_EQ(r->call.model, "test-embed");
  EXPECT_EQ(r->call.usage.prompt_tokens, 9);  // the server counts words: 4 + 1 + 4
  auto log = requests();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0].at("path"), "/v1/embeddings");
  EXPECT_EQ(log[0].at("body"),
            (Json{{"model", "test-embed"}, {"input", {"stack the red block", "wave", "stack the red block"}}}));
}

TEST_F(LlmTest, EmbeddingsNeedAModelAndNoInputsMeansNoCall) {
  serve(Json::array());
  LlmConfig c = config();
  c.embed_model.clear();
  auto r = make(c).embed({"x"});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, "no embedding model is configured");
  auto empty = make(config()).embed({});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->vectors.empty());
  EXPECT_TRUE(requests().empty());
}

TEST_F(LlmTest, BadConfigurationIsRejected) {
  LlmConfig c = config();
  c.provider = "magic";
  auto r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  EXPECT_NE(r.error().message.find("unknown LLM provider 'magic'"), std::string::npos);

  c = config();
  c.base_url = "127.0.0.1:8080/v1";
  r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("must start with http:// or https://"), std::string::npos);

  c = config();
  c.provider = "replay";
  r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "the 'replay' provider needs a cassette file");

  c.cassette = m_dir / "nope.jsonl";
  r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::not_found);
  EXPECT_EQ(r.error().message, "the cassette " + c.cassette + " does not exist");

  c = config();
  c.model.clear();
  auto chat = make(c).chat(ask("hi"));
  ASSERT_FALSE(chat.ok());
  EXPECT_EQ(chat.error().kind, ErrorKind::environment);
  EXPECT_EQ(chat.error().message, "no chat model is configured");
}

// ----- faults ----------------------------------------------------------------------------------

TEST_F(LlmTest, DelayedAnswerWithinTheTimeLimit) {
  serve(Json::array({{{"fault", "delay"}, {"seconds", 0.3}, {"content", "late but fine"}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->choices.at(0), "late but fine");
  EXPECT_EQ(r->call.attempts, 1);
  EXPECT_GE(r->call.latency_ms, 300);
}

TEST_F(LlmTest, RateLimitHonoursRetryAfter) {
  serve(Json::array({{{"fault", "status"}, {"code", 429}, {"retry_after", 1}}, {{"content", "ok"}}}));
  LlmConfig c = config();
  c.backoff_max_sec = 5;
  auto start = Clock::now();
  auto r = make(c).chat(ask("hi"));
  double elapsed = seconds_since(start);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->call.attempts, 2);
  EXPECT_GE(elapsed, 1.0);  // waited as told, not the 10 ms backoff
  EXPECT_LT(elapsed, 4.0);
  auto log = requests();
  ASSERT_EQ(log.size(), 2u);
  EXPECT_GE(log[1].at("time").get<double>() - log[0].at("time").get<double>(), 0.95);
}

TEST_F(LlmTest, RetryAfterIsCappedAtBackoffMax) {
  serve(Json::array({{{"fault", "status"}, {"code", 503}, {"retry_after", 30}}, {{"content", "ok"}}}));
  LlmConfig c = config();
  c.backoff_max_sec = 0.2;
  auto start = Clock::now();
  auto r = make(c).chat(ask("hi"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_LT(seconds_since(start), 3.0);
  EXPECT_EQ(r->call.attempts, 2);
}

TEST_F(LlmTest, ServerErrorsAreRetriedThenSucceed) {
  serve(Json::array({{{"fault", "status"}, {"code", 500}},
                     {{"fault", "status"}, {"code", 503}},
                     {{"content", "third time lucky"}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->choices.at(0), "third time lucky");
  EXPECT_EQ(r->call.attempts, 3);
  EXPECT_EQ(requests().size(), 3u);
}

TEST_F(LlmTest, ServerErrorsStopAtMaxAttempts) {
  serve(Json::array({{{"fault", "status"}, {"code", 500}, {"repeat", 10}}}));
  LlmConfig c = config();
  c.max_attempts = 4;
  auto r = make(c).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, m_server->base_url() + " answered 500 Internal Server Error 4 times; giving up");
  EXPECT_EQ(requests().size(), 4u);
}

TEST_F(LlmTest, RateLimitStopsAtMaxAttempts) {
  serve(Json::array({{{"fault", "status"}, {"code", 429}, {"repeat", 10}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, m_server->base_url() + " answered 429 Too Many Requests 3 times; giving up");
  EXPECT_NE(r.error().hint.find("rate limit"), std::string::npos);
  EXPECT_EQ(requests().size(), 3u);
}

TEST_F(LlmTest, MixedFailuresReportTheLastOne) {
  serve(Json::array({{{"fault", "status"}, {"code", 502}}, {{"fault", "status"}, {"code", 503}}}));
  LlmConfig c = config();
  c.max_attempts = 2;
  auto r = make(c).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, m_server->base_url() + " answered 503 Service Unavailable (after 2 attempts)");
}

TEST_F(LlmTest, ConnectionResetIsRetried) {
  serve(Json::array({{{"fault", "reset"}}, {{"content", "ok"}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->call.attempts, 2);
  EXPECT_EQ(requests().size(), 2u);
}

TEST_F(LlmTest, ConnectionResetStopsAtMaxAttempts) {
  serve(Json::array({{{"fault", "reset"}, {"repeat", 10}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, "the connection to " + m_server->base_url() + " was reset (after 3 attempts)");
  EXPECT_EQ(requests().size(), 3u);
}

TEST_F(LlmTest, EmptyReplyIsRetried) {
  serve(Json::array({{{"fault", "close"}, {"repeat", 10}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message,
            m_server->base_url() + " closed the connection without answering (after 3 attempts)");
  EXPECT_EQ(requests().size(), 3u);
}

TEST_F(LlmTest, TruncatedBodyIsRetried) {
  serve(Json::array({{{"fault", "truncated"}}, {{"content", "whole"}}}));
  auto r = make(config()).chat(ask("hi"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->choices.at(0), "whole");
  EXPECT_EQ(r->call.attempts, 2);

  serve(Json::array({{{"fault", "truncated"}, {"repeat", 10}}}));
  LlmConfig c = config();
  c.max_attempts = 2;
  auto bad = make(c).chat(ask("hi"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().kind, ErrorKind::environment);
  EXPECT_NE(bad.error().message.find(m_server->base_url() + " sent a truncated answer ("), std::string::npos)
      << bad.error().message;
  EXPECT_NE(bad.error().message.find("(after 2 attempts)"), std::string::npos);
  EXPECT_EQ(requests().size(), 2u);
}

TEST_F(LlmTest, SlowDripTimesOutAfterMaxAttempts) {
  serve(Json::array({{{"fault", "drip"}, {"interval", 1}, {"repeat", 10}}}));
  LlmConfig c = config();
  c.timeout_sec = 1;
  c.max_attempts = 2;
  auto start = Clock::now();
  auto r = make(c).chat(ask("hi"));
  double elapsed = seconds_since(start);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, m_server->base_url() + " did not answer within 1 s (after 2 attempts)");
  EXPECT_EQ(requests().size(), 2u);
  EXPECT_GE(elapsed, 1.9);
  EXPECT_LT(elapsed, 6.0);
}

TEST_F(LlmTest, ConnectionRefusedAfterMaxAttempts) {
  serve(Json::array());
  const std::string base = m_server->base_url();
  m_server->stop();  // nothing listens on that port any more
  LlmConfig c = config();
  auto start = Clock::now();
  auto r = make(c).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message, "cannot connect to " + base + ": connection refused (after 3 attempts)");
  EXPECT_LT(seconds_since(start), 3.0);
}

// Answers that arrive but are not an answer: not retried, ErrorKind::environment (the service is
// the problem, exit 3, as for every other failure of the call).
TEST_F(LlmTest, MalformedAnswersAreNotRetried) {
  struct Case {
    Json step;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{{"fault", "invalid_json"}}, "sent a malformed answer: not JSON"},
      {{{"fault", "wrong_content_type"}}, "sent a malformed answer: wrong content type 'text/html'"},
      {{{"contents", Json::array()}}, "sent a malformed answer: no choices"},
  };
  for (const Case& k : cases) {
    serve(Json::array({k.step, {{"content", "must not be reached"}}}));
    auto r = make(config()).chat(ask("hi"));
    ASSERT_FALSE(r.ok()) << k.step.dump();
    EXPECT_EQ(r.error().kind, ErrorKind::environment);
    EXPECT_EQ(r.error().message.rfind(m_server->base_url() + " " + k.message, 0), 0u) << r.error().message;
    EXPECT_EQ(requests().size(), 1u) << k.step.dump();
  }
}

TEST_F(LlmTest, ClientErrorsAreNotRetriedAndSayWhatIsWrong) {
  struct Case {
    Json step;
    std::string key;
    std::string message;  // after the base URL is substituted for {base}
  };
  const std::vector<Case> cases = {
      {{{"fault", "status"}, {"code", 401}}, "sk-wrong", "the API key was refused by {base} (401): Incorrect API key provided."},
      {{{"fault", "status"}, {"code", 401}}, "", "{base} requires an API key (401)"},
      {{{"fault", "status"}, {"code", 403}, {"message", "Project does not have access"}}, "k",
       "access denied by {base} (403): Project does not have access"},
      {{{"fault", "status"}, {"code", 404}}, "", "model 'test-model' not found at {base} (404)"},
      {{{"fault", "status"}, {"code", 400}, {"message", "'temperature' must be at most 2"}}, "",
       "{base} rejected the request (400): 'temperature' must be at most 2"},
      {{{"fault", "status"}, {"code", 422}, {"message", "bad field"}}, "", "{base} answered 422 Unprocessable Entity: bad field"},
  };
  for (const Case& k : cases) {
    serve(Json::array({k.step, {{"content", "must not be reached"}}}));
    LlmConfig c = config();
    c.api_key = k.key;
    auto r = make(c).chat(ask("hi"));
    ASSERT_FALSE(r.ok()) << k.step.dump();
    std::string expected = k.message;
    expected.replace(expected.find("{base}"), 6, m_server->base_url());
    EXPECT_EQ(r.error().kind, ErrorKind::environment);
    EXPECT_EQ(r.error().message, expected);
    EXPECT_EQ(requests().size(), 1u) << k.step.dump();
  }
}

TEST_F(LlmTest, UnknownModelAndWrongEndpoint) {
  serve({{"models", {"llama3"}}, {"default", {{"content", "ok"}}}});
  LlmConfig c = config();
  c.model = "gpt-7";
  auto r = make(c).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "model 'gpt-7' not found at " + m_server->base_url() + " (404)");
  EXPECT_NE(r.error().hint.find("/models"), std::string::npos);

  c = config();
  c.base_url = m_server->base_url() + "/api";  // a base URL with one segment too many
  c.model = "llama3";
  r = make(c).chat(ask("hi"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, c.base_url + " has no endpoint /chat/completions (404)");
  EXPECT_EQ(requests().size(), 2u);
}

// ----- Ctrl-C ----------------------------------------------------------------------------------

TEST_F(LlmTest, InterruptAbortsAWaitingCall) {
  serve(Json::array({{{"fault", "delay"}, {"seconds", 10}, {"content", "too late"}}}));
  LlmClient client = make(config());
  std::thread ctrl_c([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    llm_interrupt_flag() = true;
  });
  auto start = Clock::now();
  auto r = client.chat(ask("hi"));
  double elapsed = seconds_since(start);
  ctrl_c.join();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::failed);
  EXPECT_EQ(r.error().message, "interrupted");
  EXPECT_LT(elapsed, 2.0);
  EXPECT_EQ(requests().size(), 1u);
}

TEST_F(LlmTest, InterruptAbortsTheBackoffAndPreventsNewCalls) {
  serve(Json::array({{{"fault", "status"}, {"code", 503}, {"retry_after", 10}, {"repeat", 5}}}));
  LlmConfig c = config();
  c.backoff_max_sec = 20;
  LlmClient client = make(c);
  std::thread ctrl_c([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    llm_interrupt_flag() = true;
  });
  auto start = Clock::now();
  auto r = client.chat(ask("hi"));
  ctrl_c.join();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "interrupted");
  EXPECT_LT(seconds_since(start), 2.0);
  EXPECT_EQ(requests().size(), 1u);  // no retry after the interrupt

  auto again = client.chat(ask("hi"));  // the flag is still set: nothing is sent
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().message, "interrupted");
  EXPECT_EQ(requests().size(), 1u);
}

// ----- record and replay -----------------------------------------------------------------------

class LlmCassetteTest : public LlmTest {
 protected:
  std::string cassette() const { return m_dir / "session.jsonl"; }

  // Records: a chat, a chat with two candidates, an embeddings call.
  void record_session() {
    serve({{"steps",
            {{{"match", "red"}, {"content", "def stack_red():\n    pass"}},
             {{"match", "wave"}, {"contents", {"wave_a()", "wave_b()"}}},
             {{"dim", 4}}}}});
    LlmConfig c = config();
    c.provider = "record";
    c.cassette = cassette();
    LlmClient client = make(c);
    auto a = client.chat(ask("stack the red block on the blue block"));
    auto b = client.chat(ask("wave at the camera", 0.8, 2));
    auto e = client.embed({"stack", "wave"});
    ASSERT_TRUE(a.ok() && b.ok() && e.ok());
    m_recorded_chat = {a->choices, b->choices};
    m_recorded_fingerprints = {a->call.request_fingerprint, b->call.request_fingerprint, e->call.request_fingerprint};
    m_recorded_vectors = e->vectors;
    EXPECT_EQ(a->call.provider, "record");
    m_server->stop();
  }

  LlmClient replayer() {
    LlmConfig c = config();
    c.provider = "replay";
    c.cassette = cassette();
    return make(c);
  }

  std::vector<std::vector<std::string>> m_recorded_chat;
  std::vector<std::string> m_recorded_fingerprints;
  std::vector<std::vector<float>> m_recorded_vectors;
};

TEST_F(LlmCassetteTest, RecordWritesOneSortedLinePerCall) {
  record_session();
  std::istringstream in(skl::testing::read_file(cassette()));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 3u);
  for (size_t i = 0; i < lines.size(); ++i) {
    Json j = Json::parse(lines[i]);
    EXPECT_EQ(j.dump(), lines[i]);  // compact, keys sorted
    EXPECT_EQ(j.at("format_version"), 1);
    EXPECT_EQ(j.at("fingerprint"), m_recorded_fingerprints[i]);
    EXPECT_TRUE(j.at("recorded").is_string());
    EXPECT_TRUE(j.at("usage").contains("prompt_tokens"));
    EXPECT_EQ(j.at("endpoint"), i < 2 ? "chat/completions" : "embeddings");
    EXPECT_EQ(j.at("fingerprint"),
              reference_sha256(j.at("endpoint").get<std::string>() + "\n" + format::canonical(j.at("request"))));
  }
  EXPECT_EQ(Json::parse(lines[0]).at("request").at("messages")[1].at("content"),
            "stack the red block on the blue block");
}

TEST_F(LlmCassetteTest, ReplayGivesTheRecordedAnswersWithoutAServer) {
  record_session();
  LlmClient client = replayer();
  auto a = client.chat(ask("stack the red block on the blue block"));
  auto b = client.chat(ask("wave at the camera", 0.8, 2));
  auto e = client.embed({"stack", "wave"});
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_TRUE(b.ok()) << b.error().message;
  ASSERT_TRUE(e.ok()) << e.error().message;
  EXPECT_EQ(a->choices, m_recorded_chat[0]);
  EXPECT_EQ(b->choices, m_recorded_chat[1]);
  EXPECT_EQ(b->choices, (std::vector<std::string>{"wave_a()", "wave_b()"}));
  EXPECT_EQ(e->vectors, m_recorded_vectors);
  EXPECT_EQ(a->call.request_fingerprint, m_recorded_fingerprints[0]);
  EXPECT_EQ(a->call.provider, "replay");
  EXPECT_EQ(a->call.base_url, cassette());
  EXPECT_GT(a->call.usage.total_tokens, 0);
}

TEST_F(LlmCassetteTest, AChangedRequestNamesTheClosestRecordedOne) {
  record_session();
  LlmClient client = replayer();
  auto r = client.chat(ask("stack the green block on the blue block"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_EQ(r.error().message,
            "no answer recorded in " + cassette() +
                " for this chat/completions request (\"stack the green block on the blue block\"); the closest "
                "recorded one, line 1, asks \"stack the red block on the blue block\" and differs in messages[1] (user)");
  EXPECT_NE(r.error().hint.find("'record' provider"), std::string::npos);

  // The same words, other settings: the difference is named.
  r = client.chat(ask("wave at the camera", 0.2, 2));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("line 2, asks \"wave at the camera\" and differs in temperature"), std::string::npos)
      << r.error().message;

  auto e = client.embed({"something else"});
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("for this embeddings request"), std::string::npos);
  EXPECT_NE(e.error().message.find("line 3"), std::string::npos);
}

TEST_F(LlmCassetteTest, RepeatedRequestsReplayInRecordingOrder) {
  serve(Json::array({{{"content", "one"}}, {{"content", "two"}}}));
  LlmConfig c = config();
  c.provider = "record";
  c.cassette = cassette();
  {
    LlmClient rec = make(c);
    ASSERT_TRUE(rec.chat(ask("again", 1.0)).ok());
    ASSERT_TRUE(rec.chat(ask("again", 1.0)).ok());
  }
  LlmClient client = replayer();
  std::vector<std::string> got;
  for (int i = 0; i < 3; ++i) {
    auto r = client.chat(ask("again", 1.0));
    ASSERT_TRUE(r.ok()) << r.error().message;
    got.push_back(r->choices.at(0));
  }
  EXPECT_EQ(got, (std::vector<std::string>{"one", "two", "two"}));
}

TEST_F(LlmCassetteTest, FailedCallsAreNotRecorded) {
  serve(Json::array({{{"fault", "status"}, {"code", 401}}, {{"content", "ok"}}}));
  LlmConfig c = config();
  c.provider = "record";
  c.cassette = cassette();
  c.api_key = "sk-wrong";
  LlmClient client = make(c);
  ASSERT_FALSE(client.chat(ask("hi")).ok());
  EXPECT_FALSE(std::filesystem::exists(cassette()));
  ASSERT_TRUE(client.chat(ask("hi")).ok());
  const std::string text = skl::testing::read_file(cassette());
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1);
}

TEST_F(LlmCassetteTest, AMalformedCassetteNamesFileAndLine) {
  record_session();
  const std::string good = skl::testing::read_file(cassette());
  const std::string first = good.substr(0, good.find('\n') + 1);
  LlmConfig c = config();
  c.provider = "replay";
  c.cassette = cassette();

  skl::testing::write_file(cassette(), first + "\n{\"endpoint\": \"chat/completions\", oops\n");
  auto r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  EXPECT_EQ(r.error().message.rfind(cassette() + ":3: not valid JSON", 0), 0u) << r.error().message;

  skl::testing::write_file(cassette(), first + "{\"endpoint\": \"chat/completions\", \"request\": {}}\n");
  r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, cassette() + ":2: missing 'response'");

  Json edited = Json::parse(first);
  edited["request"]["temperature"] = 1.5;  // edited by hand, fingerprint left stale
  skl::testing::write_file(cassette(), edited.dump() + "\n");
  r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, cassette() + ":1: the fingerprint does not match the request (was the request edited?)");

  edited.erase("fingerprint");  // a hand-written line may leave it out
  skl::testing::write_file(cassette(), edited.dump() + "\n");
  r = LlmClient::create(c);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto answer = r->chat(ask("stack the red block on the blue block", 1.5));
  ASSERT_TRUE(answer.ok()) << answer.error().message;
  EXPECT_EQ(answer->choices, m_recorded_chat[0]);
}

// Found by tests/fuzz/fuzz_cassette (corpus/cassette/number-out-of-range.jsonl): nlohmann throws
// out_of_range, not parse_error, for 1e999, and it escaped the cassette reader.
TEST_F(LlmCassetteTest, ANumberOutOfRangeNamesFileAndLine) {
  skl::testing::write_file(cassette(), "\n{\"endpoint\": \"chat/completions\", \"request\": {\"n\": 1e999}, \"response\": {}}\n");
  LlmConfig c = config();
  c.provider = "replay";
  c.cassette = cassette();
  auto r = LlmClient::create(c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  EXPECT_EQ(r.error().message, cassette() + ":2: not valid JSON: a number is out of range");
}

}  // namespace
}  // namespace skl::engine
