add_library(skl_repo_format STATIC json_io.cpp records.cpp message.cpp)
target_include_directories(skl_repo_format PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_repo_format PUBLIC nlohmann_json::nlohmann_json)
