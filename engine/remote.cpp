#include "engine/remote.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/index.h"
#include "engine/lock.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace fs = std::filesystem;
namespace {

// ---- one transfer: callback state --------------------------------------------------------------

// What the libgit2 callbacks of one transfer share. Problems found inside a callback are kept
// here so the error names them instead of libgit2's generic text.
struct Session {
  const RemoteOptions& opts;
  std::string url;
  size_t received_objects = 0;
  bool agent_tried = false;
  size_t next_key = 0;
  std::string cert_problem, cert_hint;
  std::string auth_problem, auth_hint;
  std::vector<std::pair<std::string, std::string>> rejected;  // ref, status from the server
  std::vector<std::pair<std::string, git_oid>> pushing;        // remote ref, commit sent

  Session(const RemoteOptions& o, std::string u) : opts(o), url(std::move(u)) {}
};

int on_transfer(const git_indexer_progress* stats, void* payload) {
  auto* s = static_cast<Session*>(payload);
  s->received_objects = stats->received_objects;
  if (!s->opts.callbacks.on_transfer) return 0;
  try {
    s->opts.callbacks.on_transfer({stats->total_objects, stats->received_objects, stats->indexed_objects,
                                   stats->received_bytes});
  } catch (...) {
    return GIT_EUSER;
  }
  return 0;
}

int on_sideband(const char* text, int len, void* payload) {
  auto* s = static_cast<Session*>(payload);
  if (!s->opts.callbacks.on_server_message || len <= 0) return 0;
  try {
    s->opts.callbacks.on_server_message(std::string_view(text, static_cast<size_t>(len)));
  } catch (...) {
    return GIT_EUSER;
  }
  return 0;
}

int on_push_transfer(unsigned int current, unsigned int total, size_t bytes, void* payload) {
  auto* s = static_cast<Session*>(payload);
  if (!s->opts.callbacks.on_push_transfer) return 0;
  try {
    s->opts.callbacks.on_push_transfer({current, total, bytes});
  } catch (...) {
    return GIT_EUSER;
  }
  return 0;
}

// git_remote_push/upload return 0 even when the server refuses a ref (a pre-receive hook, a
// protected branch): this callback is the only place the refusal shows (LIBGIT2-NOTES.md).
int on_push_update_reference(const char* refname, const char* status, void* payload) {
  auto* s = static_cast<Session*>(payload);
  if (status) s->rejected.emplace_back(refname ? refname : "", status);
  return 0;
}

// The commits a push is about to send, as libgit2 resolved them: what the remote-tracking ref is
// set to afterwards even if the local branch moves meanwhile.
int on_push_negotiation(const git_push_update** updates, size_t len, void* payload) {
  auto* s = static_cast<Session*>(payload);
  for (size_t i = 0; i < len; ++i) s->pushing.emplace_back(updates[i]->dst_refname, updates[i]->dst);
  return 0;
}

bool file_exists(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

int on_credentials(git_credential** out, const char* url, const char* username_from_url, unsigned int allowed,
                   void* payload) {
  auto* s = static_cast<Session*>(payload);
  std::string user = username_from_url && *username_from_url ? username_from_url : s->opts.ssh.default_user;
  if (allowed & GIT_CREDENTIAL_SSH_KEY) {
    // Each call is a new attempt after the previous credential was refused: agent, then files.
    if (s->opts.ssh.use_agent && !s->agent_tried) {
      s->agent_tried = true;
      return git_credential_ssh_key_from_agent(out, user.c_str());
    }
    while (s->next_key < s->opts.ssh.key_files.size()) {
      const std::string& key = s->opts.ssh.key_files[s->next_key++];
      if (!file_exists(key)) continue;
      std::string pub = key + ".pub";
      return git_credential_ssh_key_new(out, user.c_str(), file_exists(pub) ? pub.c_str() : nullptr, key.c_str(),
                                        nullptr);
    }
    s->auth_problem = "the ssh server at '" + std::string(url) + "' accepted none of the keys tried for user '" +
                      user + "'";
    s->auth_hint = "load an ed25519 or ecdsa key into ssh-agent, or create ~/.ssh/id_ed25519 without a passphrase "
                   "(RSA keys do not work with this libssh2), and add its .pub to the server";
    return GIT_EAUTH;
  }
  if (allowed & GIT_CREDENTIAL_USERNAME) return git_credential_username_new(out, user.c_str());
  if (allowed & GIT_CREDENTIAL_USERPASS_PLAINTEXT) {
    s->auth_problem = "'" + std::string(url) + "' asks for a user name and password";
    s->auth_hint = "give them in the URL (https://USER:TOKEN@host/path) with 'skl remote add'";
    return GIT_EAUTH;
  }
  s->auth_problem = "'" + std::string(url) + "' asks for a kind of authentication skl does not support";
  s->auth_hint = "use an ssh key (ed25519 or ecdsa) or a token in an https URL";
  return GIT_EAUTH;
}

// ---- ssh host keys -----------------------------------------------------------------------------

std::string base64_decode(std::string_view in) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  int buf = 0, bits = 0;
  for (char c : in) {
    if (c == '=') break;
    int v = val(c);
    if (v < 0) return {};
    buf = (buf << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((buf >> bits) & 0xff));
    }
  }
  return out;
}

// The port of an ssh URL ("ssh://git@host:2222/x" → 2222), 22 otherwise (scp form included).
int ssh_port(const std::string& url) {
  auto scheme = url.find("://");
  if (scheme == std::string::npos) return 22;
  std::string rest = url.substr(scheme + 3);
  rest = rest.substr(0, rest.find('/'));
  if (auto at = rest.rfind('@'); at != std::string::npos) rest = rest.substr(at + 1);
  if (!rest.empty() && rest[0] == '[') {
    auto close = rest.find(']');
    if (close == std::string::npos) return 22;
    rest = rest.substr(close + 1);
  } else if (auto colon = rest.find(':'); colon != std::string::npos) {
    rest = rest.substr(colon);
  } else {
    return 22;
  }
  if (rest.size() < 2 || rest[0] != ':') return 22;
  int port = std::atoi(rest.c_str() + 1);
  return port > 0 ? port : 22;
}

// ssh's pattern syntax: '*' and '?' are wildcards, everything else (the '[' of "[host]:port"
// included) is literal; case-insensitive as host names are.
bool pattern_match(std::string_view pat, std::string_view text) {
  size_t p = 0, t = 0, star = std::string_view::npos, mark = 0;
  while (t < text.size()) {
    if (p < pat.size() && (pat[p] == '?' || std::tolower(static_cast<unsigned char>(pat[p])) ==
                                                std::tolower(static_cast<unsigned char>(text[t])))) {
      ++p;
      ++t;
    } else if (p < pat.size() && pat[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pat.size() && pat[p] == '*') ++p;
  return p == pat.size();
}

// Does one known_hosts host list ("host1,[host2]:2222,!bad*") name host:port?
bool hosts_match(const std::string& list, const std::string& host, int port) {
  std::string want = port == 22 ? host : "[" + host + "]:" + std::to_string(port);
  std::string want22 = "[" + host + "]:22";
  bool matched = false;
  std::stringstream ss(list);
  std::string pat;
  while (std::getline(ss, pat, ',')) {
    bool negated = !pat.empty() && pat[0] == '!';
    if (negated) pat = pat.substr(1);
    bool m = pattern_match(pat, want) || (port == 22 && pattern_match(pat, want22));
    if (m && negated) return false;
    if (m) matched = true;
  }
  return matched;
}

int on_certificate(git_cert* cert, int valid, const char* host_c, void* payload) {
  auto* s = static_cast<Session*>(payload);
  if (cert->cert_type != GIT_CERT_HOSTKEY_LIBSSH2) return valid ? 0 : GIT_PASSTHROUGH;  // TLS: libgit2 decides
  std::string host = host_c ? host_c : "";
  const auto* hk = reinterpret_cast<const git_cert_hostkey*>(cert);
  std::string file = s->opts.ssh.known_hosts.empty() ? "known_hosts" : s->opts.ssh.known_hosts;
  if (!(hk->type & GIT_CERT_SSH_RAW)) {
    s->cert_problem = "cannot check the host key of '" + host + "': libssh2 does not report the raw key";
    return GIT_ECERTIFICATE;
  }
  std::string key(hk->hostkey, hk->hostkey_len);
  int port = ssh_port(s->url);
  std::ifstream in(s->opts.ssh.known_hosts);
  std::string line;
  bool host_known = false;
  while (in && std::getline(in, line)) {
    std::istringstream ls(line);
    std::string first, hosts, type, b64;
    if (!(ls >> first) || first[0] == '#') continue;
    bool revoked = false;
    if (first[0] == '@') {
      if (first == "@cert-authority") continue;  // certificates are not supported: skip the line
      revoked = first == "@revoked";
      if (!(ls >> hosts)) continue;
    } else {
      hosts = first;
    }
    if (!(ls >> type >> b64)) continue;
    if (hosts.rfind("|1|", 0) == 0) continue;  // hashed entries are not read (documented limitation)
    if (!hosts_match(hosts, host, port)) continue;
    bool same = base64_decode(b64) == key;
    if (revoked && same) {
      s->cert_problem = "the host key of '" + host + "' is marked @revoked in " + file;
      return GIT_ECERTIFICATE;
    }
    if (revoked) continue;
    host_known = true;
    if (same) return 0;
  }
  if (host_known) {
    s->cert_problem = "the host key of '" + host + "' does not match the one in " + file;
    s->cert_hint = "someone may be intercepting the connection; if the server's key changed, fix " + file;
  } else {
    s->cert_problem = "the host key of '" + host + "' is not in " + file + " (hashed entries are not read)";
    s->cert_hint = "connect once with 'ssh -o HashKnownHosts=no " + host + "' to check and record its key";
  }
  return GIT_ECERTIFICATE;
}

git_remote_callbacks make_callbacks(Session& s) {
  git_remote_callbacks cb = GIT_REMOTE_CALLBACKS_INIT;
  cb.payload = &s;
  cb.transfer_progress = on_transfer;
  cb.sideband_progress = on_sideband;
  cb.push_transfer_progress = on_push_transfer;
  cb.push_update_reference = on_push_update_reference;
  cb.push_negotiation = on_push_negotiation;
  cb.credentials = on_credentials;
  cb.certificate_check = on_certificate;
  return cb;
}

git_proxy_options make_proxy() {
  git_proxy_options p = GIT_PROXY_OPTIONS_INIT;
  p.type = GIT_PROXY_AUTO;  // http.proxy and http_proxy as git does
  return p;
}

// A failed transfer call as an Error: the problem a callback found, else libgit2's message.
// Must be called right after the failing call (the libgit2 message is read at once).
Error transfer_error(int rc, const Session& s, const std::string& what) {
  std::string msg = git::last_error_message();
  if (!s.cert_problem.empty()) return Error::environment(s.cert_problem, s.cert_hint);
  if (!s.auth_problem.empty()) return Error::environment(s.auth_problem, s.auth_hint);
  if (rc == GIT_EAUTH)
    return Error::environment(what + ": authentication failed: " + msg, "check the user name and key for '" + s.url + "'");
  if (rc == GIT_ECERTIFICATE)
    return Error::environment(what + ": " + msg, "check the server's certificate or host key");
  return Error::environment(what + ": " + msg, "check the URL and that the server is running and reachable");
}

// A URL without a scheme that is not host:path is a local path. libgit2 reports a missing one as
// "unsupported URL protocol"; say what is wrong instead.
Status check_local_url(const std::string& url, const std::string& what) {
  if (url.find("://") != std::string::npos) return ok();
  auto colon = url.find(':');
  auto slash = url.find('/');
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash)) return ok();  // host:path
  std::error_code ec;
  if (!fs::is_directory(url, ec))
    return Error::environment(what + ": '" + url + "' does not exist or is not a directory",
                              "check the path, or give a URL (file://, git://, http(s)://, ssh://)");
  return ok();
}

// ---- remotes and refspecs ----------------------------------------------------------------------

Status check_remote_name(const std::string& name) {
  int valid = 0;
  if (name.empty() || git_remote_name_is_valid(&valid, name.c_str()) < 0 || !valid)
    return Error::invalid("'" + name + "' is not a valid remote name", "use letters, digits, '-', '_' and '.'");
  return ok();
}

Result<git::Remote> lookup_remote(RepoImpl& r, const std::string& name) {
  SKL_TRY_STATUS(check_remote_name(name));
  git_remote* raw = nullptr;
  int rc = git_remote_lookup(&raw, r.raw(), name.c_str());
  if (rc == GIT_ENOTFOUND)
    return Error::not_found("no remote named '" + name + "'",
                            "run 'skl remote list' to see the remotes, or add one with 'skl remote add " + name + " URL'");
  if (rc < 0) return git::error_from(rc, ErrorKind::invalid, "cannot read remote '" + name + "'");
  return git::Remote(raw);
}

std::string remote_url(git_remote* remote, bool pushing) {
  const char* u = pushing ? git_remote_pushurl(remote) : nullptr;
  if (!u) u = git_remote_url(remote);
  return u ? u : "";
}

// The local ref a fetch refspec of `remote` maps the remote's `ref` to ("refs/heads/main" →
// "refs/remotes/origin/main"), if any.
std::optional<std::string> tracking_ref(git_remote* remote, const std::string& ref) {
  size_t n = git_remote_refspec_count(remote);
  for (size_t i = 0; i < n; ++i) {
    const git_refspec* spec = git_remote_get_refspec(remote, i);
    if (git_refspec_direction(spec) != GIT_DIRECTION_FETCH || !git_refspec_src_matches(spec, ref.c_str())) continue;
    git_buf buf = GIT_BUF_INIT;
    if (git_refspec_transform(&buf, spec, ref.c_str()) < 0) {
      git_buf_dispose(&buf);
      continue;
    }
    std::string out(buf.ptr, buf.size);
    git_buf_dispose(&buf);
    return out;
  }
  return std::nullopt;
}

std::optional<std::string> config_string(RepoImpl& r, const std::string& key) {
  git_config* raw = nullptr;
  if (git_repository_config_snapshot(&raw, r.raw()) < 0) return std::nullopt;
  git::Config cfg(raw);
  const char* v = nullptr;
  if (git_config_get_string(&v, cfg.get(), key.c_str()) < 0 || !v) return std::nullopt;
  return std::string(v);
}

Status set_config(RepoImpl& r, const std::string& key, const std::string& value) {
  git_config* raw = nullptr;
  git::check(git_repository_config(&raw, r.raw()), "opening the repository config");
  git::Config cfg(raw);
  int rc = git_config_set_string(cfg.get(), key.c_str(), value.c_str());
  if (rc < 0) return git::error_from(rc, ErrorKind::environment, "cannot set " + key);
  return ok();
}

std::string short_branch(const std::string& ref) {
  return ref.rfind("refs/heads/", 0) == 0 ? ref.substr(11) : ref;
}

std::string hex_or_empty(const std::optional<git_oid>& id) { return id ? git::hex(*id) : ""; }

// The test results of `skl test --record` (engine/testing.cpp), and where a fetch keeps a remote's:
// git's convention for remote notes, outside refs/remotes/ so no branch refspec maps it.
constexpr const char* k_notes_ref = "refs/notes/skl-tests";
std::string notes_tracking_ref(const std::string& remote) { return "refs/notes/remotes/" + remote + "/skl-tests"; }

// Is `a` `b` or a descendant of it? False when either commit is missing here.
bool contains_commit(git_repository* repo, const git_oid& a, const git_oid& b) {
  return git_oid_equal(&a, &b) || git_graph_descendant_of(repo, &a, &b) == 1;
}

// Connected to a remote for one transfer; disconnects when it goes out of scope.
struct Connection {
  git_remote* remote;
  ~Connection() { git_remote_disconnect(remote); }
};

struct RemoteHead {
  std::string name;
  git_oid id;
};

std::vector<RemoteHead> list_heads(git_remote* remote) {
  const git_remote_head** heads = nullptr;
  size_t n = 0;
  std::vector<RemoteHead> out;
  if (git_remote_ls(&heads, &n, remote) < 0) return out;
  for (size_t i = 0; i < n; ++i) out.push_back({heads[i]->name, heads[i]->oid});
  return out;
}

// Removes a directory clone() made (or empties one that was there, empty, before).
void remove_clone_dir(const fs::path& dir, bool existed) {
  std::error_code ec;
  if (!existed) {
    fs::remove_all(dir, ec);
    return;
  }
  for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove_all(e.path(), ec);
}

}  // namespace

// ---- remotes ----------------------------------------------------------------------------------

Result<std::vector<RemoteInfo>> list_remotes(Repo& repo) {
  RepoImpl& r = repo.impl();
  git_strarray names{};
  int rc = git_remote_list(&names, r.raw());
  if (rc < 0) return git::error_from(rc, ErrorKind::environment, "cannot list the remotes");
  std::vector<RemoteInfo> out;
  for (size_t i = 0; i < names.count; ++i) {
    git_remote* raw = nullptr;
    if (git_remote_lookup(&raw, r.raw(), names.strings[i]) < 0) continue;
    git::Remote rem(raw);
    const char* push = git_remote_pushurl(rem.get());
    out.push_back({names.strings[i], remote_url(rem.get(), false), push ? push : ""});
  }
  git_strarray_dispose(&names);
  std::sort(out.begin(), out.end(), [](const RemoteInfo& a, const RemoteInfo& b) { return a.name < b.name; });
  return out;
}

Result<RemoteInfo> add_remote(Repo& repo, const std::string& name, const std::string& url) {
  SKL_TRY_STATUS(check_remote_name(name));
  if (url.empty()) return Error::invalid("the URL of remote '" + name + "' is empty");
  RepoImpl& r = repo.impl();
  WriterLock lock;  // the config is shared with other writers
  SKL_TRY_STATUS(lock.acquire(r.skl_dir + "lock", r.ctx.lock_timeout_ms));
  git_remote* raw = nullptr;
  int rc = git_remote_create(&raw, r.raw(), name.c_str(), url.c_str());
  if (rc == GIT_EEXISTS)
    return Error::invalid("remote '" + name + "' already exists",
                          "see it with 'skl remote list', or remove it first with 'skl remote remove " + name + "'");
  if (rc == GIT_EINVALIDSPEC) return git::error_from(rc, ErrorKind::invalid, "cannot add remote '" + name + "'");
  if (rc < 0) return git::error_from(rc, ErrorKind::environment, "cannot add remote '" + name + "'");
  git::Remote rem(raw);
  return RemoteInfo{name, url, ""};
}

Status remove_remote(Repo& repo, const std::string& name) {
  RepoImpl& r = repo.impl();
  { SKL_TRY(git::Remote rem, lookup_remote(r, name)); }
  return r.write_op("remote", "remove remote " + name, [&](Writer& w) -> Status {
    std::string prefix = "refs/remotes/" + name + "/";
    for (const auto& [ref, hex] : r.read_view().refs)
      if (ref.rfind(prefix, 0) == 0) SKL_TRY_STATUS(w.set_ref(ref, std::nullopt, git::parse_oid(hex), "skl remote remove " + name));
    // The config section, branch upstreams naming it and what is left under refs/remotes/NAME/
    // (the symbolic HEAD).
    int rc = git_remote_delete(r.raw(), name.c_str());
    if (rc < 0) return git::error_from(rc, ErrorKind::environment, "cannot remove remote '" + name + "'");
    return ok();
  });
}

Result<std::string> default_remote(Repo& repo) {
  RepoImpl& r = repo.impl();
  std::string name = "origin";
  if (auto b = r.head_branch_ref())
    if (auto up = config_string(r, "branch." + short_branch(*b) + ".remote")) name = *up;
  git_remote* raw = nullptr;
  int rc = git_remote_lookup(&raw, r.raw(), name.c_str());
  git_remote_free(raw);
  if (rc == 0) return name;
  auto all = list_remotes(repo);
  if (all && all->empty())
    return Error::not_found("no remote named '" + name + "' (this repository has no remotes)",
                            "add one with 'skl remote add " + name + " URL'");
  return Error::not_found("no remote named '" + name + "'",
                          "name one (see 'skl remote list'), or add it with 'skl remote add " + name + " URL'");
}

std::string default_clone_dir(const std::string& url) {
  std::string s = url;
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  if (s.size() > 5 && s.compare(s.size() - 5, 5, "/.git") == 0) s.resize(s.size() - 5);
  auto cut = s.find_last_of("/:");
  std::string base = cut == std::string::npos ? s : s.substr(cut + 1);
  if (base.size() > 4 && base.compare(base.size() - 4, 4, ".git") == 0) base.resize(base.size() - 4);
  if (base == "." || base == "..") return "";
  return base;
}

// ---- downloads (fetch, pull, clone) -----------------------------------------------------------

namespace {

struct Downloaded {
  std::string url;
  std::vector<std::pair<std::string, RemoteHead>> mapped;  // local tracking ref → remote head
  std::optional<git_oid> notes;                            // the remote's refs/notes/skl-tests
  size_t objects = 0;
};

// Network part of a fetch, outside the writer lock: objects only, no ref moves. The remote's test
// results come along when it has them; with branches false only they do (clone, whose git_clone
// fetched the branches already), and nothing is downloaded when it has none.
Result<Downloaded> download(git_remote* remote, const std::string& name, const RemoteOptions& options,
                            bool branches = true) {
  Downloaded d;
  d.url = remote_url(remote, false);
  SKL_TRY_STATUS(check_local_url(d.url, "cannot fetch from '" + name + "' (" + d.url + ")"));
  Session s(options, d.url);
  git_remote_callbacks cb = make_callbacks(s);
  git_proxy_options proxy = make_proxy();
  int rc = git_remote_connect(remote, GIT_DIRECTION_FETCH, &cb, &proxy, nullptr);
  if (rc < 0) return transfer_error(rc, s, "cannot fetch from '" + name + "' (" + d.url + ")");
  Connection conn{remote};
  const std::string notes_local = notes_tracking_ref(name);
  for (const auto& h : list_heads(remote)) {
    auto local = branches ? tracking_ref(remote, h.name) : std::nullopt;
    if (local && *local != notes_local) d.mapped.push_back({*local, h});
    if (h.name == k_notes_ref) {
      d.notes = h.id;
      d.mapped.push_back({notes_local, h});
    }
  }
  if (!branches && !d.notes) return d;
  // The configured refspecs do not name the notes; passing any replaces them for this download,
  // so they are passed along (an empty list = the configured ones).
  std::vector<std::string> specs;
  if (d.notes) {
    if (branches) {
      git_strarray configured{};
      git::check(git_remote_get_fetch_refspecs(&configured, remote), "reading the fetch refspecs");
      for (size_t i = 0; i < configured.count; ++i) specs.emplace_back(configured.strings[i]);
      git_strarray_dispose(&configured);
    }
    specs.push_back(std::string(k_notes_ref) + ":" + notes_local);
  }
  std::vector<char*> spec_ptrs;
  for (auto& spec : specs) spec_ptrs.push_back(spec.data());
  git_strarray arr{spec_ptrs.data(), spec_ptrs.size()};
  git_fetch_options fo = GIT_FETCH_OPTIONS_INIT;
  fo.callbacks = cb;
  fo.proxy_opts = proxy;
  fo.update_fetchhead = 0;
  fo.download_tags = GIT_REMOTE_DOWNLOAD_TAGS_NONE;
  rc = git_remote_download(remote, specs.empty() ? nullptr : &arr, &fo);
  if (rc < 0) return transfer_error(rc, s, "cannot fetch from '" + name + "' (" + d.url + ")");
  d.objects = s.received_objects;
  return d;
}

// The history a fetch would record, checked before any ref moves: no commit reachable from a
// fetched branch (and not already reachable from a ref here) may hold a tree with an unsafe path
// (tree_check.h), or nothing is recorded. The test results (notes) are never checked out.
Status check_fetched_history(RepoImpl& r, const std::string& name, const Downloaded& d) {
  std::vector<std::pair<std::string, git_oid>> tips;
  for (const auto& [local, head] : d.mapped)
    if (local != notes_tracking_ref(name)) tips.emplace_back(head.name, head.id);
  std::vector<git_oid> hide;
  for (const auto& [ref, hex] : r.read_view().refs) hide.push_back(*git::parse_oid(hex));
  auto bad = find_unsafe_commit(r.raw(), r.trees(), tips, hide);
  if (!bad) return ok();
  return Error::invalid("refusing to fetch from '" + name + "': " +
                            unsafe_path_message(bad->commit, bad->first, "on its branch '" + short_branch(bad->ref) + "'"),
                        "nothing was fetched: skl records no history with such a tree (docs/SECURITY.md); ask whoever "
                        "pushed it to remove the path");
}

// Moves refs/notes/skl-tests to the remote's test results `theirs` (already downloaded) when
// that is a fast-forward or it does not exist here; when the two diverged both are kept and a
// warning says how to combine them. The move is returned.
Result<std::optional<RefUpdate>> follow_notes(RepoImpl& r, Writer& w, const std::string& name, const git_oid& theirs,
                                              const std::string& log_message) {
  auto ours = r.ref_target(k_notes_ref);
  if (ours && contains_commit(r.raw(), *ours, theirs)) return std::optional<RefUpdate>{};  // same, or ahead here
  if (ours && !contains_commit(r.raw(), theirs, *ours)) {
    r.warn("the test results of '" + name + "' have diverged from the ones here; " + k_notes_ref + " was left as it is",
           "theirs are in " + notes_tracking_ref(name) + "; combine them with 'git notes --ref skl-tests merge -s ours " +
               notes_tracking_ref(name) + "', then 'skl push " + name + "'");
    return std::optional<RefUpdate>{};
  }
  SKL_TRY_STATUS(w.set_ref(k_notes_ref, theirs, ours, log_message));
  return std::optional<RefUpdate>{RefUpdate{k_notes_ref, k_notes_ref, hex_or_empty(ours), git::hex(theirs)}};
}

}  // namespace

// ---- clone ------------------------------------------------------------------------------------

Result<CloneResult> clone(const std::string& url, const std::string& dir_in, const OpContext& ctx,
                          const RemoteOptions& options) {
  git::ensure_initialised();
  std::string dir_name = dir_in.empty() ? default_clone_dir(url) : dir_in;
  if (dir_name.empty())
    return Error::invalid("cannot tell a directory name from '" + url + "'", "give one: 'skl clone " + url + " DIR'");
  std::error_code ec;
  fs::path dir = fs::absolute(dir_name, ec).lexically_normal();
  if (!dir.has_filename()) dir = dir.parent_path();  // "x/" normalises to "x/" with no file name
  bool existed = fs::exists(dir, ec);
  if (existed && (!fs::is_directory(dir, ec) || !fs::is_empty(dir, ec)))
    return Error::invalid("destination path '" + dir_name + "' already exists and is not an empty directory",
                          "choose another directory: 'skl clone " + url + " DIR'");

  SKL_TRY_STATUS(check_local_url(url, "cannot clone '" + url + "'"));
  Session s(options, url);
  git_clone_options opts = GIT_CLONE_OPTIONS_INIT;
  opts.fetch_opts.callbacks = make_callbacks(s);
  opts.fetch_opts.proxy_opts = make_proxy();
  // No checkout by libgit2: the history is checked first, and the files are written by
  // sync_workdir, which never follows a link (below).
  opts.checkout_opts.checkout_strategy = GIT_CHECKOUT_NONE;
  git_repository* raw = nullptr;
  int rc = git_clone(&raw, url.c_str(), dir.c_str(), &opts);
  if (rc < 0) {
    Error e = transfer_error(rc, s, "cannot clone '" + url + "'");
    remove_clone_dir(dir, existed);
    return e;
  }
  git::Repository cloned(raw);

  // A skl repository has skl.json at HEAD; anything else is refused and leaves nothing behind.
  std::optional<std::string> problem;
  git_oid head;
  if (git_reference_name_to_id(&head, cloned.get(), "HEAD") < 0) {
    problem = "'" + url + "' is an empty repository, not a skl repository";
  } else {
    git::Commit c = git::lookup_commit(cloned.get(), head);
    git::Tree t = git::commit_tree(c.get());
    if (!git::blob_id_at(t.get(), format::k_config_path))
      problem = "'" + url + "' is a git repository but not a skl repository (no skl.json at HEAD)";
  }
  if (problem) {
    cloned.reset();
    remove_clone_dir(dir, existed);
    return Error::invalid(*problem, "clone it with plain 'git clone', or start a skill repository with 'skl init'");
  }
  // Every branch the clone made, with all its history, as a fetch checks it.
  {
    std::vector<std::pair<std::string, git_oid>> tips;
    git_reference_iterator* raw_it = nullptr;
    git::check(git_reference_iterator_new(&raw_it, cloned.get()), "listing refs");
    git::ReferenceIterator it(raw_it);
    git_reference* raw_ref = nullptr;
    while (git_reference_next(&raw_ref, it.get()) == 0) {
      git::Reference ref(raw_ref);
      if (git_reference_type(ref.get()) != GIT_REFERENCE_DIRECT) continue;
      std::string ref_name = git_reference_name(ref.get());
      if (ref_name.rfind("refs/remotes/origin/", 0) == 0) ref_name = "refs/heads/" + ref_name.substr(20);
      tips.emplace_back(ref_name, *git_reference_target(ref.get()));
    }
    TreeChecker checker(cloned.get());
    if (auto bad = find_unsafe_commit(cloned.get(), checker, tips, {})) {
      std::string what = unsafe_path_message(bad->commit, bad->first, "on its branch '" + short_branch(bad->ref) + "'");
      cloned.reset();
      remove_clone_dir(dir, existed);
      return Error::invalid("refusing to clone '" + url + "': " + what,
                            "nothing was cloned: skl checks out no tree with such a path (docs/SECURITY.md); ask whoever "
                            "pushed it to remove the path");
    }
  }
  cloned.reset();

  auto repo = Repo::open(dir.string(), ctx);
  if (!repo) {
    remove_clone_dir(dir, existed);
    return repo.error();
  }
  RepoImpl& r = repo->impl();
  CloneResult result;
  result.dir = r.workdir;
  result.url = url;
  result.objects = s.received_objects;
  result.head = git::hex(*r.head_commit());
  if (auto b = r.head_branch_ref()) result.branch = short_branch(*b);
  // git_clone fetched the branches only; the test results need a second, small fetch. A clone
  // without them is still a good clone.
  std::optional<git_oid> notes;
  {
    auto got = [&]() -> Result<Downloaded> {
      SKL_TRY(git::Remote origin, lookup_remote(r, "origin"));
      return download(origin.get(), "origin", options, /*branches=*/false);
    }();
    if (got) notes = got->notes;
    else r.warn("the test results (" + std::string(k_notes_ref) + ") were not copied: " + got.error().message,
                "fetch them with 'skl fetch origin'");
  }
  {
    WriterLock lock;
    SKL_TRY_STATUS(lock.acquire(r.skl_dir + "lock", r.ctx.lock_timeout_ms));
    if (notes) {
      // Part of the first operation below, as the branches git_clone made are.
      Writer w(r, result.branch.empty() ? "" : "refs/heads/" + result.branch, r.head_commit());
      SKL_TRY_STATUS(w.set_ref(notes_tracking_ref("origin"), *notes, std::nullopt, "skl clone " + url));
      SKL_TRY_STATUS(follow_notes(r, w, "origin", *notes, "skl clone " + url + ": test results"));
      result.notes = git::hex(*notes);
    }
    // The first operation: undo stops here, and later operations compare against this view.
    SKL_TRY_STATUS(r.record_op("clone", "clone " + url, View{}, r.read_view(), ""));
    // The files, written from nothing (git_clone checked nothing out).
    git::Commit c = git::lookup_commit(r.raw(), *r.head_commit());
    r.sync_workdir(std::nullopt, *git_commit_tree_id(c.get()));
  }
  try {
    r.updated_index();
  } catch (const Fatal& e) {
    r.warn(std::string("the index could not be built: ") + e.what(), "run 'skl index rebuild'");
  }
  result.warnings = repo->take_warnings();
  return result;
}

// ---- fetch and pull ---------------------------------------------------------------------------

Result<FetchResult> fetch(Repo& repo, const std::string& remote_in, const RemoteOptions& options) {
  RepoImpl& r = repo.impl();
  std::string name = remote_in;
  if (name.empty()) {
    SKL_TRY(name, default_remote(repo));
  }
  SKL_TRY(git::Remote remote, lookup_remote(r, name));
  SKL_TRY(Downloaded d, download(remote.get(), name, options));
  FetchResult result;
  result.remote = name;
  result.url = d.url;
  result.objects = d.objects;
  SKL_TRY_STATUS(r.write_op("fetch", "fetch " + name, [&](Writer& w) -> Status {
    SKL_TRY_STATUS(check_fetched_history(r, name, d));
    for (const auto& [local, head] : d.mapped) {
      auto current = r.ref_target(local);
      if (current && git_oid_equal(&*current, &head.id)) continue;
      SKL_TRY_STATUS(w.set_ref(local, head.id, current, "skl fetch " + name));
      result.updated.push_back({local, head.name, hex_or_empty(current), git::hex(head.id)});
    }
    if (d.notes) {
      SKL_TRY(result.notes, follow_notes(r, w, name, *d.notes, "skl fetch " + name + ": test results"));
    }
    return ok();
  }));
  std::sort(result.updated.begin(), result.updated.end(), [](const RefUpdate& a, const RefUpdate& b) { return a.ref < b.ref; });
  return result;
}

Result<PullResult> pull(Repo& repo, const std::string& remote_in, const std::string& branch_in,
                        const std::string& message, const RemoteOptions& options) {
  RepoImpl& r = repo.impl();
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is in progress", "finish it with 'skl merge --continue' or 'skl merge --abort' first");
  SKL_TRY(std::string current, r.head_branch_ref());
  std::string cur = short_branch(current);
  std::string name = remote_in;
  if (name.empty()) {
    SKL_TRY(name, default_remote(repo));
  }
  // Which branch of the remote: the one named, else the upstream when it is on this remote,
  // else the same name as here.
  std::string remote_branch = branch_in.empty() ? "refs/heads/" + cur
                                                : (branch_in.rfind("refs/", 0) == 0 ? branch_in : "refs/heads/" + branch_in);
  if (branch_in.empty() && config_string(r, "branch." + cur + ".remote") == name)
    if (auto up = config_string(r, "branch." + cur + ".merge")) remote_branch = *up;

  PullResult result;
  SKL_TRY(result.fetch, fetch(repo, name, options));
  SKL_TRY(git::Remote remote, lookup_remote(r, name));
  auto local = tracking_ref(remote.get(), remote_branch);
  if (!local)
    return Error::invalid("remote '" + name + "' does not fetch '" + remote_branch + "' into a remote-tracking branch",
                          "check its fetch refspec with 'git config --get-all remote." + name + ".fetch'");
  if (!r.ref_target(*local))
    return Error::not_found("remote '" + name + "' has no branch '" + short_branch(remote_branch) + "'",
                            "push it with 'skl push " + name + "', or name another: 'skl pull " + name + " BRANCH'");
  result.merged_ref = *local;
  // Merge by the short name ("origin/main") so the commit subject reads as git's does, unless a
  // local branch of that name would make it ambiguous.
  std::string rev = local->rfind("refs/remotes/", 0) == 0 ? local->substr(13) : *local;
  if (r.ref_target("refs/heads/" + rev) || r.ref_target("refs/tags/" + rev)) rev = *local;
  SKL_TRY(result.merge, merge(repo, rev, message, false));
  return result;
}

// ---- push -------------------------------------------------------------------------------------

Result<PushResult> push(Repo& repo, const std::string& remote_in, const std::string& branch_in, bool set_upstream,
                        const RemoteOptions& options) {
  RepoImpl& r = repo.impl();
  std::string name = remote_in;
  if (name.empty()) {
    SKL_TRY(name, default_remote(repo));
  }
  std::string branch = branch_in;
  if (branch.empty()) {
    SKL_TRY(std::string ref, r.head_branch_ref());
    branch = short_branch(ref);
  }
  if (branch.rfind("refs/heads/", 0) == 0) branch = short_branch(branch);
  SKL_TRY_STATUS(check_branch_name(branch));
  std::string local_ref = "refs/heads/" + branch;
  auto local = r.ref_target(local_ref);
  if (!local) return Error::not_found("no branch named '" + branch + "'", "run 'skl branch' to list the branches");
  SKL_TRY(git::Remote remote, lookup_remote(r, name));

  PushResult result;
  result.remote = name;
  result.url = remote_url(remote.get(), true);
  result.branch = branch;
  result.remote_ref = local_ref;
  result.after = git::hex(*local);
  std::string what = "cannot push to '" + name + "' (" + result.url + ")";
  SKL_TRY_STATUS(check_local_url(result.url, what));

  Session s(options, result.url);
  git_remote_callbacks cb = make_callbacks(s);
  git_proxy_options proxy = make_proxy();
  int rc = git_remote_connect(remote.get(), GIT_DIRECTION_PUSH, &cb, &proxy, nullptr);
  if (rc < 0) return transfer_error(rc, s, what);
  auto notes = r.ref_target(k_notes_ref);
  bool push_notes = false;
  std::optional<Session> retry;  // a second push, on its own connection (below)
  {
    Connection conn{remote.get()};
    std::optional<git_oid> theirs, their_notes;
    for (const auto& h : list_heads(remote.get())) {
      if (h.name == local_ref) theirs = h.id;
      if (h.name == k_notes_ref) their_notes = h.id;
    }
    result.before = hex_or_empty(theirs);
    auto non_ff = [&] {
      return Error::conflict("cannot push '" + branch + "' to '" + name + "': the remote branch has commits that are not here",
                             "run 'skl pull " + name + "' first, then push again");
    };
    result.up_to_date = theirs && git_oid_equal(&*theirs, &*local);
    // Refused here, before anything is sent, when the remote's tip is not in our history
    // (libgit2 would refuse too; this gives the hint).
    if (!result.up_to_date && theirs && !contains_commit(r.raw(), *local, *theirs)) return non_ff();

    // The test results go along only as a fast-forward; the branch does not wait for them.
    if (notes) {
      result.notes = PushResult::Notes{hex_or_empty(their_notes), hex_or_empty(their_notes), false};
      push_notes = !their_notes || (!git_oid_equal(&*their_notes, &*notes) && contains_commit(r.raw(), *notes, *their_notes));
      if (!push_notes && their_notes && !contains_commit(r.raw(), *their_notes, *notes)) {
        git_odb* odb_raw = nullptr;
        git::check(git_repository_odb(&odb_raw, r.raw()), "opening the object database");
        git::Odb odb(odb_raw);
        bool known = git_odb_exists(odb.get(), &*their_notes);  // fetched before: diverged, not just newer
        r.warn("the test results were not pushed: " + std::string(k_notes_ref) + " on '" + name + "' " +
                   (known ? "has diverged from the one here" : "has results that are not here"),
               known ? "run 'skl fetch " + name + "', combine them with 'git notes --ref skl-tests merge -s ours " +
                           notes_tracking_ref(name) + "', then push again"
                     : "run 'skl fetch " + name + "' (it says how to combine them if they diverged), then push again");
      }
    }

    // One push of `specs` on the connection `sess` made; a refused ref is not an error here.
    auto upload = [&](Session& sess, const git_remote_callbacks& callbacks, std::vector<std::string> specs) -> Status {
      // libgit2's local transport takes a ref name only, not a commit id, as the source.
      std::vector<char*> spec_ptrs;
      for (auto& spec : specs) spec_ptrs.push_back(spec.data());
      git_strarray arr{spec_ptrs.data(), spec_ptrs.size()};
      git_push_options po = GIT_PUSH_OPTIONS_INIT;
      po.callbacks = callbacks;
      po.proxy_opts = proxy;
      int urc = git_remote_upload(remote.get(), &arr, &po);
      if (urc < 0 && sess.rejected.empty()) {
        if (urc == GIT_ENONFASTFORWARD) return non_ff();
        return transfer_error(urc, sess, what);
      }
      return ok();
    };
    std::vector<std::string> specs;
    if (!result.up_to_date) specs.push_back(local_ref + ":" + local_ref);
    if (push_notes) specs.push_back(std::string(k_notes_ref) + ":" + k_notes_ref);
    Session* done = &s;
    std::string notes_refusal;
    if (!specs.empty()) {
      SKL_TRY_STATUS(upload(s, cb, specs));
      for (const auto& [ref, status] : s.rejected)
        if (ref == k_notes_ref) notes_refusal = status;
      bool branch_refused = std::any_of(s.rejected.begin(), s.rejected.end(), [&](const auto& x) { return x.first == local_ref; });
      if (branch_refused && push_notes) {
        // A pre-receive hook declines every ref of a push when it refuses one: the branch is sent
        // again on its own, so a server that does not take the notes does not stop it.
        if (notes_refusal.empty()) notes_refusal = "not accepted with the branch";
        push_notes = false;
        git_remote_disconnect(remote.get());
        retry.emplace(options, result.url);
        git_remote_callbacks cb2 = make_callbacks(*retry);
        rc = git_remote_connect(remote.get(), GIT_DIRECTION_PUSH, &cb2, &proxy, nullptr);
        if (rc < 0) return transfer_error(rc, *retry, what);
        SKL_TRY_STATUS(upload(*retry, cb2, {local_ref + ":" + local_ref}));
        done = &*retry;
      }
      for (const auto& [ref, status] : done->rejected)
        if (ref == local_ref)
          return Error::failed("the remote rejected " + ref + ": " + status,
                               "the server refused the update (a hook or its settings); see the 'remote:' lines above");
      if (!notes_refusal.empty()) {
        push_notes = false;
        r.warn("the test results were not pushed: the remote rejected " + std::string(k_notes_ref) + ": " + notes_refusal,
               "the server refused the update (a hook or its settings); see the 'remote:' lines above");
      }
      for (const auto& [ref, id] : done->pushing) {
        if (ref == local_ref) local = id;
        if (ref == k_notes_ref && push_notes) notes = id;
      }
      result.after = git::hex(*local);
      if (push_notes) {
        result.notes->after = git::hex(*notes);
        result.notes->pushed = true;
      }
    }
  }

  // The remote-tracking refs follow what the remote now holds; the upstream is configuration.
  auto tracking = tracking_ref(remote.get(), local_ref);
  SKL_TRY_STATUS(r.write_op("push", "push " + branch + " to " + name, [&](Writer& w) -> Status {
    if (push_notes) {
      auto current = r.ref_target(notes_tracking_ref(name));
      if (!current || !git_oid_equal(&*current, &*notes))
        SKL_TRY_STATUS(w.set_ref(notes_tracking_ref(name), *notes, current, "skl push " + name + ": test results"));
    }
    if (!tracking) return ok();
    auto current = r.ref_target(*tracking);
    if (current && git_oid_equal(&*current, &*local)) return ok();
    return w.set_ref(*tracking, *local, current, "skl push " + name + " " + branch);
  }));
  if (set_upstream) {
    SKL_TRY_STATUS(set_config(r, "branch." + branch + ".remote", name));
    SKL_TRY_STATUS(set_config(r, "branch." + branch + ".merge", local_ref));
    result.upstream_set = true;
  }
  return result;
}

}  // namespace skl::engine
