# SPDX-License-Identifier: MIT
# `brickcast view`: the large-data viewer (GLFW window, ImGui HUD), linked into the executable.

add_library(brickcast_view STATIC
    cmd_view.cpp
    camera_control.cpp
    display.cpp
    hud.cpp
    lod_map.cpp
    scene_input.cpp
    script.cpp
    tf_editor.cpp
    view_state.cpp
    viewer.cpp
    viewer_input.cpp)
target_link_libraries(brickcast_view
    PUBLIC brickcast::tools
    PRIVATE brickcast::shaders PkgConfig::IMGUI glfw ${CMAKE_DL_LIBS} brickcast_warnings)
