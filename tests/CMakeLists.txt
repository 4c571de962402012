# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)

# Real data lives beside the clone (../shared); tests that need it skip with a message if it is absent.
get_filename_component(SPHERENET_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
set(SPHERENET_FIXTURE_DIR ${CMAKE_BINARY_DIR}/fixtures)

# Random-weight TorchScript fixtures for the runtime tests (not shipped models), made with Debian's
# python3-torch by the same export code the training uses.
set(SPHERENET_FIXTURE_NAMES tiny_scnn.pt tiny_scnn_msf.pt tiny_scnn_parity.bin tiny_scnn_msf_parity.bin
  tiny_scnn_r2.pt tiny_scnn_nometa.pt tiny_scnn_baddim.pt tiny_scnn_badbins.pt tiny_scnn_badjson.pt tiny_scnn_badvalue.pt
  tiny_scnn_log1p.pt tiny_scnn_linear.pt tiny_scnn_torchonly.pt tiny_scnn_badnative.pt)
list(TRANSFORM SPHERENET_FIXTURE_NAMES PREPEND ${SPHERENET_FIXTURE_DIR}/ OUTPUT_VARIABLE SPHERENET_FIXTURES)
add_custom_command(OUTPUT ${SPHERENET_FIXTURES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SPHERENET_FIXTURE_DIR}
  COMMAND ${SPHERENET_PYTHON} ${PROJECT_SOURCE_DIR}/training/make_fixture_models.py --out ${SPHERENET_FIXTURE_DIR}
  DEPENDS ${PROJECT_SOURCE_DIR}/training/make_fixture_models.py ${PROJECT_SOURCE_DIR}/training/spherenet_models.py
          ${PROJECT_SOURCE_DIR}/training/export_model.py ${PROJECT_SOURCE_DIR}/training/model_io.py
          ${PROJECT_SOURCE_DIR}/training/grid_layout.py ${PROJECT_SOURCE_DIR}/training/native_form.py
          ${PROJECT_SOURCE_DIR}/training/inference_form.py
  COMMENT "Generating random-weight TorchScript test fixtures")
add_custom_target(spherenet_test_fixtures ALL DEPENDS ${SPHERENET_FIXTURES})

# spherenet_add_test(<name> <libraries...>): one GoogleTest program, linked only to the modules it tests.
function(spherenet_add_test test_name)
  add_executable(${test_name} ${test_name}.cpp)
  target_link_libraries(${test_name} PRIVATE ${ARGN} GTest::gtest_main OpenMP::OpenMP_CXX)
  target_include_directories(${test_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${test_name} PRIVATE
    SPHERENET_SHARED_DIR="${SPHERENET_SHARED_DIR}"
    SPHERENET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SPHERENET_BINARY_DIR="${CMAKE_BINARY_DIR}"
    SPHERENET_FIXTURE_DIR="${SPHERENET_FIXTURE_DIR}")
  add_dependencies(${test_name} spherenet_test_fixtures)
  spherenet_uses_scnn(${test_name})
  spherenet_set_warnings(${test_name})
  # One CTest entry per test program (not per case): loading libtorch + PCL costs seconds per process.
  add_test(NAME ${test_name} COMMAND ${test_name} --gtest_color=no)
  set_tests_properties(${test_name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 900)
endfunction()

spherenet_add_test(test_io spherenet spherenet_pcl_deps)  # writes PCD/PLY with PCL itself to test our reader
spherenet_add_test(test_lrf spherenet)
spherenet_add_test(test_voxelizer spherenet)
spherenet_add_test(test_patches spherenet)
spherenet_add_test(test_voxel_grid spherenet)
spherenet_add_test(test_front_end spherenet)
spherenet_add_test(test_matching spherenet)
spherenet_add_test(test_ransac spherenet)
spherenet_add_test(test_pose_verifier spherenet)
spherenet_add_test(test_free_space spherenet)
spherenet_add_test(test_confidence spherenet spherenet_pcl_deps)  # our FPFH pair feature against PCL's
spherenet_add_test(test_mac_estimator spherenet)
spherenet_add_test(test_scnn_model spherenet)
spherenet_add_test(test_native_kernels spherenet)
spherenet_add_test(test_patch_kernels spherenet)
spherenet_add_test(test_scnn_plugin spherenet)  # links libspherenet only: libtorch comes with the plugin
if(TARGET spherenet_scnn)
  target_compile_definitions(test_scnn_plugin PRIVATE SPHERENET_TEST_HAS_SCNN_PLUGIN=1)
endif()
if(SPHERENET_SANITIZE)  # libtorch is mapped from the start there (spherenet_uses_scnn)
  target_compile_definitions(test_scnn_plugin PRIVATE SPHERENET_TEST_TORCH_AT_START=1)
endif()
spherenet_add_test(test_icp spherenet)
spherenet_add_test(test_registration spherenet spherenet-eval)
spherenet_add_test(test_scale spherenet)
spherenet_add_test(test_setup spherenet)
spherenet_add_test(test_metrics spherenet-eval)
spherenet_add_test(test_noise spherenet-eval)
spherenet_add_test(test_datasets spherenet-eval)
spherenet_add_test(test_benchmark spherenet-eval)
spherenet_add_test(test_synth spherenet-synth)
spherenet_add_test(test_synth_outdoor spherenet-synth spherenet-eval)
spherenet_add_test(test_training_export spherenet-training)
spherenet_add_test(test_shard_merge spherenet-training)
if(TARGET spherenet-multiway)
  spherenet_add_test(test_multiway spherenet-multiway spherenet-eval)
  add_dependencies(test_multiway spherenet_synth)  # makes its synthetic scene with it
endif()

# The Python training tools' unit tests (shapes, padding, loss, shards, export round trip), with Debian's
# python3-torch.
add_test(NAME training_unittests COMMAND ${SPHERENET_PYTHON} -m unittest discover -s training/tests -t training
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(training_unittests PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600)
# The tools' unit tests (tools/fit_confidence.py: the thresholds' rules, a reproducible refit).
add_test(NAME tools_unittests COMMAND ${SPHERENET_PYTHON} -m unittest discover -s tests/tools -t tests/tools
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The layering check itself: a core file that includes eval must fail the build (WILL_FAIL), a clean
# one must pass.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/layering/wrong_way.cpp "#include <spherenet/eval/metrics.hpp>\n")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/layering/right_way.cpp "#include <spherenet/registration/registrar.hpp>\n")
foreach(kind wrong_way right_way)
  add_test(NAME layering_${kind} COMMAND ${CMAKE_COMMAND} -DMODULE=core -DALLOWED=io,points,features,registration,util
           -DFILES=${CMAKE_CURRENT_BINARY_DIR}/layering/${kind}.cpp -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake)
endforeach()
set_tests_properties(layering_wrong_way PROPERTIES WILL_FAIL TRUE)

# CLI-level tests (exit codes, --help, bad input) live in a shell script run by CTest.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli_tests.sh)
  add_test(NAME cli_tests COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_tests.sh $<TARGET_FILE_DIR:spherenet_register>
           ${PROJECT_SOURCE_DIR} ${SPHERENET_SHARED_DIR} ${SPHERENET_FIXTURE_DIR})
endif()
# No program of the build links libtorch, --help and FPFH runs map none, and a missing plugin is exit 2.
# (Not in sanitizer builds, whose programs load libtorch at start-up: spherenet_uses_scnn.)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/scnn_plugin_tests.sh AND NOT SPHERENET_SANITIZE)
  add_test(NAME scnn_plugin_tests COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scnn_plugin_tests.sh ${CMAKE_BINARY_DIR}
           ${PROJECT_SOURCE_DIR})
endif()
# Job arrays: spherenet_synth / spherenet_patches in parts (--shard K/N) + --merge == one run, byte for byte.
if(TARGET spherenet_multiway)
  add_test(NAME multiway_tests COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/multiway_tests.sh $<TARGET_FILE_DIR:spherenet_multiway>)
  # SCNN under the sanitizers is several times slower
  set_tests_properties(multiway_tests PROPERTIES TIMEOUT 1800 ENVIRONMENT "OMP_NUM_THREADS=2")
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/shard_tests.sh)
  add_test(NAME shard_tests COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/shard_tests.sh $<TARGET_FILE_DIR:spherenet_synth>)
  set_tests_properties(shard_tests PROPERTIES TIMEOUT 300)
endif()
# Builds a tiny consumer against an installed copy (find_package(spherenet)).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/consumer/CMakeLists.txt)
  add_test(NAME install_consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.sh
           ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
  set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
endif()
