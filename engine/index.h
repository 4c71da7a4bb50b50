// The SQLite index (SPEC §4): a projection of the history, never the truth. It lives in
// .git/skl/index.db, records the refs it was built from, catches up incrementally when they move,
// and is rebuilt from history alone when missing, stale beyond repair or unreadable.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

struct sqlite3;

namespace skl::engine {

struct RepoImpl;

struct LogQuery {
  std::string ref;       // "refs/heads/main"
  std::string skill_id;  // only commits touching this skill
  std::string event;     // only this event kind
  size_t limit = 0;      // 0 = all
  bool with_body = true;
};

struct LogRow {
  std::string oid;
  std::vector<std::string> parents;
  std::string author, email;
  int64_t time = 0;
  int tz_offset_min = 0;
  std::string subject, body, trailers;  // trailers: "Key: value" lines
  std::string event;                    // Skl-Event, empty for a plain git commit
  std::vector<std::string> skills;      // names of the skills the commit changed
};

struct VersionRow {
  int number = 0;  // 1-based
  std::string oid;
  std::string event;
  std::string name;    // skill name at that version
  std::string source;  // blob of skills/<name>.py
  int64_t time = 0;
  std::string subject;
};

struct IndexedSkill {
  std::string id, name, status, description, source_blob;
  std::vector<std::string> calls;  // names of skills this one calls
};

class Index {
 public:
  explicit Index(RepoImpl& repo);
  Index(RepoImpl& repo, std::string path);  // an index file elsewhere (fsck builds a fresh one)
  ~Index();
  Index(const Index&) = delete;
  Index& operator=(const Index&) = delete;

  // Catches up with the refs; rebuilds when the file is unreadable or of another schema.
  void update();
  // Deletes the file and builds it again from history.
  void rebuild();
  // Every row of every table in a fixed order: two indexes with equal dumps are equal.
  std::string dump();
  // The commit the index was built from for a ref (empty when not indexed).
  std::string built_from(const std::string& ref);
  // Indexes the skills and tasks of a commit that need not be any branch's tip (skl eval --library
  // REV) and returns the name to query them under ("commit:<hex>"). Kept until a few newer pins
  // replace it; left out of dump(), so an index with pins equals a rebuild.
  std::string pin_commit(const std::string& oid);

  std::vector<LogRow> log(const LogQuery& q);
  std::vector<VersionRow> versions(const std::string& ref, const std::string& skill_id);
  // Skill id for a name on a branch: the skill of that name at the tip, or the most recent one
  // that had it in the branch's history (a removed or renamed skill).
  std::optional<std::string> skill_id_for_name(const std::string& ref, const std::string& name);
  std::vector<IndexedSkill> skills(const std::string& ref);
  std::vector<std::string> callers(const std::string& ref, const std::string& skill_id);
  int64_t commit_count();

  std::string path() const { return m_path; }
  // The open connection (engine/retrieval.cpp queries its tables on it); opens the file if needed.
  sqlite3* db();

 private:
  void open_or_create();
  void close();
  void create_schema();
  void index_commits(const std::vector<std::string>& tips, const std::vector<std::string>& hide);
  void update_reach(const std::string& ref, const std::string& old_tip, const std::string& new_tip);
  void update_tip_state(const std::string& ref, const std::string& tip);
  void drop_ref(const std::string& ref);
  void prune_unreachable(const std::map<std::string, std::string>& tips);

  RepoImpl& m_repo;
  std::string m_path;
  sqlite3* m_db = nullptr;
  // Ids of the commits the running update() inserted (hex → commits.id), so update_reach does
  // not look each one up again.
  std::unordered_map<std::string, int64_t> m_new_ids;
};

// Runs `read`, which queries the index; when a query meets a damaged page (SQLite finds the file
// corrupt), the index is rebuilt from history with a warning and `read` runs once more. For
// functions that only read: running them twice must be harmless.
void with_index_repair(RepoImpl& repo, const std::function<void()>& read);

// Names of Python identifiers followed by '(' in `source`, outside strings and comments: the
// calls a skill makes (dependencies are the ones that name other skills).
std::vector<std::string> called_names(const std::string& source);
// Every name `source` may use a skill by: calls, and identifiers used as values (passed, assigned,
// called inside an f-string), outside strings and comments. A superset of called_names, for
// what must never miss a dependency (skl test's scope and cache key).
std::vector<std::string> referenced_names(const std::string& source);

}  // namespace skl::engine
