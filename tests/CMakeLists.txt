include(GoogleTest)

# Unit tests mirror the source tree: tests/<dir>/<file>_test.cpp.
file(GLOB_RECURSE SKL_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(SKL_UNIT_TESTS)
  # cli/ is the skl executable; its pure text helpers are compiled into the tests too.
  add_executable(skl_unit_tests ${SKL_UNIT_TESTS} ${PROJECT_SOURCE_DIR}/cli/terminal.cpp)
  target_link_libraries(skl_unit_tests PRIVATE skl_web PkgConfig::HTTPLIB skl_prompts skl_runtime skl_sim skl_engine skl_repo_format GTest::gtest_main GTest::gtest
                        PkgConfig::LIBGIT2 PkgConfig::SQLITE3)
  target_compile_definitions(skl_unit_tests PRIVATE SKL_BINARY="$<TARGET_FILE:skl>"
                             SKL_RUNTIME_BINARY="$<TARGET_FILE:skl-runtime>")
  add_dependencies(skl_unit_tests skl skl-runtime)
  # The persistent runtime the tests start idles out a minute after the suite, not ten.
  gtest_discover_tests(skl_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ENVIRONMENT SKL_RUNTIME_IDLE_SEC=60)
endif()

# End-to-end tests: the real skl binary on real repositories in temp directories.
file(GLOB SKL_E2E_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_*.sh)
# A private TMPDIR: sandboxes live in the build tree, out of reach of anything cleaning /tmp.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/e2e-tmp)
foreach(t ${SKL_E2E_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME e2e.${name} COMMAND bash ${t})
  set_tests_properties(e2e.${name} PROPERTIES
    ENVIRONMENT "SKL=$<TARGET_FILE:skl>;SKL_SOURCE_DIR=${PROJECT_SOURCE_DIR};TMPDIR=${CMAKE_BINARY_DIR}/e2e-tmp;SKL_RUNTIME_IDLE_SEC=60"
    TIMEOUT 900)
endforeach()
