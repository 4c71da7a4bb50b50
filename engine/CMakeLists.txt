add_library(skl_engine STATIC
  git.cpp lock.cpp repo.cpp oplog.cpp workdir.cpp index.cpp skills.cpp merge.cpp status.cpp history.cpp fsck.cpp
  remote.cpp retrieval.cpp)
target_include_directories(skl_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_engine PUBLIC skl_repo_format PRIVATE PkgConfig::LIBGIT2 PkgConfig::SQLITE3)
