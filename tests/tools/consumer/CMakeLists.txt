# SPDX-License-Identifier: MIT
# Programs outside brickcast that link its store reader and its renderer through the installed
# CMake package (tests/tools/install_test.sh builds them against a scratch prefix).
cmake_minimum_required(VERSION 3.25)
project(brickcast_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(brickcast 0.1 CONFIG REQUIRED COMPONENTS render)
add_executable(read_brick read_brick.cpp)
target_link_libraries(read_brick PRIVATE brickcast::store)
add_executable(render_rays render_rays.cpp)
target_link_libraries(render_rays PRIVATE brickcast::render)
