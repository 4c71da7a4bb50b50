// The working tree is a projection of HEAD for people and editors: skl writes commits from the
// object database and then brings the files along. A file the user changed by hand is never
// overwritten; it is kept and reported. A kill during the update is repaired by the next one,
// because a file counts as untouched when it matches either the tree last fully written
// (.git/skl/workdir) or the HEAD before the operation.
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "engine/lock.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace fs = std::filesystem;
namespace {

using Flat = std::map<std::string, git_oid>;  // path → blob

void flatten(git_repository* repo, const git_tree* tree, const std::string& prefix, Flat& out) {
  size_t n = git_tree_entrycount(tree);
  for (size_t i = 0; i < n; ++i) {
    const git_tree_entry* e = git_tree_entry_byindex(tree, i);
    std::string path = prefix + git_tree_entry_name(e);
    if (git_tree_entry_type(e) == GIT_OBJECT_TREE) {
      git::Tree sub = git::lookup_tree(repo, *git_tree_entry_id(e));
      flatten(repo, sub.get(), path + "/", out);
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

bool write_atomically(const std::string& path, const std::string& content) {
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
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

}  // namespace

std::optional<git_oid> RepoImpl::recorded_workdir_tree() const {
  std::ifstream in(skl_dir + "workdir");
  std::string h;
  if (!(in >> h)) return std::nullopt;
  return git::parse_oid(h);
}

void RepoImpl::sync_workdir(const std::optional<git_oid>& old_head_tree, const git_oid& target_tree) {
  auto recorded = recorded_workdir_tree();
  Flat target = flatten_id(raw(), target_tree);
  Flat recorded_files = flatten_id(raw(), recorded ? recorded : old_head_tree);
  Flat old_files = flatten_id(raw(), old_head_tree);

  std::set<std::string> paths;
  for (const auto* f : {&target, &recorded_files, &old_files})
    for (const auto& [p, id] : *f) paths.insert(p);

  // Temp files of a write that was killed before its rename.
  for (const char* dir : {"", "skills", "tasks", "scenes"}) {
    std::error_code ec;
    fs::path d = fs::path(workdir) / dir;
    if (!fs::is_directory(d, ec)) continue;
    for (auto it = fs::directory_iterator(d, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
      std::string name = it->path().filename().string();
      if (name.size() > 8 && name.compare(name.size() - 8, 8, ".skl-tmp") == 0) fs::remove(it->path(), ec);
    }
  }

  std::vector<std::string> kept;
  for (const auto& p : paths) {
    auto t = target.find(p);
    std::string file = workdir + p;
    std::error_code ec;
    bool exists = fs::exists(file, ec);
    std::optional<git_oid> current;
    if (exists) {
      git_oid id;
      if (git_odb_hashfile(&id, file.c_str(), GIT_OBJECT_BLOB) == 0) current = id;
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
      fs::remove(file, ec);
      // Drop directories the removal left empty (skills/ after the last skill is removed).
      for (fs::path dir = fs::path(file).parent_path(); dir.string().size() + 1 > workdir.size() &&
                                                        dir.string() + "/" != workdir && fs::is_empty(dir, ec);
           dir = dir.parent_path())
        fs::remove(dir, ec);
    } else if (!write_atomically(file, git::read_blob(raw(), t->second))) {
      kept.push_back(p);
    }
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
}

}  // namespace skl::engine
