# Prompt templates and answer parsing (SPEC §7, prompts/README.md). The templates are plain files
# in templates/, embedded into the library at build time like runtime/python/.
file(GLOB SKL_PROMPT_PATHS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.txt
     ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.md)
list(SORT SKL_PROMPT_PATHS)
set(SKL_PROMPT_FILES)
foreach(p ${SKL_PROMPT_PATHS})
  get_filename_component(name ${p} NAME)
  list(APPEND SKL_PROMPT_FILES ${name})
endforeach()
list(SORT SKL_PROMPT_FILES)
string(REPLACE ";" "," SKL_PROMPT_FILE_LIST "${SKL_PROMPT_FILES}")
set(SKL_PROMPT_CPP ${CMAKE_CURRENT_BINARY_DIR}/templates.cpp)
add_custom_command(OUTPUT ${SKL_PROMPT_CPP}
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/templates -DOUT=${SKL_PROMPT_CPP}
          -DFILES=${SKL_PROMPT_FILE_LIST} -DHEADER=prompts/embedded.h -DNAMESPACE=skl::prompts
          -DTYPE=EmbeddedTemplate -DFUNCTION=embedded_templates -P ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  DEPENDS ${SKL_PROMPT_PATHS} ${PROJECT_SOURCE_DIR}/scripts/embed_files.cmake
  COMMENT "Embedding prompts/templates" VERBATIM)

add_library(skl_prompts STATIC prompts.cpp answer.cpp ${SKL_PROMPT_CPP})
target_include_directories(skl_prompts PUBLIC ${PROJECT_SOURCE_DIR})
# skl_sim for the scene-spec vocabulary the task-setup prompt includes; skl_runtime for parsing.
target_link_libraries(skl_prompts PUBLIC skl_runtime skl_sim skl_repo_format)
