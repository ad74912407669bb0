# SPDX-License-Identifier: MIT
brickcast_test(bricking_tests volume_test.cpp generators_test.cpp raw_reader_test.cpp
    brick_store_test.cpp sources_test.cpp vdb_grid_decoder_test.cpp)
target_include_directories(bricking_tests SYSTEM PRIVATE ${BRICKCAST_NIFTI_INCLUDE}/nifti)
target_link_libraries(bricking_tests PRIVATE brickcast::sources brickcast::store
    OpenVDB::openvdb TBB::tbb PkgConfig::TIFF ZLIB::ZLIB ${BRICKCAST_NIFTI2})
