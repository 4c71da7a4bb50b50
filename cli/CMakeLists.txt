file(GLOB SKL_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
# skl demo's cassette (scripts/demo/, recorded by scripts/record-demo.sh), compiled in.
set(SKL_DEMO_CPP ${CMAKE_CURRENT_BINARY_DIR}/demo_files.cpp)
add_custom_command(OUTPUT ${SKL_DEMO_CPP}
  COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/scripts/demo -DOUT=${SKL_DEMO_CPP} -DFILES=cassette.jsonl
          -DHEADER=cli/demo_files.h -DNAMESPACE=skl::cli -DTYPE=DemoFile -DFUNCTION=demo_files
          -P ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/scripts/demo/cassette.jsonl ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  COMMENT "Embedding scripts/demo" VERBATIM)
add_executable(skl main.cpp common.cpp terminal.cpp graph.cpp transfer.cpp settings.cpp rollout.cpp eval_report.cpp ${SKL_DEMO_CPP} ${SKL_CLI_COMMANDS})
target_compile_definitions(skl PRIVATE SKL_VERSION="${PROJECT_VERSION}")
target_link_libraries(skl PRIVATE skl_runtime skl_sim skl_engine skl_repo_format CLI11::CLI11)
add_dependencies(skl skl-runtime)  # skl runs code through it
install(TARGETS skl RUNTIME DESTINATION bin)
