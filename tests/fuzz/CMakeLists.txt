# libFuzzer targets (docs/TESTING.md, "Fuzzing"): one fuzz_<reader>.cpp per reader of untrusted
# bytes, each defining LLVMFuzzerTestOneInput. Configured only with -DSKL_FUZZ=ON and clang (the
# top-level CMakeLists.txt instruments every library); scripts/fuzz.sh builds the target
# `skl_fuzz` and runs them all. A new fuzz_*.cpp here is picked up by the next configure.
file(GLOB SKL_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
add_custom_target(skl_fuzz)
foreach(src ${SKL_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE skl_prompts skl_engine skl_runtime skl_sim skl_repo_format PkgConfig::LIBGIT2)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(skl_fuzz ${name})
endforeach()
