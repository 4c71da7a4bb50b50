// skl remote [list] | add NAME URL | remove NAME: the repositories this one shares with.
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/transfer.h"
#include "engine/remote.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct RemoteOptions {
  std::string name, url;
  bool json = false, verbose = false;
};

int run_remote_list(const RemoteOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto list = engine::list_remotes(*repo);
  if (!list) return report(list.error());
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& r : *list)
      arr.push_back({{"name", r.name}, {"url", r.url}, {"push_url", r.push_url.empty() ? r.url : r.push_url}});
    out_json(arr);
    return 0;
  }
  std::string text;
  for (const auto& r : *list) {
    if (!o.verbose) {
      text += r.name + "\n";
      continue;
    }
    text += r.name + "\t" + r.url + " (fetch)\n";
    text += r.name + "\t" + (r.push_url.empty() ? r.url : r.push_url) + " (push)\n";
  }
  out(text);
  return 0;
}

int run_remote_add(const RemoteOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::add_remote(*repo, o.name, normalize_url(o.url));
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json({{"name", r->name}, {"url", r->url}});
  else out("Added remote '" + r->name + "' (" + r->url + ")\n");
  return 0;
}

int run_remote_remove(const RemoteOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto st = engine::remove_remote(*repo, o.name);
  if (!st) return report(st.error());
  print_warnings(*repo);
  out("Removed remote '" + o.name + "' and its remote-tracking branches\n");
  return 0;
}

}  // namespace

void setup_remote(CLI::App& app) {
  auto* remote = app.add_subcommand("remote", "List, add or remove remotes (repositories to fetch from and push to)");
  remote->require_subcommand(0, 1);
  auto list_opts = std::make_shared<RemoteOptions>();
  remote->add_flag("-v,--verbose", list_opts->verbose, "Show the URLs too");
  remote->add_flag("--json", list_opts->json, "Print the remotes as JSON");
  remote->callback([remote, list_opts] {
    if (remote->get_subcommands().empty()) set_exit(run_remote_list(*list_opts));
  });

  auto lo = std::make_shared<RemoteOptions>();
  auto* list = add_command(*remote, "list", "List the remotes", lo, run_remote_list);
  list->add_flag("-v,--verbose", lo->verbose, "Show the URLs too");
  list->add_flag("--json", lo->json, "Print the remotes as JSON (name, url, push_url)");

  auto ao = std::make_shared<RemoteOptions>();
  auto* add = add_command(*remote, "add", "Add a remote", ao, run_remote_add);
  add->add_option("NAME", ao->name, "Its name (e.g. origin)")->required();
  add->add_option("URL", ao->url, "A path, file://, git://, http(s):// or ssh:// URL (a relative path is stored absolute)")
      ->required();
  add->add_flag("--json", ao->json, "Print the result as JSON");

  auto ro = std::make_shared<RemoteOptions>();
  auto* rm = add_command(*remote, "remove", "Remove a remote and its remote-tracking branches (undo with 'skl undo')", ro,
                         run_remote_remove);
  rm->alias("rm");
  rm->add_option("NAME", ro->name, "The remote to remove")->required();
}

}  // namespace skl::cli
