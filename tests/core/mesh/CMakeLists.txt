# tests for core/mesh
meshfuse_add_test(halfedge_mesh_test halfedge_mesh_test.cpp)
meshfuse_add_test(fan_repair_test fan_repair_test.cpp)
meshfuse_add_test(star_check_test star_check_test.cpp)
