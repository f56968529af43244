# tests for core/common
meshfuse_add_test(gallop_test gallop_test.cpp)
meshfuse_add_test(radix_sort_test radix_sort_test.cpp)
meshfuse_add_test(allocator_test allocator_test.cpp)
if(TARGET meshfuse_allocator AND JEMALLOC_LIBRARY AND NOT MESHFUSE_SANITIZE)
  # The same checks with the programs' allocator (jemalloc without decay).
  add_executable(allocator_jemalloc_test allocator_test.cpp)
  target_link_libraries(allocator_jemalloc_test PRIVATE meshfuse_allocator meshfuse_test_support
                                                        meshfuse_warnings GTest::gtest_main)
  gtest_discover_tests(allocator_jemalloc_test TEST_PREFIX "jemalloc." DISCOVERY_TIMEOUT 60)
endif()
