// The workbench's HTTP layer on a real loopback socket: the token, its cookie, the Host and Origin
// checks, bad input, and a repository that moves while the page is open.
#include "web/server.h"

#include <httplib.h>

#include <thread>

#include <gtest/gtest.h>

#include "engine/oplog.h"
#include "engine/skills.h"
#include "tests/engine/fixture.h"
#include "web/jobs.h"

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
  // A POST answered with `status` and a body that says `says`.
  void expect_post(const char* path, const std::string& body, const httplib::Headers& h, int status, const std::string& says) {
    auto r = post(path, body, h);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, status) << path << " " << body << ": " << r->body;
    EXPECT_NE(r->body.find(says), std::string::npos) << path << " " << body << ": " << r->body;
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

TEST_F(WorkbenchTest, TeachingRequestsAreCheckedBeforeAnythingRuns) {
  httplib::Headers mine = auth();
  mine.emplace("Origin", origin());
  Json before = get_json("/api/state");
  auto expect = [&](const char* path, const std::string& body, int status, const std::string& says) {
    expect_post(path, body, mine, status, says);
  };
  expect("/api/teach/start", "not json", 400, "the request");
  expect("/api/teach/start", "[1]", 400, "a JSON object");
  expect("/api/teach/start", "{}", 400, "needs \\\"skill\\\"");
  expect("/api/teach/start", R"({"skill":"nope","task":"t","scene":"1 red block"})", 404, "nope");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"  ","scene":"1 red block"})", 400, "\\\"task\\\" is empty");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"t","scene":"4 blu blocks"})", 404, "scene spec");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"t","scene":"1 red block","seed":"x"})", 400, "whole number");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"t","scene":"1 red block","seed":-1})", 400, "must be from 0");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"t","scene":"1 red block","candidates":9})", 400, "must be from 1 to 8");
  expect("/api/teach/start", R"({"skill":"stack_blocks","task":"\u0000","scene":"1 red block"})", 400, "\\\"task\\\" holds the control character 0x00");
  expect("/api/teach/turn", R"({"session":"../../x","action":"rerun"})", 400, "no session '../../x'");
  expect("/api/teach/turn", R"({"session":"s-000000000000","action":"rerun"})", 404, "s-000000000000");
  expect("/api/teach/turn", R"({"action":"rerun"})", 400, "needs \\\"session\\\"");
  expect("/api/teach/accept", R"({"session":"s-000000000000"})", 404, "s-000000000000");
  expect("/api/teach/accept", R"({"session":7})", 400, "is a string");
  expect("/api/teach/abandon", R"({"session":"s-000000000000"})", 404, "s-000000000000");
  expect("/api/propose", R"({"name":"no such name!","header":"def f():\n    pass\n"})", 400, "no such name!");
  expect("/api/jobs/cancel", R"({"job":"j99"})", 404, "no job 'j99'");
  EXPECT_EQ(get_json("/api/job?job=j99", 404)["error"], "no job 'j99'");
  EXPECT_EQ(get_json("/api/jobs/events?job=j99", 404)["error"], "no job 'j99'");
  EXPECT_TRUE(get_json("/api/jobs")["running"].is_null());
  EXPECT_TRUE(get_json("/api/jobs")["jobs"].empty());  // nothing was started
  EXPECT_EQ(get_json("/api/state")["state"], before["state"]);
  // A change from another site is refused before the body is read.
  auto foreign = post("/api/teach/start", R"({"skill":"stack_blocks","task":"t","scene":"1 red block"})",
                      {{"X-Skl-Token", m_wb->token()}, {"Origin", "http://evil.example"}});
  ASSERT_TRUE(foreign);
  EXPECT_EQ(foreign->status, 403);
  // A new skill from the page, as skl propose makes it.
  expect("/api/propose", R"({"name":"open_drawer","header":"def open_drawer(handle):\n    \"\"\"Open the drawer.\"\"\"\n"})", 200,
         "propose open_drawer");
  EXPECT_EQ(skill_names(), (std::vector<std::string>{"open_drawer", "stack_blocks"}));
}

TEST_F(WorkbenchTest, AJobStreamsItsEventsInOrderAndEndsWithItsOutcome) {
  httplib::Headers mine = auth();
  mine.emplace("Origin", origin());
  Json before = get_json("/api/state");
  // This server has no LLM settings: the job starts, then fails at its first step.
  auto r = post("/api/teach/start", R"({"skill":"stack_blocks","task":"stack them","scene":"2 red blocks"})", mine);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  std::string job = Json::parse(r->body)["job"];
  auto stream = m_client->Get(("/api/jobs/events?job=" + job).c_str(), auth());  // read to its end
  ASSERT_TRUE(stream);
  EXPECT_EQ(stream->status, 200);
  EXPECT_EQ(stream->get_header_value("Content-Type"), "text/event-stream");
  const std::string& body = stream->body;
  size_t failure = body.find("event: failure\ndata: ");
  ASSERT_NE(failure, std::string::npos) << body;
  EXPECT_NE(body.find("this workbench has no LLM settings", failure), std::string::npos) << body;
  EXPECT_EQ(body.find("event: result"), std::string::npos) << body;
  Json all = get_json("/api/job?job=" + job);
  EXPECT_TRUE(all["ended"]);
  ASSERT_FALSE(all["events"].empty());
  for (size_t i = 0; i < all["events"].size(); ++i) EXPECT_EQ(all["events"][i]["seq"], i + 1);
  EXPECT_EQ(all["events"].back()["type"], "failure");
  EXPECT_EQ(all["events"].back()["data"]["kind"], "environment");
  // A reconnecting browser sends the last id it saw: nothing more, and the stream ends.
  std::string last = std::to_string(all["events"].size());
  httplib::Headers again = auth();
  again.emplace("Last-Event-ID", last);
  auto rest = m_client->Get(("/api/jobs/events?job=" + job).c_str(), again);
  ASSERT_TRUE(rest);
  EXPECT_EQ(rest->body.find("event:"), std::string::npos) << rest->body;
  EXPECT_EQ(get_json("/api/jobs")["jobs"][0]["state"], "failed");
  EXPECT_EQ(get_json("/api/state")["state"], before["state"]);  // nothing was recorded
}

TEST_F(WorkbenchTest, TestRunsBehaviourAndBranchesCheckTheirInput) {
  httplib::Headers mine = auth();
  mine.emplace("Origin", origin());
  Json before = get_json("/api/state");
  auto expect = [&](const char* path, const std::string& body, int status, const std::string& says) {
    expect_post(path, body, mine, status, says);
  };
  expect("/api/test", R"({"trials":0})", 400, "must be from 1 to 100");
  expect("/api/test", R"({"jitter_mm":-1})", 400, "must be from 0");
  expect("/api/test", R"({"jitter_deg":"a lot"})", 400, "is a number");
  expect("/api/test", R"({"skill":"nope"})", 404, "nope");
  expect("/api/behaviour", R"({"name":"nope"})", 404, "nope");
  expect("/api/behaviour", R"({"name":"stack_blocks"})", 400, "no version before");  // proposed only
  expect("/api/switch", R"({"branch":"../x"})", 400, "../x");
  expect("/api/switch", R"({"branch":"nowhere"})", 404, "nowhere");
  EXPECT_EQ(get_json("/api/test-picture?task=../../etc&file=actual.png", 400)["error"], "no task '../../etc'");
  EXPECT_EQ(get_json("/api/test-picture?task=tk-1&file=../../x.png", 400)["error"], "file is expected.png or actual.png");
  EXPECT_NE(get_json("/api/test-picture?task=tk-1&file=actual.png", 404)["error"].get<std::string>().find("did not fail"), std::string::npos);
  Json br = get_json("/api/branches");
  ASSERT_EQ(br["branches"].size(), 1u);
  EXPECT_EQ(br["branches"][0]["name"], "main");
  EXPECT_TRUE(br["branches"][0]["current"]);
  Json h = get_json("/api/history");
  ASSERT_FALSE(h["commits"].empty());
  EXPECT_EQ(h["commits"][0]["graph"].get<std::string>().rfind("* ", 0), 0u) << h["commits"][0]["graph"];
  EXPECT_TRUE(get_json("/api/jobs")["jobs"].empty());  // nothing was started
  EXPECT_EQ(get_json("/api/state")["state"], before["state"]);
}

TEST(WorkbenchJobs, OneAtATimeCancelledOnRequest) {
  Jobs jobs;
  std::atomic<bool> began{false};
  auto id = jobs.start("test", "waiting for a cancel", [&](Job& job) -> Result<Json> {
    job.emit("progress", {{"line", "began"}});
    began = true;
    while (!job.cancel_flag().load()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return Error::failed("interrupted");
  });
  ASSERT_TRUE(id);
  auto second = jobs.start("test", "another", [](Job&) -> Result<Json> { return Json::object(); });
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().kind, ErrorKind::conflict);
  EXPECT_NE(second.error().message.find("busy: waiting for a cancel (job " + *id + ")"), std::string::npos) << second.error().message;
  auto first = jobs.events(*id, 0, std::chrono::seconds(60));
  ASSERT_TRUE(first.known);
  ASSERT_EQ(first.events.size(), 1u);
  EXPECT_EQ(first.events[0].data["line"], "began");
  EXPECT_FALSE(first.ended);
  EXPECT_EQ(jobs.status()["running"]["id"], *id);
  EXPECT_TRUE(jobs.known(*id));
  EXPECT_FALSE(jobs.known("j99"));
  auto busy = jobs.idle();  // what undo, switch, abandon and propose ask before changing anything
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().kind, ErrorKind::conflict);
  ASSERT_TRUE(jobs.cancel(*id));
  Jobs::Slice end;
  while (!(end = jobs.events(*id, 1, std::chrono::seconds(60))).ended) {
  }
  ASSERT_EQ(end.events.size(), 1u);
  EXPECT_EQ(end.events[0].type, "failure");
  EXPECT_EQ(end.events[0].data["error"], "interrupted");
  EXPECT_EQ(jobs.status()["jobs"][0]["state"], "cancelled");
  EXPECT_TRUE(jobs.status()["running"].is_null());
  EXPECT_TRUE(jobs.idle());
  // Free again: the next job runs and its result is the last event.
  auto third = jobs.start("test", "quick", [](Job&) -> Result<Json> { return Json{{"answer", 42}}; });
  ASSERT_TRUE(third);
  Jobs::Slice done;
  while (!(done = jobs.events(*third, 0, std::chrono::seconds(60))).ended) {
  }
  ASSERT_EQ(done.events.size(), 1u);
  EXPECT_EQ(done.events[0].type, "result");
  EXPECT_EQ(done.events[0].data["answer"], 42);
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
