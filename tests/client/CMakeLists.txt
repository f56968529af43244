# tests for client
meshfuse_add_test(client_cli_test cli_test.cpp)
target_link_libraries(client_cli_test PRIVATE nlohmann_json::nlohmann_json)
# The test runs the built CLI.
add_dependencies(client_cli_test meshfuse)
meshfuse_add_test(client_convert_eval_test convert_eval_test.cpp)
target_link_libraries(client_convert_eval_test PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(client_convert_eval_test meshfuse)
meshfuse_add_test(client_resume_test resume_test.cpp)
target_link_libraries(client_resume_test PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(client_resume_test meshfuse)
