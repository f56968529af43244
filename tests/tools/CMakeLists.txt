# tests for tools/scansim (the simulator library and the meshfuse-scansim command line)
meshfuse_add_test(scansim_test scansim_test.cpp)
target_link_libraries(scansim_test PRIVATE meshfuse_scansim nlohmann_json::nlohmann_json)
target_compile_definitions(scansim_test PRIVATE
  MESHFUSE_SCANSIM_PATH="$<TARGET_FILE:meshfuse-scansim>")
# The test runs the built command line.
add_dependencies(scansim_test meshfuse-scansim)
