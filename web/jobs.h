// Long work started from the workbench's page (a teaching turn, an accept, a test run): one job at
// a time per server, on a thread of its own, reporting what happens as numbered events the page
// reads as a stream (GET /api/jobs/events, server-sent events) and can cancel. The repository's
// writer lock still serialises a job with the CLI; one job at a time keeps the page's turns in
// the order they were asked for and the runtime's rollouts to one run.
//
// Internal to web/; no HTTP library here.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::web {

struct JobEvent {
  std::uint64_t seq = 0;  // 1, 2, … within the job
  std::string type;       // progress | turn | prior | task | result | failure (the last is result or failure)
  format::Json data;
};

class Job {
 public:
  // Adds an event and wakes the readers (any thread).
  void emit(const std::string& type, format::Json data);
  // Set by cancel(); the work passes it on (TeachContext::cancel, TestOptions::cancel).
  const std::atomic<bool>& cancel_flag() const { return m_cancel; }
  const std::string& id() const { return m_id; }

 private:
  friend class Jobs;
  std::string m_id, m_kind, m_what;
  std::atomic<bool> m_cancel{false};
  bool m_ended = false;
  std::string m_state = "running";  // running | done | failed | cancelled
  std::vector<JobEvent> m_events;
  std::mutex* m_mutex = nullptr;
  std::condition_variable* m_cv = nullptr;
  std::thread m_thread;
};

class Jobs {
 public:
  // The work's result becomes the final "result" event, its error the final "failure" event
  // ({"error", "hint", "kind"}); an exception is an error too.
  using Work = std::function<Result<format::Json>(Job&)>;
  Jobs() = default;
  ~Jobs();  // cancels the running job and waits for it
  Jobs(const Jobs&) = delete;
  Jobs& operator=(const Jobs&) = delete;

  // Starts `work` unless a job runs (conflict, naming it) or the server is stopping. `what` says
  // what it does, for that message and the status. The job's id.
  Result<std::string> start(const std::string& kind, const std::string& what, Work work);

  struct Slice {
    bool known = false;   // the id names a job (the last 16 are kept)
    bool ended = false;   // it has ended and `events` reaches its last
    std::vector<JobEvent> events;
  };
  // The job's events after `after`, waiting up to `wait` for one when there is none yet.
  Slice events(const std::string& id, std::uint64_t after, std::chrono::milliseconds wait);
  // Asks the job to stop (it ends with a "failure" event "interrupted", changing nothing).
  // not_found for an unknown id; a job that has ended is left as it is.
  Status cancel(const std::string& id);
  // {"running": {id, kind, what} or null, "jobs": [{id, kind, what, state}, …]}, newest first.
  format::Json status();
  bool known(const std::string& id);
  // A change made at once (undo, switch, abandon, propose) is refused while a job runs: the job's
  // result must land on the repository it started from. conflict naming the job.
  Status idle();
  // Cancels the running job and wakes every reader; no job starts after it.
  void shutdown();
  bool stopping() const { return m_stopping; }

 private:
  std::mutex m_mutex;
  std::condition_variable m_cv;
  std::vector<std::shared_ptr<Job>> m_jobs;  // oldest first (a reader waiting on one keeps it)
  std::uint64_t m_next = 1;
  std::atomic<bool> m_stopping{false};
};

// What a POST that started a job answers: {"job", "events"}.
format::Json job_reply(const std::string& id);

}  // namespace skl::web
