# The tabletop simulator (SPEC §5). Simbody headers stay inside the .cpp files of this folder.
find_package(Simbody 3.7 REQUIRED CONFIG)
find_package(PNG REQUIRED)
file(GLOB SKL_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SKL_SIM_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/dynamics.cpp)
# Simbody 3.7's id types have ambiguous operator== under C++20: the one file that includes
# Simbody is compiled as C++17 (sim/dynamics.h is plain C++17 for it).
add_library(skl_sim_dynamics OBJECT dynamics.cpp)
set_target_properties(skl_sim_dynamics PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE OFF)
target_include_directories(skl_sim_dynamics PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_sim_dynamics PRIVATE SimTKsimbody)
add_library(skl_sim STATIC ${SKL_SIM_SOURCES} $<TARGET_OBJECTS:skl_sim_dynamics>)
target_include_directories(skl_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skl_sim PUBLIC skl_repo_format PRIVATE SimTKsimbody PNG::PNG)
