# Prompt templates and answer parsing (SPEC §7, prompts/README.md). The templates are plain files
# in templates/, embedded into the library at build time like runtime/python/.
skl_glob_relative(SKL_PROMPT_FILES ${CMAKE_CURRENT_SOURCE_DIR}/templates ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.txt
                  ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.md)
skl_embed_files(SKL_PROMPT_CPP templates DIR ${CMAKE_CURRENT_SOURCE_DIR}/templates HEADER prompts/embedded.h
                NAMESPACE skl::prompts TYPE EmbeddedTemplate FUNCTION embedded_templates FILES ${SKL_PROMPT_FILES})

add_library(skl_prompts STATIC prompts.cpp answer.cpp ${SKL_PROMPT_CPP})
target_include_directories(skl_prompts PUBLIC ${PROJECT_SOURCE_DIR})
# skl_sim for the scene-spec vocabulary the task-setup prompt includes; skl_runtime for parsing.
target_link_libraries(skl_prompts PUBLIC skl_runtime skl_sim skl_repo_format)
