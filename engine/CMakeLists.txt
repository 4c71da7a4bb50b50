# The suites shipped with skl (suites/<name>/<case>.json), embedded like the prompt templates.
file(GLOB SKL_SUITE_PATHS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/suites/*/*.json)
set(SKL_SUITE_FILES)
foreach(p ${SKL_SUITE_PATHS})
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR}/suites ${p})
  list(APPEND SKL_SUITE_FILES ${rel})
endforeach()
list(SORT SKL_SUITE_FILES)
string(REPLACE ";" "," SKL_SUITE_FILE_LIST "${SKL_SUITE_FILES}")
set(SKL_SUITE_CPP ${CMAKE_CURRENT_BINARY_DIR}/suites.cpp)
add_custom_command(OUTPUT ${SKL_SUITE_CPP}
  COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/suites -DOUT=${SKL_SUITE_CPP}
          -DFILES=${SKL_SUITE_FILE_LIST} -DHEADER=engine/eval/builtin_suites.h -DNAMESPACE=skl::engine
          -DTYPE=EmbeddedSuiteFile -DFUNCTION=embedded_suite_files -P ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  DEPENDS ${SKL_SUITE_PATHS} ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  COMMENT "Embedding suites/" VERBATIM)

add_library(skl_engine STATIC
  git.cpp lock.cpp repo.cpp oplog.cpp workdir.cpp index.cpp skills.cpp merge.cpp status.cpp history.cpp fsck.cpp
  remote.cpp retrieval.cpp llm.cpp tasks.cpp testing.cpp oracle.cpp teach.cpp tree_check.cpp
  files.cpp import/cap_options.cpp eval/suite.cpp eval/eval.cpp ${SKL_SUITE_CPP})
target_include_directories(skl_engine PUBLIC ${PROJECT_SOURCE_DIR})
# The LLM client: libcurl for HTTP.
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
target_link_libraries(skl_engine PUBLIC skl_repo_format skl_runtime skl_sim skl_prompts PRIVATE PkgConfig::LIBGIT2 PkgConfig::SQLITE3
                      PkgConfig::CURL)
# Retrieval (retrieval.cpp): cosine top-K over the embedding matrix.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(skl_engine PRIVATE Eigen3::Eigen)
