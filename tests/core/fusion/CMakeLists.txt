meshfuse_add_test(fusion_tiny_test reduce_merge_test.cpp invariant_checker_test.cpp
                  quality_rings_test.cpp priority_sort_test.cpp
                  input_repair_test.cpp)
meshfuse_add_test(fusion_real_data_test real_data_test.cpp)
meshfuse_add_test(fusion_tls_claim_test tls_claim_test.cpp)
