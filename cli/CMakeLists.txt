file(GLOB SKL_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
# skl demo's cassette (scripts/demo/, recorded by scripts/record-demo.sh), compiled in.
skl_embed_files(SKL_DEMO_CPP demo_files DIR ${PROJECT_SOURCE_DIR}/scripts/demo HEADER cli/demo_files.h
                NAMESPACE skl::cli TYPE DemoFile FUNCTION demo_files FILES cassette.jsonl)
add_executable(skl main.cpp common.cpp terminal.cpp transfer.cpp settings.cpp rollout.cpp eval_report.cpp ${SKL_DEMO_CPP} ${SKL_CLI_COMMANDS})
target_compile_definitions(skl PRIVATE SKL_VERSION="${PROJECT_VERSION}")
target_link_libraries(skl PRIVATE skl_web skl_runtime skl_sim skl_engine skl_repo_format CLI11::CLI11)
add_dependencies(skl skl-runtime)  # skl runs code through it
install(TARGETS skl RUNTIME DESTINATION bin)
# The shell completion scripts, as the installed skl prints them (skl completion SHELL).
foreach(pair "bash;share/bash-completion/completions;skl" "zsh;share/zsh/vendor-completions;_skl"
             "fish;share/fish/vendor_completions.d;skl.fish")
  list(GET pair 0 shell)
  list(GET pair 1 dir)
  list(GET pair 2 file)
  install(CODE "file(MAKE_DIRECTORY \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${dir}\")
execute_process(COMMAND \"$<TARGET_FILE:skl>\" completion ${shell} OUTPUT_FILE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${dir}/${file}\" COMMAND_ERROR_IS_FATAL ANY)")
endforeach()
