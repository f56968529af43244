# tests for core/scene
meshfuse_add_test(scene_test scene_test.cpp)
target_link_libraries(scene_test PRIVATE nlohmann_json::nlohmann_json)
