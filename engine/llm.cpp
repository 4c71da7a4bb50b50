// The LLM client over libcurl (SPEC §7). One easy handle and one multi handle per client: the multi
// interface lets the transfer loop wake every 50 ms to notice Ctrl-C, and keeps the connection
// cache between calls.
#include "engine/llm.h"
#include "repo_format/sha256.h"

#include <curl/curl.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <system_error>
#include <thread>

#include "engine/repo_impl.h"
#include "repo_format/json_io.h"

namespace skl::engine {

std::atomic<bool>& llm_interrupt_flag() {
  static std::atomic<bool> flag{false};  // constant-initialised: safe to touch from a signal handler
  return flag;
}

namespace {

using format::Json;

constexpr int k_cassette_format_version = 1;
constexpr const char* k_chat = "chat/completions";
constexpr const char* k_embeddings = "embeddings";
constexpr size_t k_max_answer_bytes = size_t{256} << 20;  // a huge embeddings batch stays far below
constexpr auto k_poll_step = std::chrono::milliseconds(50);  // how soon Ctrl-C is noticed

struct CurlEasyDeleter {
  void operator()(CURL* h) const { curl_easy_cleanup(h); }
};
struct CurlMultiDeleter {
  void operator()(CURLM* h) const { curl_multi_cleanup(h); }
};
struct CurlSlistDeleter {
  void operator()(curl_slist* s) const { curl_slist_free_all(s); }
};
using CurlEasy = std::unique_ptr<CURL, CurlEasyDeleter>;
using CurlMulti = std::unique_ptr<CURLM, CurlMultiDeleter>;
using CurlSlist = std::unique_ptr<curl_slist, CurlSlistDeleter>;

// A file descriptor closed on scope exit.
class Fd {
 public:
  explicit Fd(int fd) : m_fd(fd) {}
  ~Fd() {
    if (m_fd >= 0) ::close(m_fd);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return m_fd; }

 private:
  int m_fd;
};

bool interrupted() { return llm_interrupt_flag().load(std::memory_order_relaxed); }
Error interrupted_error() { return Error::failed("interrupted"); }

std::string trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "2 s", "0.5 s".
std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

// One line of at most `max` bytes for quoting in a message, cut on a UTF-8 character boundary.
std::string snippet(std::string_view s, size_t max = 80) {
  std::string out;
  for (char c : s) out.push_back(c == '\n' || c == '\r' || c == '\t' ? ' ' : c);
  out = trim(out);
  if (out.size() <= max) return out;
  size_t cut = max;
  while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;
  return out.substr(0, cut) + "…";
}

std::string errno_text(long e) {
  std::string m = std::error_code(static_cast<int>(e), std::generic_category()).message();
  if (!m.empty()) m[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(m[0])));
  return m;
}

std::string reason_for(long status) {
  switch (status) {
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 408: return "Request Timeout";
    case 413: return "Payload Too Large";
    case 422: return "Unprocessable Entity";
    case 429: return "Too Many Requests";
    case 500: return "Internal Server Error";
    case 502: return "Bad Gateway";
    case 503: return "Service Unavailable";
    case 504: return "Gateway Timeout";
    default: return "";
  }
}


std::string fingerprint_of(const std::string& endpoint, const Json& body) {
  return format::sha256_hex(endpoint + "\n" + format::canonical(body));
}

// The error text a server put in its body: OpenAI's {"error": {"message"}}, Ollama's and
// llama.cpp's variants, FastAPI's {"detail"}; empty when there is none.
std::string server_message(const std::string& body) {
  Json j = Json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "";
  auto text = [](const Json& v) -> std::string {
    if (v.is_string()) return snippet(v.get<std::string>(), 300);
    return "";
  };
  if (auto it = j.find("error"); it != j.end()) {
    if (it->is_object() && it->contains("message")) return text(it->at("message"));
    return text(*it);
  }
  if (auto it = j.find("message"); it != j.end()) return text(*it);
  if (auto it = j.find("detail"); it != j.end()) return text(*it);
  return "";
}

std::string server_error_code(const std::string& body) {
  Json j = Json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("error") || !j.at("error").is_object()) return "";
  const Json& e = j.at("error");
  return e.contains("code") && e.at("code").is_string() ? e.at("code").get<std::string>() : "";
}

Usage parse_usage(const Json& response) {
  Usage u;
  auto it = response.find("usage");
  if (it == response.end() || !it->is_object()) return u;
  auto get = [&](const char* key) -> std::int64_t {
    auto f = it->find(key);
    return f != it->end() && f->is_number_integer() ? f->get<std::int64_t>() : 0;
  };
  u.prompt_tokens = get("prompt_tokens");
  u.completion_tokens = get("completion_tokens");
  u.total_tokens = get("total_tokens");
  if (u.total_tokens == 0) u.total_tokens = u.prompt_tokens + u.completion_tokens;
  return u;
}

Json usage_json(const Usage& u) {
  return Json{{"prompt_tokens", u.prompt_tokens}, {"completion_tokens", u.completion_tokens},
              {"total_tokens", u.total_tokens}};
}

// What a request is about, for finding the closest recorded one: the last user message of a chat,
// the inputs of an embeddings request.
std::string request_text(const Json& request) {
  if (auto m = request.find("messages"); m != request.end() && m->is_array()) {
    for (auto it = m->rbegin(); it != m->rend(); ++it) {
      if (it->is_object() && it->value("role", "") == "user") {
        const Json& c = it->contains("content") ? it->at("content") : Json();
        return c.is_string() ? c.get<std::string>() : c.dump();
      }
    }
    return "";
  }
  if (auto in = request.find("input"); in != request.end()) {
    if (in->is_string()) return in->get<std::string>();
    std::string out;
    if (in->is_array())
      for (const Json& x : *in) out += (out.empty() ? "" : " | ") + (x.is_string() ? x.get<std::string>() : x.dump());
    return out;
  }
  return "";
}

std::set<std::string> word_set(const std::string& text) {
  std::set<std::string> words;
  std::string w;
  for (char c : text) {
    if (std::isalnum(static_cast<unsigned char>(c)) || (static_cast<unsigned char>(c) & 0x80) || c == '_') {
      w.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    } else if (!w.empty()) {
      words.insert(std::move(w));
      w.clear();
    }
  }
  if (!w.empty()) words.insert(std::move(w));
  return words;
}

double jaccard(const std::set<std::string>& a, const std::set<std::string>& b) {
  if (a.empty() && b.empty()) return 1;
  size_t common = 0;
  for (const auto& w : a) common += b.count(w);
  return static_cast<double>(common) / static_cast<double>(a.size() + b.size() - common);
}

// The parts of two requests that differ: top-level fields, and messages by index and role.
std::vector<std::string> differences(const Json& ours, const Json& theirs) {
  std::vector<std::string> out;
  std::set<std::string> keys;
  for (const auto& [k, v] : ours.items()) keys.insert(k);
  for (const auto& [k, v] : theirs.items()) keys.insert(k);
  for (const auto& k : keys) {
    const Json a = ours.contains(k) ? ours.at(k) : Json();
    const Json b = theirs.contains(k) ? theirs.at(k) : Json();
    if (a == b) continue;
    if (k == "messages" && a.is_array() && b.is_array()) {
      if (a.size() != b.size()) {
        out.push_back("the number of messages (" + std::to_string(a.size()) + " vs " + std::to_string(b.size()) + ")");
        continue;
      }
      for (size_t i = 0; i < a.size(); ++i) {
        if (a[i] == b[i]) continue;
        std::string role = a[i].is_object() ? a[i].value("role", "") : "";
        out.push_back("messages[" + std::to_string(i) + "]" + (role.empty() ? "" : " (" + role + ")"));
      }
      continue;
    }
    out.push_back(k);
  }
  return out;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

struct CassetteEntry {
  int line = 0;
  std::string endpoint, fingerprint;
  Json request, response;
};

// Reads a cassette; every line is validated and a bad one is named by file and line.
Result<std::vector<CassetteEntry>> load_cassette(const std::string& path, bool must_exist) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    if (!must_exist) return std::vector<CassetteEntry>{};
    return Error::not_found("the cassette " + path + " does not exist",
                            "record one by running the session once with the 'record' provider");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::environment("cannot read the cassette " + path + ": " + errno_text(errno));
  std::vector<CassetteEntry> entries;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (trim(line).empty()) continue;
    const std::string at = path + ":" + std::to_string(n);
    Json j;
    try {
      j = Json::parse(line);
    } catch (const Json::parse_error& e) {
      return Error::invalid(at + ": not valid JSON at column " + std::to_string(e.byte) +
                            " (a cassette has one JSON object per line)");
    } catch (const Json::out_of_range&) {  // a number no double holds, such as 1e999
      return Error::invalid(at + ": not valid JSON: a number is out of range");
    }
    if (!j.is_object()) return Error::invalid(at + ": expected a JSON object, got " + format::type_name(j));
    auto field = [&](const char* key, bool (Json::*is)() const noexcept, const char* type) -> Result<Json> {
      auto it = j.find(key);
      if (it == j.end()) return Error::invalid(at + ": missing '" + key + "'");
      if (!((*it).*is)()) return Error::invalid(at + ": '" + key + "' must be " + type + ", got " + format::type_name(*it));
      return *it;
    };
    CassetteEntry e;
    e.line = n;
    if (j.contains("format_version")) {
      const Json& v = j.at("format_version");
      if (!v.is_number_integer() || v.get<long long>() < 1)
        return Error::invalid(at + ": 'format_version' must be a positive integer");
      if (v.get<long long>() > k_cassette_format_version)
        return Error::invalid(at + ": cassette format " + std::to_string(v.get<long long>()) +
                              " is newer than this skl supports (" + std::to_string(k_cassette_format_version) + ")",
                              "upgrade skl");
    }
    SKL_TRY(Json endpoint, field("endpoint", &Json::is_string, "a string"));
    e.endpoint = endpoint.get<std::string>();
    if (e.endpoint != k_chat && e.endpoint != k_embeddings)
      return Error::invalid(at + ": unknown endpoint '" + e.endpoint + "' (expected chat/completions or embeddings)");
    SKL_TRY(e.request, field("request", &Json::is_object, "an object"));
    SKL_TRY(e.response, field("response", &Json::is_object, "an object"));
    e.fingerprint = fingerprint_of(e.endpoint, e.request);
    // A hand-written cassette may leave the fingerprint out; a present one must fit its request.
    if (j.contains("fingerprint")) {
      SKL_TRY(Json fp, field("fingerprint", &Json::is_string, "a string"));
      if (fp.get<std::string>() != e.fingerprint)
        return Error::invalid(at + ": the fingerprint does not match the request (was the request edited?)",
                              "delete the 'fingerprint' field of that line, or re-record the cassette");
    }
    entries.push_back(std::move(e));
  }
  if (in.bad()) return Error::environment("cannot read the cassette " + path + ": " + errno_text(errno));
  return entries;
}

// One HTTP attempt and everything the classification needs.
struct Attempt {
  CURLcode code = CURLE_OK;
  long status = 0;
  std::string body;
  std::string reason;        // from the status line; empty with HTTP/2
  std::string content_type;  // without parameters, lowercase
  curl_off_t retry_after_sec = -1;
  long os_errno = 0;
  bool request_sent = false;
  bool interrupted = false;
  bool too_large = false;
  curl_off_t expected_bytes = -1, received_bytes = 0;
  std::string curl_error;
  double latency_ms = 0;
};

size_t on_body(char* data, size_t size, size_t count, void* user) {
  auto* a = static_cast<Attempt*>(user);
  size_t len = size * count;
  if (a->body.size() + len > k_max_answer_bytes) {
    a->too_large = true;
    return 0;  // aborts the transfer with CURLE_WRITE_ERROR
  }
  a->body.append(data, len);
  return len;
}

size_t on_header(char* data, size_t size, size_t count, void* user) {
  auto* a = static_cast<Attempt*>(user);
  std::string_view line(data, size * count);
  if (line.substr(0, 5) == "HTTP/") {  // "HTTP/1.1 503 Service Unavailable"; a new one after 100 Continue
    size_t sp1 = line.find(' ');
    size_t sp2 = sp1 == std::string_view::npos ? sp1 : line.find(' ', sp1 + 1);
    a->reason = sp2 == std::string_view::npos ? "" : trim(line.substr(sp2 + 1));
  }
  return size * count;
}

int on_progress(void*, curl_off_t, curl_off_t, curl_off_t, curl_off_t) { return interrupted() ? 1 : 0; }

// The verdict on one attempt.
struct Verdict {
  enum { success, retry, fail } what = fail;
  Json answer;            // success
  Error error;            // retry (the message of this attempt) or fail
  long status = 0;        // retry: the HTTP status; 0 for a transport failure
};

}  // namespace

struct LlmClient::Impl {
  LlmConfig config;
  std::string base;  // base_url without a trailing '/'
  CurlEasy easy;
  CurlMulti multi;
  std::mt19937_64 rng;
  std::vector<CassetteEntry> cassette;
  std::map<std::string, std::vector<size_t>> by_fingerprint;  // -> indexes into cassette
  std::map<std::string, size_t> served;                       // fingerprint -> answers given

  struct Exchange {
    Json response;
    double latency_ms = 0;
    int attempts = 0;
    std::string source;  // where a malformed answer came from, for the message
  };

  // Sends one request (any provider) and returns the JSON answer, not yet checked for its shape.
  Result<Exchange> call(const std::string& endpoint, const Json& body, const std::string& fingerprint) {
    if (interrupted()) return interrupted_error();
    if (config.provider == "replay") return replay(endpoint, body, fingerprint);
    return call_http(endpoint, body);
  }

  Attempt perform(const std::string& url, const std::string& payload) {
    Attempt a;
    CURL* e = easy.get();
    curl_easy_reset(e);
    char errbuf[CURL_ERROR_SIZE] = {0};
    CurlSlist headers;
    auto add_header = [&](const std::string& h) {
      curl_slist* head = curl_slist_append(headers.get(), h.c_str());
      if (!head) throw Fatal("out of memory building HTTP headers");
      (void)headers.release();
      headers.reset(head);
    };
    add_header("Content-Type: application/json");
    add_header("Accept: application/json");
    add_header("Expect:");  // no 100-continue round trip for large bodies
    if (!config.api_key.empty()) add_header("Authorization: Bearer " + config.api_key);

    curl_easy_setopt(e, CURLOPT_URL, url.c_str());
    curl_easy_setopt(e, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(e, CURLOPT_POST, 1L);
    curl_easy_setopt(e, CURLOPT_POSTFIELDS, payload.data());
    curl_easy_setopt(e, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(payload.size()));
    curl_easy_setopt(e, CURLOPT_HTTPHEADER, headers.get());
    curl_easy_setopt(e, CURLOPT_USERAGENT, "skl/0.1");
    curl_easy_setopt(e, CURLOPT_ACCEPT_ENCODING, "");  // whatever this libcurl can decode
    curl_easy_setopt(e, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(e, CURLOPT_WRITEDATA, &a);
    curl_easy_setopt(e, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(e, CURLOPT_HEADERDATA, &a);
    curl_easy_setopt(e, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(e, CURLOPT_XFERINFOFUNCTION, on_progress);
    curl_easy_setopt(e, CURLOPT_NOSIGNAL, 1L);  // no SIGALRM for DNS timeouts: we are a library
    curl_easy_setopt(e, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(config.connect_timeout_sec * 1000));
    curl_easy_setopt(e, CURLOPT_TIMEOUT_MS, static_cast<long>(config.timeout_sec * 1000));
    curl_easy_setopt(e, CURLOPT_ERRORBUFFER, errbuf);

    auto start = std::chrono::steady_clock::now();
    a.code = CURLE_FAILED_INIT;
    if (curl_multi_add_handle(multi.get(), e) != CURLM_OK) throw Fatal("curl_multi_add_handle failed");
    for (;;) {
      int running = 0;
      if (curl_multi_perform(multi.get(), &running) != CURLM_OK) break;
      if (running == 0) {
        int left = 0;
        while (CURLMsg* m = curl_multi_info_read(multi.get(), &left))
          if (m->msg == CURLMSG_DONE && m->easy_handle == e) a.code = m->data.result;
        break;
      }
      if (interrupted()) {
        a.interrupted = true;
        break;
      }
      if (curl_multi_poll(multi.get(), nullptr, 0, static_cast<int>(k_poll_step.count()), nullptr) != CURLM_OK) break;
    }
    curl_multi_remove_handle(multi.get(), e);
    a.latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (a.code == CURLE_ABORTED_BY_CALLBACK) a.interrupted = true;

    curl_easy_getinfo(e, CURLINFO_RESPONSE_CODE, &a.status);
    char* ct = nullptr;
    if (curl_easy_getinfo(e, CURLINFO_CONTENT_TYPE, &ct) == CURLE_OK && ct) {
      std::string t(ct);
      a.content_type = lower(trim(t.substr(0, t.find(';'))));
    }
    curl_easy_getinfo(e, CURLINFO_RETRY_AFTER, &a.retry_after_sec);
    if (a.retry_after_sec == 0) a.retry_after_sec = -1;  // curl reports 0 for "no header"
    curl_easy_getinfo(e, CURLINFO_OS_ERRNO, &a.os_errno);
    long request_size = 0;
    curl_easy_getinfo(e, CURLINFO_REQUEST_SIZE, &request_size);
    a.request_sent = request_size > 0;
    curl_easy_getinfo(e, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &a.expected_bytes);
    curl_easy_getinfo(e, CURLINFO_SIZE_DOWNLOAD_T, &a.received_bytes);
    a.curl_error = errbuf[0] ? trim(errbuf) : curl_easy_strerror(a.code);
    curl_easy_reset(e);  // drop the pointers to this frame (buffers, headers); connections stay cached
    return a;
  }

  std::string status_text(const Attempt& a) const {
    std::string reason = a.reason.empty() ? reason_for(a.status) : a.reason;
    return std::to_string(a.status) + (reason.empty() ? "" : " " + reason);
  }

  Verdict judge(const Attempt& a, const std::string& endpoint, const Json& body) const {
    Verdict v;
    // A transport failure has no status even when headers arrived (a drip ends in a timeout after 200).
    auto retry = [&](std::string message, std::string hint = {}) {
      v.what = Verdict::retry;
      v.error = Error::environment(std::move(message), std::move(hint));
      v.status = a.code == CURLE_OK ? a.status : 0;
      return v;
    };
    auto fail = [&](Error e) {
      v.what = Verdict::fail;
      v.error = std::move(e);
      return v;
    };
    if (a.code != CURLE_OK) {
      switch (a.code) {
        case CURLE_COULDNT_CONNECT:
          return retry("cannot connect to " + base + ": " +
                       (a.os_errno ? errno_text(a.os_errno) : a.curl_error),
                       "is the service running? check the base URL");
        case CURLE_COULDNT_RESOLVE_HOST:
        case CURLE_COULDNT_RESOLVE_PROXY:
          return retry("cannot resolve the host name of " + base, "check the base URL and the network");
        case CURLE_OPERATION_TIMEDOUT:
          if (!a.request_sent)
            return retry("cannot connect to " + base + " within " +
                         seconds_text(std::min(config.connect_timeout_sec, config.timeout_sec)));
          return retry(base + " did not answer within " + seconds_text(config.timeout_sec),
                       "a slow model may need a longer time limit");
        case CURLE_SEND_ERROR:
        case CURLE_RECV_ERROR:
          if (a.os_errno == ECONNRESET || a.os_errno == EPIPE || a.os_errno == 0)
            return retry("the connection to " + base + " was reset");
          return retry("lost the connection to " + base + ": " + errno_text(a.os_errno));
        case CURLE_GOT_NOTHING:
          return retry(base + " closed the connection without answering");
        case CURLE_PARTIAL_FILE:
          return retry(base + " sent a truncated answer (" + std::to_string(a.received_bytes) +
                       (a.expected_bytes >= 0 ? " of " + std::to_string(a.expected_bytes) : std::string()) +
                       " bytes)");
        case CURLE_HTTP2:
        case CURLE_HTTP2_STREAM:
          return retry("the HTTP/2 connection to " + base + " failed: " + a.curl_error);
        case CURLE_WRITE_ERROR:
          if (a.too_large)
            return fail(Error::environment(base + " sent an answer larger than " +
                                           std::to_string(k_max_answer_bytes >> 20) + " MB"));
          break;
        case CURLE_PEER_FAILED_VERIFICATION:
          return fail(Error::environment("the TLS certificate of " + base + " was not accepted: " + a.curl_error));
        case CURLE_SSL_CONNECT_ERROR:
          return fail(Error::environment("the TLS handshake with " + base + " failed: " + a.curl_error));
        case CURLE_URL_MALFORMAT:
        case CURLE_UNSUPPORTED_PROTOCOL:
          return fail(Error::invalid("the LLM base URL '" + config.base_url + "' is not usable: " + a.curl_error));
        default: break;
      }
      return fail(Error::environment("cannot talk to " + base + ": " + a.curl_error));
    }

    const std::string msg = server_message(a.body);
    const std::string said = msg.empty() ? "" : ": " + msg;
    if (a.status == 429 || a.status >= 500) {
      std::string hint = a.status == 429 ? "the service is rate limiting; wait a little and try again"
                                         : "the service has a problem; try again later";
      if (!msg.empty()) hint = "the server said: " + msg + "; " + hint;
      return retry(base + " answered " + status_text(a), hint);
    }
    const std::string model = body.value("model", "");
    switch (a.status) {
      case 401:
        if (config.api_key.empty())
          return fail(Error::environment(base + " requires an API key (401)",
                                         "set SKL_LLM_API_KEY or OPENAI_API_KEY, or the key in 'skl config'"));
        return fail(Error::environment("the API key was refused by " + base + " (401)" + said,
                                       "check SKL_LLM_API_KEY or OPENAI_API_KEY, or the key in 'skl config'"));
      case 403:
        return fail(Error::environment("access denied by " + base + " (403)" + said,
                                       "the key may lack access to this model or endpoint"));
      case 404: {
        bool about_model = server_error_code(a.body) == "model_not_found" || lower(msg).find("model") != std::string::npos;
        if (about_model)
          return fail(Error::environment("model '" + model + "' not found at " + base + " (404)",
                                         endpoint == k_embeddings ? "check the embedding model (SKL_EMBED_MODEL); " + base +
                                                                        "/models lists what the server offers"
                                                                  : "check the chat model (SKL_LLM_MODEL); " + base +
                                                                        "/models lists what the server offers"));
        return fail(Error::environment(base + " has no endpoint /" + endpoint + " (404)",
                                       "an OpenAI-compatible base URL usually ends in /v1, e.g. http://localhost:11434/v1"));
      }
      case 400:
        return fail(Error::environment(base + " rejected the request (400)" + (msg.empty() ? " Bad Request" : said)));
      default: break;
    }
    if (a.status < 200 || a.status >= 300)
      return fail(Error::environment(base + " answered " + status_text(a) + said));

    const std::string malformed = base + " sent a malformed answer: ";
    if (!a.content_type.empty() && a.content_type.find("json") == std::string::npos)
      return fail(Error::environment(malformed + "wrong content type '" + a.content_type + "'",
                                     "is the base URL that of the API (often ending in /v1), not of a web page?"));
    Json j = Json::parse(a.body, nullptr, false);
    if (j.is_discarded())
      return fail(Error::environment(malformed + "not JSON (it begins '" + snippet(a.body, 40) + "')"));
    if (!j.is_object()) return fail(Error::environment(malformed + "not a JSON object"));
    v.what = Verdict::success;
    v.answer = std::move(j);
    return v;
  }

  // Exponential backoff with "equal jitter": retry k waits min(max, base * 2^(k-1)) * U[0.5, 1),
  // at least Retry-After, never more than backoff_max_sec.
  double backoff_sec(int retry, curl_off_t retry_after_sec) {
    double d = std::min(config.backoff_max_sec, config.backoff_base_sec * std::pow(2.0, retry - 1));
    d *= std::uniform_real_distribution<double>(0.5, 1.0)(rng);
    if (retry_after_sec > 0) d = std::max(d, static_cast<double>(retry_after_sec));
    return std::min(d, config.backoff_max_sec);
  }

  // false when interrupted.
  static bool sleep_sec(double seconds) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point until =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (Clock::now() < until) {
      if (interrupted()) return false;
      Clock::duration left = until - Clock::now();
      std::this_thread::sleep_for(std::min<Clock::duration>(left, std::chrono::milliseconds(20)));
    }
    return !interrupted();
  }

  Result<Exchange> call_http(const std::string& endpoint, const Json& body) {
    const std::string url = base + "/" + endpoint;
    const std::string payload = body.dump();
    long first_status = -1;
    bool same_status = true;
    for (int attempt = 1;; ++attempt) {
      if (interrupted()) return interrupted_error();
      Attempt a = perform(url, payload);
      if (a.interrupted) return interrupted_error();
      Verdict v = judge(a, endpoint, body);
      if (v.what == Verdict::success) return Exchange{std::move(v.answer), a.latency_ms, attempt, base};
      if (v.what == Verdict::fail) return v.error;
      if (attempt == 1) first_status = v.status;
      else if (v.status != first_status) same_status = false;
      if (attempt >= config.max_attempts) {
        Error e = v.error;
        if (attempt > 1) {
          if (same_status && v.status != 0)
            e.message = base + " answered " + status_text(a) + " " + std::to_string(attempt) + " times; giving up";
          else
            e.message += " (after " + std::to_string(attempt) + " attempts)";
        }
        return e;
      }
      if (!sleep_sec(backoff_sec(attempt, a.retry_after_sec))) return interrupted_error();
    }
  }

  Result<Exchange> replay(const std::string& endpoint, const Json& body, const std::string& fingerprint) {
    auto start = std::chrono::steady_clock::now();
    auto it = by_fingerprint.find(fingerprint);
    if (it != by_fingerprint.end()) {
      size_t& n = served[fingerprint];
      const CassetteEntry& e = cassette[it->second[std::min(n, it->second.size() - 1)]];
      ++n;
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      return Exchange{e.response, ms, 1, config.cassette + ":" + std::to_string(e.line)};
    }
    return Error::environment(mismatch_message(endpoint, body),
                              "the prompt, model or settings changed since the cassette was recorded; re-record it by "
                              "running the session again with the 'record' provider against a real service");
  }

  std::string mismatch_message(const std::string& endpoint, const Json& body) const {
    const std::string ours = request_text(body);
    std::string m = "no answer recorded in " + config.cassette + " for this " + endpoint + " request (\"" +
                    snippet(ours) + "\")";
    // Closest: the most words shared with our last user message, then with the whole request.
    const auto our_words = word_set(ours), our_whole = word_set(body.dump());
    const CassetteEntry* best = nullptr;
    std::pair<double, double> best_score{-1, -1};
    for (const CassetteEntry& e : cassette) {
      if (e.endpoint != endpoint) continue;
      std::pair<double, double> score{jaccard(our_words, word_set(request_text(e.request))),
                                      jaccard(our_whole, word_set(e.request.dump()))};
      if (score > best_score) {
        best = &e;
        best_score = score;
      }
    }
    if (!best) return m + "; the cassette has no " + endpoint + " requests at all";
    m += "; the closest recorded one, line " + std::to_string(best->line) + ", asks \"" +
         snippet(request_text(best->request)) + "\"";
    auto diff = differences(body, best->request);
    if (!diff.empty()) m += " and differs in " + join(diff, ", ");
    return m;
  }

  Status append_to_cassette(const std::string& endpoint, const std::string& fingerprint, const Json& body,
                            const Exchange& x, const Usage& usage) {
    Json line = {{"format_version", k_cassette_format_version},
                 {"endpoint", endpoint},
                 {"fingerprint", fingerprint},
                 {"base_url", base},
                 {"request", body},
                 {"response", x.response},
                 {"usage", usage_json(usage)},
                 {"latency_ms", std::round(x.latency_ms * 10) / 10},
                 {"recorded", now_rfc3339()}};
    std::string text = line.dump() + "\n";  // one line, keys sorted (std::map-backed object)
    std::error_code ec;
    bool existed = std::filesystem::exists(config.cassette, ec);
    Fd fd(::open(config.cassette.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644));
    if (fd.get() < 0) return Error::environment("cannot open the cassette " + config.cassette + ": " + errno_text(errno));
    size_t done = 0;
    while (done < text.size()) {
      ssize_t w = ::write(fd.get(), text.data() + done, text.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) return Error::environment("cannot write the cassette " + config.cassette + ": " + errno_text(errno));
      done += static_cast<size_t>(w);
    }
    if (::fsync(fd.get()) != 0)
      return Error::environment("cannot write the cassette " + config.cassette + ": " + errno_text(errno));
    if (!existed) {  // a new file: make its directory entry durable too
      std::string dir = std::filesystem::path(config.cassette).parent_path().string();
      Fd dfd(::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
      if (dfd.get() >= 0) ::fsync(dfd.get());
    }
    return ok();
  }

  CallRecord record_for(const std::string& model, const Exchange& x, const Usage& usage,
                        const std::string& fingerprint) const {
    CallRecord c;
    c.provider = config.provider;
    c.base_url = config.provider == "replay" ? config.cassette : base;
    c.model = model;
    c.latency_ms = x.latency_ms;
    c.attempts = x.attempts;
    c.usage = usage;
    c.request_fingerprint = fingerprint;
    return c;
  }
};

LlmClient::LlmClient(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
LlmClient::LlmClient(LlmClient&&) noexcept = default;
LlmClient& LlmClient::operator=(LlmClient&&) noexcept = default;
LlmClient::~LlmClient() = default;

const LlmConfig& LlmClient::config() const { return m_impl->config; }

Result<LlmClient> LlmClient::create(const LlmConfig& config) {
  const std::string& p = config.provider;
  if (p != "openai" && p != "replay" && p != "record")
    return Error::invalid("unknown LLM provider '" + p + "' (expected openai, replay or record)");
  if (p != "replay" && config.base_url.rfind("http://", 0) != 0 && config.base_url.rfind("https://", 0) != 0)
    return Error::invalid("the LLM base URL '" + config.base_url + "' must start with http:// or https://");
  if ((p == "replay" || p == "record") && config.cassette.empty())
    return Error::invalid("the '" + p + "' provider needs a cassette file");
  if (!(config.connect_timeout_sec > 0) || !(config.timeout_sec > 0))
    return Error::invalid("LLM time limits must be positive");
  if (config.max_attempts < 1) return Error::invalid("LLM max_attempts must be at least 1");
  if (!(config.backoff_base_sec >= 0) || !(config.backoff_max_sec >= 0))
    return Error::invalid("LLM backoff times must not be negative");

  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->base = config.base_url;
  while (!impl->base.empty() && impl->base.back() == '/') impl->base.pop_back();
  std::uint64_t seed = config.jitter_seed != 0
                           ? config.jitter_seed
                           : static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  impl->rng.seed(seed);

  if (p == "replay" || p == "record") {
    SKL_TRY(impl->cassette, load_cassette(config.cassette, p == "replay"));
    for (size_t i = 0; i < impl->cassette.size(); ++i) impl->by_fingerprint[impl->cassette[i].fingerprint].push_back(i);
  }
  if (p != "replay") {
    static std::once_flag once;
    std::call_once(once, [] {
      if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) throw Fatal("curl_global_init failed");
    });
    impl->easy.reset(curl_easy_init());
    impl->multi.reset(curl_multi_init());
    if (!impl->easy || !impl->multi) throw Fatal("cannot create a libcurl handle");
  }
  return LlmClient(std::move(impl));
}

namespace {

// The request body as sent; invalid UTF-8 in a prompt is the caller's data, not a broken invariant.
Result<std::string> checked_dump(const Json& body) {
  try {
    return format::canonical(body);
  } catch (const Json::type_error&) {
    return Error::invalid("the request contains text that is not valid UTF-8");
  }
}

Result<std::vector<std::string>> parse_choices(const Json& r, const std::string& source) {
  const std::string malformed = source + " sent a malformed answer: ";
  auto it = r.find("choices");
  if (it == r.end() || !it->is_array() || it->empty()) {
    std::string err = r.contains("error") ? server_message(r.dump()) : "";
    if (!err.empty()) return Error::environment(source + " answered with an error: " + err);
    return Error::environment(malformed + "no choices");
  }
  std::vector<std::pair<long long, std::string>> texts;
  for (size_t i = 0; i < it->size(); ++i) {
    const Json& c = (*it)[i];
    const std::string at = "choice " + std::to_string(i);
    if (!c.is_object() || !c.contains("message") || !c.at("message").is_object())
      return Error::environment(malformed + at + " has no message");
    const Json& m = c.at("message");
    if (!m.contains("content") || !m.at("content").is_string())
      return Error::environment(malformed + at + " has no text content");
    long long index = c.contains("index") && c.at("index").is_number_integer() ? c.at("index").get<long long>()
                                                                             : static_cast<long long>(i);
    texts.emplace_back(index, m.at("content").get<std::string>());
  }
  std::stable_sort(texts.begin(), texts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& [i, t] : texts) out.push_back(std::move(t));
  return out;
}

Result<std::vector<std::vector<float>>> parse_embeddings(const Json& r, size_t expected, const std::string& source) {
  const std::string malformed = source + " sent a malformed answer: ";
  auto it = r.find("data");
  if (it == r.end() || !it->is_array()) {
    std::string err = r.contains("error") ? server_message(r.dump()) : "";
    if (!err.empty()) return Error::environment(source + " answered with an error: " + err);
    return Error::environment(malformed + "no embeddings");
  }
  if (it->size() != expected)
    return Error::environment(malformed + std::to_string(it->size()) + " embeddings for " + std::to_string(expected) +
                              " inputs");
  std::vector<std::vector<float>> out(expected);
  std::vector<bool> seen(expected, false);
  for (size_t i = 0; i < it->size(); ++i) {
    const Json& d = (*it)[i];
    const std::string at = "embedding " + std::to_string(i);
    if (!d.is_object() || !d.contains("embedding") || !d.at("embedding").is_array())
      return Error::environment(malformed + at + " has no vector");
    size_t index = i;
    if (d.contains("index")) {
      if (!d.at("index").is_number_unsigned() || d.at("index").get<size_t>() >= expected)
        return Error::environment(malformed + at + " has a bad index");
      index = d.at("index").get<size_t>();
    }
    if (seen[index]) return Error::environment(malformed + "two embeddings for input " + std::to_string(index));
    seen[index] = true;
    const Json& v = d.at("embedding");
    out[index].reserve(v.size());
    for (const Json& x : v) {
      if (!x.is_number()) return Error::environment(malformed + at + " holds a " + format::type_name(x));
      out[index].push_back(x.get<float>());
    }
    if (out[index].empty()) return Error::environment(malformed + at + " is empty");
    if (out[index].size() != out[0].size() && !out[0].empty())
      return Error::environment(malformed + "embeddings of different dimensions");
  }
  return out;
}

}  // namespace

Result<ChatResponse> LlmClient::chat(const ChatRequest& request) {
  Impl& impl = *m_impl;
  if (impl.config.model.empty())
    return Error::environment("no chat model is configured", "set SKL_LLM_MODEL or the model in 'skl config'");
  if (request.messages.empty()) return Error::invalid("a chat request needs at least one message");
  if (request.n < 1) return Error::invalid("a chat request must ask for at least one candidate");
  Json body = Json::object();
  body["model"] = impl.config.model;
  Json messages = Json::array();
  for (const ChatMessage& m : request.messages) messages.push_back({{"role", m.role}, {"content", m.content}});
  body["messages"] = std::move(messages);
  body["temperature"] = request.temperature;
  body["n"] = request.n;
  if (request.max_tokens > 0) body["max_tokens"] = request.max_tokens;

  SKL_TRY(std::string canonical_body, checked_dump(body));
  const std::string fingerprint = format::sha256_hex(std::string(k_chat) + "\n" + canonical_body);
  SKL_TRY(Impl::Exchange x, impl.call(k_chat, body, fingerprint));
  SKL_TRY(std::vector<std::string> choices, parse_choices(x.response, x.source));
  Usage usage = parse_usage(x.response);
  if (impl.config.provider == "record") SKL_TRY_STATUS(impl.append_to_cassette(k_chat, fingerprint, body, x, usage));
  return ChatResponse{std::move(choices), impl.record_for(impl.config.model, x, usage, fingerprint)};
}

Result<EmbeddingResponse> LlmClient::embed(const std::vector<std::string>& inputs) {
  Impl& impl = *m_impl;
  if (impl.config.embed_model.empty())
    return Error::environment("no embedding model is configured", "set SKL_EMBED_MODEL or the model in 'skl config'");
  if (inputs.empty()) {
    EmbeddingResponse r;
    r.call.provider = impl.config.provider;
    r.call.model = impl.config.embed_model;
    return r;
  }
  Json body = {{"model", impl.config.embed_model}, {"input", inputs}};
  SKL_TRY(std::string canonical_body, checked_dump(body));
  const std::string fingerprint = format::sha256_hex(std::string(k_embeddings) + "\n" + canonical_body);
  SKL_TRY(Impl::Exchange x, impl.call(k_embeddings, body, fingerprint));
  SKL_TRY(auto vectors, parse_embeddings(x.response, inputs.size(), x.source));
  Usage usage = parse_usage(x.response);
  if (impl.config.provider == "record")
    SKL_TRY_STATUS(impl.append_to_cassette(k_embeddings, fingerprint, body, x, usage));
  return EmbeddingResponse{std::move(vectors), impl.record_for(impl.config.embed_model, x, usage, fingerprint)};
}

}  // namespace skl::engine
