# bench/web: the workbench's page loads against bare cpp-httplib and civetweb servers answering the
# same recorded bytes (README.md). Built only on request, and only where Debian's libcivetweb-dev is
# installed (scripts/install-deps.sh --bench).
find_library(CIVETWEB_LIB civetweb)
find_path(CIVETWEB_INCLUDE civetweb.h)
if(CIVETWEB_LIB AND CIVETWEB_INCLUDE)
  add_executable(web_bench EXCLUDE_FROM_ALL web_bench.cpp)
  target_include_directories(web_bench PRIVATE ${CIVETWEB_INCLUDE})
  target_link_libraries(web_bench PRIVATE skl_web skl_engine PkgConfig::HTTPLIB ${CIVETWEB_LIB})
  set_target_properties(web_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/cli)
else()
  message(STATUS "bench/web: libcivetweb-dev not found; web_bench is not built")
endif()
