#include "engine/skills.h"

#include <algorithm>
#include <cctype>

#include "engine/index.h"
#include "engine/merge.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace {


std::string subject_for(const std::string& verb, const std::string& name, const std::string& message,
                        const std::string& fallback) {
  std::string line = first_line(message);
  return verb + " " + name + ": " + (line.empty() ? fallback : line);
}

format::CommitMessage message_for(const std::string& event, const std::string& subject, const std::string& body,
                                  const format::SkillMeta& meta) {
  format::CommitMessage m;
  m.subject = subject;
  m.body = body;
  m.add(format::k_trailer_event, event);
  m.add(format::k_trailer_skill, meta.name);
  m.add(format::k_trailer_skill_id, meta.id);
  return m;
}

std::string with_final_newline(std::string s) {
  while (s.size() >= 2 && s[s.size() - 1] == '\n' && s[s.size() - 2] == '\n') s.pop_back();
  if (s.empty() || s.back() != '\n') s.push_back('\n');
  return s;
}

std::string short_id(const std::string& hex) { return hex.substr(0, 10); }

Status no_merge_in_progress(Repo& repo) {
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is in progress", "resolve it with 'skl edit' and 'skl merge --continue', or run 'skl merge --abort'");
  return ok();
}

Error no_such_skill(const std::string& name) {
  return Error::not_found("no skill named '" + name + "'", "run 'skl status' to list the skills");
}

}  // namespace

std::string first_line(const std::string& s, size_t max) {
  size_t start = s.find_first_not_of(" \t\n");
  if (start == std::string::npos) return {};
  size_t nl = s.find('\n', start);
  std::string l = s.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
  while (!l.empty() && (l.back() == ' ' || l.back() == '\r')) l.pop_back();
  if (l.size() > max) l = l.substr(0, max - 3) + "...";
  return l;
}

Result<SkillRef> parse_skill_ref(std::string_view text) {
  SkillRef r;
  auto at = text.find('@');
  r.name = std::string(text.substr(0, at));
  if (at != std::string_view::npos) {
    r.rev = std::string(text.substr(at + 1));
    if (r.rev.empty())
      return Error::invalid("empty revision in '" + std::string(text) + "'",
                            "write SKILL@REV with a commit, a branch or a version number, such as move_block@3");
  }
  SKL_TRY_STATUS(format::check_skill_name(r.name));
  return r;
}

namespace {

// Where the header of the top-level `def name(` lies in a source: offsets into it, npos when
// absent. The signature ends at the first ':' outside brackets; the docstring is a triple-quoted
// string starting on a later line.
struct HeaderSpan {
  size_t def_line = std::string::npos;   // start of the def line
  size_t colon = std::string::npos;      // the ':' ending the signature
  size_t doc_open = std::string::npos;   // the opening quotes (after an r/R prefix)
  size_t doc_close = std::string::npos;  // the closing quotes
  size_t end = std::string::npos;        // just past the header's last line (its newline included)
};

Result<HeaderSpan> find_header(const std::string& name, const std::string& source) {
  HeaderSpan h;
  std::string want = "def " + name;
  size_t pos = 0;
  while (pos <= source.size()) {
    size_t nl = source.find('\n', pos);
    std::string line = source.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (line.rfind(want, 0) == 0) {
      size_t k = want.size();
      while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
      if (k < line.size() && line[k] == '(') {
        h.def_line = pos;
        break;
      }
    }
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  if (h.def_line == std::string::npos) {
    std::string hint = "the file must define the function: def " + name + "(...):";
    return Error::invalid("no top-level 'def " + name + "(' in the source", hint);
  }
  int depth = 0;
  size_t i = h.def_line;
  for (; i < source.size(); ++i) {
    char c = source[i];
    if (c == '(' || c == '[' || c == '{') ++depth;
    else if (c == ')' || c == ']' || c == '}') --depth;
    else if (c == ':' && depth == 0) break;
  }
  if (i >= source.size()) return Error::invalid("the signature of '" + name + "' does not end with ':'");
  h.colon = i;
  size_t after = source.find('\n', i);
  h.end = after == std::string::npos ? source.size() : after + 1;
  if (after != std::string::npos) {
    size_t s = source.find_first_not_of(" \t\r\n", after);
    if (s != std::string::npos) {
      size_t q = s;
      if (q < source.size() && (source[q] == 'r' || source[q] == 'R')) ++q;
      if (source.compare(q, 3, "\"\"\"") == 0 || source.compare(q, 3, "'''") == 0) {
        std::string quote = source.substr(q, 3);
        size_t close = source.find(quote, q + 3);
        if (close == std::string::npos) return Error::invalid("the docstring of '" + name + "' is not closed");
        h.doc_open = q;
        h.doc_close = close;
        size_t nl = source.find('\n', close + 3);
        h.end = nl == std::string::npos ? source.size() : nl + 1;
      }
    }
  }
  return h;
}

std::string leading_space(std::string_view line) {
  size_t k = line.find_first_not_of(" \t");
  return std::string(line.substr(0, k == std::string_view::npos ? line.size() : k));
}

// The name of the first top-level `def NAME(`, or empty.
std::string defined_name(const std::string& source) {
  size_t pos = 0;
  while (pos < source.size()) {
    if (source.compare(pos, 4, "def ") == 0) {
      size_t k = pos + 4;
      while (k < source.size() && source[k] == ' ') ++k;
      size_t b = k;
      while (k < source.size() && (std::isalnum(static_cast<unsigned char>(source[k])) || source[k] == '_')) ++k;
      return source.substr(b, k - b);
    }
    size_t nl = source.find('\n', pos);
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  return {};
}

}  // namespace

Result<std::string> check_skill_source(const std::string& name, const std::string& source, bool need_docstring) {
  if (source.find('\0') != std::string::npos) return Error::invalid("the source of '" + name + "' contains NUL bytes");
  // Python refuses such a file, and a record (JSON) cannot carry it.
  if (std::string p = format::utf8_problem(source, "the source of '" + name + "'"); !p.empty()) return Error::invalid(p);
  SKL_TRY(HeaderSpan h, find_header(name, source));
  std::string doc;
  if (h.doc_open != std::string::npos) doc = first_line(source.substr(h.doc_open + 3, h.doc_close - h.doc_open - 3), 200);
  if (need_docstring && doc.empty())
    return Error::invalid("the header of '" + name + "' has no docstring",
                          "write a docstring saying what the skill does, its arguments and its result, right after the def line");
  return doc;
}

Result<std::string> skill_header(const std::string& source, const std::string& name) {
  SKL_TRY(HeaderSpan h, find_header(name, source));
  std::string header = source.substr(h.def_line, h.end - h.def_line);
  if (header.empty() || header.back() != '\n') header.push_back('\n');
  return header;
}

Result<std::string> replace_header(const std::string& source, const std::string& name, const std::string& header_in) {
  SKL_TRY(HeaderSpan old, find_header(name, source));
  std::string header = with_final_newline(header_in);
  SKL_TRY(HeaderSpan h, find_header(name, header));
  // A body on the def line itself (`def f(x): return x`) leaves nothing to splice after.
  size_t nl = source.find('\n', old.colon);
  std::string rest_of_def = source.substr(old.colon + 1, nl == std::string::npos ? std::string::npos : nl - old.colon - 1);
  size_t c = rest_of_def.find_first_not_of(" \t\r");
  if (c != std::string::npos && rest_of_def[c] != '#')
    return Error::invalid("the body of '" + name + "' is on its def line; its header cannot be replaced",
                          "put the body on lines of its own with 'skl edit " + name + "' first");
  // Only the def line(s) and the docstring of the new header: a body the model wrote (`pass`) goes.
  header = header.substr(h.def_line, h.end - h.def_line);
  if (header.empty() || header.back() != '\n') header.push_back('\n');
  std::string body = source.substr(old.end);
  // The new docstring's lines take the body's indentation, so the function stays one block.
  std::string body_indent;
  for (size_t p = 0; p < body.size();) {
    size_t e = body.find('\n', p);
    std::string_view line(body.data() + p, (e == std::string::npos ? body.size() : e) - p);
    size_t first = line.find_first_not_of(" \t\r");
    if (first != std::string_view::npos && line[first] != '#') {
      body_indent = leading_space(line);
      break;
    }
    if (e == std::string::npos) break;
    p = e + 1;
  }
  size_t colon = h.colon - h.def_line;
  size_t sig_nl = header.find('\n', colon);
  if (!body_indent.empty() && sig_nl != std::string::npos && sig_nl + 1 < header.size()) {
    std::string head = header.substr(0, sig_nl + 1), doc_lines = header.substr(sig_nl + 1);
    std::string doc_indent = leading_space(doc_lines.substr(0, doc_lines.find('\n')));
    if (!doc_indent.empty() && doc_indent != body_indent) {
      std::string out;
      for (size_t p = 0; p < doc_lines.size();) {
        size_t e = doc_lines.find('\n', p);
        std::string line = doc_lines.substr(p, e == std::string::npos ? std::string::npos : e - p + 1);
        if (line.rfind(doc_indent, 0) == 0) line = body_indent + line.substr(doc_indent.size());
        out += line;
        if (e == std::string::npos) break;
        p = e + 1;
      }
      header = head + out;
    }
  }
  return source.substr(0, old.def_line) + header + body;
}

std::string rename_def(const std::string& source, const std::string& old_name, const std::string& new_name) {
  std::string want = "def " + old_name;
  size_t pos = 0;
  while (pos < source.size()) {
    if (source.compare(pos, want.size(), want) == 0) {
      size_t k = pos + want.size();
      while (k < source.size() && (source[k] == ' ' || source[k] == '\t')) ++k;
      if (k < source.size() && source[k] == '(')
        return source.substr(0, pos) + "def " + new_name + source.substr(pos + want.size());
    }
    size_t nl = source.find('\n', pos);
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  return source;
}

static Result<SkillVersion> resolve_skill_once(Repo& repo, const SkillRef& ref);

Result<SkillVersion> resolve_skill(Repo& repo, const SkillRef& ref) {
  std::optional<Result<SkillVersion>> out;
  with_index_repair(repo.impl(), [&] { out.emplace(resolve_skill_once(repo, ref)); });
  return std::move(*out);
}

static Result<SkillVersion> resolve_skill_once(Repo& repo, const SkillRef& ref) {
  RepoImpl& r = repo.impl();
  SKL_TRY(std::string branch, r.head_branch_ref());
  Index& index = r.updated_index();
  bool all_digits = !ref.rev.empty() && ref.rev.size() <= 5 &&
                    std::all_of(ref.rev.begin(), ref.rev.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  auto id = index.skill_id_for_name(branch, ref.name);
  // A skill unknown to the current branch may still be named at a git revision (another branch).
  if (!id && (ref.rev.empty() || all_digits)) return no_such_skill(ref.name);
  std::vector<VersionRow> versions;
  if (id) versions = index.versions(branch, *id);

  git_oid commit;
  if (ref.rev.empty()) {
    commit = *r.head_commit();
  } else if (all_digits) {
    int n = std::stoi(ref.rev);
    if (n < 1 || n > static_cast<int>(versions.size()))
      return Error::not_found("skill '" + ref.name + "' has " + std::to_string(versions.size()) + " version" +
                                  (versions.size() == 1 ? "" : "s") + "; there is no version " + ref.rev,
                              "run 'skl log " + ref.name + "' to see its history");
    commit = *git::parse_oid(versions[static_cast<size_t>(n - 1)].oid);
  } else {
    git_object* obj = nullptr;
    int rc = git_revparse_single(&obj, r.raw(), ref.rev.c_str());
    if (rc < 0)
      return Error::not_found("unknown revision '" + ref.rev + "'",
                              "use a commit, a branch, or a version number such as " + ref.name + "@1");
    git::Object o(obj);
    git_object* peeled = nullptr;
    if (git_object_peel(&peeled, o.get(), GIT_OBJECT_COMMIT) < 0)
      return Error::invalid("revision '" + ref.rev + "' is not a commit");
    commit = *git_object_id(peeled);
    git_object_free(peeled);
  }

  git::Commit c = git::lookup_commit(r.raw(), commit);
  git::Tree t = git::commit_tree(c.get());
  TreeSkills skills = r.read_skills(t.get());
  const SkillFile* f = id ? skills.by_id(*id) : skills.by_name(ref.name);
  if (!f) {
    if (ref.rev.empty() || !id) return no_such_skill(ref.name);
    return Error::not_found("skill '" + ref.name + "' did not exist at " + ref.rev);
  }
  SkillVersion v;
  v.id = f->meta.id;
  v.name = f->meta.name;
  v.status = std::string(format::to_string(f->meta.status));
  v.description = f->meta.description;
  v.created = f->meta.created;
  v.source = f->source;
  v.commit = git::hex(commit);
  v.version_count = static_cast<int>(versions.size());
  // The version at this commit: the newest version commit that is this commit or an ancestor.
  for (auto it = versions.rbegin(); it != versions.rend(); ++it) {
    auto vid = git::parse_oid(it->oid);
    if (git_oid_equal(&*vid, &commit) || git_graph_descendant_of(r.raw(), &commit, &*vid) == 1) {
      v.version = it->number;
      v.version_commit = it->oid;
      v.event = it->event;
      v.time = it->time;
      break;
    }
  }
  for (const auto& called : called_names(f->source)) {
    const SkillFile* other = skills.by_name(called);
    if (other && other->meta.id != f->meta.id) v.calls.push_back(called);
  }
  for (const auto& sk : index.skills(branch))
    if (std::find(sk.calls.begin(), sk.calls.end(), v.name) != sk.calls.end()) v.callers.push_back(sk.name);
  return v;
}

Result<std::vector<SkillSource>> skill_sources(Repo& repo, const std::string& rev) {
  RepoImpl& r = repo.impl();
  git_oid commit;
  if (rev.empty()) {
    auto head = r.head_commit();
    if (!head) return std::vector<SkillSource>{};  // no commit yet: no skills
    commit = *head;
  } else {
    git_object* obj = nullptr;
    if (git_revparse_single(&obj, r.raw(), rev.c_str()) < 0)
      return Error::not_found("unknown revision '" + rev + "'", "use a commit or a branch");
    git::Object o(obj);
    git_object* peeled = nullptr;
    if (git_object_peel(&peeled, o.get(), GIT_OBJECT_COMMIT) < 0) return Error::invalid("revision '" + rev + "' is not a commit");
    commit = *git_object_id(peeled);
    git_object_free(peeled);
  }
  git::Commit c = git::lookup_commit(r.raw(), commit);
  git::Tree t = git::commit_tree(c.get());
  std::vector<SkillSource> out;
  for (const SkillFile& f : r.read_skills(t.get()).skills) out.push_back({f.meta.name, f.source});
  return out;
}

static Result<std::vector<SkillSummary>> list_skills_once(Repo& repo);

Result<std::vector<SkillSummary>> list_skills(Repo& repo) {
  std::optional<Result<std::vector<SkillSummary>>> out;
  with_index_repair(repo.impl(), [&] { out.emplace(list_skills_once(repo)); });
  return std::move(*out);
}

static Result<std::vector<SkillSummary>> list_skills_once(Repo& repo) {
  RepoImpl& r = repo.impl();
  SKL_TRY(std::string branch, r.head_branch_ref());
  Index& index = r.updated_index();
  std::vector<SkillSummary> out;
  for (const auto& s : index.skills(branch)) {
    SkillSummary sum{s.id, s.name, s.status, s.description, 0, s.calls};
    sum.versions = static_cast<int>(index.versions(branch, s.id).size());
    out.push_back(std::move(sum));
  }
  return out;
}

format::Json transcript_json(const std::string& event, const std::string& skill, const LlmProvenance& llm) {
  format::Json steps = format::Json::array();
  for (const auto& st : llm.steps) {
    format::Json exchanges = format::Json::array();
    for (const auto& ex : st.exchanges) {
      format::Json messages = format::Json::array();
      for (const auto& m : ex.messages) messages.push_back({{"role", m.role}, {"content", m.content}});
      const CallRecord& c = ex.call;
      exchanges.push_back({{"messages", messages},
                           {"answer", ex.answer},
                           {"call",
                            {{"provider", c.provider},
                             {"base_url", c.base_url},
                             {"model", c.model},
                             {"latency_ms", c.latency_ms},
                             {"attempts", c.attempts},
                             {"usage",
                              {{"prompt_tokens", c.usage.prompt_tokens},
                               {"completion_tokens", c.usage.completion_tokens},
                               {"total_tokens", c.usage.total_tokens}}},
                             {"request_fingerprint", c.request_fingerprint}}}});
    }
    steps.push_back({{"family", st.family},
                     {"family_sha256", st.family_sha256},
                     {"rendered_sha256", st.rendered_sha256},
                     {"reask_problems", st.reask_problems},
                     {"exchanges", exchanges}});
  }
  return {{"format_version", 1}, {"event", event}, {"skill", skill}, {"model", llm.model}, {"edited", llm.edited},
          {"steps", steps}};
}

namespace {

// Adds the LLM's trailers to `msg` and the transcript file to `edits`; returns the file's path.
std::string add_provenance(const std::string& event, const std::string& name, const LlmProvenance& llm,
                           format::CommitMessage& msg, std::vector<FileEdit>& edits) {
  msg.add(format::k_trailer_model, llm.model);
  for (const auto& st : llm.steps) msg.add(format::k_trailer_prompt, st.rendered_sha256);
  // 16 hex digits from the kernel's randomness, as skill ids draw them: no two transcripts collide.
  std::string path = "transcripts/" + event + "-" + name + "-" + format::new_skill_id().substr(3) + ".json";
  edits.push_back({path, format::canonical(transcript_json(event, name, llm))});
  return path;
}

}  // namespace

Result<CommitResult> propose_skill(Repo& repo, const std::string& name, const std::string& header,
                                   const std::string& message, const LlmProvenance* llm, std::string* transcript_path) {
  SKL_TRY_STATUS(format::check_skill_name(name));
  SKL_TRY_STATUS(no_merge_in_progress(repo));
  std::string source = with_final_newline(header);
  SKL_TRY(std::string doc, check_skill_source(name, source, true));
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("propose", "propose " + name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    if (skills.by_name(name) || git::blob_id_at(tip.get(), format::skill_source_path(name)))
      return Error::invalid("a skill named '" + name + "' already exists", "change it with 'skl edit " + name + "'");
    format::SkillMeta meta;
    meta.id = format::new_skill_id();
    meta.name = name;
    meta.status = format::SkillStatus::proposed;
    meta.created = now_rfc3339();
    meta.description = doc;
    auto msg = message_for("propose", subject_for("propose", name, message, doc), message, meta);
    std::vector<FileEdit> edits{{format::skill_source_path(name), source},
                                {format::skill_meta_path(name), format::canonical(format::to_json(meta))}};
    std::string path;
    if (llm) path = add_provenance("propose", name, *llm, msg, edits);
    SKL_TRY(git_oid id, w.commit(edits, msg));
    out = {git::hex(id), msg.subject};
    if (transcript_path) *transcript_path = path;
    return ok();
  }));
  return out;
}

Result<CommitResult> refine_header(Repo& repo, const std::string& name, const std::string& header_in,
                                   const std::string& message, const std::optional<std::string>& expected_source,
                                   const LlmProvenance* llm, std::string* transcript_path) {
  SKL_TRY_STATUS(format::check_skill_name(name));
  SKL_TRY_STATUS(no_merge_in_progress(repo));
  std::string header = with_final_newline(header_in);
  std::string named = defined_name(header);
  if (named.empty()) return Error::invalid("the new header of '" + name + "' has no def line");
  if (named != name)
    return Error::failed("the new header renames '" + name + "' to '" + named + "'; nothing was changed",
                         "rename a skill with 'skl mv " + name + " " + named + "'; ask again without a new name");
  SKL_TRY_STATUS(check_skill_source(name, header, true));
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("refine-header", "refine-header " + name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_name(name);
    if (!f) return no_such_skill(name);
    if (expected_source && *expected_source != f->source)
      return Error::conflict("skill '" + name + "' was changed by another operation since this refinement started (now at " +
                                 short_id(git::hex(*w.tip())) + ")",
                             "retry: run 'skl propose --refine " + name + "' again");
    std::string source;
    if (f->meta.status == format::SkillStatus::proposed) {
      SKL_TRY(source, skill_header(header, name));
    } else {
      SKL_TRY(source, replace_header(f->source, name, header));
    }
    SKL_TRY(std::string doc, check_skill_source(name, source, true));
    if (f->source == source)
      return Error::failed("nothing changed: the refined header of '" + name + "' is the same as the current one",
                           "say more precisely what to change");
    format::SkillMeta meta = f->meta;
    meta.description = doc;
    auto msg = message_for("refine-header", subject_for("refine-header", name, message, "new header"), message, meta);
    std::vector<FileEdit> edits{{format::skill_source_path(name), source},
                                {format::skill_meta_path(name), format::canonical(format::to_json(meta))}};
    std::string path;
    if (llm) path = add_provenance("refine-header", name, *llm, msg, edits);
    SKL_TRY(git_oid id, w.commit(edits, msg));
    out = {git::hex(id), msg.subject};
    if (transcript_path) *transcript_path = path;
    return ok();
  }));
  return out;
}

Result<CommitResult> edit_skill(Repo& repo, const std::string& name, const std::string& source_in,
                                const std::string& message, const std::optional<std::string>& expected_source) {
  SKL_TRY_STATUS(format::check_skill_name(name));
  std::string source = with_final_newline(source_in);
  MergeState ms = merge_state(repo);
  if (ms.in_progress) {
    bool conflicting = std::any_of(ms.conflicts.begin(), ms.conflicts.end(), [&](const MergeConflict& c) { return c.skill == name; });
    if (!conflicting)
      return Error::conflict("a merge is in progress and '" + name + "' is not one of its conflicts",
                             "finish it with 'skl merge --continue' or 'skl merge --abort' first");
    return resolve_conflict(repo, name, source);
  }
  SKL_TRY(std::string doc, check_skill_source(name, source, false));
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("edit", "edit " + name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_name(name);
    if (!f) return no_such_skill(name);
    if (expected_source && *expected_source != f->source)
      return Error::conflict("skill '" + name + "' was changed by another operation since this edit started (now at " +
                                 short_id(git::hex(*w.tip())) + ")",
                             "retry: run 'skl show " + name + "' to see the new version and edit again");
    if (f->source == source)
      return Error::invalid("nothing changed: the new source of '" + name + "' is the same as the current one");
    format::SkillMeta meta = f->meta;
    if (meta.status == format::SkillStatus::proposed) meta.status = format::SkillStatus::implemented;
    if (!doc.empty()) meta.description = doc;
    auto msg = message_for("edit", subject_for("edit", name, message, "new revision by hand"), message, meta);
    SKL_TRY(git_oid id, w.commit({{format::skill_source_path(name), source},
                                  {format::skill_meta_path(name), format::canonical(format::to_json(meta))}},
                                 msg));
    out = {git::hex(id), msg.subject};
    return ok();
  }));
  return out;
}

Result<CommitResult> move_skill(Repo& repo, const std::string& old_name, const std::string& new_name,
                                const std::string& message) {
  SKL_TRY_STATUS(format::check_skill_name(old_name));
  SKL_TRY_STATUS(format::check_skill_name(new_name));
  SKL_TRY_STATUS(no_merge_in_progress(repo));
  if (old_name == new_name) return Error::invalid("'" + old_name + "' already has that name");
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("mv", "mv " + old_name + " " + new_name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_name(old_name);
    if (!f) return no_such_skill(old_name);
    if (skills.by_name(new_name) || git::blob_id_at(tip.get(), format::skill_source_path(new_name)))
      return Error::invalid("a skill named '" + new_name + "' already exists");
    format::SkillMeta meta = f->meta;
    meta.name = new_name;
    auto msg = message_for("mv", "mv " + old_name + " " + new_name + (message.empty() ? "" : ": " + first_line(message)),
                           message, meta);
    msg.add(format::k_trailer_renamed_from, old_name);
    SKL_TRY(git_oid id, w.commit({{format::skill_source_path(old_name), std::nullopt},
                                  {format::skill_meta_path(old_name), std::nullopt},
                                  {format::skill_source_path(new_name), rename_def(f->source, old_name, new_name)},
                                  {format::skill_meta_path(new_name), format::canonical(format::to_json(meta))}},
                                 msg));
    out = {git::hex(id), msg.subject};
    std::vector<std::string> callers;
    for (const auto& s : skills.skills) {
      if (s.meta.id == f->meta.id) continue;
      auto calls = called_names(s.source);
      if (std::find(calls.begin(), calls.end(), old_name) != calls.end()) callers.push_back(s.meta.name);
    }
    for (const auto& c : callers)
      r.warn("skill '" + c + "' still calls '" + old_name + "'", "update it with 'skl edit " + c + "'");
    return ok();
  }));
  return out;
}

Result<CommitResult> remove_skill(Repo& repo, const std::string& name, const std::string& message) {
  SKL_TRY_STATUS(format::check_skill_name(name));
  SKL_TRY_STATUS(no_merge_in_progress(repo));
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("rm", "rm " + name, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_name(name);
    if (!f) return no_such_skill(name);
    auto msg = message_for("rm", "rm " + name + (message.empty() ? "" : ": " + first_line(message)), message, f->meta);
    SKL_TRY(git_oid id, w.commit({{format::skill_source_path(name), std::nullopt}, {format::skill_meta_path(name), std::nullopt}},
                                 msg));
    out = {git::hex(id), msg.subject};
    return ok();
  }));
  return out;
}

Result<CommitResult> revert_skill(Repo& repo, const SkillRef& ref, const std::string& message) {
  SKL_TRY_STATUS(no_merge_in_progress(repo));
  RepoImpl& r = repo.impl();
  SKL_TRY(std::string branch, r.head_branch_ref());
  Index& index = r.updated_index();
  auto id = index.skill_id_for_name(branch, ref.name);
  if (!id) return no_such_skill(ref.name);
  SkillRef target = ref;
  if (target.rev.empty()) {
    // Default: the version before the current one.
    auto versions = index.versions(branch, *id);
    git::Commit head = git::lookup_commit(r.raw(), *r.head_commit());
    git::Tree t = git::commit_tree(head.get());
    TreeSkills now = r.read_skills(t.get());
    const SkillFile* cur = now.by_id(*id);
    int current = 0;
    for (const auto& v : versions) {
      if (!cur) break;
      if (v.source == git::hex(cur->source_blob)) {
        current = v.number;
      } else if (v.name != cur->meta.name) {
        // mv renames the def without making a version: compare under the current name.
        auto blob = git::parse_oid(v.source);
        if (blob && rename_def(git::read_blob(r.raw(), *blob), v.name, cur->meta.name) == cur->source) current = v.number;
      }
    }
    if (!cur) current = static_cast<int>(versions.size()) + 1;  // removed: restore the last version
    if (current <= 1)
      return Error::invalid("skill '" + ref.name + "' has no earlier version to revert to",
                            "name one with 'skl revert " + ref.name + "@REV'");
    target.rev = std::to_string(current - 1);
  }
  SKL_TRY(SkillVersion old, resolve_skill(repo, target));
  std::string label = target.rev;
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("revert", "revert " + ref.name + " to " + label, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* cur = skills.by_id(old.id);
    std::vector<FileEdit> edits;
    format::SkillMeta meta;
    std::string source = old.source;
    if (cur) {
      meta = cur->meta;
      source = rename_def(old.source, old.name, meta.name);
      if (cur->source == source)
        return Error::invalid("nothing to revert: '" + meta.name + "' already has the source of " + ref.name + "@" + label);
    } else {
      // A removed skill comes back with its id, under the name it was asked for (the name it was
      // removed with, or an older one), not necessarily the name it had at the version restored.
      if (skills.by_name(ref.name)) return Error::invalid("a skill named '" + ref.name + "' exists; it cannot be restored");
      meta.id = old.id;
      meta.name = ref.name;
      source = rename_def(old.source, old.name, meta.name);
      meta.created = old.created;
      meta.description = old.description;
      meta.status = old.status == "accepted" ? format::SkillStatus::accepted
                    : old.status == "implemented" ? format::SkillStatus::implemented
                                                  : format::SkillStatus::proposed;
    }
    edits.push_back({format::skill_source_path(meta.name), source});
    edits.push_back({format::skill_meta_path(meta.name), format::canonical(format::to_json(meta))});
    std::string what = "version " + std::to_string(old.version) + " (" + short_id(old.commit) + ")";
    auto msg = message_for("revert", subject_for("revert", meta.name, message, "back to " + what), message, meta);
    msg.add(format::k_trailer_revert_of, old.version_commit.empty() ? old.commit : old.version_commit);
    SKL_TRY(git_oid nid, w.commit(edits, msg));
    out = {git::hex(nid), msg.subject};
    return ok();
  }));
  return out;
}

}  // namespace skl::engine
