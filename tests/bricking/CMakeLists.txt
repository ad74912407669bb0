# SPDX-License-Identifier: MIT
# The source tests write their files with the helpers of tests/testing/ (source_files, tiff_writer)
# and judge what the sources read with source_checks.
brickcast_test(bricking_tests volume_test.cpp generators_test.cpp raw_reader_test.cpp
    brick_store_test.cpp vdb_grid_decoder_test.cpp gpu_payload_test.cpp mesh_test.cpp
    slice_source_test.cpp raw_source_test.cpp raw_writer_test.cpp nrrd_source_test.cpp nifti_source_test.cpp
    tiff_source_test.cpp imagej_tiff_test.cpp ome_tiff_test.cpp vdb_source_test.cpp
    ../testing/source_checks.cpp ../testing/source_files.cpp ../testing/tiff_writer.cpp)
target_include_directories(bricking_tests SYSTEM PRIVATE ${BRICKCAST_NIFTI_INCLUDE}/nifti)
target_link_libraries(bricking_tests PRIVATE brickcast::sources brickcast::store brickcast::mesh
    OpenVDB::openvdb TBB::tbb PkgConfig::TIFF ZLIB::ZLIB ${BRICKCAST_NIFTI2})
