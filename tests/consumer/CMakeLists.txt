# A tiny out-of-tree user of the installed package: find_package(spherenet) + spherenet::spherenet.
cmake_minimum_required(VERSION 3.18)
project(spherenet_consumer CXX)
find_package(spherenet REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE spherenet::spherenet)
