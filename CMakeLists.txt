cmake_minimum_required(VERSION 3.25)
project(skl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_compile_options(-Wall -Wextra)
option(SKL_WERROR "Treat warnings as errors" OFF)
if(SKL_WERROR)
  add_compile_options(-Werror)
endif()

# Sanitizer build (scripts/run.sh sanitize, docs/TESTING.md): ASan and UBSan over everything,
# every UBSan finding fatal so a test cannot pass over one.
option(SKL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(SKL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Fuzz targets (tests/fuzz, scripts/fuzz.sh): libFuzzer needs clang. Every library is instrumented
# for coverage and built with ASan and UBSan; only the targets link libFuzzer's main.
option(SKL_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
if(SKL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SKL_FUZZ=ON needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                      -Wno-missing-field-initializers)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBGIT2 REQUIRED IMPORTED_TARGET libgit2>=1.5)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.0 REQUIRED)
find_package(GTest REQUIRED)

# One library per folder of the design card; cli/ links them into the single `skl` binary.
include(${PROJECT_SOURCE_DIR}/scripts/Embed.cmake)
add_subdirectory(repo_format)
add_subdirectory(engine)
add_subdirectory(sim)
add_subdirectory(runtime)
add_subdirectory(prompts)
add_subdirectory(web)
add_subdirectory(cli)
add_subdirectory(man)
add_subdirectory(bench)

# The Debian package (docs/INSTALL.md): cpack -G DEB in the build directory. skl and skl-runtime,
# the man pages and the completion scripts; the libraries they link found by dpkg-shlibdeps, the
# Python the runtime embeds named here.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME skl)
set(CPACK_PACKAGE_VENDOR "skl")
set(CPACK_PACKAGE_CONTACT "skl developers <skl@skl.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "git for robot skills: teach, version, test and share a simulated arm's skills")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION devel)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3 (>= 3.11), python3-numpy, python3-scipy, python3-pil, git")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "chromium")
include(CPack)

enable_testing()
add_subdirectory(tests)
if(SKL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
