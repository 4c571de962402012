# SPDX-License-Identifier: BSD-3-Clause
# spherenet_add_module(NAME <name> TARGET <target> SOURCES ... [LINKS ...] [PRIVATE_LINKS ...] ALLOWED ...)
# One shared library per module (core, eval, synth, training), exported as spherenet::<name>.
# ALLOWED lists the include folders (spherenet/<folder>/) the module may use; the layering check below
# fails the build when a source or header of the module includes any other spherenet folder.
set(SPHERENET_MODULE_FOLDERS_core io points features registration util)
set(SPHERENET_MODULE_FOLDERS_eval eval)
set(SPHERENET_MODULE_FOLDERS_synth synth)
set(SPHERENET_MODULE_FOLDERS_training training)
set(SPHERENET_MODULE_FOLDERS_multiway multiway)

# spherenet_check_layering(<target> <name> <allowed folders> <files>): building <target> first checks that
# <files> include only spherenet/<allowed>/ headers (cmake/CheckLayering.cmake).
function(spherenet_check_layering target name allowed files)
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/layering_${name}.stamp)
  string(REPLACE ";" "," allowed_list "${allowed}")
  string(REPLACE ";" "," file_list "${files}")
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DMODULE=${name} -DALLOWED=${allowed_list} -DFILES=${file_list}
            -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${files} ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake
    COMMENT "Checking the include layering of ${name}")
  add_custom_target(${target}_layering DEPENDS ${stamp})
  add_dependencies(${target} ${target}_layering)
endfunction()

function(spherenet_add_module)
  cmake_parse_arguments(M "" "NAME;TARGET" "SOURCES;LINKS;PRIVATE_LINKS;ALLOWED" ${ARGN})
  add_library(${M_TARGET} SHARED ${M_SOURCES})
  add_library(spherenet::${M_NAME} ALIAS ${M_TARGET})
  target_include_directories(${M_TARGET} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_include_directories(${M_TARGET} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${M_TARGET} PUBLIC Eigen3::Eigen ${M_LINKS} PRIVATE ${M_PRIVATE_LINKS})
  set_target_properties(${M_TARGET} PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0 INSTALL_RPATH "$ORIGIN")
  spherenet_set_warnings(${M_TARGET})

  # Layering: every file of the module's folders, headers included.
  set(files "")
  foreach(folder ${SPHERENET_MODULE_FOLDERS_${M_NAME}})
    file(GLOB folder_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${folder}/* ${PROJECT_SOURCE_DIR}/include/spherenet/${folder}/*)
    list(APPEND files ${folder_files})
  endforeach()
  if(M_NAME STREQUAL "core")
    file(GLOB top_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/spherenet/*.hpp)
    list(APPEND files ${top_headers})
  endif()
  spherenet_check_layering(${M_TARGET} ${M_NAME} "${M_ALLOWED}" "${files}")
endfunction()
