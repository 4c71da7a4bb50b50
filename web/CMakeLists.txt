# skl serve's web workbench (docs/WORKBENCH.md): the HTTP server (cpp-httplib, Debian's
# libcpp-httplib-dev, kept inside this folder's .cpp files) and its static files, compiled in.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib>=0.11)
skl_glob_relative(SKL_WEB_FILES ${CMAKE_CURRENT_SOURCE_DIR}/assets ${CMAKE_CURRENT_SOURCE_DIR}/assets/*)
skl_embed_files(SKL_WEB_ASSETS_CPP web_assets DIR ${CMAKE_CURRENT_SOURCE_DIR}/assets HEADER web/assets.h
                NAMESPACE skl::web TYPE WebAsset FUNCTION assets FILES ${SKL_WEB_FILES})
# three.js (libjs-three) and highlight.js (libjs-highlight.js) from Debian, as installed.
set(SKL_JS_DIR /usr/share/javascript CACHE PATH "Where Debian's libjs-* packages put their files")
foreach(f three/three.min.js three/examples/js/controls/OrbitControls.js highlight.js/highlight.min.js)
  if(NOT EXISTS ${SKL_JS_DIR}/${f})
    message(FATAL_ERROR "${SKL_JS_DIR}/${f} is missing: install libjs-three and libjs-highlight.js (scripts/install-deps.sh)")
  endif()
endforeach()
skl_embed_files(SKL_WEB_VENDOR_CPP web_vendor DIR ${SKL_JS_DIR} HEADER web/assets.h NAMESPACE skl::web TYPE WebAsset
                FUNCTION vendor_assets FILES three/three.min.js three/examples/js/controls/OrbitControls.js
                highlight.js/highlight.min.js)
add_library(skl_web STATIC server.cpp routes.cpp teach_routes.cpp test_routes.cpp jobs.cpp ${SKL_WEB_ASSETS_CPP} ${SKL_WEB_VENDOR_CPP})
target_include_directories(skl_web PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_web PUBLIC skl_engine skl_repo_format PRIVATE skl_sim PkgConfig::HTTPLIB)
