add_executable(meshfuse
  main.cpp
  fuse_command.cpp
  terminal_progress.cpp
)
target_link_libraries(meshfuse PRIVATE meshfuse_core meshfuse_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
