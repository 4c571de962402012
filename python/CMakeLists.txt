# SPDX-License-Identifier: BSD-3-Clause
# The Python module spherenet._core (pybind11) over libspherenet; python/spherenet/ is the package around it.
# `pip install .` (pyproject.toml) builds it with the apps and tests off and installs component "python":
# the module in the package folder, and below it an install prefix of its own, lib/ (libspherenet, the SCNN
# plugin) and share/spherenet/models/, so the library finds the plugin beside itself and the models where
# find_data_file looks (<lib>/../share/spherenet), with no environment variable.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

pybind11_add_module(spherenet_python MODULE src/module.cpp src/arrays.cpp src/registrar.cpp src/result.cpp)
set_target_properties(spherenet_python PROPERTIES OUTPUT_NAME _core INSTALL_RPATH "$ORIGIN/lib")
target_link_libraries(spherenet_python PRIVATE spherenet)
spherenet_set_warnings(spherenet_python)
spherenet_uses_scnn(spherenet_python)
# The bindings are a node of the layering graph: core headers only.
file(GLOB spherenet_python_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
spherenet_check_layering(spherenet_python python "io;points;features;registration;util" "${spherenet_python_files}")

set(spherenet_python_dir spherenet)
install(TARGETS spherenet_python LIBRARY DESTINATION ${spherenet_python_dir} COMPONENT python)
# The library under its soname only (a wheel has no symlinks; the linker name is for C++ builds).
get_target_property(spherenet_soversion spherenet SOVERSION)
install(FILES $<TARGET_FILE:spherenet> DESTINATION ${spherenet_python_dir}/lib
  RENAME libspherenet.so.${spherenet_soversion} COMPONENT python)
if(TARGET spherenet_scnn)
  install(TARGETS spherenet_scnn LIBRARY DESTINATION ${spherenet_python_dir}/lib COMPONENT python)
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${spherenet_python_dir}/share/spherenet/models
  COMPONENT python FILES_MATCHING PATTERN "*.pt" PATTERN "*.md")
