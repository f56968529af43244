# tests for core/geometry
meshfuse_add_test(triangle_geometry_test triangle_geometry_test.cpp)
meshfuse_add_test(box_grid_test box_grid_test.cpp)
meshfuse_add_test(uniform_grid_test uniform_grid_test.cpp)
meshfuse_add_test(vec3_test vec3_test.cpp)
meshfuse_add_test(cell_mask_test cell_mask_test.cpp)
