# skl_embed_files(OUT_VAR NAME DIR dir HEADER h NAMESPACE ns TYPE T FUNCTION f FILES a b ...):
# a build step that compiles the FILES (paths relative to DIR, in the given order) into a .cpp
# defining `const std::vector<T>& ns::f()` (scripts/embed_files.cmake), rebuilt when one changes;
# sets OUT_VAR to that .cpp for add_library/add_executable. Prompt templates, skl-runtime's Python,
# the shipped suites and the demo cassette are embedded so an installed skl needs no data files.
function(skl_embed_files out_var name)
  cmake_parse_arguments(E "" "DIR;HEADER;NAMESPACE;TYPE;FUNCTION" "FILES" ${ARGN})
  set(cpp ${CMAKE_CURRENT_BINARY_DIR}/${name}.cpp)
  set(deps)
  foreach(f ${E_FILES})
    list(APPEND deps ${E_DIR}/${f})
  endforeach()
  string(REPLACE ";" "," list "${E_FILES}")
  add_custom_command(OUTPUT ${cpp}
    COMMAND ${CMAKE_COMMAND} -DDIR=${E_DIR} -DOUT=${cpp} -DFILES=${list} -DHEADER=${E_HEADER}
            -DNAMESPACE=${E_NAMESPACE} -DTYPE=${E_TYPE} -DFUNCTION=${E_FUNCTION}
            -P ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
    DEPENDS ${deps} ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
    COMMENT "Embedding ${name}" VERBATIM)
  set(${out_var} ${cpp} PARENT_SCOPE)
endfunction()

# The files under DIR matching the GLOB patterns (relative to DIR, sorted), re-globbed when a file
# is added or removed.
function(skl_glob_relative out_var dir)
  file(GLOB paths CONFIGURE_DEPENDS ${ARGN})
  set(rel)
  foreach(p ${paths})
    file(RELATIVE_PATH r ${dir} ${p})
    list(APPEND rel ${r})
  endforeach()
  list(SORT rel)
  set(${out_var} ${rel} PARENT_SCOPE)
endfunction()
