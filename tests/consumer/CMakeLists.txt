# SPDX-License-Identifier: BSD-3-Clause
# A tiny out-of-tree user of the installed package: the core component only.
cmake_minimum_required(VERSION 3.18)
project(spherenet_consumer CXX)
find_package(spherenet REQUIRED COMPONENTS core)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE spherenet::core)
