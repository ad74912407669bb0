# SPDX-License-Identifier: MIT
# The one executable: command-line parsing and printing; the jobs are in src/app.

# Flags shared by the subcommands, and CLI11 glue (the viewer uses them too).
add_library(brickcast_cli STATIC
    cli_common.cpp
    option_flags.cpp)
brickcast_module(brickcast_cli tools ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(brickcast_cli PUBLIC brickcast::app CLI11::CLI11 PRIVATE brickcast_warnings)
target_compile_definitions(brickcast_cli PUBLIC $<$<CONFIG:Debug>:BRICKCAST_DEBUG_GL_DEFAULT=1>)

add_subdirectory(view)

# The version and the commit built, rewritten at every build when the commit changed.
set(BRICKCAST_VERSION_CPP ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_custom_target(brickcast_version_info
    COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DVERSION=${PROJECT_VERSION} -DOUT=${BRICKCAST_VERSION_CPP}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/version_info.cmake
    BYPRODUCTS ${BRICKCAST_VERSION_CPP}
    COMMENT "Version and commit")

add_executable(brickcast
    main.cpp
    ${BRICKCAST_VERSION_CPP}
    cmd_render.cpp
    cmd_demo.cpp
    cmd_convert.cpp
    cmd_info.cpp
    cmd_mesh.cpp
    cmd_compare.cpp
    cmd_bench.cpp)
target_link_libraries(brickcast PRIVATE brickcast_view brickcast::tools brickcast_warnings)
add_dependencies(brickcast brickcast_version_info)
