# bench/sim: skl's simulator against MuJoCo and Bullet on the same task (bench/sim/README.md).
# Every target here is EXCLUDE_FROM_ALL: only `cmake --build BUILD --target mujoco_bench ...`
# (or bench/sim/run.py) builds them, so the normal build and CI never need the peer engines.
# A peer whose package is missing is simply not defined. The default build type
# (RelWithDebInfo: -O2 -g -DNDEBUG) is what the figures in README.md were measured with.

find_package(mujoco CONFIG QUIET)  # libmujoco-dev; its config also needs libqhull-dev
if(mujoco_FOUND)
  add_executable(mujoco_bench EXCLUDE_FROM_ALL mujoco_bench.cpp)
  target_link_libraries(mujoco_bench PRIVATE mujoco::mujoco)
else()
  message(STATUS "bench/sim: MuJoCo not found, no mujoco_bench")
endif()

# Bullet's CMake config is broken on Debian; its pkg-config file for the double-precision build
# adds -DBT_USE_DOUBLE_PRECISION.
pkg_check_modules(BULLET QUIET IMPORTED_TARGET bullet-float64)
if(BULLET_FOUND)
  add_executable(bullet_bench EXCLUDE_FROM_ALL bullet_bench.cpp)
  target_link_libraries(bullet_bench PRIVATE PkgConfig::BULLET)
else()
  message(STATUS "bench/sim: bullet-float64 not found, no bullet_bench")
endif()

# skl's own simulator on the same workload (skl_bench.cpp, against workload.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/skl_bench.cpp AND TARGET skl_sim)
  add_executable(skl_bench EXCLUDE_FROM_ALL skl_bench.cpp)
  target_link_libraries(skl_bench PRIVATE skl_sim)
endif()

# skl's contact model and Simbody doing the peers' work: workload.h's tool driver, every cube
# awake (skl_tool_bench.cpp).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/skl_tool_bench.cpp AND TARGET skl_sim)
  add_executable(skl_tool_bench EXCLUDE_FROM_ALL skl_tool_bench.cpp)
  target_link_libraries(skl_tool_bench PRIVATE skl_sim)
endif()
