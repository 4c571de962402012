# SPDX-License-Identifier: BSD-3-Clause
# A stand-alone user of an installed spherenet:
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=<install prefix> && cmake --build build-example
cmake_minimum_required(VERSION 3.18)
project(spherenet_register_pair CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(spherenet REQUIRED COMPONENTS core)
add_executable(register_pair register_pair.cpp)
target_link_libraries(register_pair PRIVATE spherenet::core)
