# bench/runtime: the Python runtime's per-rollout overhead and primitive call cost (README.md).
add_executable(runtime_bench EXCLUDE_FROM_ALL runtime_bench.cpp)
target_link_libraries(runtime_bench PRIVATE skl_runtime)
add_dependencies(runtime_bench skl-runtime)
set_target_properties(runtime_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/cli)
