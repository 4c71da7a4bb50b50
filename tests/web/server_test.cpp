// The workbench's HTTP layer on a real loopback socket: the token, its cookie, the Host and Origin
// checks, bad input, and a repository that moves while the page is open.
#include "web/server.h"

#include <httplib.h>

#include <gtest/gtest.h>

#include "engine/oplog.h"
#include "engine/skills.h"
#include "tests/engine/fixture.h"

namespace skl::web {
namespace {

using format::Json;

class WorkbenchTest : public skl::testing::RepoTest {
 protected:
  void SetUp() override {
    RepoTest::SetUp();
    propose("stack_blocks", "Stack blocks.");
    ServeOptions o;
    o.repo_dir = dir();
    o.op = skl::testing::test_context();
    auto wb = Workbench::start(o);
    ASSERT_TRUE(wb) << wb.error().message;
    m_wb = std::move(*wb);
    m_client = std::make_unique<httplib::Client>("127.0.0.1", m_wb->port());
  }
  std::string host() const { return "127.0.0.1:" + std::to_string(m_wb->port()); }
  std::string origin() const { return "http://" + host(); }
  httplib::Headers auth() const { return {{"X-Skl-Token", m_wb->token()}}; }
  Json get_json(const std::string& path, int want = 200) {
    auto r = m_client->Get(path.c_str(), auth());
    EXPECT_TRUE(r);
    if (!r) return {};
    EXPECT_EQ(r->status, want) << path << ": " << r->body;
    return Json::parse(r->body);
  }
  httplib::Result post(const std::string& path, const std::string& body, httplib::Headers h, const char* type = "application/json") {
    return m_client->Post(path.c_str(), h, body, type);
  }
  std::vector<std::string> skill_names() {
    std::vector<std::string> names;
    Json lib = get_json("/api/library");
    for (const auto& s : lib["skills"]) names.push_back(s["name"]);
    return names;
  }
  std::unique_ptr<Workbench> m_wb;
  std::unique_ptr<httplib::Client> m_client;
};

TEST_F(WorkbenchTest, EveryRequestNeedsTheToken) {
  for (const char* path : {"/", "/api/library", "/assets/app.js", "/api/state"}) {
    auto r = m_client->Get(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << path;
    EXPECT_NE(r->body.find("needs its access token"), std::string::npos) << r->body;
    EXPECT_EQ(r->body.find("stack_blocks"), std::string::npos);
  }
  auto wrong = m_client->Get("/api/library", {{"X-Skl-Token", std::string(64, 'a')}});
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
  EXPECT_NE(wrong->body.find("wrong access token"), std::string::npos);
  auto cookie_wrong = m_client->Get("/api/library", {{"Cookie", "skl_token=" + m_wb->token().substr(1) + "x"}});
  ASSERT_TRUE(cookie_wrong);
  EXPECT_EQ(cookie_wrong->status, 401);
  EXPECT_EQ(m_wb->token().size(), 64u);
  EXPECT_EQ(skill_names(), std::vector<std::string>{"stack_blocks"});
}

TEST_F(WorkbenchTest, TheUrlsTokenBecomesACookieAndLeavesTheAddress) {
  auto r = m_client->Get(("/?token=" + m_wb->token()).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 303);
  EXPECT_EQ(r->get_header_value("Location"), "/");
  std::string cookie = r->get_header_value("Set-Cookie");
  EXPECT_EQ(cookie, "skl_token=" + m_wb->token() + "; HttpOnly; SameSite=Strict; Path=/");
  auto page = m_client->Get("/", {{"Cookie", "other=1; skl_token=" + m_wb->token()}});
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("/assets/app.js"), std::string::npos);
  EXPECT_NE(page->get_header_value("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  auto three = m_client->Get("/assets/three.min.js", auth());
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  EXPECT_GT(three->body.size(), 100000u);
  EXPECT_EQ(three->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
}

TEST_F(WorkbenchTest, AnotherHostNameIsRefused) {
  // A page on another site that resolves its own name to 127.0.0.1 (DNS rebinding) sends its Host.
  auto r = m_client->Get("/api/library", {{"X-Skl-Token", m_wb->token()}, {"Host", "evil.example:" + std::to_string(m_wb->port())}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  EXPECT_EQ(r->body.find("stack_blocks"), std::string::npos);
}

TEST_F(WorkbenchTest, AChangeNeedsTheWorkbenchsOriginAndJson) {
  std::string op = get_json("/api/history")["undo"]["id"];
  std::string body = Json{{"op", op}}.dump();
  httplib::Headers no_origin = auth();
  auto r = post("/api/undo", body, no_origin);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  EXPECT_NE(r->body.find("needs the Origin header"), std::string::npos) << r->body;
  httplib::Headers evil = auth();
  evil.emplace("Origin", "http://evil.example");
  r = post("/api/undo", body, evil);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  EXPECT_NE(r->body.find("another site (http://evil.example)"), std::string::npos) << r->body;
  httplib::Headers mine = auth();
  mine.emplace("Origin", origin());
  r = post("/api/undo", body, mine, "text/plain");  // a form or a "simple" request cannot send JSON
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  r = post("/api/undo", "{not json", mine);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = post("/api/undo", "[1]", mine);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  auto del = m_client->Delete("/api/undo", mine);
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 405);
  // None of that changed anything.
  EXPECT_EQ(skill_names(), std::vector<std::string>{"stack_blocks"});
  EXPECT_EQ(get_json("/api/history")["undo"]["id"], op);
  r = post("/api/undo", "{}", mine);  // which operation the page meant is not optional
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("names the operation to undo"), std::string::npos) << r->body;
  // The page's own request undoes the proposal.
  r = post("/api/undo", body, mine);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(Json::parse(r->body)["undone"]["id"], op);
  EXPECT_TRUE(skill_names().empty());
}

TEST_F(WorkbenchTest, ARepositoryThatMovesUnderneathIsSeenAndAStaleUndoRefused) {
  Json before = get_json("/api/state");
  std::string op = get_json("/api/history")["undo"]["id"];
  // The CLI proposes another skill while the page is open.
  reopen();
  propose("open_drawer", "Open a drawer.");
  Json after = get_json("/api/state");
  EXPECT_NE(after["state"], before["state"]);
  EXPECT_NE(after["head"], before["head"]);
  EXPECT_EQ(skill_names(), (std::vector<std::string>{"open_drawer", "stack_blocks"}));
  // An undo of what the page showed as newest is refused now: it would undo the CLI's change.
  httplib::Headers mine = auth();
  mine.emplace("Origin", origin());
  auto r = post("/api/undo", Json{{"op", op}}.dump(), mine);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_NE(r->body.find("the repository moved: undo would now reverse 'propose open_drawer'"), std::string::npos) << r->body;
  EXPECT_EQ(skill_names(), (std::vector<std::string>{"open_drawer", "stack_blocks"}));
  EXPECT_EQ(get_json("/api/state")["state"], after["state"]);
}

TEST_F(WorkbenchTest, BadRequestsGetClearErrors) {
  EXPECT_EQ(get_json("/api/nothing-here", 404)["error"], "nothing at /api/nothing-here");
  EXPECT_NE(get_json("/api/skill?name=nope", 404)["error"].get<std::string>().find("nope"), std::string::npos);
  EXPECT_NE(get_json("/api/skill", 400)["error"].get<std::string>().find("which skill"), std::string::npos);
  EXPECT_NE(get_json("/api/search?q=", 400)["error"].get<std::string>().find("empty"), std::string::npos);
  EXPECT_NE(get_json("/api/history?limit=ten", 400)["error"].get<std::string>().find("whole number"), std::string::npos);
  // A turn's files are named by session, turn and a fixed file name: nothing walks out of .skl/.
  EXPECT_EQ(get_json("/api/turn-file?id=../../etc&turn=1&file=end.png", 400)["error"], "no session '../../etc'");
  EXPECT_NE(get_json("/api/turn-file?id=s-1&turn=1&file=../../../etc/passwd", 400)["error"].get<std::string>().find("file is one of"),
            std::string::npos);
  EXPECT_EQ(get_json("/api/turn-file?id=s-000000000000&turn=1&file=end.png", 404).contains("error"), true);
  EXPECT_NE(get_json("/api/session?id=s-000000000000", 404)["error"].get<std::string>().find("s-000000000000"), std::string::npos);
  Json lib = get_json("/api/library");
  EXPECT_EQ(lib["skills"][0]["name"], "stack_blocks");
  EXPECT_EQ(lib["skills"][0]["versions"], 0);  // proposed: no accepted or edited version yet
  Json skill = get_json("/api/skill?name=stack_blocks");
  EXPECT_NE(skill["source"].get<std::string>().find("def stack_blocks"), std::string::npos);
  EXPECT_EQ(skill["log"].size(), 1u);
}

TEST(Workbench, ATakenPortIsAClearError) {
  skl::testing::TempDir tmp;
  ASSERT_TRUE(engine::Repo::init(tmp.path() + "/r", skl::testing::test_context()));
  ServeOptions o;
  o.repo_dir = tmp.path() + "/r";
  auto first = Workbench::start(o);
  ASSERT_TRUE(first) << first.error().message;
  o.port = (*first)->port();
  auto second = Workbench::start(o);
  ASSERT_FALSE(second);
  EXPECT_NE(second.error().message.find("cannot listen on 127.0.0.1:" + std::to_string(o.port)), std::string::npos);
  ServeOptions none;
  none.repo_dir = tmp.path();
  EXPECT_FALSE(Workbench::start(none));  // no repository there
}

}  // namespace
}  // namespace skl::web
