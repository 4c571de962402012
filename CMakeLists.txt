# SPDX-License-Identifier: BSD-3-Clause
cmake_minimum_required(VERSION 3.18)
# Debian's PCL config pulls VTK, whose MPI target needs the C language enabled.
project(spherenet VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# build/compile_commands.json: what scripts/tidy.sh (clang-tidy) compiles each file with.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# No -march=native: Debian's PCL is built for baseline x86-64, and Eigen objects shared with it must
# keep the same alignment (AVX changes Eigen's alignment and crashes inside PCL). libtorch dispatches
# to AVX-512/AMX kernels at run time by itself.
option(SPHERENET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPHERENET_WITH_TORCH "Build the libtorch network engine (plugin); OFF: FPFH and the native SCNN engine only" ON)
option(SPHERENET_BUILD_FUZZERS "Build the libFuzzer targets (needs clang; scripts/fuzz.sh)" OFF)
option(SPHERENET_SANITIZE "Build everything with ASan + UBSan (scripts/test.sh --sanitize)" OFF)
# A reduced build (pip install ., colcon) turns the apps off: libspherenet and the SCNN plugin only.
option(SPHERENET_BUILD_APPS "Build the apps and the eval / synth / training libraries they use" ON)
option(SPHERENET_BUILD_PYTHON "Build the Python module spherenet._core (python/, docs/python.md)" OFF)

# Eigen switches to its own aligned allocator under ASan (it tests __SANITIZE_ADDRESS__), which mismatches
# Debian's PCL and shows as false heap-buffer-overflows in PCL destructors: keep the system allocator.
if(SPHERENET_SANITIZE OR SPHERENET_BUILD_FUZZERS)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SPHERENET_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ccache, where installed, lets the several builds of one checkout (release, sanitizer, no libtorch) and
# repeated CI runs share compiled objects; it never changes what is compiled.
find_program(SPHERENET_CCACHE ccache)
if(SPHERENET_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${SPHERENET_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SPHERENET_CCACHE})
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SpherenetDependencies)
include(SpherenetModules)

# ---------------------------------------------------------------- libraries (docs/ARCHITECTURE.md)
# The confidence model (models/confidence.json, written by tools/fit_confidence.py) is built into the
# library, so there is no file to find at run time; editing the JSON re-runs CMake.
set(SPHERENET_CONFIDENCE_MODEL ${PROJECT_SOURCE_DIR}/models/confidence.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SPHERENET_CONFIDENCE_MODEL})
file(READ ${SPHERENET_CONFIDENCE_MODEL} SPHERENET_CONFIDENCE_JSON)
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/generated/confidence_model.cpp @ONLY CONTENT
  "namespace spherenet {\nextern const char* const kBundledConfidenceModel;\nconst char* const kBundledConfidenceModel = R\"json(@SPHERENET_CONFIDENCE_JSON@)json\";\n}  // namespace spherenet\n")

# core: everything a robot needs to register two clouds.
spherenet_add_module(NAME core TARGET spherenet
  SOURCES
    src/io/cloud_io.cpp src/io/field_reader.cpp src/io/pcd_reader.cpp src/io/ply_reader.cpp src/io/las_reader.cpp
    src/points/cell_index.cpp src/points/keypoints.cpp src/points/local_normal.cpp src/points/voxel_grid.cpp
    src/features/fpfh.cpp src/features/pair_feature.cpp src/features/lrf.cpp src/features/model_info.cpp src/features/patch_extractor.cpp
    src/features/scnn_model.cpp src/features/model_archive.cpp src/features/describer.cpp
    src/features/native_network.cpp src/features/native_kernels.cpp src/features/native_kernels_avx2.cpp
    src/features/native_kernels_avx512.cpp
    src/features/patch_kernels.cpp src/features/patch_kernels_avx2.cpp
    src/features/spherical_voxelizer.cpp src/features/spheroid_generator.cpp
    src/registration/compat_graph.cpp src/registration/estimator.cpp src/registration/hypothesis_verifier.cpp
    src/registration/icp.cpp src/registration/trust.cpp src/registration/confidence.cpp
    ${PROJECT_BINARY_DIR}/generated/confidence_model.cpp
    src/registration/mac_estimator.cpp src/registration/matcher.cpp
    src/registration/pose_verifier.cpp src/registration/ransac.cpp src/registration/surface_evidence.cpp
    src/registration/registrar.cpp src/registration/result_json.cpp src/registration/scale.cpp
    src/registration/setup.cpp src/registration/pose_error.cpp
    src/util/json.cpp src/util/npy.cpp src/util/paths.cpp src/util/png.cpp src/util/text.cpp
    src/util/job_part.cpp src/util/threads.cpp src/util/cpu_features.cpp
  PRIVATE_LINKS spherenet_pcl_deps OpenMP::OpenMP_CXX ${CMAKE_DL_LIBS}
  ALLOWED io points features registration util)
add_library(spherenet::spherenet ALIAS spherenet)
# PCL's normal and FPFH templates instantiated in our own sources, so libspherenet does not load
# libpcl_features: its ~45 ms of symbol relocation at start-up was most of --help's time
# (src/features/fpfh.cpp supplies the one non-template function it needed).
set_source_files_properties(src/features/fpfh.cpp src/registration/pose_verifier.cpp src/registration/icp.cpp
  PROPERTIES COMPILE_DEFINITIONS PCL_NO_PRECOMPILE)
# The native network's AVX2 + FMA and AVX-512 kernels: only these files are compiled for them, and only
# CPUs that have them call them (native::has_avx2_fma, has_avx512f); everything else stays baseline x86-64
# (see -march above).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(src/features/native_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(src/features/native_kernels_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx2;-mfma")
  # The patch front end's AVX2 loops give the portable loops' bits: no FMA, and no contraction either.
  set_source_files_properties(src/features/patch_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
else()
  set_source_files_properties(src/features/native_kernels_avx2.cpp src/features/native_kernels_avx512.cpp
    src/features/patch_kernels_avx2.cpp PROPERTIES HEADER_FILE_ONLY ON)
endif()
# The SCNN descriptor's libtorch half, a plugin beside libspherenet that ScnnModel opens with dlopen on
# first use (src/features/scnn_plugin.hpp): loading libtorch costs ~0.8 s, which no FPFH run or --help
# should pay. Nothing links it; programs that may use SCNN depend on it so that it is built with them.
if(SPHERENET_WITH_TORCH)
  add_library(spherenet_scnn MODULE src/features/scnn_torch.cpp)
  target_include_directories(spherenet_scnn PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(spherenet_scnn PRIVATE spherenet spherenet_torch_deps OpenMP::OpenMP_CXX)
  set_target_properties(spherenet_scnn PROPERTIES INSTALL_RPATH "$ORIGIN")
  spherenet_set_warnings(spherenet_scnn)
  set_source_files_properties(src/features/scnn_model.cpp PROPERTIES COMPILE_DEFINITIONS SPHERENET_WITH_TORCH=1)
  install(TARGETS spherenet_scnn LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
# spherenet_uses_scnn(<target>): <target> may load the plugin at run time, so building it builds the plugin.
# Sanitizer builds also load libtorch at start-up: GCC 12's LeakSanitizer crashes (tracer signal 11) on the
# dynamic TLS of a dlopen'd libtorch's OpenMP threads, and libtorch mapped at start has static TLS.
function(spherenet_uses_scnn target)
  if(TARGET spherenet_scnn)
    add_dependencies(${target} spherenet_scnn)
    if(SPHERENET_SANITIZE)
      target_link_options(${target} PRIVATE "LINKER:--no-as-needed")
      target_link_libraries(${target} PRIVATE spherenet_torch_deps)
    endif()
  endif()
endfunction()
# The patch front end's inner loops: without errno and FP-trap semantics the compiler may use vector
# square roots and branch-free divisions. Neither flag changes any computed value (no fast-math).
set_source_files_properties(src/features/patch_kernels.cpp src/features/spherical_voxelizer.cpp src/features/lrf.cpp
  src/points/cell_index.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
if(SPHERENET_BUILD_APPS)  # up to "install": the non-core libraries and the apps
# eval: metrics, dataset readers, 3DMatch-noise, the benchmark runner and its reports.
spherenet_add_module(NAME eval TARGET spherenet-eval
  SOURCES src/eval/benchmark.cpp src/eval/datasets.cpp src/eval/metrics.cpp src/eval/noise.cpp src/eval/plot.cpp
          src/eval/report.cpp
  LINKS spherenet PRIVATE_LINKS OpenMP::OpenMP_CXX
  ALLOWED io points features registration util eval)
# synth: the synthetic scan generator (indoor RGB-D, outdoor LiDAR).
spherenet_add_module(NAME synth TARGET spherenet-synth
  SOURCES src/synth/dataset.cpp src/synth/dataset_parts.cpp src/synth/fusion.cpp src/synth/indoor_furniture.cpp
          src/synth/indoor_scene.cpp
          src/synth/kitti_writer.cpp src/synth/lidar.cpp src/synth/mesh.cpp src/synth/outdoor_drive.cpp
          src/synth/outdoor_scene.cpp src/synth/overlap.cpp src/synth/preview.cpp src/synth/raycast.cpp
          src/synth/sensor.cpp src/synth/trajectory.cpp
  LINKS spherenet PRIVATE_LINKS OpenMP::OpenMP_CXX
  ALLOWED io points features registration util synth)
# training: patch-pair export for the Python trainer.
spherenet_add_module(NAME training TARGET spherenet-training
  SOURCES src/training/patch_pairs.cpp src/training/shard_export.cpp
  LINKS spherenet spherenet-eval PRIVATE_LINKS spherenet_flann_deps OpenMP::OpenMP_CXX
  ALLOWED io points features registration util eval training)
# multiway: registration of a scene of many scans through a pose graph; the only module that links Ceres.
if(Ceres_FOUND)
  spherenet_add_module(NAME multiway TARGET spherenet-multiway
    SOURCES src/multiway/candidate_pairs.cpp src/multiway/ceres_graph.cpp src/multiway/corroboration.cpp src/multiway/edge_information.cpp
            src/multiway/edge_refinement.cpp
            src/multiway/feature_cache.cpp src/multiway/graph_components.cpp src/multiway/pair_cache.cpp src/multiway/pose_graph.cpp
            src/multiway/scene_io.cpp src/multiway/scene_map.cpp src/multiway/scene_registrar.cpp
    LINKS spherenet PRIVATE_LINKS Ceres::ceres
    ALLOWED io points features registration util multiway)
  set_target_properties(spherenet-multiway PROPERTIES EXPORT_NAME multiway)
endif()
set_target_properties(spherenet-eval PROPERTIES EXPORT_NAME eval)
set_target_properties(spherenet-synth PROPERTIES EXPORT_NAME synth)
set_target_properties(spherenet-training PROPERTIES EXPORT_NAME training)
endif()

# The data files beside the build tree's library, where find_data_file() looks (the install's layout).
# configure_file (not file(COPY)): CMake re-runs when a model file changes, so a build never keeps a stale copy.
file(GLOB spherenet_model_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/models models/*.pt models/*.md)
foreach(f IN LISTS spherenet_model_files)
  configure_file(models/${f} ${CMAKE_BINARY_DIR}/share/spherenet/models/${f} COPYONLY)
endforeach()
file(COPY examples/ DESTINATION ${CMAKE_BINARY_DIR}/share/spherenet/examples)

# ---------------------------------------------------------------- apps
if(SPHERENET_BUILD_APPS)
# One command-line layer (flags, help, exit codes) for all apps.
add_library(spherenet_cli STATIC apps/cli_args.cpp apps/pipeline_flags.cpp)
target_include_directories(spherenet_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_link_libraries(spherenet_cli PUBLIC spherenet)
spherenet_set_warnings(spherenet_cli)
target_compile_definitions(spherenet_cli PRIVATE SPHERENET_VERSION="${PROJECT_VERSION}")

# The include layering of the apps: each may use only the modules it links (cli_args and pipeline_flags
# are core-only), so spherenet_register stays a core-only program.
function(spherenet_check_app_layering name allowed)
  set(files ${PROJECT_SOURCE_DIR}/apps/${name}.cpp)
  if(name STREQUAL "spherenet_cli")
    file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/cli_args.* ${PROJECT_SOURCE_DIR}/apps/pipeline_flags.*)
  endif()
  spherenet_check_layering(${name} ${name} "${allowed}" "${files}")
endfunction()
set(spherenet_core_folders io points features registration util)
spherenet_check_app_layering(spherenet_cli "${spherenet_core_folders}")

# ALLOWED: the include folders of the modules the app links.
function(spherenet_add_app name)
  cmake_parse_arguments(A "" "" "LINKS;ALLOWED" ${ARGN})
  add_executable(${name} apps/${name}.cpp)
  target_link_libraries(${name} PRIVATE spherenet_cli ${A_LINKS})
  set_target_properties(${name} PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  spherenet_set_warnings(${name})
  set(allowed ${spherenet_core_folders} ${A_ALLOWED})
  spherenet_check_app_layering(${name} "${allowed}")
  spherenet_uses_scnn(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()
spherenet_add_app(spherenet_register LINKS spherenet)
spherenet_add_app(spherenet_benchmark LINKS spherenet-eval ALLOWED eval)
spherenet_add_app(spherenet_synth LINKS spherenet-synth OpenMP::OpenMP_CXX ALLOWED synth)
spherenet_add_app(spherenet_patches LINKS spherenet-training spherenet-eval ALLOWED eval training)
# spherenet_multiway: with MPI (C), mpirun shares its stages among processes (apps/multiway_mpi.hpp).
if(TARGET spherenet-multiway)
  option(SPHERENET_WITH_MPI "Build spherenet_multiway with MPI (mpirun -np P shares its stages)" ON)
  spherenet_add_app(spherenet_multiway LINKS spherenet-multiway ALLOWED multiway)
  target_sources(spherenet_multiway PRIVATE apps/multiway_mpi.cpp)
  if(SPHERENET_WITH_MPI AND MPI_C_FOUND)
    target_link_libraries(spherenet_multiway PRIVATE MPI::MPI_C)
    target_compile_definitions(spherenet_multiway PRIVATE SPHERENET_WITH_MPI=1)
  endif()
endif()
# FLANN: the kd-tree matcher it compares with
spherenet_add_app(spherenet_microbench LINKS spherenet spherenet_flann_deps OpenMP::OpenMP_CXX)
endif()
if(SPHERENET_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# ---------------------------------------------------------------- install
# One export set per component: find_package(spherenet COMPONENTS core eval synth training multiway).
set(spherenet_components core)
if(SPHERENET_BUILD_APPS)
  list(APPEND spherenet_components eval synth training)
  if(TARGET spherenet-multiway)
    list(APPEND spherenet_components multiway)  # Ceres is private to the shared library: no dependency to find
  endif()
endif()
foreach(component ${spherenet_components})
  set(target spherenet-${component})
  if(component STREQUAL "core")
    set(target spherenet)
  endif()
  install(TARGETS ${target} EXPORT spherenet-${component}-targets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(EXPORT spherenet-${component}-targets NAMESPACE spherenet::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherenet)
endforeach()
install(DIRECTORY include/spherenet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spherenet/models
  FILES_MATCHING PATTERN "*.pt" PATTERN "*.md")
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spherenet/examples)
install(FILES package.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/spherenet)  # where ROS 2 tools look for it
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
# The tests run the apps: a reduced build (SPHERENET_BUILD_APPS=OFF) has none.
if(SPHERENET_BUILD_TESTS AND SPHERENET_BUILD_APPS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPHERENET_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
