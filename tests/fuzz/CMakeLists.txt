# SPDX-License-Identifier: BSD-3-Clause
# libFuzzer targets for every parser (scripts/fuzz.sh builds this folder with clang and runs them).
# Configure the whole project with clang and -DSPHERENET_BUILD_FUZZERS=ON: the library is then compiled
# with coverage instrumentation (fuzzer-no-link) + ASan + UBSan, so the fuzzer sees inside the parsers.
set(SPHERENET_FUZZERS fuzz_pcd fuzz_ply fuzz_las fuzz_xyz fuzz_kitti_bin fuzz_matrix4 fuzz_3dmatch_gt fuzz_kitti_poses
    fuzz_model_metadata fuzz_cli fuzz_cli_config)
foreach(name ${SPHERENET_FUZZERS})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/apps)
  target_link_libraries(${name} PRIVATE spherenet spherenet-eval spherenet_cli)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
