// Retrieval latency (issue 5): top-10 of N indexed tasks (default 100,000), for the embedding path
// (random unit vectors, dimension 1536) and the BM25 path (synthetic instructions from a fixed
// vocabulary), each against a brute-force scan in the same run. Prints medians and ratios; asserts
// nothing (bench/README.md). The tasks are written straight into a temporary index file through the
// tables and statements engine/retrieval.cpp uses, instead of through N commits.
//
//   retrieval_bench [TASKS [QUERIES [bm25|embedding]]]
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "engine/index.h"
#include "engine/repo.h"
#include "engine/repo_impl.h"
#include "engine/retrieval.h"

namespace fs = std::filesystem;
using namespace skl;
using Clock = std::chrono::steady_clock;

namespace {

constexpr uint64_t k_seed = 20261213;
constexpr size_t k_dim = 1536;
constexpr size_t k_top = 10;
const std::string k_ref = "refs/heads/main";

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

void sql(sqlite3* db, const std::string& s) {
  char* err = nullptr;
  if (sqlite3_exec(db, s.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::fprintf(stderr, "sqlite: %s\n", err ? err : "?");
    std::exit(3);
  }
}

template <typename T>
T must(Result<T> r, const char* what) {
  if (!r) {
    std::fprintf(stderr, "%s: %s\n", what, r.error().message.c_str());
    std::exit(3);
  }
  return std::move(r).value();
}

// ---- the synthetic instructions --------------------------------------------------------------

// No two words share a porter stem, so matching words exactly (the brute force) and matching
// stems (FTS5) agree; the run checks it against FTS5's own vocabulary.
const std::vector<std::vector<std::string>> k_vocabulary = {
    {"stack", "put", "move", "place", "push", "slide", "lift", "rotate", "align", "drop", "carry", "nudge", "swap",
     "center", "raise", "lower", "shift", "pick", "set", "turn"},
    {"red", "blue", "green", "yellow", "orange", "purple", "white", "black", "pink", "brown", "grey", "cyan", "magenta",
     "beige", "teal", "golden"},
    {"small", "large", "tall", "flat", "heavy", "light", "wooden", "metal", "plastic", "round", "square", "narrow",
     "wide", "short", "shiny", "matte"},
    {"block", "cube", "cylinder", "cup", "bowl", "plate", "box", "bottle", "tin", "ball", "brick", "tray", "lid", "jar",
     "sponge", "marker", "spoon", "fork", "knife", "mug", "pan", "pot", "tile", "ring", "peg", "cone", "disk", "wedge",
     "bead", "token"},
    {"atop", "next", "left", "right", "behind", "front", "above", "below", "near", "between", "beside", "under", "over",
     "against", "inside", "around"},
    {"table", "shelf", "corner", "edge", "zone", "bin", "drawer", "basket", "rack", "stand", "platform", "mat", "board",
     "counter", "floor", "cabinet", "sink", "stove", "window", "door"}};

std::string pick(std::mt19937_64& g, size_t category) {
  const auto& words = k_vocabulary[category];
  return words[std::uniform_int_distribution<size_t>(0, words.size() - 1)(g)];
}

// "slide the small red cup next to the blue bowl on the shelf"
std::string instruction(std::mt19937_64& g) {
  std::string s = pick(g, 0) + " the ";
  if (g() % 2) s += pick(g, 2) + " ";
  s += pick(g, 1) + " " + pick(g, 3) + " " + pick(g, 4) + " the " + pick(g, 1) + " " + pick(g, 3);
  if (g() % 2) s += " on the " + pick(g, 5);  // "on": a stop word, as in real instructions
  return s;
}

std::vector<std::string> words_of(const std::string& s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && !std::isalnum(static_cast<unsigned char>(s[i]))) ++i;
    size_t b = i;
    while (i < s.size() && std::isalnum(static_cast<unsigned char>(s[i]))) ++i;
    if (i > b) out.push_back(s.substr(b, i - b));
  }
  return out;
}

// ---- brute force -----------------------------------------------------------------------------

struct Top {
  std::vector<std::string> ids;
};

// BM25 as FTS5's bm25() computes it (k1 = 1.2, b = 0.75, idf = ln((N - n + 0.5) / (n + 0.5)),
// at least 1e-6), over every row of the tasks table read afresh, with the query's words minus the
// same stop words.
Top brute_bm25(sqlite3* db, const std::vector<std::string>& query) {
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "SELECT id, instruction FROM tasks WHERE ref = ?1", -1, &s, nullptr);
  sqlite3_bind_text(s, 1, k_ref.c_str(), -1, SQLITE_STATIC);
  struct Doc {
    std::string id;
    std::vector<int> tf;
    int len;
  };
  std::vector<Doc> hits;
  std::vector<int> df(query.size(), 0);
  size_t rows = 0;
  double tokens = 0;
  while (sqlite3_step(s) == SQLITE_ROW) {
    ++rows;
    const char* text = reinterpret_cast<const char*>(sqlite3_column_text(s, 1));
    auto words = words_of(text);
    tokens += words.size();
    std::vector<int> tf(query.size(), 0);
    bool any = false;
    for (const auto& w : words)
      for (size_t q = 0; q < query.size(); ++q)
        if (w == query[q]) ++tf[q], any = true;
    if (!any) continue;
    for (size_t q = 0; q < query.size(); ++q) df[q] += tf[q] > 0;
    hits.push_back({reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), std::move(tf), static_cast<int>(words.size())});
  }
  sqlite3_finalize(s);
  const double avgdl = tokens / static_cast<double>(rows), k1 = 1.2, b = 0.75;
  std::vector<double> idf(query.size());
  for (size_t q = 0; q < query.size(); ++q) {
    idf[q] = std::log((rows - df[q] + 0.5) / (df[q] + 0.5));
    if (idf[q] <= 0) idf[q] = 1e-6;
  }
  std::vector<std::pair<double, size_t>> scored;
  for (size_t i = 0; i < hits.size(); ++i) {
    double sc = 0;
    for (size_t q = 0; q < query.size(); ++q) {
      double tf = hits[i].tf[q];
      sc += idf[q] * tf * (k1 + 1) / (tf + k1 * (1 - b + b * hits[i].len / avgdl));
    }
    scored.push_back({sc, i});
  }
  size_t k = std::min(k_top, scored.size());
  std::partial_sort(scored.begin(), scored.begin() + static_cast<std::ptrdiff_t>(k), scored.end(), [&](auto& x, auto& y) {
    return x.first != y.first ? x.first > y.first : hits[x.second].id < hits[y.second].id;
  });
  Top t;
  for (size_t i = 0; i < k; ++i) t.ids.push_back(hits[scored[i].second].id);
  return t;
}

// Cosine of the query with every row, one multiply-add at a time.
Top brute_cosine(const std::vector<float>& all, const std::vector<std::string>& ids, const std::vector<float>& q) {
  const size_t n = ids.size();
  std::vector<std::pair<float, size_t>> scored(n);
  double qn = 0;
  for (float x : q) qn += double(x) * x;
  for (size_t i = 0; i < n; ++i) {
    const float* v = &all[i * k_dim];
    float dot = 0, vn = 0;
    for (size_t j = 0; j < k_dim; ++j) dot += v[j] * q[j], vn += v[j] * v[j];
    scored[i] = {static_cast<float>(dot / std::sqrt(double(vn) * qn)), i};
  }
  std::partial_sort(scored.begin(), scored.begin() + static_cast<std::ptrdiff_t>(k_top), scored.end(), [&](auto& x, auto& y) {
    return x.first != y.first ? x.first > y.first : ids[x.second] < ids[y.second];
  });
  Top t;
  for (size_t i = 0; i < k_top; ++i) t.ids.push_back(ids[scored[i].second]);
  return t;
}

std::vector<float> unit_vector(std::mt19937_64& g) {
  std::normal_distribution<float> normal;
  std::vector<float> v(k_dim);
  double n = 0;
  for (auto& x : v) x = normal(g), n += double(x) * x;
  for (auto& x : v) x = static_cast<float>(x / std::sqrt(n));
  return v;
}

size_t overlap(const std::vector<engine::RetrievalHit>& hits, const Top& t) {
  size_t same = 0;
  for (size_t i = 0; i < std::min(hits.size(), t.ids.size()); ++i) same += hits[i].id == t.ids[i];
  return same;
}

}  // namespace

int main(int argc, char** argv) {
  const size_t n_tasks = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 100000;
  const size_t n_queries = argc > 2 ? std::strtoul(argv[2], nullptr, 10) : 30;
  const std::string only = argc > 3 ? argv[3] : "";
  const char* tmp_env = std::getenv("TMPDIR");
  fs::path dir = fs::path(tmp_env ? tmp_env : "/tmp") / ("skl-retrieval-bench-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  engine::OpContext ctx;
  ctx.identity = engine::Identity{"Bench", "bench@example.com"};
  auto repo = must(engine::Repo::init((dir / "repo").string(), ctx), "init");
  engine::Index index(repo.impl(), (dir / "index.db").string());
  index.update();
  sqlite3* db = index.db();

  // ---- the dataset
  std::printf("retrieval_bench: %zu tasks, %zu queries, top %zu, seed %llu\n", n_tasks, n_queries, k_top,
              static_cast<unsigned long long>(k_seed));
  auto t0 = Clock::now();
  std::mt19937_64 gen(k_seed);
  sql(db, "BEGIN");
  {
    sqlite3_stmt* ins = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO tasks(ref, id, skill_id, instruction) VALUES(?1, ?2, ?3, ?4)", -1, &ins, nullptr);
    for (size_t i = 0; i < n_tasks; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "tk-%016zx", i);
      std::string text = instruction(gen);
      sqlite3_bind_text(ins, 1, k_ref.c_str(), -1, SQLITE_STATIC);
      sqlite3_bind_text(ins, 2, id, -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(ins, 3, "sk-0000000000000001", -1, SQLITE_STATIC);
      sqlite3_bind_text(ins, 4, text.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(ins);
      sqlite3_reset(ins);
    }
    sqlite3_finalize(ins);
  }
  engine::RetrievalTables(db).add_tasks_from_index(k_ref);  // as Index::update does for a branch tip
  sql(db, "UPDATE refs SET tasks_tree = 'bench-" + std::to_string(n_tasks) + "' WHERE name = '" + k_ref + "'");
  sql(db, "COMMIT");
  std::printf("  dataset: %.0f ms (tasks and tasks_fts)\n", ms_since(t0));
  {
    size_t vocab = 0;
    for (const auto& c : k_vocabulary) vocab += c.size();
    sql(db, "CREATE VIRTUAL TABLE temp.bench_vocab USING fts5vocab(main, tasks_fts, row)");
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db, "SELECT count(*) FROM temp.bench_vocab", -1, &s, nullptr);
    sqlite3_step(s);
    size_t terms = static_cast<size_t>(sqlite3_column_int64(s, 0));
    sqlite3_finalize(s);
    std::printf("  vocabulary: %zu words, %zu FTS5 terms (with 'the' and 'on')%s\n", vocab, terms,
                terms == vocab + 2 ? "" : "  ** stems collide: the brute force may disagree **");
  }

  std::vector<std::string> queries;
  std::mt19937_64 qgen(k_seed + 1);
  for (size_t i = 0; i < n_queries; ++i) queries.push_back(instruction(qgen));

  // ---- BM25
  if (only != "embedding") {
    engine::RetrieverOptions sql_only;
    sql_only.bm25_memory_min_records = SIZE_MAX;
    engine::Retriever retriever(index), fts(index, std::nullopt, sql_only);
    engine::RetrievalQuery q;
    q.text = "warm up";
    q.k = k_top;
    q.skills = false;
    t0 = Clock::now();
    must(retriever.search(k_ref, q), "bm25 search");
    std::printf("  bm25: loading the in-memory copy of the FTS5 index: %.0f ms\n", ms_since(t0));
    std::vector<double> memory, sql_ms, brute;
    size_t agree = 0, agree_sql = 0, same_scores = 0, slots = 0;
    for (size_t i = 0; i < n_queries; ++i) {
      q.text = queries[i];
      auto t = Clock::now();
      auto r = must(retriever.search(k_ref, q), "bm25 search");
      memory.push_back(ms_since(t));
      t = Clock::now();
      auto f = must(fts.search(k_ref, q), "bm25 search");
      sql_ms.push_back(ms_since(t));
      // The brute force drops the query's stop words as retrieval does ("the" and "on" are the
      // only ones the generator uses).
      std::vector<std::string> words;
      for (const auto& w : words_of(queries[i]))
        if (w != "the" && w != "on" && std::find(words.begin(), words.end(), w) == words.end()) words.push_back(w);
      t = Clock::now();
      Top b = brute_bm25(db, words);
      brute.push_back(ms_since(t));
      agree += overlap(r.tasks, b);
      agree_sql += overlap(f.tasks, b);
      for (size_t j = 0; j < std::min(r.tasks.size(), f.tasks.size()); ++j)
        same_scores += r.tasks[j].id == f.tasks[j].id && r.tasks[j].score == f.tasks[j].score;
      slots += b.ids.size();
    }
    double m = median(memory), ms = median(sql_ms), mb = median(brute);
    std::printf("bm25, in-memory copy of FTS5's index:          %8.2f ms per query (median), brute-force scan %8.2f ms, "
                "ratio %.1fx; top-10 agree %zu/%zu; target <= 20 ms: %s\n",
                m, mb, mb / m, agree, slots, m <= 20 ? "met" : "NOT met");
    std::printf("bm25, FTS5 bm25() in SQL:                      %8.2f ms per query (median), ratio %.1fx; top-10 agree "
                "%zu/%zu; scores equal to the in-memory ones %zu/%zu\n",
                ms, mb / ms, agree_sql, slots, same_scores, slots);
    std::printf("  e.g. '%s'\n", queries[0].c_str());
  }

  // ---- embeddings
  if (only != "bm25") {
    // Records get random unit vectors in the order they are embedded (by id); each query text has
    // its own, which the brute force gets too.
    std::mt19937_64 vgen(k_seed + 2), qgen_v(k_seed + 3);
    std::unordered_map<std::string, std::vector<float>> query_vectors;
    for (size_t i = 0; i < n_queries; ++i) query_vectors["query " + std::to_string(i)] = unit_vector(qgen_v);
    query_vectors["warm up"] = unit_vector(qgen_v);
    engine::Embedder fake{[&](const std::vector<std::string>& in) -> Result<std::vector<std::vector<float>>> {
                            std::vector<std::vector<float>> out;
                            for (const auto& text : in) {
                              auto it = query_vectors.find(text);
                              out.push_back(it != query_vectors.end() ? it->second : unit_vector(vgen));
                            }
                            return out;
                          },
                          "bench-random-1536", 2048};
    engine::RetrievalQuery q;
    q.text = "warm up";
    q.k = k_top;
    q.skills = false;
    {
      engine::Retriever cold(index, fake);
      t0 = Clock::now();
      auto r = must(cold.search(k_ref, q), "embedding search");
      std::printf("  first search: %.0f ms (embed and store %zu vectors, build the matrix)\n", ms_since(t0), r.embedded);
    }
    engine::Retriever retriever(index, fake);
    t0 = Clock::now();
    must(retriever.search(k_ref, q), "embedding search");
    std::printf("  load from the index: %.0f ms (%zu vectors of %zu floats, and the int8 copy)\n", ms_since(t0), n_tasks, k_dim);
    engine::Retriever exact(index, fake, engine::RetrieverOptions{SIZE_MAX});
    must(exact.search(k_ref, q), "embedding search");

    // The brute force's copy of the vectors, read once.
    std::vector<float> all(n_tasks * k_dim);
    std::vector<std::string> ids;
    {
      sqlite3_stmt* s = nullptr;
      sqlite3_prepare_v2(db, "SELECT id, vector FROM embeddings WHERE kind = 'task' AND model = 'bench-random-1536' ORDER BY id",
                         -1, &s, nullptr);
      while (sqlite3_step(s) == SQLITE_ROW && ids.size() < n_tasks) {
        std::memcpy(&all[ids.size() * k_dim], sqlite3_column_blob(s, 1), k_dim * sizeof(float));
        ids.push_back(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
      }
      sqlite3_finalize(s);
    }

    std::vector<double> fast, full, brute;
    size_t agree = 0, agree_full = 0, slots = 0;
    for (size_t i = 0; i < n_queries; ++i) {
      q.text = "query " + std::to_string(i);
      auto t = Clock::now();
      auto r = must(retriever.search(k_ref, q), "embedding search");
      fast.push_back(ms_since(t));
      t = Clock::now();
      auto e = must(exact.search(k_ref, q), "embedding search");
      full.push_back(ms_since(t));
      t = Clock::now();
      Top b = brute_cosine(all, ids, query_vectors[q.text]);
      brute.push_back(ms_since(t));
      agree += overlap(r.tasks, b);
      agree_full += overlap(e.tasks, b);
      slots += b.ids.size();
    }
    double m = median(fast), mf = median(full), mb = median(brute);
    std::printf("embedding, int8 first pass + exact rescoring: %8.2f ms per query (median), brute-force loop %8.2f ms, "
                "ratio %.1fx; top-10 agree %zu/%zu; target <= 20 ms: %s\n",
                m, mb, mb / m, agree, slots, m <= 20 ? "met" : "NOT met");
    std::printf("embedding, float32 Eigen scan only:           %8.2f ms per query (median), ratio %.1fx; top-10 agree %zu/%zu\n",
                mf, mb / mf, agree_full, slots);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return 0;
}
