# SPDX-License-Identifier: BSD-3-Clause
# Finds the third-party packages. Each is wrapped in an INTERFACE target linked PRIVATE by the module
# that needs it, so the public interface of every library stays Eigen-only.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Debian's PCL config references VTK::mpi; MPI's C component has to be found first.
find_package(MPI COMPONENTS C QUIET)
find_package(PCL 1.10 REQUIRED COMPONENTS common io kdtree search features filters sample_consensus registration)
find_package(flann REQUIRED)
# Ceres (the multiway module's pose graph): without it the multiway module and app are not built.
find_package(Ceres 2.0 QUIET)

add_library(spherenet_pcl_deps INTERFACE)
target_include_directories(spherenet_pcl_deps SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_compile_definitions(spherenet_pcl_deps INTERFACE ${PCL_DEFINITIONS})
target_link_libraries(spherenet_pcl_deps INTERFACE ${PCL_LIBRARIES} flann::flann_cpp)

add_library(spherenet_flann_deps INTERFACE)
target_link_libraries(spherenet_flann_deps INTERFACE flann::flann_cpp)

# libtorch: linked only by the SCNN plugin (libspherenet_scnn.so), never by libspherenet or the apps.
add_library(spherenet_torch_deps INTERFACE)
if(SPHERENET_WITH_TORCH)
  find_package(Torch REQUIRED)
  target_link_libraries(spherenet_torch_deps INTERFACE ${TORCH_LIBRARIES})
endif()

# Debian's Python with torch, used only by build-time tools (test fixtures) and training.
find_program(SPHERENET_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SPHERENET_PYTHON)
  find_program(SPHERENET_PYTHON NAMES python3)
endif()

function(spherenet_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()
