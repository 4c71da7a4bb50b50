#include "engine/index.h"

#include <sqlite3.h>
#include <sys/mman.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "engine/repo_impl.h"
#include "engine/sqlite.h"
#include "engine/retrieval.h"

namespace skl::engine {
namespace fs = std::filesystem;
namespace {

constexpr int k_schema_version = 4;  // 4: the retrieval tables (engine/retrieval.cpp)

bool indexed_ref(const std::string& name) {
  return name.rfind("refs/heads/", 0) == 0 || name.rfind("refs/remotes/", 0) == 0 ||
         name.rfind("refs/skl/sessions/", 0) == 0;
}
bool reach_ref(const std::string& name) { return name.rfind("refs/heads/", 0) == 0; }
// A commit no branch names, indexed on demand (Index::pin_commit) under a name no git ref can
// have; update() leaves these rows alone, and dump() leaves them out (they are a cache).
constexpr const char* k_pinned_prefix = "commit:";
bool pinned_ref(const std::string& name) { return name.rfind(k_pinned_prefix, 0) == 0; }
constexpr size_t k_max_pinned = 4;

using sqlite::exec;
using sqlite::SqliteError;
using sqlite::Stmt;

// "a b c" → {"a", "b", "c"}; "" → {}. Appends to `out`, one allocation per part at most.
void split_into(const char* s, size_t n, char sep, std::vector<std::string>& out) {
  if (n == 0) return;
  const char* end = s + n;
  for (;;) {
    const char* p = static_cast<const char*>(std::memchr(s, sep, static_cast<size_t>(end - s)));
    if (!p) {
      out.emplace_back(s, end);
      return;
    }
    out.emplace_back(s, p);
    s = p + 1;
  }
}

std::string join(const std::vector<std::string>& v, char sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out.push_back(sep);
    out += v[i];
  }
  return out;
}

// Versions count the events that produce a new implementation of a skill (issue 2: "@3 = the
// third accepted-or-edited version"); a commit without an Skl-Event is a hand edit with plain git.
constexpr const char* k_version_events = "('accept','edit','revert','merge','import','refine-header','')";

struct SkillEntryPair {
  std::optional<git_oid> py, json;
};

// A skills/ tree with its entries read out once: each tree is compared twice (with its parent's
// and with its child's), and the comparison then runs on plain memory, not on accessor calls.
struct FlatTree {
  struct Entry {
    const unsigned char* id;  // GIT_OID_RAWSZ bytes, owned by `tree`
    const char* name;
    bool is_tree, is_blob;
  };
  const git_tree* tree = nullptr;
  std::vector<Entry> entries;

  void assign(const git_tree* t) {
    tree = t;
    entries.clear();
    size_t n = git_tree_entrycount(t);
    entries.reserve(n);
    for (size_t i = 0; i < n; ++i) {
      const git_tree_entry* e = git_tree_entry_byindex(t, i);
      git_object_t type = git_tree_entry_type(e);
      entries.push_back({git_tree_entry_id(e)->id, git_tree_entry_name(e), type == GIT_OBJECT_TREE, type == GIT_OBJECT_BLOB});
    }
  }
};

// The stem of skills/<stem>.py or skills/<stem>.json, empty for any other entry.
std::string_view skill_stem(const FlatTree::Entry& e) {
  if (!e.is_blob) return {};
  std::string_view name = e.name;
  if (name.size() > 3 && name.substr(name.size() - 3) == ".py") return name.substr(0, name.size() - 3);
  if (name.size() > 5 && name.substr(name.size() - 5) == ".json") return name.substr(0, name.size() - 5);
  return {};
}

// git's order of tree entries (base_name_compare): a tree sorts as if its name ended in '/'.
int tree_order(const FlatTree::Entry& a, const FlatTree::Entry& b) {
  auto* pa = reinterpret_cast<const unsigned char*>(a.name);
  auto* pb = reinterpret_cast<const unsigned char*>(b.name);
  while (*pa && *pa == *pb) ++pa, ++pb;
  unsigned ca = *pa ? *pa : a.is_tree ? '/' : 0;
  unsigned cb = *pb ? *pb : b.is_tree ? '/' : 0;
  return ca < cb ? -1 : ca > cb ? 1 : 0;
}

bool same_entry(const FlatTree::Entry& a, const FlatTree::Entry& b) {
  return std::memcmp(a.id, b.id, GIT_OID_RAWSZ) == 0 && std::strcmp(a.name, b.name) == 0 && a.is_tree == b.is_tree &&
         a.is_blob == b.is_blob;
}

// Stems whose .py or .json blob may differ between two skills/ trees, sorted: one pass over both
// entry lists (git keeps them sorted), instead of a map of every entry of both trees per commit.
// Every entry is either paired with an identical one (same name, type and id) or its stem is
// listed, so no change is missed even in a tree that is not sorted; the caller compares each
// listed stem by name and skips the unchanged ones.
std::vector<std::string> changed_stems(const FlatTree* before, const FlatTree* after) {
  static const std::vector<FlatTree::Entry> k_none;
  const auto& b = before ? before->entries : k_none;
  const auto& a = after ? after->entries : k_none;
  std::vector<std::string> out;
  size_t i = 0, j = 0;
  auto note = [&](const FlatTree::Entry& e) {
    std::string_view stem = skill_stem(e);
    if (!stem.empty()) out.emplace_back(stem);
  };
  while (i < b.size() && j < a.size()) {
    if (same_entry(b[i], a[j])) {
      ++i, ++j;
      continue;
    }
    int c = tree_order(b[i], a[j]);
    if (c <= 0) note(b[i++]);
    if (c >= 0) note(a[j++]);
  }
  for (; i < b.size(); ++i) note(b[i]);
  for (; j < a.size(); ++j) note(a[j]);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::optional<git_oid> blob_named(const FlatTree* t, const std::string& name) {
  if (!t) return std::nullopt;
  const git_tree_entry* e = git_tree_entry_byname(t->tree, name.c_str());
  if (!e || git_tree_entry_type(e) != GIT_OBJECT_BLOB) return std::nullopt;
  return *git_tree_entry_id(e);
}

struct OidHash {
  size_t operator()(const git_oid& id) const {
    size_t h;
    std::memcpy(&h, id.id, sizeof h);  // a SHA-1 is already uniformly distributed
    return h;
  }
};
struct OidEq {
  bool operator()(const git_oid& a, const git_oid& b) const { return git_oid_equal(&a, &b); }
};

// Skill ids by skills/<name>.json blob: a record is parsed once however many commits carry it.
using IdCache = std::unordered_map<git_oid, std::string, OidHash, OidEq>;

std::string skill_id_of(git_repository* repo, const std::optional<git_oid>& json_blob, IdCache& cache) {
  if (!json_blob) return {};
  auto hit = cache.find(*json_blob);
  if (hit != cache.end()) return hit->second;
  std::string id;
  auto j = format::Json::parse(git::read_blob(repo, *json_blob), nullptr, false);
  if (!j.is_discarded() && j.is_object()) {
    auto it = j.find("id");
    if (it != j.end() && it->is_string()) {
      id = it->get<std::string>();
      if (!format::is_skill_id(id)) id.clear();
    }
  }
  cache.emplace(*json_blob, id);
  return id;
}

bool same(const std::optional<git_oid>& a, const std::optional<git_oid>& b) {
  if (!a || !b) return !a && !b;
  return git_oid_equal(&*a, &*b);
}

struct Touch {
  std::string skill_id, name, old_name, change, source;
  bool source_changed = false;
};

// What a commit did to skills/ relative to its first parent, by stable id. `before` and `after`
// are the two skills/ trees (null when there is none).
std::vector<Touch> touches_between(git_repository* repo, const FlatTree* before, const FlatTree* after, IdCache& ids) {
  std::vector<Touch> out;
  struct Side {
    std::string stem, id;
    std::optional<git_oid> py;
  };
  std::vector<Side> removed, added;  // stems whose id left or arrived
  for (const auto& stem : changed_stems(before, after)) {
    SkillEntryPair b{blob_named(before, stem + ".py"), blob_named(before, stem + ".json")};
    SkillEntryPair a{blob_named(after, stem + ".py"), blob_named(after, stem + ".json")};
    bool has_b = b.py || b.json, has_a = a.py || a.json;
    if (has_b && has_a && same(b.py, a.py) && same(b.json, a.json)) continue;
    std::string id_b = has_b ? skill_id_of(repo, b.json, ids) : "";
    std::string id_a = has_a ? skill_id_of(repo, a.json, ids) : "";
    if (!id_b.empty() && id_b == id_a) {
      bool changed = !same(b.py, a.py);
      out.push_back({id_a, stem, "", changed ? "modified" : "meta", a.py ? git::hex(*a.py) : "", changed});
      continue;
    }
    if (!id_b.empty()) removed.push_back({stem, id_b, b.py});
    if (!id_a.empty()) added.push_back({stem, id_a, a.py});
  }
  for (const auto& a : added) {
    auto r = std::find_if(removed.begin(), removed.end(), [&](const Side& s) { return s.id == a.id; });
    if (r != removed.end()) {
      bool changed = !same(r->py, a.py);
      out.push_back({a.id, a.stem, r->stem, "renamed", a.py ? git::hex(*a.py) : "", changed});
      removed.erase(r);
    } else {
      out.push_back({a.id, a.stem, "", "added", a.py ? git::hex(*a.py) : "", true});
    }
  }
  for (const auto& r : removed) out.push_back({r.id, r.stem, "", "removed", "", true});
  return out;
}

// The last two skills/ trees read: in a linear history a commit's parent tree is the tree read
// for the commit before it, so each tree is read once.
class TreeCache {
 public:
  explicit TreeCache(git_repository* repo) : m_repo(repo) {}
  const FlatTree* get(const std::optional<git_oid>& id) {
    if (!id) return nullptr;
    for (int i = 0; i < 2; ++i) {
      if (m_slots[i].tree && git_oid_equal(&m_slots[i].id, &*id)) {
        m_next = 1 - i;  // least recently used goes first
        return &m_slots[i].flat;
      }
    }
    Slot& victim = m_slots[m_next];
    m_next = 1 - m_next;
    victim.id = *id;
    victim.tree = git::lookup_tree(m_repo, *id);
    victim.flat.assign(victim.tree.get());
    return &victim.flat;
  }

 private:
  struct Slot {
    git_oid id{};
    git::Tree tree;
    FlatTree flat;
  };
  git_repository* m_repo;
  Slot m_slots[2];
  int m_next = 0;
};

// Reading history for the index reads each object once, so two libgit2 defaults only cost:
// hashing every object read to check it against its id (SHA-1DC over every tree of the history
// was two thirds of a rebuild; git does not check on read either, `skl fsck` and `git fsck` do,
// with the check on) and keeping every commit read in the object cache (memory that grows with
// history and is never read again). Both are process-wide settings, restored when the walk ends.
class ReadOnce {
 public:
  ReadOnce() {
    git_libgit2_opts(GIT_OPT_ENABLE_STRICT_HASH_VERIFICATION, 0);
    git_libgit2_opts(GIT_OPT_ENABLE_CACHING, 0);
  }
  ~ReadOnce() {
    git_libgit2_opts(GIT_OPT_ENABLE_CACHING, 1);
    git_libgit2_opts(GIT_OPT_ENABLE_STRICT_HASH_VERIFICATION, 1);
  }
  ReadOnce(const ReadOnce&) = delete;
  ReadOnce& operator=(const ReadOnce&) = delete;
};

// A full log holds every row at once (LogRow is about 300 bytes, 30 MB for 100,000 commits), and
// first touching fresh memory in 4 KB pages was the largest single cost of `skl log` on a virtual
// machine: one page fault per 14 rows. Asking for 2 MB pages for that one block (only a hint;
// nothing changes where transparent huge pages are off) took a third off building the rows.
void advise_huge_pages(const void* p, size_t bytes) {
  constexpr uintptr_t k_huge = uintptr_t{2} << 20;
  auto begin = (reinterpret_cast<uintptr_t>(p) + k_huge - 1) & ~(k_huge - 1);
  auto end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(k_huge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

}  // namespace

namespace {

// The scanner behind called_names and referenced_names: Python tokens at the level that matters
// here (identifiers, strings, comments, attribute access). With `references`, every identifier
// not after '.' counts (not only calls), except a def's name and a keyword argument's, and the
// inside of an f-string is scanned as code, so a skill passed as a value or called in an
// f-string is found too.
void scan_names(std::string_view src, bool references, std::set<std::string>& names) {
  size_t i = 0, n = src.size();
  auto ident_start = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  auto ident_char = [&](char c) { return ident_start(c) || (c >= '0' && c <= '9'); };
  auto string_prefix = [](std::string_view w) {
    if (w.empty() || w.size() > 2) return false;
    for (char c : w)
      if (!std::strchr("rRbBfFuU", c)) return false;
    return true;
  };
  char prev_sig = 0;  // last non-space character before the identifier ('.' = attribute access)
  std::string_view last_word;
  size_t last_word_end = std::string::npos;
  while (i < n) {
    char c = src[i];
    if (c == '#') {
      while (i < n && src[i] != '\n') ++i;
    } else if (c == '"' || c == '\'') {
      bool fstring = last_word_end == i && string_prefix(last_word) &&
                     (last_word.find('f') != std::string_view::npos || last_word.find('F') != std::string_view::npos);
      bool triple = i + 2 < n && src[i + 1] == c && src[i + 2] == c;
      size_t q = triple ? 3 : 1;
      i += q;
      size_t body = i;
      while (i < n) {
        if (src[i] == '\\') {
          i += 2;
          continue;
        }
        if (triple ? (i + 2 < n && src[i] == c && src[i + 1] == c && src[i + 2] == c) : src[i] == c) break;
        if (!triple && src[i] == '\n') break;
        ++i;
      }
      if (fstring && references) scan_names(src.substr(body, std::min(i, n) - body), true, names);
      if (i < n && src[i] == c) i += q;
      prev_sig = c;
    } else if (ident_start(c)) {
      size_t s = i;
      while (i < n && ident_char(src[i])) ++i;
      std::string_view word = src.substr(s, i - s);
      last_word = word, last_word_end = i;
      size_t j = i;
      while (j < n && (src[j] == ' ' || src[j] == '\t')) ++j;
      bool call = j < n && src[j] == '(';
      bool keyword_arg = j < n && src[j] == '=' && !(j + 1 < n && src[j + 1] == '=');
      bool counts = references ? !keyword_arg : call;
      if (counts && prev_sig != '.' && word != "def" && word != "class") names.insert(std::string(word));
      prev_sig = word == "def" ? 'd' : 'w';
      if (word == "def" || word == "class") {
        // Skip the defined name: a definition is neither a call nor a reference.
        while (i < n && (src[i] == ' ' || src[i] == '\t')) ++i;
        while (i < n && ident_char(src[i])) ++i;
      }
    } else {
      if (c != ' ' && c != '\t') prev_sig = c;
      ++i;
    }
  }
}

}  // namespace

void with_index_repair(RepoImpl& repo, const std::function<void()>& read) {
  try {
    read();
    return;
  } catch (const SqliteError& e) {
    if ((e.code & 0xff) != SQLITE_CORRUPT && (e.code & 0xff) != SQLITE_NOTADB) throw;
    // update() only meets the pages it writes; a query can find damage anywhere else.
    repo.warn(std::string("the index was unreadable (") + e.what() + "); it was rebuilt from history");
  }
  if (!repo.index) repo.index = std::make_unique<Index>(repo);
  repo.index->rebuild();
  read();
}

std::vector<std::string> called_names(const std::string& src) {
  std::set<std::string> names;
  scan_names(src, false, names);
  return {names.begin(), names.end()};
}

std::vector<std::string> referenced_names(const std::string& src) {
  std::set<std::string> names;
  scan_names(src, true, names);
  return {names.begin(), names.end()};
}

Index::Index(RepoImpl& repo) : m_repo(repo), m_path(repo.skl_dir + "index.db") {}
Index::Index(RepoImpl& repo, std::string path) : m_repo(repo), m_path(std::move(path)) {}

Index::~Index() { close(); }

void Index::close() {
  if (m_db) sqlite3_close(m_db);
  m_db = nullptr;
}

void Index::create_schema() {
  exec(m_db, R"sql(
    CREATE TABLE IF NOT EXISTS commits(
      id INTEGER PRIMARY KEY, oid TEXT NOT NULL UNIQUE, parents TEXT NOT NULL, author TEXT NOT NULL,
      email TEXT NOT NULL, time INTEGER NOT NULL, tz INTEGER NOT NULL, subject TEXT NOT NULL,
      body TEXT NOT NULL, trailers TEXT NOT NULL, event TEXT NOT NULL, skills TEXT NOT NULL);
    CREATE TABLE IF NOT EXISTS touches(
      skill_id TEXT NOT NULL, commit_id INTEGER NOT NULL, name TEXT NOT NULL, old_name TEXT NOT NULL,
      change TEXT NOT NULL, source TEXT NOT NULL, source_changed INTEGER NOT NULL,
      PRIMARY KEY(skill_id, commit_id)) WITHOUT ROWID;
    CREATE INDEX IF NOT EXISTS touches_by_name ON touches(name);
    CREATE TABLE IF NOT EXISTS refs(name TEXT PRIMARY KEY, oid TEXT NOT NULL, length INTEGER NOT NULL,
      skills_tree TEXT NOT NULL, tasks_tree TEXT NOT NULL) WITHOUT ROWID;
    CREATE TABLE IF NOT EXISTS reach(ref TEXT NOT NULL, pos INTEGER NOT NULL, commit_id INTEGER NOT NULL,
      PRIMARY KEY(ref, pos)) WITHOUT ROWID;
    CREATE UNIQUE INDEX IF NOT EXISTS reach_by_commit ON reach(ref, commit_id);
    CREATE TABLE IF NOT EXISTS skills(ref TEXT NOT NULL, id TEXT NOT NULL, name TEXT NOT NULL,
      status TEXT NOT NULL, description TEXT NOT NULL, source TEXT NOT NULL, PRIMARY KEY(ref, id)) WITHOUT ROWID;
    CREATE TABLE IF NOT EXISTS deps(ref TEXT NOT NULL, skill_id TEXT NOT NULL, calls TEXT NOT NULL,
      PRIMARY KEY(ref, skill_id, calls)) WITHOUT ROWID;
    CREATE TABLE IF NOT EXISTS tasks(ref TEXT NOT NULL, id TEXT NOT NULL, skill_id TEXT NOT NULL,
      instruction TEXT NOT NULL, PRIMARY KEY(ref, id)) WITHOUT ROWID;
  )sql");
  exec(m_db, k_retrieval_schema);
  exec(m_db, ("PRAGMA user_version = " + std::to_string(k_schema_version)).c_str());
}

void Index::open_or_create() {
  if (m_db) return;
  int rc = sqlite3_open_v2(m_path.c_str(), &m_db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                           nullptr);
  if (rc != SQLITE_OK) {
    std::string m = m_db ? sqlite3_errmsg(m_db) : sqlite3_errstr(rc);
    close();
    throw SqliteError(rc, "index: cannot open " + m_path + ": " + m);
  }
  sqlite3_busy_timeout(m_db, 30000);
  // Reading the schema version is the first read of the file: garbage bytes fail here.
  int64_t version = 0;
  {
    Stmt v(m_db, "PRAGMA user_version");
    v.step();
    version = v.integer(0);
  }
  if (version != 0 && version != k_schema_version)
    throw SqliteError(SQLITE_SCHEMA, "index: schema version " + std::to_string(version) + ", expected " +
                                         std::to_string(k_schema_version));
  exec(m_db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;");
  // Reads straight from the mapped file rather than copying every page through read(2) into a
  // 2 MB cache that a 100,000-commit log overflows; the larger cache keeps a rebuild's B-tree
  // inserts in memory. Both are limits, not allocations.
  exec(m_db, "PRAGMA mmap_size=1073741824; PRAGMA cache_size=-65536;");
  if (version == 0) create_schema();
}

sqlite3* Index::db() {
  open_or_create();
  return m_db;
}

void Index::rebuild() {
  close();
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(m_path + suffix, ec);
  open_or_create();
  update();
}

void Index::update() {
  try {
    open_or_create();
    std::map<std::string, std::string> current;
    for (const auto& [name, oid] : m_repo.read_view().refs)
      if (indexed_ref(name)) current[name] = oid;
    std::map<std::string, std::string> indexed;
    {
      Stmt s(m_db, "SELECT name, oid FROM refs");
      while (s.step())
        if (!pinned_ref(s.text(0))) indexed[s.text(0)] = s.text(1);
    }
    if (current == indexed) return;

    exec(m_db, "BEGIN IMMEDIATE");
    try {
      // Another process may have caught up while we waited for the write lock.
      indexed.clear();
      {
        Stmt s(m_db, "SELECT name, oid FROM refs");
        while (s.step())
          if (!pinned_ref(s.text(0))) indexed[s.text(0)] = s.text(1);
      }
      std::vector<std::string> tips, hide;
      for (const auto& [name, oid] : current)
        if (!indexed.count(name) || indexed[name] != oid) tips.push_back(oid);
      for (const auto& [name, oid] : indexed) hide.push_back(oid);
      index_commits(tips, hide);
      // Commits no ref reaches any more (after undo, a deleted branch, a reset) leave the index,
      // so it stays a function of the refs alone and equals a rebuild.
      bool prune = false;
      for (const auto& [name, oid] : indexed)
        if (!current.count(name)) {
          drop_ref(name);
          prune = true;
        }
      for (const auto& [name, oid] : current) {
        auto it = indexed.find(name);
        if (it == indexed.end() || it->second == oid) continue;
        auto old_id = git::parse_oid(it->second), new_id = git::parse_oid(oid);
        if (!old_id || !new_id || git_graph_descendant_of(m_repo.raw(), &*new_id, &*old_id) != 1) prune = true;
      }
      if (prune) prune_unreachable(current);
      for (const auto& [name, oid] : current) {
        auto it = indexed.find(name);
        std::string old = it == indexed.end() ? "" : it->second;
        if (old == oid) continue;
        if (it == indexed.end()) {
          Stmt ins(m_db, "INSERT INTO refs(name, oid, length, skills_tree, tasks_tree) VALUES(?1, ?2, 0, '', '')");
          ins.bind(1, name).bind(2, oid).run();
        }
        if (reach_ref(name)) update_reach(name, old, oid);
        Stmt up(m_db, "UPDATE refs SET oid = ?2 WHERE name = ?1");
        up.bind(1, name).bind(2, oid).run();
        if (reach_ref(name)) update_tip_state(name, oid);
      }
      exec(m_db, "COMMIT");
      m_new_ids = {};
    } catch (...) {
      m_new_ids = {};
      sqlite3_exec(m_db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  } catch (const SqliteError& e) {
    if (e.code == SQLITE_BUSY || e.code == SQLITE_LOCKED) throw;
    // The index is a projection: when it cannot be read it is rebuilt, and nothing is lost.
    m_repo.warn(std::string("the index was unreadable (") + e.what() + "); it was rebuilt from history");
    close();
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(m_path + suffix, ec);
    open_or_create();
    update();
  }
}

void Index::prune_unreachable(const std::map<std::string, std::string>& tips) {
  git_repository* repo = m_repo.raw();
  git_revwalk* raw = nullptr;
  git::check(git_revwalk_new(&raw, repo), "walking history");
  git::Revwalk walk(raw);
  for (const auto& [name, oid] : tips)
    if (auto id = git::parse_oid(oid)) git::check(git_revwalk_push(walk.get(), &*id), "walking history of " + name);
  std::unordered_set<std::string> live;
  git_oid id;
  while (git_revwalk_next(&id, walk.get()) == 0) live.insert(git::hex(id));
  std::vector<int64_t> dead;
  {
    Stmt all(m_db, "SELECT id, oid FROM commits");
    while (all.step())
      if (!live.count(all.text(1))) dead.push_back(all.integer(0));
  }
  if (dead.empty()) return;
  // One pass over touches (keyed by skill first) rather than one scan per dead commit.
  exec(m_db, "CREATE TEMP TABLE IF NOT EXISTS dead(id INTEGER PRIMARY KEY); DELETE FROM dead;");
  {
    Stmt ins(m_db, "INSERT INTO dead(id) VALUES(?1)");
    for (int64_t d : dead) ins.bind(1, d).run();
  }
  exec(m_db, "DELETE FROM touches WHERE commit_id IN (SELECT id FROM dead); "
             "DELETE FROM commits WHERE id IN (SELECT id FROM dead); DELETE FROM dead;");
}

void Index::index_commits(const std::vector<std::string>& tips, const std::vector<std::string>& hide) {
  m_new_ids.clear();
  if (tips.empty()) return;
  git_repository* repo = m_repo.raw();
  ReadOnce read_once;
  git_revwalk* raw = nullptr;
  git::check(git_revwalk_new(&raw, repo), "walking history");
  git::Revwalk walk(raw);
  git_revwalk_sorting(walk.get(), GIT_SORT_TOPOLOGICAL | GIT_SORT_REVERSE);
  for (const auto& t : tips) {
    auto id = git::parse_oid(t);
    if (id) git::check(git_revwalk_push(walk.get(), &*id), "walking history from " + t);
  }
  for (const auto& h : hide) {
    auto id = git::parse_oid(h);
    if (id) git_revwalk_hide(walk.get(), &*id);  // a vanished old tip just hides nothing
  }

  Stmt exists(m_db, "SELECT 1 FROM commits WHERE oid = ?1");
  bool fresh = false;  // nothing indexed yet (a rebuild): no commit of the walk can be known
  {
    Stmt any(m_db, "SELECT NOT EXISTS(SELECT 1 FROM commits)");
    fresh = any.step() && any.integer(0) == 1;
  }
  Stmt ins(m_db,
           "INSERT INTO commits(oid, parents, author, email, time, tz, subject, body, trailers, event, skills) "
           "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
  Stmt touch(m_db,
             "INSERT OR REPLACE INTO touches(skill_id, commit_id, name, old_name, change, source, source_changed) "
             "VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  // skills/ subtree of commits seen in this walk, so a parent's tree is read once.
  std::unordered_map<git_oid, std::optional<git_oid>, OidHash, OidEq> skills_sub;
  auto sub_of = [&](const git_oid& id) -> std::optional<git_oid> {
    auto it = skills_sub.find(id);
    if (it != skills_sub.end()) return it->second;
    git::Commit c = git::lookup_commit(repo, id);
    git::Tree t = git::commit_tree(c.get());
    return git::subtree_id(t.get(), "skills");
  };
  TreeCache trees(repo);
  IdCache ids;

  git_oid id;
  while (git_revwalk_next(&id, walk.get()) == 0) {
    std::string h = git::hex(id);
    bool known = false;
    if (!fresh) {
      exists.bind(1, h);
      known = exists.step();
      exists.reset();
    }
    git::Commit c = git::lookup_commit(repo, id);
    git::Tree t = git::commit_tree(c.get());
    auto sub = git::subtree_id(t.get(), "skills");
    skills_sub[id] = sub;
    if (known) continue;

    std::vector<std::string> parents;
    for (unsigned i = 0; i < git_commit_parentcount(c.get()); ++i) parents.push_back(git::hex(*git_commit_parent_id(c.get(), i)));
    std::optional<git_oid> parent_sub;
    if (!parents.empty()) parent_sub = sub_of(*git_commit_parent_id(c.get(), 0));
    std::vector<Touch> touches;
    if (!same(parent_sub, sub)) {
      const FlatTree* before = trees.get(parent_sub);
      touches = touches_between(repo, before, trees.get(sub), ids);
    }

    const git_signature* a = git_commit_author(c.get());
    format::CommitMessage m = format::parse_message(git_commit_message(c.get()));
    std::string trailers;
    for (const auto& [k, v] : m.trailers) trailers += k + ": " + v + "\n";
    std::vector<std::string> names;
    for (const auto& tch : touches) names.push_back(tch.name);
    ins.bind(1, h)
        .bind(2, join(parents, ' '))
        .bind(3, std::string(a->name ? a->name : ""))
        .bind(4, std::string(a->email ? a->email : ""))
        .bind(5, static_cast<int64_t>(git_commit_time(c.get())))
        .bind(6, static_cast<int64_t>(git_commit_time_offset(c.get())))
        .bind(7, m.subject)
        .bind(8, m.body)
        .bind(9, trailers)
        .bind(10, m.trailer(format::k_trailer_event))
        .bind(11, join(names, ','));
    ins.run();
    int64_t rowid = sqlite3_last_insert_rowid(m_db);
    m_new_ids.emplace(std::move(h), rowid);
    for (const auto& tch : touches) {
      touch.bind(1, tch.skill_id)
          .bind(2, rowid)
          .bind(3, tch.name)
          .bind(4, tch.old_name)
          .bind(5, tch.change)
          .bind(6, tch.source)
          .bind(7, static_cast<int64_t>(tch.source_changed));
      touch.run();
    }
  }
}

void Index::update_reach(const std::string& ref, const std::string& old_tip, const std::string& new_tip) {
  git_repository* repo = m_repo.raw();
  auto new_id = git::parse_oid(new_tip);
  auto old_id = git::parse_oid(old_tip);
  bool append = false;
  if (old_id && new_id) {
    git_object* o = nullptr;
    if (git_object_lookup(&o, repo, &*old_id, GIT_OBJECT_COMMIT) == 0) {
      git_object_free(o);
      append = git_graph_descendant_of(repo, &*new_id, &*old_id) == 1;
    }
  }
  int64_t pos = 0;
  if (append) {
    Stmt len(m_db, "SELECT length FROM refs WHERE name = ?1");
    len.bind(1, ref);
    if (len.step()) pos = len.integer(0);
  } else {
    Stmt del(m_db, "DELETE FROM reach WHERE ref = ?1");
    del.bind(1, ref).run();
  }
  git_revwalk* raw = nullptr;
  git::check(git_revwalk_new(&raw, repo), "walking history");
  git::Revwalk walk(raw);
  git_revwalk_sorting(walk.get(), GIT_SORT_TOPOLOGICAL | GIT_SORT_REVERSE);
  git::check(git_revwalk_push(walk.get(), &*new_id), "walking history of " + ref);
  if (append) git_revwalk_hide(walk.get(), &*old_id);
  Stmt find(m_db, "SELECT id FROM commits WHERE oid = ?1");
  Stmt ins(m_db, "INSERT INTO reach(ref, pos, commit_id) VALUES(?1, ?2, ?3)");
  git_oid id;
  while (git_revwalk_next(&id, walk.get()) == 0) {
    std::string h = git::hex(id);
    int64_t cid = 0;
    if (auto it = m_new_ids.find(h); it != m_new_ids.end()) {
      cid = it->second;
    } else {
      find.bind(1, h);
      if (!find.step()) throw Fatal("index: commit " + h + " of " + ref + " was not indexed");
      cid = find.integer(0);
      find.reset();
    }
    ins.bind(1, ref).bind(2, pos++).bind(3, cid);
    ins.run();
  }
  Stmt up(m_db, "UPDATE refs SET length = ?2 WHERE name = ?1");
  up.bind(1, ref).bind(2, pos).run();
}

void Index::update_tip_state(const std::string& ref, const std::string& tip) {
  git_repository* repo = m_repo.raw();
  git::Commit c = git::lookup_commit(repo, *git::parse_oid(tip));
  git::Tree t = git::commit_tree(c.get());
  auto skills_sub = git::subtree_id(t.get(), "skills");
  auto tasks_sub = git::subtree_id(t.get(), "tasks");
  std::string skills_tree = skills_sub ? git::hex(*skills_sub) : "";
  std::string tasks_tree = tasks_sub ? git::hex(*tasks_sub) : "";
  std::string old_skills, old_tasks;
  {
    Stmt s(m_db, "SELECT skills_tree, tasks_tree FROM refs WHERE name = ?1");
    s.bind(1, ref);
    if (s.step()) {
      old_skills = s.text(0);
      old_tasks = s.text(1);
    }
  }
  RetrievalTables retrieval(m_db);
  if (old_skills != skills_tree || skills_tree.empty()) {
    retrieval.clear_skills(ref);
    Stmt del(m_db, "DELETE FROM skills WHERE ref = ?1");
    del.bind(1, ref).run();
    Stmt deld(m_db, "DELETE FROM deps WHERE ref = ?1");
    deld.bind(1, ref).run();
    TreeSkills skills = m_repo.read_skills(t.get());
    Stmt ins(m_db, "INSERT INTO skills(ref, id, name, status, description, source) VALUES(?1, ?2, ?3, ?4, ?5, ?6)");
    Stmt dep(m_db, "INSERT OR IGNORE INTO deps(ref, skill_id, calls) VALUES(?1, ?2, ?3)");
    for (const auto& s : skills.skills) {
      ins.bind(1, ref)
          .bind(2, s.meta.id)
          .bind(3, s.meta.name)
          .bind(4, std::string(format::to_string(s.meta.status)))
          .bind(5, s.meta.description)
          .bind(6, git::hex(s.source_blob));
      ins.run();
      retrieval.add_skill(ref, s.meta.id, s.meta.name, s.meta.description, s.source);
      for (const auto& called : called_names(s.source)) {
        const SkillFile* other = skills.by_name(called);
        if (other && other->meta.id != s.meta.id) {
          dep.bind(1, ref).bind(2, s.meta.id).bind(3, other->meta.id);
          dep.run();
        }
      }
    }
  }
  if (old_tasks != tasks_tree || tasks_tree.empty()) {
    retrieval.clear_tasks(ref);
    Stmt del(m_db, "DELETE FROM tasks WHERE ref = ?1");
    del.bind(1, ref).run();
    if (tasks_sub) {
      git::Tree tt = git::lookup_tree(repo, *tasks_sub);
      Stmt ins(m_db, "INSERT OR REPLACE INTO tasks(ref, id, skill_id, instruction) VALUES(?1, ?2, ?3, ?4)");
      for (size_t i = 0; i < git_tree_entrycount(tt.get()); ++i) {
        const git_tree_entry* e = git_tree_entry_byindex(tt.get(), i);
        if (git_tree_entry_type(e) != GIT_OBJECT_BLOB) continue;
        std::string path = std::string("tasks/") + git_tree_entry_name(e);
        auto j = format::parse_json(git::read_blob(repo, *git_tree_entry_id(e)), path);
        if (!j) continue;
        auto task = format::task_from_json(*j, path);
        if (!task) continue;  // fsck reports it; the index holds only readable records
        ins.bind(1, ref).bind(2, task->id).bind(3, task->skill_id).bind(4, task->instruction);
        ins.run();
      }
      retrieval.add_tasks_from_index(ref);
    }
  }
  Stmt up(m_db, "UPDATE refs SET skills_tree = ?2, tasks_tree = ?3 WHERE name = ?1");
  up.bind(1, ref).bind(2, skills_tree).bind(3, tasks_tree).run();
}

std::string Index::pin_commit(const std::string& oid) {
  open_or_create();
  std::string name = k_pinned_prefix + oid;
  {
    Stmt s(m_db, "SELECT 1 FROM refs WHERE name = ?1");
    s.bind(1, name);
    if (s.step()) return name;
  }
  exec(m_db, "BEGIN IMMEDIATE");
  try {
    // Another process may have pinned it while we waited; the oldest pins make room.
    std::vector<std::string> pinned;
    bool there = false;
    {
      Stmt s(m_db, "SELECT name FROM refs WHERE name LIKE 'commit:%' ORDER BY length");
      while (s.step()) {
        there = there || s.text(0) == name;
        pinned.push_back(s.text(0));
      }
    }
    if (!there) {
      for (size_t i = 0; i + k_max_pinned <= pinned.size(); ++i) drop_ref(pinned[i]);
      // A pin has no reach rows; its length is the order it was pinned in, the oldest first.
      Stmt ins(m_db,
               "INSERT INTO refs(name, oid, length, skills_tree, tasks_tree) SELECT ?1, ?2, coalesce(max(length), 0) + 1, '', '' "
               "FROM refs WHERE name LIKE 'commit:%'");
      ins.bind(1, name).bind(2, oid).run();
      update_tip_state(name, oid);
    }
    exec(m_db, "COMMIT");
  } catch (...) {
    sqlite3_exec(m_db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  return name;
}

void Index::drop_ref(const std::string& ref) {
  RetrievalTables retrieval(m_db);
  retrieval.clear_tasks(ref);
  retrieval.clear_skills(ref);
  for (const char* sql : {"DELETE FROM reach WHERE ref = ?1", "DELETE FROM skills WHERE ref = ?1",
                          "DELETE FROM deps WHERE ref = ?1", "DELETE FROM tasks WHERE ref = ?1",
                          "DELETE FROM refs WHERE name = ?1"}) {
    Stmt s(m_db, sql);
    s.bind(1, ref).run();
  }
}

std::string Index::dump() {
  open_or_create();
  std::ostringstream out;
  auto table = [&](const char* title, const char* sql, int cols) {
    out << "## " << title << "\n";
    Stmt s(m_db, sql);
    while (s.step()) {
      if (pinned_ref(s.text(0))) continue;
      for (int i = 0; i < cols; ++i) out << (i ? "\t" : "") << s.text(i);
      out << "\n";
    }
  };
  table("commits",
        "SELECT oid, parents, author, email, time, tz, subject, body, trailers, event, skills FROM commits ORDER BY oid", 11);
  table("touches",
        "SELECT c.oid, t.skill_id, t.name, t.old_name, t.change, t.source, t.source_changed FROM touches t "
        "JOIN commits c ON c.id = t.commit_id ORDER BY c.oid, t.skill_id",
        7);
  table("refs", "SELECT name, oid, length, skills_tree, tasks_tree FROM refs ORDER BY name", 5);
  table("reach", "SELECT r.ref, r.pos, c.oid FROM reach r JOIN commits c ON c.id = r.commit_id ORDER BY r.ref, r.pos", 3);
  table("skills", "SELECT ref, id, name, status, description, source FROM skills ORDER BY ref, id", 6);
  table("deps", "SELECT ref, skill_id, calls FROM deps ORDER BY ref, skill_id, calls", 3);
  table("tasks", "SELECT ref, id, skill_id, instruction FROM tasks ORDER BY ref, id", 4);
  // The FTS5 tables mirror skills and tasks; the embeddings table is a cache of a model's answers,
  // not a projection of history, and is left out.
  table("skills_fts", "SELECT ref, id, name, doc FROM skills_fts ORDER BY ref, id", 4);
  table("tasks_fts", "SELECT ref, id, instruction FROM tasks_fts ORDER BY ref, id", 3);
  return out.str();
}

std::string Index::built_from(const std::string& ref) {
  open_or_create();
  Stmt s(m_db, "SELECT oid FROM refs WHERE name = ?1");
  s.bind(1, ref);
  return s.step() ? s.text(0) : std::string();
}

std::vector<LogRow> Index::log(const LogQuery& q) {
  open_or_create();
  std::string cols = "c.oid, c.parents, c.author, c.email, c.time, c.tz, c.subject, c.event, c.skills";
  if (q.with_body) cols += ", c.body, c.trailers";
  std::string sql;
  if (!q.skill_id.empty())
    // CROSS JOIN keeps this join order: the few touches of the skill, then their positions. Left
    // to itself SQLite walks the whole branch in order to skip the sort, probing touches for every
    // commit (0.6 s instead of milliseconds on 100,000 commits).
    sql = "SELECT " + cols +
          " FROM touches t CROSS JOIN reach r ON r.ref = ?1 AND r.commit_id = t.commit_id"
          " CROSS JOIN commits c ON c.id = t.commit_id WHERE t.skill_id = ?2";
  else
    sql = "SELECT " + cols + " FROM reach r JOIN commits c ON c.id = r.commit_id WHERE r.ref = ?1";
  if (!q.event.empty()) sql += " AND c.event = ?3";
  sql += " ORDER BY r.pos DESC";
  if (q.limit) sql += " LIMIT " + std::to_string(q.limit);
  std::vector<LogRow> rows;
  if (q.skill_id.empty() && q.event.empty()) {
    Stmt len(m_db, "SELECT length FROM refs WHERE name = ?1");
    len.bind(1, q.ref);
    if (len.step()) {
      auto n = static_cast<size_t>(std::max<int64_t>(len.integer(0), 0));
      rows.reserve(q.limit ? std::min(n, q.limit) : n);
      advise_huge_pages(rows.data(), rows.capacity() * sizeof(LogRow));
    }
  }
  Stmt s(m_db, sql.c_str());
  s.bind(1, q.ref);
  if (!q.skill_id.empty()) s.bind(2, q.skill_id);
  if (!q.event.empty()) s.bind(3, q.event);
  while (s.step()) {
    LogRow& r = rows.emplace_back();
    s.text_to(0, r.oid);
    auto parents = s.view(1);
    split_into(parents.data(), parents.size(), ' ', r.parents);
    s.text_to(2, r.author);
    s.text_to(3, r.email);
    r.time = s.integer(4);
    r.tz_offset_min = static_cast<int>(s.integer(5));
    s.text_to(6, r.subject);
    s.text_to(7, r.event);
    auto skills = s.view(8);
    split_into(skills.data(), skills.size(), ',', r.skills);
    if (q.with_body) {
      s.text_to(9, r.body);
      s.text_to(10, r.trailers);
    }
  }
  return rows;
}

std::vector<VersionRow> Index::versions(const std::string& ref, const std::string& skill_id) {
  open_or_create();
  std::string sql =
      "SELECT c.oid, c.event, t.name, t.source, c.time, c.subject FROM touches t "
      "JOIN reach r ON r.ref = ?1 AND r.commit_id = t.commit_id JOIN commits c ON c.id = t.commit_id "
      "WHERE t.skill_id = ?2 AND t.source_changed = 1 AND t.change != 'removed' AND c.event IN " +
      std::string(k_version_events) + " ORDER BY r.pos";
  Stmt s(m_db, sql.c_str());
  s.bind(1, ref).bind(2, skill_id);
  std::vector<VersionRow> out;
  while (s.step()) {
    VersionRow v;
    v.number = static_cast<int>(out.size()) + 1;
    v.oid = s.text(0);
    v.event = s.text(1);
    v.name = s.text(2);
    v.source = s.text(3);
    v.time = s.integer(4);
    v.subject = s.text(5);
    out.push_back(std::move(v));
  }
  return out;
}

std::optional<std::string> Index::skill_id_for_name(const std::string& ref, const std::string& name) {
  open_or_create();
  {
    Stmt s(m_db, "SELECT id FROM skills WHERE ref = ?1 AND name = ?2");
    s.bind(1, ref).bind(2, name);
    if (s.step()) return s.text(0);
  }
  Stmt s(m_db,
         "SELECT t.skill_id FROM touches t JOIN reach r ON r.ref = ?1 AND r.commit_id = t.commit_id "
         "WHERE t.name = ?2 OR t.old_name = ?2 ORDER BY r.pos DESC LIMIT 1");
  s.bind(1, ref).bind(2, name);
  if (s.step()) return s.text(0);
  return std::nullopt;
}

std::vector<IndexedSkill> Index::skills(const std::string& ref) {
  open_or_create();
  std::vector<IndexedSkill> out;
  Stmt s(m_db, "SELECT id, name, status, description, source FROM skills WHERE ref = ?1 ORDER BY name");
  s.bind(1, ref);
  while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2), s.text(3), s.text(4), {}});
  Stmt d(m_db,
         "SELECT k.name FROM deps d JOIN skills k ON k.ref = d.ref AND k.id = d.calls "
         "WHERE d.ref = ?1 AND d.skill_id = ?2 ORDER BY k.name");
  for (auto& sk : out) {
    d.bind(1, ref).bind(2, sk.id);
    while (d.step()) sk.calls.push_back(d.text(0));
    d.reset();
  }
  return out;
}

std::vector<std::string> Index::callers(const std::string& ref, const std::string& skill_id) {
  open_or_create();
  std::vector<std::string> out;
  Stmt s(m_db, "SELECT skill_id FROM deps WHERE ref = ?1 AND calls = ?2 ORDER BY skill_id");
  s.bind(1, ref).bind(2, skill_id);
  while (s.step()) out.push_back(s.text(0));
  return out;
}

int64_t Index::commit_count() {
  open_or_create();
  Stmt s(m_db, "SELECT count(*) FROM commits");
  s.step();
  return s.integer(0);
}

}  // namespace skl::engine
