#include "engine/retrieval.h"
#include "repo_format/sha256.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "engine/merge.h"
#include "engine/sqlite.h"
#include "engine/tasks.h"
#include "tests/engine/fixture.h"

namespace skl::engine {
namespace {

using skl::testing::fails_with;
using skl::testing::must;

// A deterministic stand-in for the embedding service. By default a text's vector counts its
// letters a–z (so similar spellings are close and the expected cosine is easy to compute here);
// `fixed` gives chosen texts chosen vectors; `random_dim` > 0 gives every text a Gaussian vector
// seeded by the text's SHA-256 instead. Records every input and every batch.
struct FakeEmbedder {
  std::vector<std::string> inputs;
  std::vector<size_t> batches;
  std::map<std::string, std::vector<float>> fixed;
  size_t random_dim = 0;
  int fail_at_call = -1;  // this call (0-based) returns an error
  int calls = 0;

  static std::vector<float> letters(const std::string& text) {
    std::vector<float> v(26, 0.0f);
    for (char c : text)
      if (c >= 'a' && c <= 'z') v[static_cast<size_t>(c - 'a')] += 1;
    return v;
  }
  std::vector<float> vector_of(const std::string& text) const {
    if (auto it = fixed.find(text); it != fixed.end()) return it->second;
    if (random_dim == 0) return letters(text);
    std::mt19937_64 gen(std::stoull(format::sha256_hex(text).substr(0, 16), nullptr, 16));
    std::normal_distribution<float> normal;
    std::vector<float> v(random_dim);
    for (auto& x : v) x = normal(gen);
    return v;
  }
  Embedder make(const std::string& model = "fake-1", size_t batch = 64) {
    return {[this](const std::vector<std::string>& in) -> Result<std::vector<std::vector<float>>> {
              if (calls++ == fail_at_call) return Error::environment("the embedding service is unreachable");
              batches.push_back(in.size());
              std::vector<std::vector<float>> out;
              for (const auto& t : in) {
                inputs.push_back(t);
                out.push_back(vector_of(t));
              }
              return out;
            },
            model, batch};
  }
  size_t count(const std::string& text) const { return static_cast<size_t>(std::count(inputs.begin(), inputs.end(), text)); }
};

double cosine(const std::vector<float>& a, const std::vector<float>& b) {
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) ab += double(a[i]) * b[i], aa += double(a[i]) * a[i], bb += double(b[i]) * b[i];
  return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0;
}

std::vector<std::string> ids(const std::vector<RetrievalHit>& hits) {
  std::vector<std::string> out;
  for (const auto& h : hits) out.push_back(h.id);
  return out;
}
std::vector<std::string> texts(const std::vector<RetrievalHit>& hits) {
  std::vector<std::string> out;
  for (const auto& h : hits) out.push_back(h.text);
  return out;
}

std::string task_id(int n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "tk-%016x", n);
  return buf;
}

class RetrievalTest : public skl::testing::RepoTest {
 protected:
  const std::string k_main = "refs/heads/main";

  void SetUp() override {
    RepoTest::SetUp();
    propose_doc("stack_blocks", "Stack blocks on top of each other, largest first.");
    propose_doc("move_block_next_to_reference", "Move a block next to a reference block, leaving a gap.");
    propose_doc("open_drawer",
                "Open a drawer by pulling its handle.\n\n    The handle is found from the scene; the drawer must be closed.");
    propose_doc("sort_by_color", "Sort the objects on the table into rows by colour.");
    m_skill = must(resolve_skill(repo(), {"stack_blocks", ""})).id;
  }

  void propose_doc(const std::string& name, const std::string& doc) {
    must(propose_skill(repo(), name, "def " + name + "(scene):\n    \"\"\"" + doc + "\"\"\"\n", "propose " + name), "propose");
  }

  format::Task task(int n, const std::string& instruction) {
    format::Task t;
    t.id = task_id(n);
    t.skill_id = m_skill;
    t.instruction = instruction;
    t.code = "pass\n";
    t.created = "2026-01-01T00:00:00Z";
    return t;
  }

  // Writes the task records in one commit, as accepting tasks does.
  void commit_tasks(const std::vector<format::Task>& tasks, const std::string& subject = "add tasks") {
    must(impl().write_op("task", subject, [&](Writer& w) -> Status {
      std::vector<FileEdit> edits;
      for (const auto& t : tasks) edits.push_back({format::task_path(t.id), format::canonical(format::to_json(t))});
      format::CommitMessage m;
      m.subject = subject;
      m.add(format::k_trailer_event, "task");
      SKL_TRY(git_oid id, w.commit(edits, m));
      (void)id;
      return ok();
    }), "commit tasks");
  }

  void add_standard_tasks() {
    commit_tasks({task(1, "stack the red blocks on the blue block"),
                  task(2, "put the green cylinder next to the yellow block"),
                  task(3, "open the top drawer of the cabinet"),
                  task(4, "line up the blocks by size along the table edge"),
                  task(5, "push the cup to the edge of the table"),
                  task(6, "sort the blocks by colour into two rows")});
  }

  RetrievalResult find(const RetrievalQuery& q, const std::optional<Embedder>& e = std::nullopt) {
    return must(search(repo(), q, e), "search");
  }
  RetrievalResult find(const std::string& text, size_t k = 10, const std::string& hint = "") {
    RetrievalQuery q;
    q.text = text;
    q.k = k;
    q.hint = hint;
    return find(q);
  }

  std::string m_skill;
};

// ---- BM25 ----------------------------------------------------------------------------------

TEST_F(RetrievalTest, Bm25RanksTheObviouslyRelevantTaskFirst) {
  add_standard_tasks();
  auto r = find("stack two red blocks");
  EXPECT_EQ(r.backend, "bm25");
  ASSERT_FALSE(r.tasks.empty());
  EXPECT_EQ(r.tasks[0].id, task_id(1));
  EXPECT_EQ(r.tasks[0].text, "stack the red blocks on the blue block");
  EXPECT_EQ(r.tasks[0].detail, "stack_blocks");  // the skill it was accepted for
  EXPECT_EQ(r.tasks[0].skill_id, m_skill);
  EXPECT_EQ(r.tasks[0].backend, "bm25");
  EXPECT_FALSE(r.tasks[0].forced);
  // The porter stemmer: "blocks" in the query matches "blocks" and "block".
  EXPECT_NE(r.tasks[0].reason.find("stack"), std::string::npos) << r.tasks[0].reason;
  EXPECT_NE(r.tasks[0].reason.find("red"), std::string::npos) << r.tasks[0].reason;
  for (size_t i = 1; i < r.tasks.size(); ++i) EXPECT_GE(r.tasks[i - 1].score, r.tasks[i].score);
  EXPECT_GT(r.tasks[0].score, r.tasks.back().score);
  EXPECT_EQ(r.task_count, 6u);
  // A task sharing no word with the query is not retrieved.
  for (const auto& h : r.tasks) EXPECT_NE(h.id, task_id(3));

  auto d = find("open the drawer");
  ASSERT_FALSE(d.tasks.empty());
  EXPECT_EQ(d.tasks[0].id, task_id(3));
  ASSERT_FALSE(d.skills.empty());
  EXPECT_EQ(d.skills[0].text, "open_drawer");
  EXPECT_EQ(d.skills[0].detail, "Open a drawer by pulling its handle.");
}

TEST_F(RetrievalTest, SkillsAreSearchedByTheirWholeDocstring) {
  // Only the docstring's second paragraph mentions the handle's whereabouts.
  auto r = find("where is the scene's handle found");
  ASSERT_FALSE(r.skills.empty());
  EXPECT_EQ(r.skills[0].text, "open_drawer");
  auto c = find("arrange things by colour");
  ASSERT_FALSE(c.skills.empty());
  EXPECT_EQ(c.skills[0].text, "sort_by_color");
}

TEST_F(RetrievalTest, TopKLimitsEachKind) {
  std::vector<format::Task> many;
  for (int i = 0; i < 12; ++i) many.push_back(task(100 + i, "move block number " + std::to_string(i) + " to the left"));
  commit_tasks(many);
  auto r = find("move the block left", 3);
  EXPECT_EQ(r.tasks.size(), 3u);
  auto all = find("move the block left", 100);
  EXPECT_EQ(all.tasks.size(), 12u);
  // Equal scores are ordered by id, so the order is stable.
  for (size_t i = 1; i < all.tasks.size(); ++i) {
    if (all.tasks[i - 1].score == all.tasks[i].score) {
      EXPECT_LT(all.tasks[i - 1].id, all.tasks[i].id);
    }
  }
  auto all_ids = ids(all.tasks);
  EXPECT_EQ(ids(r.tasks), std::vector<std::string>(all_ids.begin(), all_ids.begin() + 3));
}

TEST_F(RetrievalTest, OnlyTheWantedKindsAndOnlyTheBranch) {
  add_standard_tasks();
  RetrievalQuery q;
  q.text = "stack the blocks";
  q.skills = false;
  auto r = find(q);
  EXPECT_FALSE(r.tasks.empty());
  EXPECT_TRUE(r.skills.empty());

  must(create_branch(repo(), "feature", ""), "branch");
  must(switch_branch(repo(), "feature", false), "switch");
  commit_tasks({task(50, "stack the wooden cubes into a tower")});
  auto on_feature = find("wooden tower");
  ASSERT_EQ(on_feature.tasks.size(), 1u);
  EXPECT_EQ(on_feature.tasks[0].id, task_id(50));
  auto on_main = must(search(repo(), {"wooden tower", "", 10, true, true}, std::nullopt, "main"));
  EXPECT_TRUE(on_main.tasks.empty());
  EXPECT_TRUE(fails_with(search(repo(), {"x", "", 10, true, true}, std::nullopt, "nope"), ErrorKind::not_found, "nope"));
}

// skl eval --library REV: a commit no branch is at is searched as it was, its index rows stay out
// of the comparison with a rebuild, and only the last few such commits are kept.
TEST_F(RetrievalTest, AnyRevisionIsSearchedAtTheCommitItNames) {
  commit_tasks({task(1, "stack the red blocks on the blue block")});
  std::string before = must(resolve_commit(repo(), "HEAD"), "HEAD");
  commit_tasks({task(2, "stack the wooden cubes into a tower")});
  must(remove_skill(repo(), "sort_by_color", ""), "rm");
  RetrievalQuery q{"stack wooden tower sort colour", "", 10, true, true};
  auto now = must(search(repo(), q), "now");
  EXPECT_EQ(ids(now.tasks), (std::vector<std::string>{task_id(2), task_id(1)}));
  auto now_names = texts(now.skills);
  EXPECT_EQ(std::count(now_names.begin(), now_names.end(), "sort_by_color"), 0);
  for (const std::string& rev : {before, std::string("main~2"), before.substr(0, 12)}) {
    auto then = must(search(repo(), q, std::nullopt, rev), rev.c_str());
    EXPECT_EQ(then.ref, "commit:" + before) << rev;
    EXPECT_EQ(ids(then.tasks), (std::vector<std::string>{task_id(1)})) << rev;
    auto names = texts(then.skills);
    EXPECT_EQ(std::count(names.begin(), names.end(), "sort_by_color"), 1) << rev;
    EXPECT_EQ(then.skill_count, 4u) << rev;
  }
  EXPECT_EQ(incremental_dump(), rebuilt_dump());
  // The branch moving on leaves the pinned commit as it was.
  commit_tasks({task(3, "stack a wooden pyramid")});
  EXPECT_EQ(ids(must(search(repo(), q, std::nullopt, before)).tasks), (std::vector<std::string>{task_id(1)}));
  EXPECT_TRUE(fails_with(search(repo(), q, std::nullopt, "v9-no-such"), ErrorKind::not_found, "v9-no-such"));
  // Four pins at most: the oldest makes room.
  std::vector<std::string> commits;
  for (int i = 0; i < 5; ++i) {
    commit_tasks({task(10 + i, "task number " + std::to_string(i))});
    commits.push_back(must(resolve_commit(repo(), "HEAD")));
  }
  commit_tasks({task(20, "the tip")});
  for (const auto& c : commits) must(search(repo(), q, std::nullopt, c), c.c_str());
  int pins = 0;
  {
    sqlite::Stmt s(impl().updated_index().db(), "SELECT count(*) FROM refs WHERE name LIKE 'commit:%'");
    s.step();
    pins = static_cast<int>(s.integer(0));
  }
  EXPECT_EQ(pins, 4);
  EXPECT_EQ(must(search(repo(), q, std::nullopt, commits[0])).task_count, 4u);  // pinned again: tasks 1–3 and 10
}

TEST_F(RetrievalTest, RefusesAnEmptyQuery) {
  EXPECT_TRUE(fails_with(search(repo(), {"  ", "", 10, true, true}), ErrorKind::invalid, "empty"));
  EXPECT_TRUE(fails_with(search(repo(), {"stack", "", 0, true, true}), ErrorKind::invalid, "k must"));
  // Only stop words: nothing to match, no error.
  auto r = find("the of and");
  EXPECT_TRUE(r.tasks.empty());
  EXPECT_TRUE(r.skills.empty());
}

// ---- embeddings ----------------------------------------------------------------------------

TEST_F(RetrievalTest, EmbeddingPathRanksByCosine) {
  add_standard_tasks();
  FakeEmbedder fake;
  // A query sharing no word with the stacking task, given that task's own vector: only the
  // embedding path can find it.
  fake.fixed["heap crimson cubes"] = FakeEmbedder::letters("stack the red blocks on the blue block");
  RetrievalQuery q;
  q.text = "heap crimson cubes";
  auto bm25 = find(q);
  EXPECT_TRUE(bm25.tasks.empty());
  auto r = find(q, fake.make());
  EXPECT_EQ(r.backend, "embedding");
  ASSERT_EQ(r.tasks.size(), 6u);
  EXPECT_EQ(r.tasks[0].id, task_id(1));
  EXPECT_NEAR(r.tasks[0].score, 1.0, 1e-5);
  EXPECT_EQ(r.tasks[0].backend, "embedding");
  EXPECT_NE(r.tasks[0].reason.find("cosine 1.000"), std::string::npos) << r.tasks[0].reason;

  // The order and the scores are the cosines computed here, for a query with no fixed vector.
  q.text = "line the blocks up by size";
  auto s = find(q, fake.make());
  std::vector<std::pair<double, std::string>> expected;
  for (const auto& h : s.tasks) expected.push_back({cosine(fake.letters(q.text), fake.letters(h.text)), h.id});
  ASSERT_EQ(expected.size(), 6u);
  for (size_t i = 0; i < s.tasks.size(); ++i) EXPECT_NEAR(s.tasks[i].score, expected[i].first, 1e-5) << s.tasks[i].text;
  for (size_t i = 1; i < s.tasks.size(); ++i) EXPECT_GE(s.tasks[i - 1].score, s.tasks[i].score);
  EXPECT_EQ(s.tasks[0].id, task_id(4));
  // Skills are embedded as name and docstring.
  EXPECT_EQ(fake.count("open_drawer\nOpen a drawer by pulling its handle.\n\nThe handle is found from the scene; the drawer "
                       "must be closed."),
            1u);
}

TEST_F(RetrievalTest, VectorsOfUnchangedRecordsAreNotRecomputed) {
  add_standard_tasks();
  FakeEmbedder fake;
  RetrievalQuery q;
  q.text = "stack red blocks";
  auto first = find(q, fake.make("fake-1", 4));
  EXPECT_EQ(first.embedded, 10u);  // 6 tasks and 4 skills
  for (size_t b : fake.batches) EXPECT_LE(b, 4u);
  EXPECT_EQ(fake.count("stack the red blocks on the blue block"), 1u);
  size_t after_first = fake.inputs.size();

  // A second search, and one from a new process: only the query is embedded.
  auto second = find(q, fake.make("fake-1", 4));
  EXPECT_EQ(second.embedded, 0u);
  reopen();
  auto third = find(q, fake.make("fake-1", 4));
  EXPECT_EQ(third.embedded, 0u);
  EXPECT_EQ(fake.inputs.size(), after_first + 2);
  EXPECT_EQ(fake.count("stack red blocks"), 3u);
  EXPECT_EQ(ids(second.tasks), ids(first.tasks));

  // One task edited: only it is embedded again.
  auto edited = task(2, "put the green cylinder on top of the yellow block");
  commit_tasks({edited}, "edit a task");
  auto fourth = find(q, fake.make("fake-1", 4));
  EXPECT_EQ(fourth.embedded, 1u);
  EXPECT_EQ(fake.count(edited.instruction), 1u);
  EXPECT_EQ(fake.inputs.size(), after_first + 2 + 2);

  // A long-lived retriever keeps the matrix in memory and reloads it when the tasks change.
  Retriever kept(impl().updated_index(), fake.make("fake-1", 4));
  auto a = must(kept.search(k_main, q));
  EXPECT_EQ(a.embedded, 0u);
  commit_tasks({task(7, "stack the small red blocks")}, "one more");
  impl().updated_index();
  auto b = must(kept.search(k_main, q));
  EXPECT_EQ(b.embedded, 1u);
  EXPECT_EQ(b.task_count, 7u);
  auto b_ids = ids(b.tasks);
  EXPECT_NE(std::find(b_ids.begin(), b_ids.end(), task_id(7)), b_ids.end());
}

TEST_F(RetrievalTest, AModelChangeReEmbeds) {
  add_standard_tasks();
  FakeEmbedder fake;
  RetrievalQuery q;
  q.text = "open a drawer";
  EXPECT_EQ(find(q, fake.make("model-a")).embedded, 10u);
  EXPECT_EQ(find(q, fake.make("model-b")).embedded, 10u);
  // Both models' vectors stay: switching back costs nothing.
  EXPECT_EQ(find(q, fake.make("model-a")).embedded, 0u);
  EXPECT_EQ(find(q, fake.make("model-b")).embedded, 0u);
}

TEST_F(RetrievalTest, AFailedEmbeddingCallKeepsTheBatchesBefore) {
  add_standard_tasks();
  FakeEmbedder fake;
  fake.fail_at_call = 2;  // the second batch of records (the first call embeds the query)
  RetrievalQuery q;
  q.text = "open a drawer";
  auto r = search(repo(), q, fake.make("fake-1", 4));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::environment);
  EXPECT_NE(r.error().message.find("unreachable"), std::string::npos);
  auto again = find(q, fake.make("fake-1", 4));
  EXPECT_EQ(again.embedded, 10u - 4u);  // the first batch of 4 was stored

  // A service that answers with the wrong number of vectors is an error, not a crash.
  Embedder bad{[](const std::vector<std::string>& in) -> Result<std::vector<std::vector<float>>> {
                 return std::vector<std::vector<float>>(in.size() + 1, std::vector<float>(3, 1.0f));
               },
               "bad", 64};
  EXPECT_TRUE(fails_with(search(repo(), q, bad), ErrorKind::failed, "returned 2 vectors for 1 texts"));
}

TEST_F(RetrievalTest, TheInt8FirstPassFindsTheSameTopK) {
  std::vector<format::Task> many;
  for (int i = 0; i < 300; ++i) many.push_back(task(1000 + i, "task number " + std::to_string(i)));
  commit_tasks(many);
  FakeEmbedder fake;
  fake.random_dim = 40;  // not a multiple of 16: the int8 rows are padded
  Index& index = impl().updated_index();
  Retriever exact(index, fake.make()), quantized(index, fake.make(), RetrieverOptions{0});
  for (int i = 0; i < 20; ++i) {
    RetrievalQuery q;
    q.text = "query " + std::to_string(i);
    q.k = 10;
    auto a = must(exact.search(k_main, q));
    auto b = must(quantized.search(k_main, q));
    ASSERT_EQ(ids(a.tasks), ids(b.tasks)) << q.text;
    for (size_t j = 0; j < a.tasks.size(); ++j) EXPECT_NEAR(a.tasks[j].score, b.tasks[j].score, 1e-5);
    // And the exact scan agrees with a brute force here.
    std::vector<std::pair<double, std::string>> brute;
    for (const auto& t : many) brute.push_back({cosine(fake.vector_of(q.text), fake.vector_of(t.instruction)), t.id});
    std::sort(brute.begin(), brute.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    for (size_t j = 0; j < a.tasks.size(); ++j) EXPECT_EQ(a.tasks[j].id, brute[j].second);
  }
}

TEST_F(RetrievalTest, TheInMemoryBm25EqualsFts5) {
  add_standard_tasks();
  std::vector<format::Task> more;
  for (int i = 0; i < 40; ++i)
    more.push_back(task(200 + i, std::string(i % 3 ? "slide" : "stack") + " block " + std::to_string(i % 7) + " onto the " +
                                     (i % 2 ? "red" : "blue blue") + " tray"));
  commit_tasks(more);
  // Another branch's rows count in FTS5's statistics; the in-memory copy must count them too.
  must(create_branch(repo(), "feature", ""), "branch");
  must(switch_branch(repo(), "feature", false), "switch");
  commit_tasks({task(300, "stack the red tray on the shelf"), task(301, "slide it")});
  must(switch_branch(repo(), "main", false), "switch");
  Index& index = impl().updated_index();
  RetrieverOptions in_memory;
  in_memory.bm25_memory_min_records = 0;
  Retriever fts(index), memory(index, std::nullopt, in_memory);
  for (std::string text : {"stack the red blocks", "slide block 3 onto the blue tray", "open drawer", "tray tray red",
                           "blocks and block", "a\xe2\x86\x92" "b stack"}) {
    for (std::string hint : {"", "use open_drawer; like the task where we stacked blue"}) {
      RetrievalQuery q{text, hint, 8, true, true};
      auto a = must(fts.search(k_main, q));
      auto b = must(memory.search(k_main, q));
      ASSERT_EQ(ids(a.tasks), ids(b.tasks)) << text;
      ASSERT_EQ(ids(a.skills), ids(b.skills)) << text;
      for (size_t i = 0; i < a.tasks.size(); ++i) {
        EXPECT_EQ(a.tasks[i].score, b.tasks[i].score) << text << " " << a.tasks[i].id;  // bit for bit
        EXPECT_EQ(a.tasks[i].reason, b.tasks[i].reason);
      }
      for (size_t i = 0; i < a.skills.size(); ++i) EXPECT_EQ(a.skills[i].score, b.skills[i].score) << text;
    }
  }
  // The copy follows the index.
  commit_tasks({task(400, "stack everything on the windowsill")}, "one more");
  impl().updated_index();
  auto r = must(memory.search(k_main, {"windowsill", "", 10, true, false}));
  ASSERT_EQ(r.tasks.size(), 1u);
  EXPECT_EQ(r.tasks[0].id, task_id(400));
}

// ---- hints ---------------------------------------------------------------------------------

TEST_F(RetrievalTest, HintsForceNamedSkillsAndMisspeltOnes) {
  add_standard_tasks();
  auto r = find("open the drawer", 10, "use move_block_next_to_reference, and stak_blocks too");
  ASSERT_GE(r.skills.size(), 3u);
  EXPECT_EQ(r.skills[0].text, "move_block_next_to_reference");
  EXPECT_TRUE(r.skills[0].forced);
  EXPECT_NE(r.skills[0].reason.find("names 'move_block_next_to_reference'"), std::string::npos) << r.skills[0].reason;
  EXPECT_EQ(r.skills[1].text, "stack_blocks");
  EXPECT_TRUE(r.skills[1].forced);
  EXPECT_NE(r.skills[1].reason.find("'stak_blocks' is 1 edit"), std::string::npos) << r.skills[1].reason;
  EXPECT_EQ(r.skills[2].text, "open_drawer");
  EXPECT_FALSE(r.skills[2].forced);
  EXPECT_TRUE(r.notes.empty());
  // Forced records take slots first.
  auto one = find("open the drawer", 1, "use move_block_next_to_reference and stack_blocks");
  EXPECT_EQ(texts(one.skills), (std::vector<std::string>{"move_block_next_to_reference", "stack_blocks"}));
  // A snake_case word naming nothing is reported.
  auto none = find("open the drawer", 10, "use frobnicate_widget");
  EXPECT_EQ(none.skills.size(), 1u);
  ASSERT_EQ(none.notes.size(), 1u);
  EXPECT_NE(none.notes[0].find("frobnicate_widget"), std::string::npos);
}

TEST_F(RetrievalTest, HintsForceTheTaskWhere) {
  add_standard_tasks();
  auto r = find("push the cup somewhere", 10, "like the task where we stacked the red blocks");
  ASSERT_FALSE(r.tasks.empty());
  EXPECT_EQ(r.tasks[0].id, task_id(1));
  EXPECT_TRUE(r.tasks[0].forced);
  EXPECT_NE(r.tasks[0].reason.find("best match for 'we stacked the red blocks'"), std::string::npos) << r.tasks[0].reason;
  // The forced task is not listed twice, and the query's own best match follows.
  auto r_ids = ids(r.tasks);
  EXPECT_EQ(std::count(r_ids.begin(), r_ids.end(), task_id(1)), 1);
  ASSERT_GE(r.tasks.size(), 2u);
  EXPECT_EQ(r.tasks[1].id, task_id(5));
  // By id, and with embeddings.
  auto by_id = find("push the cup somewhere", 10, "as in " + task_id(3));
  EXPECT_EQ(by_id.tasks[0].id, task_id(3));
  EXPECT_TRUE(by_id.tasks[0].forced);
  FakeEmbedder fake;
  fake.fixed["we piled up the scarlet cubes"] = FakeEmbedder::letters("stack the red blocks on the blue block");
  RetrievalQuery q;
  q.text = "push the cup somewhere";
  q.hint = "do it like the one where we piled up the scarlet cubes";
  auto e = find(q, fake.make());
  EXPECT_EQ(e.tasks[0].id, task_id(1));
  EXPECT_TRUE(e.tasks[0].forced);
  EXPECT_EQ(e.tasks[0].backend, "embedding");
  auto unknown = find("push the cup somewhere", 10, "like the task where we juggled");
  ASSERT_EQ(unknown.notes.size(), 1u);
  EXPECT_NE(unknown.notes[0].find("we juggled"), std::string::npos);
}

// ---- the index -------------------------------------------------------------------------------

TEST_F(RetrievalTest, ARebuiltIndexRetrievesTheSame) {
  add_standard_tasks();
  commit_tasks({task(2, "put the green cylinder on the yellow block")}, "edit");
  must(remove_skill(repo(), "sort_by_color", ""), "rm");
  auto snapshot = [](const RetrievalResult& r) {
    std::string s;
    for (const auto* list : {&r.tasks, &r.skills})
      for (const auto& h : *list) s += h.id + " " + std::to_string(h.score) + " " + h.reason + "\n";
    return s;
  };
  FakeEmbedder fake;
  std::vector<std::string> queries = {"stack the blocks", "open drawer", "the table edge"};
  std::vector<std::string> before, before_e;
  for (const auto& t : queries) {
    before.push_back(snapshot(find(t, 10, "use stack_blocks")));
    before_e.push_back(snapshot(find({t, "", 10, true, true}, fake.make())));
  }
  EXPECT_EQ(incremental_dump(), rebuilt_dump());
  impl().updated_index().rebuild();
  for (size_t i = 0; i < queries.size(); ++i) {
    EXPECT_EQ(snapshot(find(queries[i], 10, "use stack_blocks")), before[i]);
    EXPECT_EQ(snapshot(find({queries[i], "", 10, true, true}, fake.make())), before_e[i]);
  }
}

// ---- pieces ----------------------------------------------------------------------------------

TEST(RetrievalPieces, DocstringOf) {
  EXPECT_EQ(docstring_of("def f(a, b=(1, 2)):\n    \"\"\"One line.\n\n    More, indented:\n        x\n    \"\"\"\n", "f"),
            "One line.\n\nMore, indented:\n    x");
  EXPECT_EQ(docstring_of("def g():\n    '''Single quotes.'''\n", "g"), "Single quotes.");
  EXPECT_EQ(docstring_of("def g():\n    \"Plain string.\"\n", "g"), "Plain string.");
  EXPECT_EQ(docstring_of("def g():\n    return 1\n", "g"), "");
  EXPECT_EQ(docstring_of("def other():\n    \"\"\"No.\"\"\"\n", "g"), "");
}

TEST(RetrievalPieces, HintParsing) {
  EXPECT_EQ(edit_distance("stack_blocks", "stak_blocks"), 1);
  EXPECT_EQ(edit_distance("move_block", "mvoe_block"), 1);  // a transposition is one edit
  EXPECT_EQ(edit_distance("abc", ""), 3);
  std::vector<std::string> names = {"move_block", "move_clock", "stack"};
  auto n = names_in_hint("Use move_blok, then STACK, not stacks or mvoe_blocks", names);
  ASSERT_EQ(n.size(), 3u);
  EXPECT_EQ(n[0].name, "move_block");
  EXPECT_EQ(n[0].distance, 1);
  EXPECT_EQ(n[1].name, "stack");  // exact, ignoring case
  EXPECT_EQ(n[1].distance, 0);
  EXPECT_EQ(n[2].name, "move_block");  // "mvoe_blocks": 2 edits; listed once per word
  EXPECT_EQ(n[2].word, "mvoe_blocks");
  EXPECT_TRUE(names_in_hint("use far_away_name", names).empty());
  EXPECT_EQ(task_phrases_in_hint("Like the task where we stacked the red blocks. Use stack."),
            std::vector<std::string>{"we stacked the red blocks"});
  EXPECT_EQ(task_phrases_in_hint("as in the one with the cups, or like when I pushed the box"),
            (std::vector<std::string>{"the cups", "I pushed the box"}));
  EXPECT_TRUE(task_phrases_in_hint("use stack_blocks").empty());
}

TEST(RetrievalPieces, Sha256) {
  EXPECT_EQ(format::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(format::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

}  // namespace
}  // namespace skl::engine
