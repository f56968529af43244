# tests for core/eval
meshfuse_add_test(eval_mesh_evaluation_test mesh_evaluation_test.cpp)
