# bench/retrieval: top-10 retrieval latency over 100,000 indexed tasks, embeddings and BM25 (README.md).
add_executable(retrieval_bench EXCLUDE_FROM_ALL retrieval_bench.cpp)
target_link_libraries(retrieval_bench PRIVATE skl_engine PkgConfig::SQLITE3 PkgConfig::LIBGIT2)
set_target_properties(retrieval_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/cli)
