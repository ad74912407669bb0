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

add_executable(brickcast
    main.cpp
    cmd_render.cpp
    cmd_demo.cpp
    cmd_convert.cpp
    cmd_info.cpp
    cmd_mesh.cpp
    cmd_compare.cpp
    cmd_bench.cpp)
target_link_libraries(brickcast PRIVATE brickcast_view brickcast::tools brickcast_warnings)
