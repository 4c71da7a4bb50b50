// The workbench's JSON routes (web/routes.cpp), installed on the server after its guard.
// Internal to web/: it includes the HTTP library.
#pragma once

#include <httplib.h>

#include "engine/teach.h"
#include "web/body.h"
#include "repo_format/json_io.h"
#include "web/server.h"

namespace skl::web {

class Jobs;

void install_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs);
// The teaching actions and the jobs' routes (web/teach_routes.cpp).
void install_teach_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs);

// skl test, skl diff --behaviour, branches (web/test_routes.cpp).
void install_test_routes(httplib::Server& server, const ServeOptions& options, Jobs& jobs);

// A POST route: its body read as a JSON object (web/body.h), the repository opened afresh, the
// handler's result sent as JSON, an Error as its status.
using PostHandler = std::function<Result<format::Json>(engine::Repo&, const Body&)>;
void post_json(httplib::Server& server, const ServeOptions& options, const char* path, PostHandler h);

// An id as skl makes them (a session's, a task's), and nothing that could walk out of a directory:
// letters, digits, '-' and '_', at most 64.
bool id_ok(const std::string& id);
// The directory of a turn's pictures and playback, where the teaching commands put them.
std::string turn_dir(const std::string& workdir, const std::string& id, int turn, size_t candidates, size_t candidate);
// A session as the page reads it (GET /api/session), one of its turns, an earlier task's result.
format::Json session_json(const std::string& workdir, const engine::Session& s);
format::Json turn_json(const std::string& workdir, const engine::Session& s, const engine::Turn& t);
format::Json prior_json(const engine::PriorResult& p);
void send_error(httplib::Response& res, int status, const std::string& message, const std::string& hint);
void send_json(httplib::Response& res, const format::Json& j);
// An engine error as its status (invalid 400, not_found 404, conflict 409, failed 422, environment 503).
void send_failure(httplib::Response& res, const Error& e);

}  // namespace skl::web
