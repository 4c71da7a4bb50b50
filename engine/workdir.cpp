// The working tree is a projection of HEAD for people and editors: skl writes commits from the
// object database and then brings the files along. A file the user changed by hand is never
// overwritten; it is kept and reported. A kill during the update is repaired by the next one,
// because a file counts as untouched when it matches either the tree last fully written
// (.git/skl/workdir) or the HEAD before the operation.
//
// Every path is reached one component at a time from a descriptor of the working tree's
// directory (openat with O_NOFOLLOW, mkdirat, renameat, unlinkat), never by a path string: a
// symbolic link in the working tree — put there by a tree skl refused, another program or the
// user — is never written, read or removed through. Such a path is left alone and reported.
#include "engine/workdir.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "engine/lock.h"
#include "engine/repo_impl.h"
#include "repo_format/tree_path.h"

namespace skl::engine {
namespace {

using Flat = std::map<std::string, git_oid>;  // path → blob

// Recursion is bounded by the depth limit of the tree check (tree_check.h): a tree skl did not
// check (an old HEAD moved by plain git) is cut there rather than overflowing the stack.
void flatten(git_repository* repo, const git_tree* tree, const std::string& prefix, Flat& out, size_t depth = 0) {
  size_t n = git_tree_entrycount(tree);
  for (size_t i = 0; i < n; ++i) {
    const git_tree_entry* e = git_tree_entry_byindex(tree, i);
    std::string path = prefix + git_tree_entry_name(e);
    if (git_tree_entry_type(e) == GIT_OBJECT_TREE) {
      if (depth >= TreeChecker::k_max_depth) continue;
      git_tree* raw = nullptr;
      if (git_tree_lookup(&raw, repo, git_tree_entry_id(e)) < 0) continue;
      git::Tree sub(raw);
      flatten(repo, sub.get(), path + "/", out, depth + 1);
    } else if (git_tree_entry_type(e) == GIT_OBJECT_BLOB) {
      out[path] = *git_tree_entry_id(e);
    }
  }
}

Flat flatten_id(git_repository* repo, const std::optional<git_oid>& id) {
  Flat out;
  if (!id) return out;
  git::Tree t = git::lookup_tree(repo, *id);
  flatten(repo, t.get(), "", out);
  return out;
}

// For files under .git/skl/, which no tree can reach.
bool write_atomically(const std::string& path, const std::string& content) {
  std::string tmp = path + ".skl-tmp";
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  size_t off = 0;
  while (off < content.size()) {
    ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n <= 0) {
      ::close(fd);
      ::unlink(tmp.c_str());
      return false;
    }
    off += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  return ::rename(tmp.c_str(), path.c_str()) == 0;
}

class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : m_fd(fd) {}
  Fd(Fd&& o) noexcept : m_fd(o.m_fd) { o.m_fd = -1; }
  Fd& operator=(Fd&& o) noexcept {
    if (this != &o) {
      reset();
      m_fd = o.m_fd;
      o.m_fd = -1;
    }
    return *this;
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  int get() const { return m_fd; }
  explicit operator bool() const { return m_fd >= 0; }

 private:
  void reset() {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = -1;
  }
  int m_fd = -1;
};

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    size_t slash = path.find('/', start);
    parts.push_back(path.substr(start, slash == std::string::npos ? std::string::npos : slash - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return parts;
}

// Where a path of the working tree is, reached without following links.
struct Place {
  std::vector<std::string> parts;  // the path's components; the last is the file
  std::vector<Fd> dirs;            // dirs[0] the working tree, dirs[i] its (i-1)-th directory component
  enum class State { found, missing, blocked } state = State::found;
  // For `blocked`: why the path cannot be reached ("'scenes' is a symbolic link").
  std::string why;
  bool unsafe_name = false;        // blocked by a name no tree may hold (never written, not worth a warning)

  int dir() const { return dirs.back().get(); }
  const std::string& leaf() const { return parts.back(); }
};

enum class Kind { absent, file, link, other };

class WorkTree {
 public:
  explicit WorkTree(const std::string& root)
      : m_root(::open(root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {}
  bool usable() const { return static_cast<bool>(m_root); }

  // Opens each directory of `path` in turn; with `create`, makes the missing ones.
  Place locate(const std::string& path, bool create) const {
    Place p;
    p.parts = split_path(path);
    for (const auto& part : p.parts) {
      if (format::path_component_problem(part)) {
        p.state = Place::State::blocked;
        p.unsafe_name = true;
        p.why = "it has a name no tree may hold";
        return p;
      }
    }
    p.dirs.emplace_back(::dup(m_root.get()));
    std::string prefix;
    for (size_t i = 0; i + 1 < p.parts.size(); ++i) {
      const std::string& part = p.parts[i];
      prefix += (prefix.empty() ? "" : "/") + part;
      int parent = p.dirs.back().get();
      int fd = ::openat(parent, part.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (fd < 0 && errno == ENOENT && create) {
        if (::mkdirat(parent, part.c_str(), 0755) == 0 || errno == EEXIST)
          fd = ::openat(parent, part.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      }
      if (fd < 0) {
        int err = errno;
        if (err == ENOENT) {
          p.state = Place::State::missing;
          return p;
        }
        p.state = Place::State::blocked;
        Kind k = kind_at(parent, part);
        p.why = "'" + format::display_path(prefix) + "' " +
                (k == Kind::link ? "is a symbolic link" : k == Kind::absent ? std::string(std::strerror(err)) : "is not a directory");
        return p;
      }
      p.dirs.emplace_back(fd);
    }
    return p;
  }

  static Kind kind_at(int dir, const std::string& name) {
    struct stat st;
    if (::fstatat(dir, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) return Kind::absent;
    if (S_ISLNK(st.st_mode)) return Kind::link;
    if (S_ISREG(st.st_mode)) return Kind::file;
    return Kind::other;
  }

  // The content of a plain file; nullopt when it is anything else or cannot be read. O_NONBLOCK:
  // a FIFO swapped in after kind_at must not hang the read.
  static std::optional<std::string> read(int dir, const std::string& name) {
    Fd fd(::openat(dir, name.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC));
    if (!fd) return std::nullopt;
    struct stat st;
    if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
    std::string out;
    out.reserve(static_cast<size_t>(st.st_size));
    char buf[65536];
    while (true) {
      ssize_t n = ::read(fd.get(), buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return std::nullopt;
      if (n == 0) break;
      out.append(buf, static_cast<size_t>(n));
    }
    return out;
  }

  // Temp file, fsync, rename, all inside `dir`: the new file replaces the name itself, never what
  // a link there points at. The temp name stays within NAME_MAX for long names.
  static bool write(int dir, const std::string& name, const std::string& content) {
    std::string tmp = name.substr(0, 200) + ".skl-tmp";
    ::unlinkat(dir, tmp.c_str(), 0);  // a leftover of a killed write (a link by that name goes, not its target)
    Fd fd(::openat(dir, tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644));
    if (!fd) return false;
    size_t off = 0;
    while (off < content.size()) {
      ssize_t n = ::write(fd.get(), content.data() + off, content.size() - off);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        ::unlinkat(dir, tmp.c_str(), 0);
        return false;
      }
      off += static_cast<size_t>(n);
    }
    if (::fsync(fd.get()) != 0) {
      ::unlinkat(dir, tmp.c_str(), 0);
      return false;
    }
    if (::renameat(dir, tmp.c_str(), dir, name.c_str()) != 0) {
      ::unlinkat(dir, tmp.c_str(), 0);
      return false;
    }
    return true;
  }

  // Removes the file, then the directories that removal left empty (skills/ after the last skill).
  static void remove(Place& p) {
    if (::unlinkat(p.dir(), p.leaf().c_str(), 0) != 0) return;
    for (size_t i = p.dirs.size() - 1; i >= 1; --i) {
      if (::unlinkat(p.dirs[i - 1].get(), p.parts[i - 1].c_str(), AT_REMOVEDIR) != 0) break;
    }
  }

  // Temp files of a write that was killed before its rename, in the directory `rel` ("" = top).
  void remove_temp_files(const std::string& rel) const {
    Place p = locate(rel.empty() ? "x" : rel + "/x", false);
    if (p.state != Place::State::found) return;
    int dup_fd = ::dup(p.dir());
    if (dup_fd < 0) return;
    DIR* d = ::fdopendir(dup_fd);
    if (!d) {
      ::close(dup_fd);
      return;
    }
    std::vector<std::string> stale;
    while (struct dirent* e = ::readdir(d)) {
      std::string name = e->d_name;
      if (name.size() > 8 && name.compare(name.size() - 8, 8, ".skl-tmp") == 0) stale.push_back(name);
    }
    ::closedir(d);
    for (const auto& name : stale) ::unlinkat(p.dir(), name.c_str(), 0);  // a directory of that name stays
  }

 private:
  Fd m_root;
};

}  // namespace

std::optional<git_oid> RepoImpl::recorded_workdir_tree() const {
  std::ifstream in(skl_dir + "workdir");
  std::string h;
  if (!(in >> h)) return std::nullopt;
  return git::parse_oid(h);
}

void RepoImpl::sync_workdir(const std::optional<git_oid>& old_head_tree, const git_oid& target_tree) {
  // Every skl command that points HEAD somewhere checked that tree first (Writer::set_ref,
  // Writer::set_head); this catches a HEAD that plain git moved.
  if (auto bad = trees().check(target_tree, 1); !bad.empty()) {
    warn("the working tree was not updated: tree " + git::hex(target_tree).substr(0, 7) + " at HEAD has an unsafe path '" +
             bad.front().path + "': " + bad.front().reason,
         "move the branch back to a safe commit ('skl op log', 'skl undo'); 'skl fsck' lists every unsafe path");
    return;
  }
  WorkTree wt(workdir);
  if (!wt.usable()) {
    warn("the working tree '" + workdir + "' cannot be opened: " + std::strerror(errno), "check its permissions");
    return;
  }
  auto recorded = recorded_workdir_tree();
  Flat target = flatten_id(raw(), target_tree);
  Flat recorded_files = flatten_id(raw(), recorded ? recorded : old_head_tree);
  Flat old_files = flatten_id(raw(), old_head_tree);

  std::set<std::string> paths;
  for (const auto* f : {&target, &recorded_files, &old_files})
    for (const auto& [p, id] : *f) paths.insert(p);

  for (const char* dir : {"", "skills", "tasks", "scenes"}) wt.remove_temp_files(dir);

  std::vector<std::string> kept;
  std::vector<std::pair<std::string, std::string>> blocked;  // path, why it was not reached
  for (const auto& p : paths) {
    auto t = target.find(p);
    Place place = wt.locate(p, false);
    if (place.state == Place::State::blocked) {
      if (!place.unsafe_name) blocked.emplace_back(p, place.why);
      continue;
    }
    Kind kind = place.state == Place::State::missing ? Kind::absent : WorkTree::kind_at(place.dir(), place.leaf());
    if (kind == Kind::link) {
      blocked.emplace_back(p, "it is a symbolic link");
      continue;
    }
    bool exists = kind != Kind::absent;
    std::optional<git_oid> current;
    if (kind == Kind::file) {
      if (auto content = WorkTree::read(place.dir(), place.leaf())) {
        git_oid id;
        if (git_odb_hash(&id, content->data(), content->size(), GIT_OBJECT_BLOB) == 0) current = id;
      }
    }
    if (t != target.end() && current && git_oid_equal(&*current, &t->second)) continue;  // already right
    if (t == target.end() && !exists) continue;
    // Untouched means: absent, or equal to what skl last wrote or to the previous HEAD.
    bool untouched = !exists;
    for (const auto* f : {&recorded_files, &old_files}) {
      auto it = f->find(p);
      if (current && it != f->end() && git_oid_equal(&*current, &it->second)) untouched = true;
    }
    if (!untouched) {
      // A file that was not in any of the trees is the user's own; leave it alone silently.
      if (recorded_files.count(p) || old_files.count(p) || t != target.end()) kept.push_back(p);
      continue;
    }
    if (t == target.end()) {
      WorkTree::remove(place);
      continue;
    }
    if (place.state == Place::State::missing) {
      place = wt.locate(p, true);
      if (place.state != Place::State::found) {
        blocked.emplace_back(p, place.why);
        continue;
      }
    }
    git_blob* raw_blob = nullptr;
    if (git_blob_lookup(&raw_blob, raw(), &t->second) < 0) {
      blocked.emplace_back(p, "its content cannot be read from the repository");
      continue;
    }
    git::Blob blob(raw_blob);
    std::string content(static_cast<const char*>(git_blob_rawcontent(blob.get())), git_blob_rawsize(blob.get()));
    if (!WorkTree::write(place.dir(), place.leaf(), content)) kept.push_back(p);
  }

  // The git index follows HEAD so plain `git status` shows only the user's own changes. An
  // index.lock left by a killed process is taken over once it is stale (as in Writer::set_ref).
  git_index* raw_index = nullptr;
  if (git_repository_index(&raw_index, raw()) == 0) {
    git::Index idx(raw_index);
    git::Tree t = git::lookup_tree(raw(), target_tree);
    if (git_index_read_tree(idx.get(), t.get()) == 0) {
      for (int attempt = 0; git_index_write(idx.get()) == GIT_ELOCKED && attempt < 100; ++attempt) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        remove_stale_git_locks(git_dir, 1000);
      }
    }
  }
  write_atomically(skl_dir + "workdir", git::hex(target_tree) + "\n");
  for (const auto& p : kept)
    warn("'" + p + "' has local changes; it was left as it is", "record them with 'skl edit' or discard them with 'git checkout -- " + p + "'");
  for (const auto& [p, why] : blocked)
    warn("'" + format::display_path(p) + "' in the working tree was left as it is: " + why,
         "skl writes nothing through a symbolic link; replace it with a plain directory or file, then restore the file "
         "with 'git checkout -- " + format::display_path(p) + "'");
}

Result<std::optional<std::string>> read_working_file(const Repo& repo, const std::string& path) {
  WorkTree wt(repo.workdir());
  if (!wt.usable()) return Error::environment("the working tree '" + repo.workdir() + "' cannot be opened: " + std::strerror(errno));
  Place p = wt.locate(path, false);
  if (p.state == Place::State::missing || p.unsafe_name) return std::optional<std::string>{};
  auto refused = [&](const std::string& why) {
    return Error::invalid("'" + format::display_path(path) + "' in the working tree is not read: " + why,
                          "skl reads no file through a symbolic link; replace it with the file itself");
  };
  if (p.state == Place::State::blocked) return refused(p.why);
  switch (WorkTree::kind_at(p.dir(), p.leaf())) {
    case Kind::absent: return std::optional<std::string>{};
    case Kind::link: return refused("it is a symbolic link");
    case Kind::other: return refused("it is not a plain file");
    case Kind::file: break;
  }
  auto content = WorkTree::read(p.dir(), p.leaf());
  if (!content) return Error::environment("cannot read '" + format::display_path(path) + "': " + std::strerror(errno));
  return std::optional<std::string>{std::move(*content)};
}

}  // namespace skl::engine
