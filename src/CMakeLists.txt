# SPDX-License-Identifier: MIT
# The renderer library, one target a module (docs/architecture.md has the graph).

add_library(brickcast_core STATIC
    core/atomic_file.cpp
    core/error.cpp
    core/interrupt.cpp
    core/json_reader.cpp
    core/parallel.cpp
    core/progress.cpp)
brickcast_module(brickcast_core core ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(brickcast_core PUBLIC nlohmann_json::nlohmann_json PRIVATE TBB::tbb brickcast_warnings)

# The shaders, embedded in the library at build time (regenerated when any of them changes).
file(GLOB BRICKCAST_SHADER_FILES CONFIGURE_DEPENDS ${BRICKCAST_SHADER_DIR}/*)
set(BRICKCAST_EMBEDDED_SHADERS ${CMAKE_BINARY_DIR}/generated/embedded_shaders.cpp)
add_custom_command(OUTPUT ${BRICKCAST_EMBEDDED_SHADERS}
    COMMAND ${CMAKE_COMMAND} -DDIR=${BRICKCAST_SHADER_DIR} -DOUT=${BRICKCAST_EMBEDDED_SHADERS}
            -P ${CMAKE_SOURCE_DIR}/tools/embed_shaders.cmake
    DEPENDS ${BRICKCAST_SHADER_FILES} ${CMAKE_SOURCE_DIR}/tools/embed_shaders.cmake
    COMMENT "Embedding shaders/")
add_library(brickcast_gl STATIC
    gl/context.cpp
    gl/egl_context.cpp
    gl/osmesa_context.cpp
    gl/glfw_context.cpp
    gl/shader.cpp
    gl/objects.cpp
    ${BRICKCAST_EMBEDDED_SHADERS})
brickcast_module(brickcast_gl gl ${CMAKE_CURRENT_SOURCE_DIR}/gl)
target_link_libraries(brickcast_gl
    PUBLIC brickcast::core brickcast_glad
    PRIVATE OpenGL::EGL PkgConfig::OSMESA glfw ${CMAKE_DL_LIBS} brickcast_warnings)

add_library(brickcast_image STATIC
    image/image.cpp
    image/exr_io.cpp
    image/png_io.cpp)
brickcast_module(brickcast_image image ${CMAKE_CURRENT_SOURCE_DIR}/image)
target_link_libraries(brickcast_image
    PUBLIC brickcast::core PRIVATE OpenEXR::OpenEXR PNG::PNG brickcast_warnings)

# The host cache of decompressed bricks: no GL.
add_library(brickcast_cache STATIC
    cache/host_brick_cache.cpp)
brickcast_module(brickcast_cache cache ${CMAKE_CURRENT_SOURCE_DIR}/cache)
target_link_libraries(brickcast_cache PUBLIC brickcast::store PRIVATE brickcast_warnings)

# The GPU brick pool and page table.
add_library(brickcast_pool STATIC
    pool/brick_pool.cpp
    pool/compressed_tier.cpp)
brickcast_module(brickcast_pool pool ${CMAKE_CURRENT_SOURCE_DIR}/pool)
target_link_libraries(brickcast_pool PUBLIC brickcast::store brickcast::gl PRIVATE brickcast::shaders brickcast_warnings)

add_library(brickcast_render STATIC
    render/camera.cpp
    render/transfer_function.cpp
    render/error_bounds.cpp
    render/render_settings.cpp
    render/shader_variant.cpp
    render/kernel_cache.cpp
    render/render_volume.cpp
    render/cpu_raycaster.cpp
    render/mesh_set.cpp
    render/mesh_layer.cpp
    render/empty_space.cpp
    render/ray_order.cpp
    render/gpu_raycaster.cpp
    render/bricked_raycaster.cpp
    render/brick_decoder.cpp
    render/zfp_gpu.cpp)
brickcast_module(brickcast_render render ${CMAKE_CURRENT_SOURCE_DIR}/render)
target_link_libraries(brickcast_render
    PUBLIC brickcast::gl brickcast::sources brickcast::store brickcast::mesh brickcast::cache brickcast::pool brickcast::shaders
           glm::glm Threads::Threads
    PRIVATE TBB::tbb brickcast_warnings)

add_library(brickcast_scene STATIC
    scene/scene.cpp)
brickcast_module(brickcast_scene scene ${CMAKE_CURRENT_SOURCE_DIR}/scene)
target_link_libraries(brickcast_scene
    PUBLIC brickcast::render brickcast::sources brickcast::store PRIVATE brickcast_warnings)

# The adaptive screen-space sampler: a quadtree algorithm on RGBA at points; core and GLM only.
add_library(brickcast_sampler STATIC
    sampler/adaptive_sampler.cpp
    sampler/point_evaluator.cpp)
brickcast_module(brickcast_sampler sampler ${CMAKE_CURRENT_SOURCE_DIR}/sampler)
target_link_libraries(brickcast_sampler PUBLIC brickcast::core glm::glm PRIVATE brickcast_warnings)

# The jobs the programs run: render a scene, the progressive session, the bench harness, convert
# a volume, describe a store, the store benchmark. Options struct in, result struct out.
add_library(brickcast_app STATIC
    app/backend.cpp
    app/point_evaluators.cpp
    app/progressive_render.cpp
    app/render_job.cpp
    app/adaptive_job.cpp
    app/bench_job.cpp
    app/bench_suite.cpp
    app/bench_references.cpp
    app/bench_tables.cpp
    app/convert_job.cpp
    app/mesh_job.cpp
    app/store_report.cpp
    app/store_bench.cpp)
brickcast_module(brickcast_app app ${CMAKE_CURRENT_SOURCE_DIR}/app)
# The harness's plots are drawn by tools/bench_plots.py of this checkout.
target_compile_definitions(brickcast_app PRIVATE BRICKCAST_TOOLS_DIR="${CMAKE_SOURCE_DIR}/tools")
target_link_libraries(brickcast_app
    PUBLIC brickcast::scene brickcast::render brickcast::sampler brickcast::image brickcast::store brickcast::mesh
    PRIVATE TBB::tbb PkgConfig::BLOSC ZLIB::ZLIB brickcast_warnings)
