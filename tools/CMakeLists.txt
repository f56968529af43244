find_package(PNG REQUIRED)

# Experiment fixtures shared by tools, tests and benchmarks.
add_library(meshfuse_experiments STATIC experiments/bunny_split.cpp experiments/tls_claim.cpp)
target_include_directories(meshfuse_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_experiments PUBLIC meshfuse_core meshfuse_scansim PRIVATE meshfuse_warnings)

add_executable(meshfuse-render render_mesh.cpp)
target_link_libraries(meshfuse-render PRIVATE meshfuse_allocator meshfuse_core meshfuse_warnings CLI11::CLI11 PNG::PNG)

add_executable(meshfuse-bunny-split bunny_split_main.cpp)
target_link_libraries(meshfuse-bunny-split PRIVATE meshfuse_allocator meshfuse_experiments meshfuse_warnings CLI11::CLI11)

find_package(nanoflann CONFIG REQUIRED)
add_executable(meshfuse-bench bench/fusion_bench.cpp)
target_link_libraries(meshfuse-bench PRIVATE meshfuse_allocator meshfuse_experiments meshfuse_warnings CLI11::CLI11 nanoflann::nanoflann)

add_executable(meshfuse-ptx-bench bench/ptx_bench.cpp)
target_link_libraries(meshfuse-ptx-bench PRIVATE meshfuse_allocator meshfuse_core meshfuse_warnings CLI11::CLI11)

add_executable(meshfuse-page-bench bench/page_bench.cpp)
target_link_libraries(meshfuse-page-bench PRIVATE meshfuse_warnings CLI11::CLI11)

add_subdirectory(scansim)

add_executable(meshfuse-tls-claim tls_claim_main.cpp)
target_link_libraries(meshfuse-tls-claim PRIVATE meshfuse_allocator meshfuse_experiments meshfuse_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
