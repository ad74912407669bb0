# SPDX-License-Identifier: MIT
# The bottom layer: volume sources (readers and generators) and the brick store on top of them.

add_library(brickcast_sources STATIC
    sources/volume.cpp
    sources/generators.cpp
    sources/raw_reader.cpp
    sources/raw_writer.cpp
    sources/slice_source.cpp
    sources/source_common.cpp
    sources/nrrd_source.cpp
    sources/nifti_source.cpp
    sources/tiff_page.cpp
    sources/tiff_source.cpp
    sources/tiff_description.cpp
    sources/tiff_pixels.cpp
    sources/tiff_stack.cpp
    sources/vdb_source.cpp)
brickcast_module(brickcast_sources sources ${CMAKE_CURRENT_SOURCE_DIR}/sources)
target_include_directories(brickcast_sources SYSTEM PRIVATE ${BRICKCAST_TEEM_INCLUDE} ${BRICKCAST_NIFTI_INCLUDE} ${BRICKCAST_NIFTI_INCLUDE}/nifti)
target_link_libraries(brickcast_sources
    PUBLIC brickcast::core Threads::Threads
    PRIVATE OpenVDB::openvdb TBB::tbb ZLIB::ZLIB PkgConfig::TIFF PkgConfig::EXPAT ${BRICKCAST_NIFTI2}
            $<$<BOOL:${BRICKCAST_ZNZ}>:${BRICKCAST_ZNZ}> ${BRICKCAST_TEEM} brickcast_warnings)

add_library(brickcast_store STATIC
    store/store_layout.cpp
    store/store_writer.cpp
    store/convert_plan.cpp
    store/brick_maker.cpp
    store/brick_file_writer.cpp
    store/band_stream.cpp
    store/store_commit.cpp
    store/store_reader.cpp
    store/store_payloads.cpp
    store/lod_error.cpp
    store/gpu_codec.cpp
    store/vdb_grid_decoder.cpp)
brickcast_module(brickcast_store store ${CMAKE_CURRENT_SOURCE_DIR}/store)
target_link_libraries(brickcast_store
    PUBLIC brickcast::sources brickcast::core Threads::Threads
    PRIVATE OpenVDB::openvdb TBB::tbb Imath::Imath ZLIB::ZLIB PkgConfig::XXHASH PkgConfig::BLOSC zfp::zfp brickcast_warnings)

# Iso-surface meshes of a store: extraction brick by brick, Draco coding, neuroglancer's
# multi-resolution mesh folders and glTF binaries (docs/meshes.md).
find_package(draco CONFIG REQUIRED)
add_library(brickcast_mesh STATIC
    mesh/iso_mesher.cpp
    mesh/draco_mesh.cpp
    mesh/mesh_folder.cpp
    mesh/mesh_writer.cpp
    mesh/glb_writer.cpp)
brickcast_module(brickcast_mesh mesh ${CMAKE_CURRENT_SOURCE_DIR}/mesh)
target_link_libraries(brickcast_mesh
    PUBLIC brickcast::store brickcast::core
    PRIVATE draco::draco TBB::tbb brickcast_warnings)
