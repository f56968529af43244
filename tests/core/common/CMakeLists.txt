# tests for core/common
meshfuse_add_test(gallop_test gallop_test.cpp)
meshfuse_add_test(radix_sort_test radix_sort_test.cpp)
