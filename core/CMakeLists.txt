add_library(meshfuse_core STATIC
  meshfuse/common/huge_pages.cpp
  meshfuse/mesh/scalar_type.cpp
  meshfuse/mesh/halfedge_mesh.cpp
  meshfuse/mesh/fan_repair.cpp
  meshfuse/geometry/triangle_geometry.cpp
  meshfuse/geometry/uniform_grid.cpp
  meshfuse/geometry/box_grid.cpp
  meshfuse/io/ply_reader.cpp
  meshfuse/io/conf_reader.cpp
  meshfuse/io/fused_ply_writer.cpp
  meshfuse/scan/range_grid_triangulation.cpp
  meshfuse/scan/registration.cpp
  meshfuse/scan/load_scan.cpp
  meshfuse/fusion/quality.cpp
  meshfuse/fusion/face_frames.cpp
  meshfuse/fusion/reduce_overlap.cpp
  meshfuse/fusion/merge_borders.cpp
  meshfuse/fusion/fuse_scans.cpp
)
target_include_directories(meshfuse_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_core PRIVATE meshfuse_warnings)
