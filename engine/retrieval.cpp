// Retrieval of examples and skills (SPEC §7). BM25 runs inside SQLite (FTS5's bm25()), or, for
// large branches, on a copy of FTS5's postings in memory with bm25()'s exact arithmetic. The
// embedding path keeps each branch's vectors as one contiguous row-major Eigen matrix (plus an int8
// copy for large ones). See engine/retrieval.h for the contract and bench/retrieval/ for figures.
#include "engine/retrieval.h"
#include "repo_format/sha256.h"

#include <sqlite3.h>

#include <Eigen/Dense>

#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <regex>
#include <set>
#include <unordered_map>
#include <unordered_set>

#if defined(__x86_64__) || defined(_M_X64)
#include <immintrin.h>
#define SKL_RETRIEVAL_X86 1
#endif

#include "engine/index.h"
#include "engine/repo_impl.h"
#include "engine/sqlite.h"
#include "engine/tasks.h"

namespace skl::engine {
namespace {

// ---- SQLite --------------------------------------------------------------------------------

using sqlite::exec;
using sqlite::SqliteError;
using sqlite::Stmt;

// ---- text ----------------------------------------------------------------------------------

bool word_char(unsigned char c) { return std::isalnum(c) || c >= 0x80; }
std::string lower(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Words that carry no meaning for retrieval.
const std::unordered_set<std::string>& stopwords() {
  static const std::unordered_set<std::string> k_words = {
      "a",    "an",    "and",   "are",  "as",    "at",    "be",     "by",    "can",  "could", "did",  "do",    "does",
      "for",  "from",  "i",     "in",   "into",  "is",    "it",     "its",   "just", "like",  "me",   "my",    "of",
      "on",   "onto",  "or",    "our",  "please", "should", "so",   "than",  "that", "the",   "their", "them", "then",
      "there", "these", "they", "this", "those", "to",    "us",     "was",   "we",   "were",  "when", "where", "which",
      "while", "will", "with",  "would", "you",  "your"};
  return k_words;
}

// The meaningful words of free text, lowercased, in order, without repeats. Stop words are left
// out of BM25 queries so that they neither score nor make every record a candidate.
std::vector<std::string> query_words(const std::string& text) {
  std::vector<std::string> words;
  std::set<std::string> seen;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && !word_char(static_cast<unsigned char>(text[i]))) ++i;
    size_t s = i;
    while (i < text.size() && word_char(static_cast<unsigned char>(text[i]))) ++i;
    if (i == s) continue;
    std::string w = lower(std::string_view(text).substr(s, i - s));
    if (stopwords().count(w) || !seen.insert(w).second) continue;
    words.push_back(std::move(w));
  }
  return words;
}

// The FTS5 query for the words: each one quoted, joined with OR (BM25 ranks the records matching
// more and rarer words first).
std::string fts_match(const std::vector<std::string>& words) {
  std::string q;
  for (const auto& w : words) q += (q.empty() ? "\"" : " OR \"") + w + "\"";
  return q;
}

// The words FTS5's highlight() marked with \x01 … \x02, lowercased, in order, without repeats.
std::vector<std::string> marked_words(const std::string& marked) {
  std::vector<std::string> terms;
  size_t p = 0;
  while ((p = marked.find('\x01', p)) != std::string::npos) {
    size_t e = marked.find('\x02', p);
    if (e == std::string::npos) break;
    std::string t = lower(std::string_view(marked).substr(p + 1, e - p - 1));
    if (std::find(terms.begin(), terms.end(), t) == terms.end()) terms.push_back(t);
    p = e + 1;
  }
  return terms;
}

std::string join_words(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : ", ") + w;
  return out;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

bool is_ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool is_ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// ---- embeddings ----------------------------------------------------------------------------

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The int8 copy of a matrix for the first pass over large matrices. Row i is v_i ≈ scale_i * q_i
// with |error| <= scale_i / 2 per element; `deq_norm` and `err_norm` bound how far a dot product
// computed on it can be from the exact one (Cauchy-Schwarz), so rows that cannot reach the top-K
// are ruled out without error.
struct Quantized {
  size_t stride = 0;                // d rounded up to a multiple of 16, zero padded
  std::vector<int8_t> q;            // (n x stride)
  std::vector<float> scale, deq_norm, err_norm;  // (n)
};

// Memory first touched costs a page fault per 4 KB (about 10 µs on this VM, bench/README.md):
// the large buffers ask for 2 MB pages.
void advise_huge_pages(const void* p, size_t bytes) {
  constexpr uintptr_t k_huge = uintptr_t{2} << 20;
  auto begin = (reinterpret_cast<uintptr_t>(p) + k_huge - 1) & ~(k_huge - 1);
  auto end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(k_huge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

struct CachedMatrix {
  std::string key;                         // tree id + model: the records and the vectors they map to
  std::vector<std::string> ids;            // row order: by id
  std::unordered_map<std::string, size_t> row_of;
  RowMatrix m;                             // (n x d), rows of unit length (or zero)
  std::optional<Quantized> quantized;
  std::vector<double> lower, upper;        // per-search scratch of the int8 pass, kept to be reused
};

constexpr int k_query_bits_max = 4095;  // query as int16 in [-4095, 4095]: no int32 overflow per block

// x rounded to the nearest integer (halves away from zero), clamped to [-limit, limit].
int round_clamp(float x, int limit) {
  float r = x >= 0 ? x + 0.5f : x - 0.5f;
  return std::clamp(static_cast<int>(std::clamp(r, -float(limit) - 1, float(limit) + 1)), -limit, limit);
}

Quantized quantize(const RowMatrix& m) {
  Quantized out;
  const auto n = static_cast<size_t>(m.rows()), d = static_cast<size_t>(m.cols());
  out.stride = (d + 15) / 16 * 16;
  out.q.reserve(n * out.stride);
  advise_huge_pages(out.q.data(), n * out.stride);
  out.q.assign(n * out.stride, 0);
  out.scale.resize(n);
  out.deq_norm.resize(n);
  out.err_norm.resize(n);
  Eigen::ArrayXf v(static_cast<Eigen::Index>(d)), back(static_cast<Eigen::Index>(d));
  for (size_t i = 0; i < n; ++i) {
    auto x = m.row(static_cast<Eigen::Index>(i)).array();
    float mx = x.abs().maxCoeff();
    float s = mx > 0 ? mx / 127.0f : 1.0f;
    v = (x / s).round().max(-127.0f).min(127.0f);  // halves away from zero
    back = v * s;
    int8_t* dst = &out.q[i * out.stride];
    for (size_t j = 0; j < d; ++j) dst[j] = static_cast<int8_t>(v(static_cast<Eigen::Index>(j)));
    out.scale[i] = s;
    out.deq_norm[i] = back.matrix().norm();
    out.err_norm[i] = (x.transpose() - back).matrix().norm();
  }
  return out;
}

// Σ a[j] * b[j] over `n` elements (a multiple of 16), exact: int32 lanes summed into an int64
// every 2048 elements, long before 127 * 4095 per product could overflow them.
#ifdef SKL_RETRIEVAL_X86
int64_t dot_i8_i16_sse2(const int8_t* a, const int16_t* b, size_t n) {
  int64_t total = 0;
  const __m128i zero = _mm_setzero_si128();
  for (size_t start = 0; start < n; start += 2048) {
    size_t end = std::min(n, start + 2048);
    __m128i acc = _mm_setzero_si128();
    for (size_t j = start; j < end; j += 16) {
      __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + j));
      __m128i sign = _mm_cmpgt_epi8(zero, x);
      __m128i lo = _mm_unpacklo_epi8(x, sign), hi = _mm_unpackhi_epi8(x, sign);
      __m128i b_lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + j));
      __m128i b_hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + j + 8));
      acc = _mm_add_epi32(acc, _mm_add_epi32(_mm_madd_epi16(lo, b_lo), _mm_madd_epi16(hi, b_hi)));
    }
    alignas(16) int32_t lanes[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
    total += int64_t(lanes[0]) + lanes[1] + lanes[2] + lanes[3];
  }
  return total;
}

__attribute__((target("avx2"))) int64_t dot_i8_i16_avx2(const int8_t* a, const int16_t* b, size_t n) {
  int64_t total = 0;
  for (size_t start = 0; start < n; start += 2048) {
    size_t end = std::min(n, start + 2048);
    __m256i acc = _mm256_setzero_si256();
    for (size_t j = start; j < end; j += 16) {
      __m256i x = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + j)));
      __m256i y = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + j));
      acc = _mm256_add_epi32(acc, _mm256_madd_epi16(x, y));
    }
    __m128i sum = _mm_add_epi32(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
    alignas(16) int32_t lanes[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(lanes), sum);
    total += int64_t(lanes[0]) + lanes[1] + lanes[2] + lanes[3];
  }
  return total;
}
#else
int64_t dot_i8_i16_scalar(const int8_t* a, const int16_t* b, size_t n) {
  int64_t total = 0;
  for (size_t j = 0; j < n; ++j) total += int32_t(a[j]) * b[j];
  return total;
}
#endif

using DotFn = int64_t (*)(const int8_t*, const int16_t*, size_t);
// The widest kernel the CPU has (the build targets baseline x86-64, which has SSE2 only).
DotFn dot_i8_i16() {
#ifdef SKL_RETRIEVAL_X86
  static const DotFn k_fn = __builtin_cpu_supports("avx2") ? dot_i8_i16_avx2 : dot_i8_i16_sse2;
  return k_fn;
#else
  return dot_i8_i16_scalar;
#endif
}

struct Scored {
  size_t row;
  float score;
};

// The `want` best rows of `scores` by score, ties by id, skipping `skip`.
std::vector<Scored> best_rows(std::vector<Scored> all, size_t want, const CachedMatrix& cm) {
  auto better = [&](const Scored& a, const Scored& b) {
    if (a.score != b.score) return a.score > b.score;
    return cm.ids[a.row] < cm.ids[b.row];
  };
  want = std::min(want, all.size());
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(want), all.end(), better);
  all.resize(want);
  return all;
}

// Top `want` rows by cosine with the unit vector `q` (d).
std::vector<Scored> top_cosine(CachedMatrix& cm, const Eigen::VectorXf& q, size_t want) {
  const auto n = static_cast<size_t>(cm.m.rows());
  if (n == 0 || want == 0) return {};
  if (!cm.quantized) {
    Eigen::VectorXf s = cm.m * q;  // (n)
    std::vector<Scored> all(n);
    for (size_t i = 0; i < n; ++i) all[i] = {i, s(static_cast<Eigen::Index>(i))};
    return best_rows(std::move(all), want, cm);
  }
  const Quantized& qm = *cm.quantized;
  const auto d = static_cast<size_t>(q.size());
  float qmax = q.cwiseAbs().maxCoeff();
  float qs = qmax > 0 ? qmax / k_query_bits_max : 1.0f;
  std::vector<int16_t> q16(qm.stride, 0);
  double q_err = 0;
  for (size_t j = 0; j < d; ++j) {
    float x = q(static_cast<Eigen::Index>(j));
    auto v = static_cast<int16_t>(round_clamp(x / qs, k_query_bits_max));
    q16[j] = v;
    double back = double(qs) * v;
    q_err += (x - back) * (x - back);
  }
  q_err = std::sqrt(q_err);
  const double q_norm = q.norm();
  // |exact - approx| <= ||s_i q8_i|| * ||q - qs q16|| + ||v_i - s_i q8_i|| * ||q||, plus float
  // rounding of the final products.
  constexpr double k_slack = 1e-5;
  auto& lower = cm.lower;
  auto& upper = cm.upper;
  lower.resize(n);
  upper.resize(n);
  const DotFn dot = dot_i8_i16();
  for (size_t i = 0; i < n; ++i) {
    double approx = double(qm.scale[i]) * qs * double(dot(&qm.q[i * qm.stride], q16.data(), qm.stride));
    double bound = double(qm.deq_norm[i]) * q_err + double(qm.err_norm[i]) * q_norm + k_slack;
    lower[i] = approx - bound;
    upper[i] = approx + bound;
  }
  want = std::min(want, n);
  // The want-th largest lower bound: `want` rows score at least this much, so a row whose upper
  // bound is below it cannot be among them. (nth_element reorders `lower`; `upper` stays by row.)
  std::nth_element(lower.begin(), lower.begin() + static_cast<std::ptrdiff_t>(want - 1), lower.end(), std::greater<>());
  const double threshold = lower[want - 1];
  std::vector<Scored> candidates;
  for (size_t i = 0; i < n; ++i)
    if (upper[i] >= threshold) candidates.push_back({i, cm.m.row(static_cast<Eigen::Index>(i)).dot(q)});
  return best_rows(std::move(candidates), want, cm);
}

Error embedding_error(const Embedder& e, const std::string& what) {
  return Error::failed("the embedding model '" + e.model + "' " + what);
}

Status check_vectors(const Embedder& e, const std::vector<std::vector<float>>& v, size_t inputs) {
  if (v.size() != inputs)
    return embedding_error(e, "returned " + std::to_string(v.size()) + " vectors for " + std::to_string(inputs) + " texts");
  for (const auto& x : v) {
    if (x.empty()) return embedding_error(e, "returned an empty vector");
    if (x.size() != v.front().size())
      return embedding_error(e, "returned vectors of " + std::to_string(v.front().size()) + " and " +
                                    std::to_string(x.size()) + " dimensions");
    for (float f : x)
      if (!std::isfinite(f)) return embedding_error(e, "returned a vector with a non-finite value");
  }
  return ok();
}

// ---- BM25 in memory ------------------------------------------------------------------------

constexpr double k_bm25_k1 = 1.2, k_bm25_b = 0.75;  // FTS5's constants

// A branch's part of an FTS5 table, as postings in memory, with the table-wide statistics bm25()
// uses: rows in the table, tokens per row (all columns), rows per term. Scores are computed with
// FTS5's expressions in FTS5's order (fts5_aux.c, fts5Bm25Function), so they equal bm25()'s.
struct Bm25Memory {
  struct Doc {
    int64_t rowid = 0;
    std::string id;
    double norm = 0;  // k1 * (1 - b + b * D / avgdl), D = the row's tokens
  };
  struct Term {
    int64_t n_hit = 0;                               // rows of the whole table containing it
    std::vector<std::pair<uint32_t, double>> postings;  // the branch's docs: (doc, weighted frequency)
  };
  std::string key;  // every branch's tree: the statistics span the table
  int64_t n_rows = 0;
  std::vector<Doc> docs;
  std::unordered_map<std::string, size_t> doc_of_id;
  std::unordered_map<std::string, Term> terms;

  // The summed score of every doc for the query's phrases (one stem each, in query order; an
  // empty stem is a word that makes no token and matches nothing).
  void scores(const std::vector<std::string>& stems, std::vector<double>& acc) const {
    acc.assign(docs.size(), 0.0);
    for (const auto& st : stems) {
      auto it = terms.find(st);
      if (st.empty() || it == terms.end()) continue;  // adds +0.0 to every score in FTS5
      double idf = std::log((n_rows - it->second.n_hit + 0.5) / (it->second.n_hit + 0.5));
      if (idf <= 0.0) idf = 1e-6;
      for (const auto& [d, f] : it->second.postings)
        acc[d] += idf * ((f * (k_bm25_k1 + 1.0)) / (f + docs[d].norm));
    }
  }

  // Whether doc `d` contains each stem.
  std::vector<bool> matches(const std::vector<std::string>& stems, size_t d) const {
    std::vector<bool> out(stems.size(), false);
    for (size_t i = 0; i < stems.size(); ++i) {
      auto it = terms.find(stems[i]);
      if (stems[i].empty() || it == terms.end()) continue;
      const auto& p = it->second.postings;  // ordered by doc
      auto at = std::lower_bound(p.begin(), p.end(), std::make_pair(static_cast<uint32_t>(d), -1.0));
      out[i] = at != p.end() && at->first == d;
    }
    return out;
  }
};

}  // namespace

// ---- public helpers --------------------------------------------------------------------------

std::string_view to_string(RecordKind k) { return k == RecordKind::task ? "task" : "skill"; }


std::string embedding_text(RecordKind kind, const std::string& text, const std::string& doc) {
  if (kind == RecordKind::task) return text;
  return doc.empty() ? text : text + "\n" + doc;
}

std::string docstring_of(const std::string& source, const std::string& name) {
  const std::string want = "def " + name;
  size_t pos = 0, def = std::string::npos;
  while (pos < source.size()) {
    if (source.compare(pos, want.size(), want) == 0) {
      size_t k = pos + want.size();
      while (k < source.size() && (source[k] == ' ' || source[k] == '\t')) ++k;
      if (k < source.size() && source[k] == '(') {
        def = k;
        break;
      }
    }
    size_t nl = source.find('\n', pos);
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  if (def == std::string::npos) return {};
  int depth = 0;
  size_t i = def;
  for (; i < source.size(); ++i) {
    char c = source[i];
    if (c == '(' || c == '[' || c == '{') ++depth;
    else if (c == ')' || c == ']' || c == '}') --depth;
    else if (c == ':' && depth == 0) break;
  }
  size_t s = source.find_first_not_of(" \t\r\n", i + 1);
  if (i >= source.size() || s == std::string::npos) return {};
  if (source[s] == 'r' || source[s] == 'R' || source[s] == 'u' || source[s] == 'U') ++s;
  std::string body;
  if (source.compare(s, 3, "\"\"\"") == 0 || source.compare(s, 3, "'''") == 0) {
    size_t end = source.find(source.substr(s, 3), s + 3);
    if (end == std::string::npos) return {};
    body = source.substr(s + 3, end - s - 3);
  } else if (s < source.size() && (source[s] == '"' || source[s] == '\'')) {
    size_t end = source.find(source[s], s + 1);
    size_t nl = source.find('\n', s);
    if (end == std::string::npos || end > nl) return {};
    body = source.substr(s + 1, end - s - 1);
  } else {
    return {};
  }
  // As inspect.cleandoc: the first line stripped, the common indentation of the others removed,
  // blank lines at either end dropped.
  std::vector<std::string> lines;
  size_t p = 0;
  for (;;) {
    size_t nl = body.find('\n', p);
    lines.push_back(body.substr(p, nl == std::string::npos ? std::string::npos : nl - p));
    if (nl == std::string::npos) break;
    p = nl + 1;
  }
  size_t indent = std::string::npos;
  for (size_t l = 1; l < lines.size(); ++l) {
    size_t f = lines[l].find_first_not_of(" \t\r");
    if (f != std::string::npos) indent = std::min(indent, f);
  }
  auto strip = [](std::string x) {
    size_t a = x.find_first_not_of(" \t\r"), b = x.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : x.substr(a, b - a + 1);
  };
  lines[0] = strip(lines[0]);
  for (size_t l = 1; l < lines.size(); ++l) {
    std::string& x = lines[l];
    x = indent != std::string::npos && x.size() >= indent ? x.substr(indent) : strip(x);
    while (!x.empty() && (x.back() == ' ' || x.back() == '\t' || x.back() == '\r')) x.pop_back();
  }
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  while (!lines.empty() && lines.front().empty()) lines.erase(lines.begin());
  std::string out;
  for (size_t l = 0; l < lines.size(); ++l) out += (l ? "\n" : "") + lines[l];
  return out;
}

int edit_distance(std::string_view a, std::string_view b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::vector<NamedInHint> names_in_hint(const std::string& hint, const std::vector<std::string>& candidates) {
  std::vector<NamedInHint> out;
  std::set<std::string> named;
  size_t i = 0;
  while (i < hint.size()) {
    if (!is_ident_start(hint[i]) || (i > 0 && is_ident_char(hint[i - 1]))) {
      ++i;
      continue;
    }
    size_t s = i;
    while (i < hint.size() && is_ident_char(hint[i])) ++i;
    std::string word = hint.substr(s, i - s);
    std::string low = lower(word);
    std::vector<std::string> best;
    int best_d = 3;
    for (const auto& c : candidates) {
      if (c == word || lower(c) == low) {
        best = {c};
        best_d = 0;
        break;
      }
    }
    // Only a snake_case word is taken for a misspelt name: ordinary words are too close to short
    // names ("stack" and "stick").
    if (best_d != 0 && word.find('_') != std::string::npos && word.find_first_not_of('_') != std::string::npos) {
      for (const auto& c : candidates) {
        int dist = edit_distance(low, lower(c));
        if (dist < best_d) {
          best_d = dist;
          best = {c};
        } else if (dist == best_d) {
          best.push_back(c);
        }
      }
    }
    if (best_d > 2) continue;
    for (const auto& c : best)
      if (named.insert(word + "\n" + c).second) out.push_back({c, word, best_d});
  }
  return out;
}

std::vector<std::string> task_phrases_in_hint(const std::string& hint) {
  static const std::regex k_trigger(
      R"((?:\btasks?|\bone|\btime|\bexample|\bdemo)\s+(?:where|when|in which|that|with)\s+([^.;!?,\n]+)|\blike when\s+([^.;!?,\n]+))",
      std::regex::icase);
  std::vector<std::string> out;
  for (std::sregex_iterator it(hint.begin(), hint.end(), k_trigger), end; it != end; ++it) {
    std::string p = (*it)[1].matched ? (*it)[1].str() : (*it)[2].str();
    size_t a = p.find_first_not_of(" \t"), b = p.find_last_not_of(" \t");
    if (a == std::string::npos) continue;
    p = p.substr(a, b - a + 1);
    if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  }
  return out;
}

// ---- the tables ----------------------------------------------------------------------------

// tasks_fts and skills_fts mirror the index's `tasks` and `skills` tables (the porter stemmer lets
// "stacked" find "stack"; '_' separates words, so a skill's name is searched word by word).
// `embeddings` is a cache, not a projection: vectors keyed by record, the SHA-256 of the embedded
// text and the model; it is left out of Index::dump().
const char* const k_retrieval_schema = R"sql(
  CREATE VIRTUAL TABLE IF NOT EXISTS tasks_fts USING fts5(instruction, ref UNINDEXED, id UNINDEXED,
    tokenize = 'porter unicode61');
  CREATE VIRTUAL TABLE IF NOT EXISTS skills_fts USING fts5(name, doc, ref UNINDEXED, id UNINDEXED,
    tokenize = 'porter unicode61');
  CREATE TABLE IF NOT EXISTS embeddings(kind TEXT NOT NULL, id TEXT NOT NULL, sha TEXT NOT NULL, model TEXT NOT NULL,
    vector BLOB NOT NULL, PRIMARY KEY(kind, id, sha, model));
)sql";

struct RetrievalTables::Impl {
  sqlite3* db;
  Stmt add_skill{db, "INSERT INTO skills_fts(name, doc, ref, id) VALUES(?1, ?2, ?3, ?4)"};
  explicit Impl(sqlite3* d) : db(d) {}
};

RetrievalTables::RetrievalTables(sqlite3* db) : m_impl(std::make_unique<Impl>(db)) {}
RetrievalTables::~RetrievalTables() = default;

void RetrievalTables::clear_tasks(const std::string& ref) {
  Stmt s(m_impl->db, "DELETE FROM tasks_fts WHERE ref = ?1");
  s.bind(1, ref).run();
}
void RetrievalTables::clear_skills(const std::string& ref) {
  Stmt s(m_impl->db, "DELETE FROM skills_fts WHERE ref = ?1");
  s.bind(1, ref).run();
}
void RetrievalTables::add_tasks_from_index(const std::string& ref) {
  Stmt s(m_impl->db, "INSERT INTO tasks_fts(instruction, ref, id) SELECT instruction, ref, id FROM tasks WHERE ref = ?1 ORDER BY id");
  s.bind(1, ref).run();
}
void RetrievalTables::add_skill(const std::string& ref, const std::string& id, const std::string& name,
                                const std::string& description, const std::string& source) {
  std::string doc = docstring_of(source, name);
  if (doc.empty()) doc = description;
  m_impl->add_skill.bind(1, name).bind(2, doc).bind(3, ref).bind(4, id).run();
}

// ---- the retriever ---------------------------------------------------------------------------

struct Retriever::Impl {
  Impl(Index& i, std::optional<Embedder> e, RetrieverOptions o) : index(i), embedder(std::move(e)), options(o) {}

  Index& index;
  std::optional<Embedder> embedder;
  RetrieverOptions options;
  std::map<std::string, CachedMatrix> cache;  // by kind + ref
  std::map<std::string, Bm25Memory> bm25_cache;  // by kind + ref
  std::vector<double> bm25_scratch;               // scores of one search, kept to be reused
  std::map<std::string, std::pair<std::string, size_t>> counts;  // by kind + ref: tree, count
  size_t embedded = 0;                        // in the running search

  sqlite3* db() { return index.db(); }

  struct Record {
    std::string id, text, doc;
  };

  std::vector<Record> records(RecordKind kind, const std::string& ref) {
    std::vector<Record> out;
    if (kind == RecordKind::task) {
      Stmt s(db(), "SELECT id, instruction FROM tasks WHERE ref = ?1 ORDER BY id");
      s.bind(1, ref);
      while (s.step()) out.push_back({s.text(0), s.text(1), {}});
    } else {
      Stmt s(db(), "SELECT id, name, doc FROM skills_fts WHERE ref = ?1");
      s.bind(1, ref);
      while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2)});
      std::sort(out.begin(), out.end(), [](const Record& a, const Record& b) { return a.id < b.id; });
    }
    return out;
  }

  // Records of a kind on a branch; counted again only when the branch's tree changed.
  size_t count(RecordKind kind, const std::string& ref) {
    std::string key = tree_key(kind, ref);
    auto& [cached_key, n] = counts[std::string(to_string(kind)) + " " + ref];
    if (cached_key == key && !key.empty()) return n;
    Stmt s(db(), kind == RecordKind::task ? "SELECT count(*) FROM tasks WHERE ref = ?1" : "SELECT count(*) FROM skills WHERE ref = ?1");
    s.bind(1, ref);
    s.step();
    cached_key = key;
    n = static_cast<size_t>(s.integer(0));
    return n;
  }

  // ---- filling in a hit

  void describe(RetrievalHit& h, const std::string& ref) {
    if (h.kind == RecordKind::task) {
      Stmt s(db(),
             "SELECT t.instruction, t.skill_id, coalesce(k.name, '') FROM tasks t "
             "LEFT JOIN skills k ON k.ref = t.ref AND k.id = t.skill_id WHERE t.ref = ?1 AND t.id = ?2");
      s.bind(1, ref).bind(2, h.id);
      if (s.step()) {
        h.text = s.text(0);
        h.skill_id = s.text(1);
        h.detail = s.text(2);
      }
    } else {
      Stmt s(db(), "SELECT name, description FROM skills WHERE ref = ?1 AND id = ?2");
      s.bind(1, ref).bind(2, h.id);
      if (s.step()) {
        h.text = s.text(0);
        h.detail = s.text(1);
      }
      h.skill_id = h.id;
    }
  }

  // ---- BM25

  const char* fts_table(RecordKind kind) { return kind == RecordKind::task ? "tasks_fts" : "skills_fts"; }
  // bm25() with the skill's name weighing twice its docstring.
  std::string bm25_expr(RecordKind kind) {
    return kind == RecordKind::task ? "bm25(tasks_fts)" : "bm25(skills_fts, 2.0, 1.0, 0.0, 0.0)";
  }
  static double column_weight(RecordKind kind, std::string_view column) {
    return kind == RecordKind::skill && column == "name" ? 2.0 : 1.0;
  }

  // The state of every branch's tree of this kind: what the FTS5 table's content follows.
  std::string table_key(RecordKind kind) {
    Stmt s(db(), kind == RecordKind::task ? "SELECT name, tasks_tree FROM refs ORDER BY name"
                                          : "SELECT name, skills_tree FROM refs ORDER BY name");
    std::string key;
    while (s.step()) key += s.text(0) + "=" + s.text(1) + "\n";
    return key;
  }

  // The in-memory BM25 index of a branch, when it has enough records for it to pay.
  const Bm25Memory* bm25_memory(RecordKind kind, const std::string& ref) {
    if (count(kind, ref) < options.bm25_memory_min_records) return nullptr;
    std::string key = table_key(kind);
    Bm25Memory& m = bm25_cache[std::string(to_string(kind)) + " " + ref];
    if (m.key == key && !key.empty()) return &m;
    m = Bm25Memory{};
    const std::string table = fts_table(kind);
    std::unordered_map<int64_t, uint32_t> doc_of_rowid;
    {
      Stmt s(db(), ("SELECT rowid, id FROM " + table + " WHERE ref = ?1").c_str());
      s.bind(1, ref);
      while (s.step()) {
        doc_of_rowid[s.integer(0)] = static_cast<uint32_t>(m.docs.size());
        m.doc_of_id[s.text(1)] = m.docs.size();
        m.docs.push_back({s.integer(0), s.text(1), 0});
      }
    }
    {
      Stmt s(db(), ("SELECT count(*) FROM " + table).c_str());
      s.step();
      m.n_rows = s.integer(0);
    }
    exec(db(), ("CREATE VIRTUAL TABLE IF NOT EXISTS temp.skl_" + table + "_instances USING fts5vocab(main, " + table +
                ", instance)")
                   .c_str());
    // Every token of the table, ordered by term, then row, then column.
    Stmt s(db(), ("SELECT term, doc, col FROM temp.skl_" + table + "_instances").c_str());
    std::vector<int64_t> sizes(m.docs.size(), 0);
    int64_t n_tokens = 0, last_doc = 0;
    std::string term;
    Bm25Memory::Term* t = nullptr;
    while (s.step()) {
      ++n_tokens;
      std::string_view tv = s.view(0);
      int64_t doc = s.integer(1);
      if (!t || tv != term) {
        term.assign(tv);
        t = &m.terms[term];
        last_doc = doc;
        ++t->n_hit;
      } else if (doc != last_doc) {
        last_doc = doc;
        ++t->n_hit;
      }
      auto it = doc_of_rowid.find(doc);
      if (it == doc_of_rowid.end()) continue;
      ++sizes[it->second];
      if (t->postings.empty() || t->postings.back().first != it->second) t->postings.push_back({it->second, 0.0});
      t->postings.back().second += column_weight(kind, s.view(2));
    }
    const double avgdl = m.n_rows ? static_cast<double>(n_tokens) / static_cast<double>(m.n_rows) : 1.0;
    for (size_t d = 0; d < m.docs.size(); ++d) {
      const double D = static_cast<double>(sizes[d]), k1 = k_bm25_k1, b = k_bm25_b;
      m.docs[d].norm = k1 * (1 - b + b * D / avgdl);
    }
    m.key = key;
    return &m;
  }

  // The stems FTS5's tokenizer makes of each word, from a temporary FTS5 table with the same
  // tokenizer read back through fts5vocab; nullopt when a word makes more than one token (FTS5
  // then matches it as a phrase, which only the SQL path does).
  std::optional<std::vector<std::string>> stems_of(const std::vector<std::string>& words) {
    exec(db(),
         "CREATE VIRTUAL TABLE IF NOT EXISTS temp.skl_query USING fts5(w, tokenize = 'porter unicode61');"
         "CREATE VIRTUAL TABLE IF NOT EXISTS temp.skl_query_terms USING fts5vocab(temp, skl_query, instance);"
         "DELETE FROM temp.skl_query;");
    {
      Stmt ins(db(), "INSERT INTO temp.skl_query(rowid, w) VALUES(?1, ?2)");
      for (size_t i = 0; i < words.size(); ++i) ins.bind(1, static_cast<int64_t>(i)).bind(2, words[i]).run();
    }
    std::vector<std::string> stems(words.size());
    std::vector<int> tokens(words.size(), 0);
    Stmt s(db(), "SELECT doc, term FROM temp.skl_query_terms");
    while (s.step()) {
      auto i = static_cast<size_t>(s.integer(0));
      if (i >= words.size() || ++tokens[i] > 1) return std::nullopt;
      stems[i] = s.text(1);
    }
    return stems;
  }

  struct Bm25Row {
    int64_t rowid = 0;
    std::string id;
    double score = 0;
    std::string matched;  // the query's words the record contains
  };

  // The `want` best rows of the branch for `words`, leaving out `skip`: score, then id.
  std::vector<Bm25Row> bm25_rows(RecordKind kind, const std::string& ref, const std::vector<std::string>& words,
                                 size_t want, const std::set<std::string>& skip) {
    std::vector<Bm25Row> rows;
    auto matched_words = [&](const std::vector<bool>& m) {
      std::vector<std::string> out;
      for (size_t i = 0; i < words.size(); ++i)
        if (m[i]) out.push_back(words[i]);
      return join_words(out);
    };
    if (const Bm25Memory* m = bm25_memory(kind, ref)) {
      if (auto stems = stems_of(words)) {
        std::vector<double>& acc = bm25_scratch;
        m->scores(*stems, acc);
        std::vector<uint32_t> hits;
        for (size_t d = 0; d < acc.size(); ++d)
          if (acc[d] > 0 && (skip.empty() || !skip.count(m->docs[d].id))) hits.push_back(static_cast<uint32_t>(d));
        auto better = [&](uint32_t a, uint32_t b) {
          return acc[a] != acc[b] ? acc[a] > acc[b] : m->docs[a].id < m->docs[b].id;
        };
        size_t n = std::min(want, hits.size());
        std::partial_sort(hits.begin(), hits.begin() + static_cast<std::ptrdiff_t>(n), hits.end(), better);
        for (size_t i = 0; i < n; ++i) {
          const auto& doc = m->docs[hits[i]];
          rows.push_back({doc.rowid, doc.id, acc[hits[i]], matched_words(m->matches(*stems, hits[i]))});
        }
        return rows;
      }
    }
    // Sorting by the score and then the id (not FTS5's own rank order, which breaks ties by
    // rowid) keeps the result identical between an incrementally kept and a rebuilt index.
    const std::string table = fts_table(kind), match = fts_match(words);
    std::string sql = "SELECT rowid, id, " + bm25_expr(kind) + " AS score FROM " + table + " WHERE " + table +
                      " MATCH ?1 AND ref = ?2 ORDER BY score, id LIMIT ?3";
    {
      Stmt s(db(), sql.c_str());
      s.bind(1, match).bind(2, ref).bind(3, static_cast<int64_t>(want + skip.size()));
      while (s.step()) {
        Bm25Row r{s.integer(0), s.text(1), -s.real(2), {}};
        if (!skip.count(r.id) && rows.size() < want) rows.push_back(std::move(r));
      }
    }
    // Which of the query's words each row contains: the words highlight() marks in the row,
    // stemmed, against the query's stems.
    std::string hl_sql = "SELECT highlight(" + table + ", 0, char(1), char(2))" +
                         (kind == RecordKind::skill ? " || ' ' || highlight(skills_fts, 1, char(1), char(2))" : std::string()) +
                         " FROM " + table + " WHERE " + table + " MATCH ?1 AND rowid = ?2";
    Stmt hl(db(), hl_sql.c_str());
    auto stems = stems_of(words);
    for (auto& r : rows) {
      hl.bind(1, match).bind(2, r.rowid);
      std::vector<std::string> marked;
      if (hl.step()) marked = marked_words(hl.text(0));
      hl.reset();
      auto marked_stems = stems ? stems_of(marked) : std::nullopt;
      if (!marked_stems) {
        r.matched = join_words(marked);
        continue;
      }
      std::vector<bool> m(words.size(), false);
      for (size_t i = 0; i < words.size(); ++i)
        m[i] = !(*stems)[i].empty() &&
               std::find(marked_stems->begin(), marked_stems->end(), (*stems)[i]) != marked_stems->end();
      r.matched = matched_words(m);
    }
    return rows;
  }

  std::vector<RetrievalHit> bm25_top(RecordKind kind, const std::string& ref, const std::string& text, size_t want,
                                     const std::set<std::string>& skip) {
    std::vector<RetrievalHit> out;
    std::vector<std::string> words = query_words(text);
    if (words.empty() || want == 0) return out;
    for (auto& r : bm25_rows(kind, ref, words, want, skip)) {
      RetrievalHit h;
      h.kind = kind;
      h.id = r.id;
      h.score = r.score;
      h.backend = "bm25";
      h.reason = "bm25: matches " + (r.matched.empty() ? std::string("the query") : r.matched);
      out.push_back(std::move(h));
    }
    return out;
  }

  // The BM25 score of one record for `text` (0 when it matches none of its words).
  double bm25_score(RecordKind kind, const std::string& ref, const std::string& id, const std::string& text) {
    std::vector<std::string> words = query_words(text);
    if (words.empty()) return 0;
    if (const Bm25Memory* m = bm25_memory(kind, ref)) {
      auto d = m->doc_of_id.find(id);
      if (d == m->doc_of_id.end()) return 0;
      if (auto stems = stems_of(words)) {
        m->scores(*stems, bm25_scratch);
        return bm25_scratch[d->second];
      }
    }
    const std::string table = fts_table(kind);
    std::string sql = "SELECT " + bm25_expr(kind) + " FROM " + table + " WHERE " + table + " MATCH ?1 AND ref = ?2 AND id = ?3";
    Stmt s(db(), sql.c_str());
    s.bind(1, fts_match(words)).bind(2, ref).bind(3, id);
    return s.step() ? -s.real(0) : 0;
  }

  // ---- embeddings

  std::string tree_key(RecordKind kind, const std::string& ref) {
    Stmt s(db(), kind == RecordKind::task ? "SELECT tasks_tree FROM refs WHERE name = ?1" : "SELECT skills_tree FROM refs WHERE name = ?1");
    s.bind(1, ref);
    return s.step() ? s.text(0) : std::string();
  }

  // The matrix of a branch's records, from memory when its tree and the model are unchanged, else
  // from the cached vectors, embedding (in batches) only the records that have none.
  Result<CachedMatrix*> matrix(RecordKind kind, const std::string& ref) {
    const Embedder& e = *embedder;
    std::string key = tree_key(kind, ref) + "\n" + e.model;
    CachedMatrix& cm = cache[std::string(to_string(kind)) + " " + ref];
    if (!cm.key.empty() && cm.key == key) return &cm;
    cm = CachedMatrix{};

    const std::string k(to_string(kind));
    std::vector<Record> recs = records(kind, ref);
    const size_t n = recs.size();
    std::vector<std::string> texts(n), shas(n);
    std::vector<int64_t> stored(n, 0);  // rowid of the cached vector, 0 = none
    size_t d = 0;
    std::vector<size_t> missing;
    {
      Stmt get(db(), "SELECT rowid, length(vector) FROM embeddings WHERE kind = ?1 AND id = ?2 AND sha = ?3 AND model = ?4");
      for (size_t i = 0; i < n; ++i) {
        texts[i] = embedding_text(kind, recs[i].text, recs[i].doc);
        shas[i] = format::sha256_hex(texts[i]);
        get.bind(1, k).bind(2, recs[i].id).bind(3, shas[i]).bind(4, e.model);
        if (get.step()) {
          auto bytes = static_cast<size_t>(get.integer(1));
          if (d == 0) d = bytes / sizeof(float);
          if (bytes == 0 || bytes != d * sizeof(float))
            return Error::failed("the stored vectors of model '" + e.model + "' have " + std::to_string(d) + " and " +
                                     std::to_string(bytes / sizeof(float)) + " dimensions",
                                 "run 'skl index rebuild' to drop them");
          stored[i] = get.integer(0);
        }
        get.reset();
        if (!stored[i]) missing.push_back(i);
      }
    }
    std::unordered_map<size_t, std::vector<float>> fresh;  // the vectors embedded now, by record
    const size_t batch = std::max<size_t>(e.batch_size, 1);
    for (size_t b = 0; b < missing.size(); b += batch) {
      std::vector<std::string> inputs;
      for (size_t j = b; j < std::min(missing.size(), b + batch); ++j) inputs.push_back(texts[missing[j]]);
      auto got = e.embed(inputs);
      if (!got) return got.error();
      SKL_TRY_STATUS(check_vectors(e, *got, inputs.size()));
      if (d == 0) d = got->front().size();
      if (got->front().size() != d)
        return embedding_error(e, "returned vectors of " + std::to_string(got->front().size()) + " dimensions where " +
                                      std::to_string(d) + " are stored");
      // Each batch is stored as it arrives: a failure later keeps what was already paid for.
      exec(db(), "BEGIN IMMEDIATE");
      try {
        Stmt put(db(), "INSERT OR REPLACE INTO embeddings(kind, id, sha, model, vector) VALUES(?1, ?2, ?3, ?4, ?5)");
        for (size_t j = 0; j < inputs.size(); ++j) {
          size_t i = missing[b + j];
          auto& v = fresh[i] = std::move((*got)[j]);
          put.bind(1, k).bind(2, recs[i].id).bind(3, shas[i]).bind(4, e.model);
          put.bind_blob(5, v.data(), v.size() * sizeof(float));
          put.run();
        }
        exec(db(), "COMMIT");
      } catch (...) {
        sqlite3_exec(db(), "ROLLBACK", nullptr, nullptr, nullptr);
        throw;
      }
      embedded += inputs.size();
    }

    // The stored vectors are read straight into the matrix rows (incremental blob I/O).
    cm.m.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(d));
    advise_huge_pages(cm.m.data(), n * d * sizeof(float));
    sqlite3_blob* blob = nullptr;
    for (size_t i = 0; i < n; ++i) {
      float* row = cm.m.data() + i * d;
      if (auto f = fresh.find(i); f != fresh.end()) {
        std::copy(f->second.begin(), f->second.end(), row);
      } else {
        int rc = blob ? sqlite3_blob_reopen(blob, stored[i])
                      : sqlite3_blob_open(db(), "main", "embeddings", "vector", stored[i], 0, &blob);
        if (rc == SQLITE_OK) rc = sqlite3_blob_read(blob, row, static_cast<int>(d * sizeof(float)), 0);
        if (rc != SQLITE_OK) {
          sqlite3_blob_close(blob);
          throw Fatal(std::string("index: reading a stored vector: ") + sqlite3_errstr(rc));
        }
      }
      auto r = cm.m.row(static_cast<Eigen::Index>(i));
      float norm = r.norm();
      if (norm > 0) r /= norm;
      cm.ids.push_back(recs[i].id);
      cm.row_of[recs[i].id] = i;
    }
    sqlite3_blob_close(blob);
    if (n * d >= options.quantized_min_elements && n > 0) cm.quantized = quantize(cm.m);
    cm.key = key;
    return &cm;
  }

  // Unit query vectors for `texts`, in one call.
  Result<std::vector<Eigen::VectorXf>> embed_queries(const std::vector<std::string>& texts) {
    const Embedder& e = *embedder;
    auto got = e.embed(texts);
    if (!got) return got.error();
    SKL_TRY_STATUS(check_vectors(e, *got, texts.size()));
    std::vector<Eigen::VectorXf> out;
    for (const auto& v : *got) {
      Eigen::VectorXf q = Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()));
      float norm = q.norm();
      if (norm > 0) q /= norm;
      out.push_back(std::move(q));
    }
    return out;
  }

  Result<std::vector<RetrievalHit>> embedding_top(RecordKind kind, const std::string& ref, const Eigen::VectorXf& q,
                                                  size_t want, const std::set<std::string>& skip) {
    SKL_TRY(CachedMatrix * cm, matrix(kind, ref));
    std::vector<RetrievalHit> out;
    if (cm->m.rows() == 0 || want == 0) return out;
    if (cm->m.cols() != q.size())
      return Error::failed("the embedding model '" + embedder->model + "' returned " + std::to_string(q.size()) +
                               " dimensions for the query but " + std::to_string(cm->m.cols()) + " for the records",
                           "run 'skl index rebuild' to drop the stored vectors");
    for (const auto& s : top_cosine(*cm, q, want + skip.size())) {
      if (skip.count(cm->ids[s.row]) || out.size() == want) continue;
      RetrievalHit h;
      h.kind = kind;
      h.id = cm->ids[s.row];
      h.score = s.score;
      h.backend = "embedding";
      h.reason = "embedding: cosine " + fixed(s.score, 3) + " (" + embedder->model + ")";
      out.push_back(std::move(h));
    }
    return out;
  }

  Result<double> cosine_of(RecordKind kind, const std::string& ref, const std::string& id, const Eigen::VectorXf& q) {
    SKL_TRY(CachedMatrix * cm, matrix(kind, ref));
    auto it = cm->row_of.find(id);
    if (it == cm->row_of.end() || cm->m.cols() != q.size()) return 0.0;
    return static_cast<double>(cm->m.row(static_cast<Eigen::Index>(it->second)).dot(q));
  }

  // ---- one search

  Result<RetrievalResult> search(const std::string& ref, const RetrievalQuery& q) {
    if (q.text.find_first_not_of(" \t\r\n") == std::string::npos) return Error::invalid("the instruction is empty");
    if (q.k == 0) return Error::invalid("k must be at least 1");
    embedded = 0;
    RetrievalResult res;
    res.ref = ref;
    res.backend = embedder ? "embedding" : "bm25";
    res.task_count = count(RecordKind::task, ref);
    res.skill_count = count(RecordKind::skill, ref);

    // What the hint names.
    std::vector<std::string> phrases = q.hint.empty() ? std::vector<std::string>{} : task_phrases_in_hint(q.hint);
    std::vector<Eigen::VectorXf> qv;  // the instruction, then each phrase
    if (embedder) {
      std::vector<std::string> texts{q.text};
      if (q.tasks) texts.insert(texts.end(), phrases.begin(), phrases.end());
      SKL_TRY(auto v, embed_queries(texts));
      qv = std::move(v);
    }
    auto score_for_query = [&](RecordKind kind, const std::string& id) -> Result<double> {
      if (embedder) return cosine_of(kind, ref, id, qv[0]);
      return bm25_score(kind, ref, id, q.text);
    };

    std::vector<RetrievalHit> forced_skills, forced_tasks;
    std::set<std::string> forced_skill_ids, forced_task_ids;
    if (q.skills && !q.hint.empty()) {
      std::vector<std::string> names;
      std::map<std::string, std::string> id_of;
      {
        Stmt s(db(), "SELECT name, id FROM skills WHERE ref = ?1 ORDER BY name");
        s.bind(1, ref);
        while (s.step()) {
          names.push_back(s.text(0));
          id_of[names.back()] = s.text(1);
        }
      }
      auto named = names_in_hint(q.hint, names);
      std::set<std::string> words_used;
      for (const auto& n : named) {
        words_used.insert(n.word);
        RetrievalHit h;
        h.kind = RecordKind::skill;
        h.id = id_of[n.name];
        if (!forced_skill_ids.insert(h.id).second) continue;
        h.forced = true;
        h.backend = res.backend;
        h.reason = n.distance == 0 ? "forced by the hint, which names '" + n.name + "'"
                                   : "forced by the hint: its '" + n.word + "' is " + std::to_string(n.distance) + " edit" +
                                         (n.distance == 1 ? "" : "s") + " from this name";
        SKL_TRY(double sc, score_for_query(RecordKind::skill, h.id));
        h.score = sc;
        forced_skills.push_back(std::move(h));
      }
      // A snake_case word that named nothing is most likely a skill the user expected to exist.
      size_t i = 0;
      const std::string& hint = q.hint;
      while (i < hint.size()) {
        if (!is_ident_start(hint[i]) || (i > 0 && (is_ident_char(hint[i - 1]) || hint[i - 1] == '-'))) {
          ++i;
          continue;
        }
        size_t s = i;
        while (i < hint.size() && is_ident_char(hint[i])) ++i;
        std::string w = hint.substr(s, i - s);
        if (w.find('_') != std::string::npos && w.find_first_not_of('_') != std::string::npos && !words_used.count(w))
          res.notes.push_back("the hint names no skill '" + w + "' on this branch (nor one within 2 edits)");
      }
    }
    if (q.tasks && !q.hint.empty()) {
      static const std::regex k_task_id(R"(\btk-[0-9a-f]{16}\b)");
      for (std::sregex_iterator it(q.hint.begin(), q.hint.end(), k_task_id), end; it != end; ++it) {
        std::string id = it->str();
        Stmt s(db(), "SELECT 1 FROM tasks WHERE ref = ?1 AND id = ?2");
        s.bind(1, ref).bind(2, id);
        if (!s.step()) {
          res.notes.push_back("the hint names task " + id + ", which is not on this branch");
          continue;
        }
        if (!forced_task_ids.insert(id).second) continue;
        RetrievalHit h;
        h.kind = RecordKind::task;
        h.id = id;
        h.forced = true;
        h.backend = res.backend;
        h.reason = "forced by the hint, which names " + id;
        SKL_TRY(double sc, score_for_query(RecordKind::task, id));
        h.score = sc;
        forced_tasks.push_back(std::move(h));
      }
      for (size_t p = 0; p < phrases.size(); ++p) {
        std::vector<RetrievalHit> best;
        if (embedder) {
          SKL_TRY(auto b, embedding_top(RecordKind::task, ref, qv[1 + p], 1, forced_task_ids));
          best = std::move(b);
        } else {
          best = bm25_top(RecordKind::task, ref, phrases[p], 1, forced_task_ids);
        }
        if (best.empty()) {
          res.notes.push_back("no task matches the hint's '" + phrases[p] + "'");
          continue;
        }
        RetrievalHit h = std::move(best.front());
        forced_task_ids.insert(h.id);
        h.forced = true;
        h.reason = "forced by the hint: best match for '" + phrases[p] + "' (" + h.backend + " " + fixed(h.score, 3) + ")";
        SKL_TRY(double sc, score_for_query(RecordKind::task, h.id));
        h.score = sc;
        forced_tasks.push_back(std::move(h));
      }
    }

    // The ranked records fill the slots the forced ones left.
    auto fill = [&](RecordKind kind, std::vector<RetrievalHit> forced, const std::set<std::string>& skip,
                    std::vector<RetrievalHit>& dest) -> Status {
      size_t want = q.k > forced.size() ? q.k - forced.size() : 0;
      std::vector<RetrievalHit> ranked;
      if (embedder) {
        SKL_TRY(auto r, embedding_top(kind, ref, qv[0], want, skip));
        ranked = std::move(r);
      } else {
        ranked = bm25_top(kind, ref, q.text, want, skip);
      }
      dest = std::move(forced);
      for (auto& h : ranked) dest.push_back(std::move(h));
      for (auto& h : dest) describe(h, ref);
      return ok();
    };
    if (q.tasks) SKL_TRY_STATUS(fill(RecordKind::task, std::move(forced_tasks), forced_task_ids, res.tasks));
    if (q.skills) SKL_TRY_STATUS(fill(RecordKind::skill, std::move(forced_skills), forced_skill_ids, res.skills));
    res.embedded = embedded;
    return res;
  }
};

Retriever::Retriever(Index& index, std::optional<Embedder> embedder, RetrieverOptions options)
    : m_impl(std::make_unique<Impl>(index, std::move(embedder), options)) {}
Retriever::~Retriever() = default;

Result<RetrievalResult> Retriever::search(const std::string& ref, const RetrievalQuery& q) { return m_impl->search(ref, q); }

static Result<RetrievalResult> search_once(Repo& repo, const RetrievalQuery& q, const std::optional<Embedder>& embedder,
                                           const std::string& rev);

Result<RetrievalResult> search(Repo& repo, const RetrievalQuery& q, const std::optional<Embedder>& embedder,
                               const std::string& rev) {
  std::optional<Result<RetrievalResult>> out;
  with_index_repair(repo.impl(), [&] { out.emplace(search_once(repo, q, embedder, rev)); });
  return std::move(*out);
}

static Result<RetrievalResult> search_once(Repo& repo, const RetrievalQuery& q, const std::optional<Embedder>& embedder,
                                           const std::string& rev) {
  RepoImpl& r = repo.impl();
  std::string ref, pin;
  if (rev.empty()) {
    SKL_TRY(std::string b, r.head_branch_ref());
    ref = b;
  } else if (r.ref_target("refs/heads/" + rev)) {
    ref = "refs/heads/" + rev;
  } else {
    // Any other revision (a tag, a commit, main~3) is indexed on its own, not through a branch.
    auto commit = resolve_commit(repo, rev);
    if (!commit && commit.error().kind == ErrorKind::not_found)
      return Error::not_found("no branch or commit '" + rev + "'", "run 'skl branch' to list the branches");
    if (!commit) return commit.error();  // a revision that names no commit (a tree, a blob)
    pin = *commit;
  }
  Index& index = r.updated_index();
  if (!pin.empty()) ref = index.pin_commit(pin);
  // One search: the in-memory BM25 copy and the int8 matrix cost more to build than they save
  // on a single query (bench/retrieval/README.md); a long-lived Retriever uses them.
  RetrieverOptions one_shot;
  one_shot.bm25_memory_min_records = SIZE_MAX;
  one_shot.quantized_min_elements = SIZE_MAX;
  Retriever retriever(index, embedder, one_shot);
  return retriever.search(ref, q);
}

}  // namespace skl::engine
