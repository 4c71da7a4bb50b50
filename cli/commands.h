// The registration list of subcommands: one cli/cmd_<name>.cpp each (see cli/README.md).
#pragma once

#include <CLI/CLI.hpp>

namespace skl::cli {

void setup_init(CLI::App& app);
void setup_status(CLI::App& app);
void setup_propose(CLI::App& app);
void setup_edit(CLI::App& app);
void setup_mv(CLI::App& app);
void setup_rm(CLI::App& app);
void setup_log(CLI::App& app);
void setup_show(CLI::App& app);
void setup_diff(CLI::App& app);
void setup_revert(CLI::App& app);
void setup_branch(CLI::App& app);
void setup_switch(CLI::App& app);
void setup_merge(CLI::App& app);
void setup_clone(CLI::App& app);
void setup_remote(CLI::App& app);
void setup_fetch(CLI::App& app);
void setup_pull(CLI::App& app);
void setup_push(CLI::App& app);
void setup_scene(CLI::App& app);
void setup_exec(CLI::App& app);
void setup_task(CLI::App& app);
void setup_test(CLI::App& app);
void setup_bisect(CLI::App& app);
void setup_teach(CLI::App& app);
void setup_session(CLI::App& app);
void setup_demo(CLI::App& app);
void setup_run(CLI::App& app);
void setup_eval(CLI::App& app);
void setup_search(CLI::App& app);
void setup_config(CLI::App& app);
void setup_doctor(CLI::App& app);
void setup_op(CLI::App& app);
void setup_undo(CLI::App& app);
void setup_redo(CLI::App& app);
void setup_index(CLI::App& app);
void setup_fsck(CLI::App& app);
void setup_import(CLI::App& app);
void setup_serve(CLI::App& app);
void setup_completion(CLI::App& app);
// `skl __complete WORD…`, the completion scripts' helper (main() calls it before parsing, so every
// word, flags included, is the command line being completed): one candidate per line for the last
// word; __files__ asks the shell for file names.
int run_complete(const CLI::App& root, std::vector<std::string> words);
// skl serve's loop, also `skl demo --serve`'s end: serves the workbench for the repository at DIR
// until Ctrl-C or SIGTERM (exit 0); 3 when the port is taken.
int serve_workbench(const std::string& dir, int port, bool open);

// In the order `skl --help` lists them.
inline void setup_all(CLI::App& app) {
  for (auto* setup : {setup_init, setup_status, setup_propose, setup_teach, setup_session, setup_serve, setup_run, setup_eval, setup_edit, setup_mv, setup_rm, setup_log, setup_show,
                      setup_diff, setup_revert, setup_branch, setup_switch, setup_merge, setup_clone, setup_remote, setup_fetch,
                      setup_pull, setup_push, setup_import, setup_scene, setup_exec, setup_task, setup_test, setup_bisect, setup_search, setup_config, setup_doctor, setup_op,
                      setup_undo, setup_redo, setup_index, setup_fsck, setup_demo, setup_completion})
    setup(app);
}

}  // namespace skl::cli
