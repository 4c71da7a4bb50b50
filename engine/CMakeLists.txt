# The suites shipped with skl (suites/<name>/<case>.json), embedded like the prompt templates.
skl_glob_relative(SKL_SUITE_FILES ${PROJECT_SOURCE_DIR}/suites ${PROJECT_SOURCE_DIR}/suites/*/*.json)
skl_embed_files(SKL_SUITE_CPP suites DIR ${PROJECT_SOURCE_DIR}/suites HEADER engine/eval/builtin_suites.h
                NAMESPACE skl::engine TYPE EmbeddedSuiteFile FUNCTION embedded_suite_files FILES ${SKL_SUITE_FILES})

add_library(skl_engine STATIC
  git.cpp lock.cpp repo.cpp oplog.cpp workdir.cpp index.cpp skills.cpp merge.cpp status.cpp history.cpp fsck.cpp
  remote.cpp retrieval.cpp llm.cpp tasks.cpp testing.cpp oracle.cpp teach.cpp tree_check.cpp
  files.cpp graph.cpp import/cap_options.cpp eval/suite.cpp eval/eval.cpp ${SKL_SUITE_CPP})
target_include_directories(skl_engine PUBLIC ${PROJECT_SOURCE_DIR})
# The LLM client: libcurl for HTTP.
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
target_link_libraries(skl_engine PUBLIC skl_repo_format skl_runtime skl_sim skl_prompts PRIVATE PkgConfig::LIBGIT2 PkgConfig::SQLITE3
                      PkgConfig::CURL)
# Retrieval (retrieval.cpp): cosine top-K over the embedding matrix.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(skl_engine PRIVATE Eigen3::Eigen)
