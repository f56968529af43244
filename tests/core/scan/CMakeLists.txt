meshfuse_add_test(scan_test range_grid_triangulation_test.cpp range_grid_stream_test.cpp
                  load_scan_test.cpp)
