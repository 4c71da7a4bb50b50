file(GLOB SKL_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(skl main.cpp common.cpp graph.cpp transfer.cpp settings.cpp rollout.cpp ${SKL_CLI_COMMANDS})
target_compile_definitions(skl PRIVATE SKL_VERSION="${PROJECT_VERSION}")
target_link_libraries(skl PRIVATE skl_runtime skl_sim skl_engine skl_repo_format CLI11::CLI11)
add_dependencies(skl skl-runtime)  # skl runs code through it
install(TARGETS skl RUNTIME DESTINATION bin)
