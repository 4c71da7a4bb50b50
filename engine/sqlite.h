// Internal to engine/: the thin SQLite layer the index (index.cpp) and retrieval (retrieval.cpp)
// share. Failures of SQLite are broken invariants of a projection that can be rebuilt, so they
// throw SqliteError (a Fatal with SQLite's result code); callers turn them into messages.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "repo_format/result.h"

namespace skl::engine::sqlite {

struct SqliteError : Fatal {
  int code;
  SqliteError(int c, const std::string& m) : Fatal(m), code(c) {}
};

inline void exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string m = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw SqliteError(rc, "index: " + m);
  }
}

// A prepared statement, finalized with its scope.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : m_db(db) {
    int rc = sqlite3_prepare_v2(db, sql, -1, &m_s, nullptr);
    if (rc != SQLITE_OK) throw SqliteError(rc, std::string("index: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(m_s); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, std::string_view v) {
    sqlite3_bind_text(m_s, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, int64_t v) {
    sqlite3_bind_int64(m_s, i, v);
    return *this;
  }
  Stmt& bind_blob(int i, const void* p, size_t n) {
    sqlite3_bind_blob(m_s, i, p, static_cast<int>(n), SQLITE_TRANSIENT);
    return *this;
  }
  // True while there is a row.
  bool step() {
    int rc = sqlite3_step(m_s);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw SqliteError(rc, std::string("index: ") + sqlite3_errmsg(m_db));
  }
  // One step, then ready to be bound and run again.
  void run() {
    step();
    reset();
  }
  void reset() {
    sqlite3_reset(m_s);
    sqlite3_clear_bindings(m_s);
  }
  std::string text(int col) const {
    auto v = view(col);
    return std::string(v.data(), v.size());
  }
  // Valid until the next step() or reset().
  std::string_view view(int col) const {
    auto* p = reinterpret_cast<const char*>(sqlite3_column_text(m_s, col));
    if (!p) return {};
    return {p, static_cast<size_t>(sqlite3_column_bytes(m_s, col))};
  }
  void text_to(int col, std::string& out) const {
    auto v = view(col);
    out.assign(v.data(), v.size());
  }
  double real(int col) const { return sqlite3_column_double(m_s, col); }
  int64_t integer(int col) const { return sqlite3_column_int64(m_s, col); }

 private:
  sqlite3* m_db;
  sqlite3_stmt* m_s = nullptr;
};

}  // namespace skl::engine::sqlite
