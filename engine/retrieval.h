// Retrieval of accepted tasks (by instruction) and skills (by docstring) for prompts (SPEC §7):
// top-K with scores and the reason each record was chosen, on one branch. Two backends behind one
// interface: BM25 over SQLite FTS5 tables kept by the index, and cosine similarity of embeddings
// when an embedding function is given. Embeddings are cached in the index, keyed by record, content
// hash and model, so a record's vector is computed once. Hints ("use move_block", "like the task
// where we stacked the red blocks") force records into the result.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/repo.h"
#include "repo_format/result.h"

struct sqlite3;

namespace skl::engine {

class Index;

enum class RecordKind { task, skill };
std::string_view to_string(RecordKind k);  // "task" | "skill"

// One vector per input, in order. The CLI passes LlmClient::embed; tests pass a fake.
using EmbedFn = std::function<Result<std::vector<std::vector<float>>>(const std::vector<std::string>&)>;

struct Embedder {
  EmbedFn embed;
  std::string model;        // part of the cache key: another model's vectors are never reused
  size_t batch_size = 64;   // inputs per call when embedding records that have no vector yet
};

struct RetrievalHit {
  RecordKind kind = RecordKind::task;
  std::string id;           // tk-… or sk-…
  std::string text;         // task: the instruction; skill: the name
  std::string detail;       // task: name of the skill it was accepted for; skill: its description
  std::string skill_id;     // task: the skill it was accepted for; skill: its own id
  double score = 0;         // bm25: -bm25() (higher is better); embedding: cosine in [-1, 1]
  std::string backend;      // "bm25" | "embedding"
  bool forced = false;      // included because of the hint
  std::string reason;       // why: the matching terms, the cosine, or what in the hint named it
};

struct RetrievalQuery {
  std::string text;         // the instruction
  std::string hint;         // free text naming skills or tasks; may be empty
  size_t k = 10;            // per kind; forced records take slots first
  bool tasks = true, skills = true;
};

struct RetrievalResult {
  std::string ref;                   // "refs/heads/main"
  std::string backend;               // "bm25" | "embedding"
  std::vector<RetrievalHit> tasks;   // forced first (in hint order), then by score, then by id
  std::vector<RetrievalHit> skills;
  std::vector<std::string> notes;    // hint parts that named nothing ("no skill named 'x'")
  size_t embedded = 0;               // record vectors computed by this call (the rest were cached)
  size_t task_count = 0, skill_count = 0;  // records searched on the branch
};

struct RetrieverOptions {
  // At or above this many matrix elements (records x dimension) the embedding scan runs first on
  // an int8 copy of the matrix, then rescores exactly the few rows its error bound cannot rule
  // out: the same top-K as the float scan, with a quarter of the memory traffic.
  size_t quantized_min_elements = size_t{1} << 23;
  // From this many records on the branch, BM25 is computed from a copy of the FTS5 index held in
  // memory (loaded once per change of the index), with the statistics and arithmetic of FTS5's
  // bm25(), so the scores are the same bit for bit. FTS5 computes bm25() for every row matching
  // any word of the query, which at 100,000 tasks takes hundreds of milliseconds.
  size_t bm25_memory_min_records = 20000;
};

// Retrieval on an index. Keeps the normalised embedding matrix of each branch, and for large
// branches the BM25 postings, in memory between searches (a teaching session searches many
// times); they are reloaded when the index's trees or the model change. Does not bring the index
// up to date: the caller does (the `search` function below, or Index::update()). One thread at a
// time, like the Index it reads.
class Retriever {
 public:
  explicit Retriever(Index& index, std::optional<Embedder> embedder = std::nullopt, RetrieverOptions options = {});
  ~Retriever();
  Retriever(const Retriever&) = delete;
  Retriever& operator=(const Retriever&) = delete;

  // Errors: an invalid query (empty text, k = 0), or the embedding function's error.
  Result<RetrievalResult> search(const std::string& ref, const RetrievalQuery& q);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

// Searches `rev` (empty: the current branch; a branch's name: its tip as the index follows it; any
// other revision: that commit, indexed on demand and reported as ref "commit:<hex>") after bringing
// the index up to date, once: with a Retriever that builds no in-memory copies but the embedding
// matrix (keep a Retriever to search many times). Errors: no such revision, a detached HEAD, an
// invalid query, the embedding function's error.
Result<RetrievalResult> search(Repo& repo, const RetrievalQuery& q, const std::optional<Embedder>& embedder = std::nullopt,
                               const std::string& rev = "");

// ---- used by the index (engine/index.cpp) and the benchmark ----------------------------------

// The FTS5 and embedding tables, created with the rest of the index schema.
extern const char* const k_retrieval_schema;

// Keeps the FTS5 tables of one branch in step with the index's `tasks` and `skills` tables.
class RetrievalTables {
 public:
  explicit RetrievalTables(sqlite3* db);
  ~RetrievalTables();
  RetrievalTables(const RetrievalTables&) = delete;
  RetrievalTables& operator=(const RetrievalTables&) = delete;

  void clear_tasks(const std::string& ref);
  void clear_skills(const std::string& ref);
  // Copies the branch's rows of the `tasks` table into the FTS5 table (after clear_tasks).
  void add_tasks_from_index(const std::string& ref);
  // `source` is the skill's Python source: its docstring is what is searched.
  void add_skill(const std::string& ref, const std::string& id, const std::string& name, const std::string& description,
                 const std::string& source);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

// The docstring of the top-level `def name(` in `source`, dedented; empty when it has none.
std::string docstring_of(const std::string& source, const std::string& name);

// The text whose embedding stands for a record, and the key of its cached vector.
std::string embedding_text(RecordKind kind, const std::string& text, const std::string& doc);

// Hint parsing, exposed for tests: the names of `candidates` the hint names (exactly, or as a
// snake_case word at most 2 edits away: every closest name), one entry per word and name, in the
// order of the words; and the "like the task where …" phrases.
struct NamedInHint {
  std::string name;
  std::string word;  // as written in the hint
  int distance = 0;  // 0 = exact
};
std::vector<NamedInHint> names_in_hint(const std::string& hint, const std::vector<std::string>& candidates);
std::vector<std::string> task_phrases_in_hint(const std::string& hint);
// Optimal string alignment distance (Levenshtein plus adjacent transpositions).
int edit_distance(std::string_view a, std::string_view b);

}  // namespace skl::engine
