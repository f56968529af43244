add_executable(meshfuse
  main.cpp
  cli_common.cpp
  convert_command.cpp
  eval_command.cpp
  fuse_command.cpp
  terminal_progress.cpp
)
target_link_libraries(meshfuse PRIVATE meshfuse_allocator meshfuse_core meshfuse_engine meshfuse_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
