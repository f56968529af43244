add_library(meshfuse_core STATIC
  meshfuse/common/allocator.cpp
  meshfuse/common/huge_pages.cpp
  meshfuse/mesh/scalar_type.cpp
  meshfuse/mesh/halfedge_mesh.cpp
  meshfuse/mesh/star_check.cpp
  meshfuse/mesh/fan_repair.cpp
  meshfuse/mesh/mesh_stats.cpp
  meshfuse/geometry/triangle_geometry.cpp
  meshfuse/geometry/uniform_grid.cpp
  meshfuse/geometry/box_grid.cpp
  meshfuse/io/atomic_file.cpp
  meshfuse/io/mapped_file.cpp
  meshfuse/io/ply_reader.cpp
  meshfuse/io/conf_reader.cpp
  meshfuse/io/fused_ply_writer.cpp
  meshfuse/io/ptx.cpp
  meshfuse/io/ptx_spill.cpp
  meshfuse/scan/range_grid_triangulation.cpp
  meshfuse/scan/registration.cpp
  meshfuse/scan/load_scan.cpp
  meshfuse/fusion/quality.cpp
  meshfuse/fusion/face_frames.cpp
  meshfuse/fusion/reduce_overlap.cpp
  meshfuse/fusion/merge_borders.cpp
  meshfuse/fusion/fuse_scans.cpp
  meshfuse/scene/scene_description.cpp
  meshfuse/scene/scene.cpp
  meshfuse/scene/relief.cpp
  meshfuse/scene/scene_json.cpp
  meshfuse/scene/hall_layout.cpp
  meshfuse/eval/mesh_evaluation.cpp
  meshfuse/tiling/tiling.cpp
)
target_include_directories(meshfuse_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_core PRIVATE meshfuse_warnings)
target_link_libraries(meshfuse_core PRIVATE nlohmann_json::nlohmann_json)


# The tile store (DESIGN "Data flow"): RocksDB, schema v1, for out-of-core runs and resume.
find_package(RocksDB CONFIG REQUIRED)
add_library(meshfuse_store STATIC
  meshfuse/store/tile_store.cpp
)
target_include_directories(meshfuse_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_store PUBLIC meshfuse_core PRIVATE RocksDB::rocksdb meshfuse_warnings)

# The tiled engine: TBB workers over tiles, in memory or out of the tile store (the pure
# geometry above stays free of TBB and RocksDB).
find_package(TBB CONFIG REQUIRED)
add_library(meshfuse_engine STATIC
  meshfuse/engine/tile_fuser.cpp
  meshfuse/engine/stored_fusion.cpp
  meshfuse/engine/streamed_mesh.cpp
  meshfuse/engine/tiled_fusion.cpp
)
target_include_directories(meshfuse_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshfuse_engine PUBLIC meshfuse_core meshfuse_store TBB::tbb
                      PRIVATE nlohmann_json::nlohmann_json meshfuse_warnings)
