cmake_minimum_required(VERSION 3.18)
# Debian's PCL config pulls VTK, whose MPI target needs the C language enabled.
project(spherenet VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# No -march=native: Debian's PCL is built for baseline x86-64, and Eigen objects shared with it must
# keep the same alignment (AVX changes Eigen's alignment and crashes inside PCL). libtorch dispatches
# to AVX-512/AMX kernels at run time by itself.
option(SPHERENET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPHERENET_WITH_TORCH "Build the TorchScript descriptor (libtorch)" ON)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SpherenetDependencies)

# ---------------------------------------------------------------- library
file(GLOB_RECURSE SPHERENET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(spherenet SHARED ${SPHERENET_SOURCES})
add_library(spherenet::spherenet ALIAS spherenet)
target_include_directories(spherenet PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(spherenet PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Public headers only use Eigen and the standard library; everything heavy stays private.
target_link_libraries(spherenet PUBLIC Eigen3::Eigen
  PRIVATE spherenet_private_deps)
target_compile_definitions(spherenet PRIVATE
  SPHERENET_DEFAULT_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/spherenet/models"
  SPHERENET_SOURCE_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
set_target_properties(spherenet PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)
spherenet_set_warnings(spherenet)

# ---------------------------------------------------------------- apps
file(GLOB SPHERENET_APPS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
set(SPHERENET_APP_TARGETS "")
foreach(app_src ${SPHERENET_APPS})
  get_filename_component(app ${app_src} NAME_WE)
  add_executable(${app} ${app_src})
  target_link_libraries(${app} PRIVATE spherenet OpenMP::OpenMP_CXX)
  target_include_directories(${app} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps)
  # Where the apps look for sample data when the user names none (a source checkout).
  target_compile_definitions(${app} PRIVATE SPHERENET_SOURCE_DEFAULT="${CMAKE_CURRENT_SOURCE_DIR}"
    SPHERENET_SHARED_DEFAULT="${CMAKE_CURRENT_SOURCE_DIR}/../shared")
  spherenet_set_warnings(${app})
  list(APPEND SPHERENET_APP_TARGETS ${app})
endforeach()

# ---------------------------------------------------------------- install
# Relative RPATHs keep an installed tree relocatable (cmake --install --prefix anywhere).
set_target_properties(${SPHERENET_APP_TARGETS} PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set_target_properties(spherenet PROPERTIES INSTALL_RPATH "$ORIGIN")
install(TARGETS spherenet EXPORT spherenetTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ${SPHERENET_APP_TARGETS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/spherenet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spherenet/models
  FILES_MATCHING PATTERN "*.pt" PATTERN "*.md")
install(EXPORT spherenetTargets NAMESPACE spherenet::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherenet)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/spherenetConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/spherenetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherenet)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/spherenetConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/spherenetConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/spherenetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherenet)

# ---------------------------------------------------------------- tests
if(SPHERENET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
