# The Python skill runtime (SPEC §6). skl links the client (skl_runtime); the interpreter,
# pybind11 and the sandbox live in the separate executable skl-runtime (docs/ARCHITECTURE.md).
# Debian's own Python: the python3 first on PATH may lack numpy and scipy.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python skl-runtime embeds (Debian's, with numpy and scipy)")
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Embed)
find_package(pybind11 2.10 REQUIRED CONFIG)
pkg_check_modules(SECCOMP REQUIRED IMPORTED_TARGET libseccomp)

add_library(skl_runtime STATIC runtime.cpp protocol.cpp world_link.cpp)
target_include_directories(skl_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_runtime PUBLIC skl_sim skl_repo_format)

# runtime/python/*.py, in load order (imports first), compiled into skl-runtime.
set(SKL_PY_FILES skl_policy.py skl_parsing.py utils/__init__.py utils/core_types.py utils/core_primitives.py
                 skl_runner.py skl_capread.py)
skl_embed_files(SKL_PY_CPP python_sources DIR ${CMAKE_CURRENT_SOURCE_DIR}/python HEADER runtime/python_sources.h
                NAMESPACE skl::runtime TYPE EmbeddedSource FUNCTION embedded_python_sources FILES ${SKL_PY_FILES})

add_executable(skl-runtime zygote.cpp bindings.cpp sandbox.cpp protocol.cpp world_link.cpp ${SKL_PY_CPP})
target_include_directories(skl-runtime PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(skl-runtime PRIVATE skl_sim skl_repo_format pybind11::embed PkgConfig::SECCOMP)
# Next to skl, where skl looks for it (build tree and install alike).
set_target_properties(skl-runtime PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/cli)
install(TARGETS skl-runtime RUNTIME DESTINATION bin)
