// Shared by the teaching commands (cmd_teach.cpp) and the commands a session extends: skl edit
// without a skill name edits the session's current attempt; skl status shows the open session.
#pragma once

#include <string>

#include "engine/repo.h"

namespace skl::cli {

// `skl edit` while a session is open: the skill source from FILE (or $EDITOR), the task code
// from TASK_FILE when given (else the current attempt's).
int run_session_edit(const std::string& file, const std::string& task_file, const std::string& message, bool json);
// Appends the open session's summary to `skl status`; nothing when none is open.
std::string session_status_text(engine::Repo& repo);

}  // namespace skl::cli
