// The workbench's JSON routes (web/routes.cpp), installed on the server after its guard.
// Internal to web/: it includes the HTTP library.
#pragma once

#include <httplib.h>

#include "repo_format/json_io.h"
#include "web/server.h"

namespace skl::web {

void install_routes(httplib::Server& server, const ServeOptions& options);
void send_error(httplib::Response& res, int status, const std::string& message, const std::string& hint);
void send_json(httplib::Response& res, const format::Json& j);

}  // namespace skl::web
