# tests for core/common
meshfuse_add_test(gallop_test gallop_test.cpp)
