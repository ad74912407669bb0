# SPDX-License-Identifier: MIT
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

add_library(brickcast_testing STATIC testing/gl_fixture.cpp testing/scenes.cpp)
target_include_directories(brickcast_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(brickcast_testing PUBLIC brickcast::render brickcast::scene brickcast::image GTest::gtest PRIVATE brickcast_warnings)

# One executable per module; tests register individually with ctest.
function(brickcast_test name)
    add_executable(${name} ${ARGN})
    target_link_libraries(${name} PRIVATE brickcast_testing GTest::gtest_main brickcast_warnings)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

brickcast_test(core_tests core/json_reader_test.cpp core/atomic_file_test.cpp)
add_subdirectory(bricking)
brickcast_test(gl_tests gl/context_test.cpp gl/shader_test.cpp)
brickcast_test(render_tests
    render/camera_test.cpp
    render/transfer_function_test.cpp
    render/cpu_raycaster_test.cpp
    render/gpu_raycaster_test.cpp
    render/effects_test.cpp
    render/shader_variant_test.cpp
    render/bricked_raycaster_test.cpp
    render/empty_space_test.cpp
    render/mesh_render_test.cpp
    render/gpu_codec_test.cpp
    render/error_estimate_test.cpp
    render/zfp_decode_test.cpp
    render/ray_order_test.cpp
    cache/host_brick_cache_test.cpp)
# The out-of-core tests include the progressive API on stores.
target_link_libraries(render_tests PRIVATE brickcast::app)
# The GPU zfp decoder is checked against libzfp's own compressor and decompressor.
target_link_libraries(render_tests PRIVATE zfp::zfp)
# The sampler alone, on analytic images: no GL, no renderer (checked at configure time).
add_executable(sampler_tests sampler/adaptive_sampler_test.cpp)
target_link_libraries(sampler_tests PRIVATE brickcast::sampler GTest::gtest_main brickcast_warnings)
target_include_directories(sampler_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # testing/sampler_runs.h
gtest_discover_tests(sampler_tests DISCOVERY_TIMEOUT 60)
brickcast_forbid(sampler_tests ${BRICKCAST_GL_LIBRARIES} brickcast_render brickcast_testing)
brickcast_test(app_tests app/progressive_render_test.cpp)
target_link_libraries(app_tests PRIVATE brickcast::app)
brickcast_test(app_job_tests
    app/render_job_test.cpp
    app/convert_job_test.cpp
    app/store_report_test.cpp
    app/store_bench_test.cpp
    app/bench_job_test.cpp)
target_link_libraries(app_job_tests PRIVATE brickcast::app)
brickcast_test(cli_tests tools/cli_common_test.cpp)
target_link_libraries(cli_tests PRIVATE brickcast::tools)
brickcast_test(scene_tests scene/scene_test.cpp)
target_compile_definitions(scene_tests PRIVATE BRICKCAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
brickcast_test(image_tests image/image_io_test.cpp)

# End-to-end checks of the command line: exit codes, error lines, outputs left behind.
add_test(NAME cli.bad_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli_test.sh $<TARGET_FILE:brickcast>
         ${CMAKE_CURRENT_SOURCE_DIR}/tools)
add_test(NAME cli.convert_and_info COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/convert_test.sh $<TARGET_FILE:brickcast>)
add_test(NAME cli.view_under_xvfb COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/view_test.sh $<TARGET_FILE:brickcast>)
add_test(NAME cli.soak_stores_under_load COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/soak_test.sh $<TARGET_FILE:brickcast> 20)
set_tests_properties(cli.soak_stores_under_load PROPERTIES TIMEOUT 300)
add_test(NAME cli.install_and_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/install_test.sh ${CMAKE_BINARY_DIR})
# The package on a clean Debian 12 (debootstrap, dpkg -i, apt-get -f install, brickcast demo);
# needs root and network: skipped without root, debootstrap, a proc mount or the mirror.
add_test(NAME cli.deb_on_clean_debian COMMAND bash ${CMAKE_SOURCE_DIR}/tools/deb_clean_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(cli.deb_on_clean_debian PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
# Both run cpack on this tree, which builds its preinstall target: one at a time.
set_tests_properties(cli.install_and_package cli.deb_on_clean_debian PROPERTIES RESOURCE_LOCK brickcast_build_tree)
add_test(NAME cli.bench_quick_suite COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_test.sh $<TARGET_FILE:brickcast> ${CMAKE_SOURCE_DIR})
# libFuzzer targets (clang) for the header parsers, run briefly: index, manifest, NRRD, NIfTI, TIFF.
add_test(NAME fuzz.header_parsers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzzers.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} 8)
set_tests_properties(fuzz.header_parsers PROPERTIES TIMEOUT 900)

# The sanitizer runs (tools/sanitize.sh): every unit and command-line test under ASan + UBSan, the
# threaded ones under TSan, each in a build tree of its own below this one. They take most of the
# suite's time (docs/performance.md); -DBRICKCAST_SANITIZER_TESTS=OFF or ctest -E '^sanitize'
# leaves them out. Never registered inside a sanitized tree (no recursion).
if(BRICKCAST_SANITIZER_TESTS AND BRICKCAST_SANITIZE STREQUAL "")
    foreach(mode address thread)
        add_test(NAME sanitize.${mode}
                 COMMAND bash ${CMAKE_SOURCE_DIR}/tools/sanitize.sh ${mode} ${CMAKE_BINARY_DIR}/sanitize-${mode})
        # Both cores for its own build and tests: nothing else runs beside it.
        set_tests_properties(sanitize.${mode} PROPERTIES TIMEOUT 3600 RUN_SERIAL ON PROCESSORS 2)
    endforeach()
endif()
