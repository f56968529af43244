# The scan simulator: the scanner model as a library (tests recompute pixels with it), the
# command line tool, and a benchmark of the scene's queries.
add_library(meshfuse_scansim STATIC scan_simulator.cpp)
target_include_directories(meshfuse_scansim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_scansim PUBLIC meshfuse_core PRIVATE meshfuse_warnings)

add_executable(meshfuse-scansim scansim_main.cpp)
target_link_libraries(meshfuse-scansim PRIVATE meshfuse_allocator meshfuse_scansim meshfuse_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(meshfuse-scene-bench scene_bench.cpp)
target_link_libraries(meshfuse-scene-bench PRIVATE meshfuse_allocator meshfuse_scansim meshfuse_warnings CLI11::CLI11)
