# Tests mirror the source tree. Three kinds: tiny exact cases, oracles (brute force, CGAL,
# OpenMesh) and real data (the Stanford scans, found in $MESHFUSE_DATA or ../shared/data).
find_package(GTest CONFIG REQUIRED)
find_package(CGAL CONFIG REQUIRED)
find_package(OpenMesh CONFIG REQUIRED)
find_package(RocksDB CONFIG REQUIRED)  # the store tests look at the raw database
include(GoogleTest)

set(MESHFUSE_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

# Independent oracles for the invariant checks (kept in one library: CGAL is slow to compile).
add_library(meshfuse_test_support STATIC
  support/mesh_oracles.cpp
  support/fusion_invariants.cpp
  support/test_paths.cpp
  support/cli_expectations.cpp
)
target_include_directories(meshfuse_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_test_support PUBLIC meshfuse_core meshfuse_experiments GTest::gtest
                      PRIVATE CGAL::CGAL OpenMeshCore)
target_compile_definitions(meshfuse_test_support PUBLIC
  MESHFUSE_TEST_DATA_DIR="${MESHFUSE_TEST_DATA_DIR}"
  MESHFUSE_CLI_PATH="$<TARGET_FILE:meshfuse>")
target_compile_options(meshfuse_test_support PRIVATE -Wno-conversion)

# meshfuse_add_test(NAME source...): one GoogleTest binary, registered with ctest.
function(meshfuse_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE meshfuse_test_support meshfuse_warnings GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(core/common)
add_subdirectory(core/mesh)
add_subdirectory(core/geometry)
add_subdirectory(core/io)
add_subdirectory(core/scan)
add_subdirectory(core/fusion)
add_subdirectory(core/scene)
add_subdirectory(core/eval)
add_subdirectory(core/engine)
add_subdirectory(core/store)
add_subdirectory(client)
add_subdirectory(tools)
