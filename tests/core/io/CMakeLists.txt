# tests for core/io
meshfuse_add_test(io_ply_reader_test ply_reader_test.cpp)
meshfuse_add_test(io_ply_writer_test ply_writer_test.cpp)
meshfuse_add_test(io_conf_reader_test conf_reader_test.cpp)
meshfuse_add_test(io_ptx_test ptx_test.cpp)
meshfuse_add_test(io_mapped_file_test mapped_file_test.cpp)
