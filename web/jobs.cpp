#include "web/jobs.h"

#include "engine/llm.h"

namespace skl::web {

using format::Json;

namespace {
constexpr size_t k_kept = 16;  // ended jobs whose events a late reader can still fetch

Json error_json(const Error& e) {
  const char* kind = "failed";
  switch (e.kind) {
    case ErrorKind::invalid: kind = "invalid"; break;
    case ErrorKind::not_found: kind = "not_found"; break;
    case ErrorKind::conflict: kind = "conflict"; break;
    case ErrorKind::failed: kind = "failed"; break;
    case ErrorKind::environment: kind = "environment"; break;
  }
  return {{"error", e.message}, {"hint", e.hint}, {"kind", kind}};
}
}  // namespace

void Job::emit(const std::string& type, Json data) {
  std::lock_guard<std::mutex> l(*m_mutex);
  m_events.push_back({m_events.size() + 1, type, std::move(data)});
  m_cv->notify_all();
}

Jobs::~Jobs() {
  shutdown();
  for (auto& j : m_jobs)
    if (j->m_thread.joinable()) j->m_thread.join();
}

Result<std::string> Jobs::start(const std::string& kind, const std::string& what, Work work) {
  std::lock_guard<std::mutex> l(m_mutex);
  if (m_stopping) return Error::environment("the workbench is stopping");
  for (const auto& j : m_jobs)
    if (!j->m_ended)
      return Error::conflict("the workbench is busy: " + j->m_what + " (job " + j->m_id + ")",
                             "wait for it to finish, or cancel it");
  // Drop the oldest ended jobs (their threads have finished their work).
  while (m_jobs.size() >= k_kept) {
    if (m_jobs.front()->m_thread.joinable()) m_jobs.front()->m_thread.join();
    m_jobs.erase(m_jobs.begin());
  }
  auto job = std::make_shared<Job>();
  job->m_id = "j" + std::to_string(m_next++);
  job->m_kind = kind;
  job->m_what = what;
  job->m_mutex = &m_mutex;
  job->m_cv = &m_cv;
  Job* j = job.get();
  engine::llm_interrupt_flag().store(false);  // one job at a time: the flag is this job's
  j->m_thread = std::thread([this, j, work = std::move(work)] {
    Result<Json> r = Error::failed("the job did not run");
    try {
      r = work(*j);
    } catch (const std::exception& e) {
      r = Error::failed(std::string("the job failed: ") + e.what());
    } catch (...) {
      r = Error::failed("the job failed");
    }
    std::lock_guard<std::mutex> l(m_mutex);
    if (r) {
      j->m_events.push_back({j->m_events.size() + 1, "result", std::move(*r)});
      j->m_state = "done";
    } else {
      j->m_events.push_back({j->m_events.size() + 1, "failure", error_json(r.error())});
      j->m_state = j->m_cancel ? "cancelled" : "failed";
    }
    j->m_ended = true;
    m_cv.notify_all();
  });
  m_jobs.push_back(std::move(job));
  return j->m_id;
}

Jobs::Slice Jobs::events(const std::string& id, std::uint64_t after, std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> l(m_mutex);
  Slice s;
  std::shared_ptr<Job> j;
  for (auto& x : m_jobs)
    if (x->m_id == id) j = x;
  if (!j) return s;
  s.known = true;
  m_cv.wait_for(l, wait, [&] { return j->m_events.size() > after || j->m_ended || m_stopping; });
  for (size_t i = after; i < j->m_events.size(); ++i) s.events.push_back(j->m_events[i]);
  s.ended = j->m_ended;
  return s;
}

bool Jobs::known(const std::string& id) {
  std::lock_guard<std::mutex> l(m_mutex);
  for (const auto& j : m_jobs)
    if (j->m_id == id) return true;
  return false;
}

Status Jobs::idle() {
  std::lock_guard<std::mutex> l(m_mutex);
  for (const auto& j : m_jobs)
    if (!j->m_ended)
      return Error::conflict("the workbench is busy: " + j->m_what + " (job " + j->m_id + ")",
                             "wait for it to finish, or cancel it, then try again");
  return ok();
}

Json job_reply(const std::string& id) { return {{"job", id}, {"events", "/api/jobs/events?job=" + id}}; }

Status Jobs::cancel(const std::string& id) {
  std::lock_guard<std::mutex> l(m_mutex);
  for (auto& j : m_jobs)
    if (j->m_id == id) {
      if (!j->m_ended) {
        j->m_cancel = true;
        engine::llm_interrupt_flag().store(true);
      }
      return ok();
    }
  return Error::not_found("no job '" + id + "'", "the workbench keeps the last " + std::to_string(k_kept) + " jobs");
}

Json Jobs::status() {
  std::lock_guard<std::mutex> l(m_mutex);
  Json running = nullptr, all = Json::array();
  for (auto it = m_jobs.rbegin(); it != m_jobs.rend(); ++it) {
    const Job& j = **it;
    Json x = {{"id", j.m_id}, {"kind", j.m_kind}, {"what", j.m_what}, {"state", j.m_state}, {"events", j.m_events.size()}};
    if (!j.m_ended) running = x;
    all.push_back(x);
  }
  return {{"running", running}, {"jobs", all}};
}

void Jobs::shutdown() {
  std::lock_guard<std::mutex> l(m_mutex);
  m_stopping = true;
  for (auto& j : m_jobs)
    if (!j->m_ended) {
      j->m_cancel = true;
      engine::llm_interrupt_flag().store(true);
    }
  m_cv.notify_all();
}

}  // namespace skl::web
