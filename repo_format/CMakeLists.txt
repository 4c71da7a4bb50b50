add_library(skl_repo_format STATIC json_io.cpp records.cpp message.cpp sha256.cpp tree_path.cpp)
target_include_directories(skl_repo_format PUBLIC ${PROJECT_SOURCE_DIR})
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
target_link_libraries(skl_repo_format PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::LIBCRYPTO)
