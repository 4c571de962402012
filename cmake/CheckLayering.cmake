# SPDX-License-Identifier: BSD-3-Clause
# cmake -DMODULE=core -DALLOWED=io,points,... -DFILES=a.cpp,b.hpp -P CheckLayering.cmake
# Fails (non-zero exit, message naming file and line) when one of FILES includes <spherenet/X/...> for a
# folder X that is not in ALLOWED. Top-level headers (<spherenet/types.hpp>, ...) are core's, which every
# module may use.
string(REPLACE "," ";" allowed "${ALLOWED}")
string(REPLACE "," ";" files "${FILES}")
set(violations "")
foreach(f ${files})
  file(STRINGS "${f}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]spherenet/")
  foreach(line ${lines})
    if(line MATCHES "spherenet/([A-Za-z0-9_]+)/")
      list(FIND allowed "${CMAKE_MATCH_1}" at)
      if(at EQUAL -1)
        string(STRIP "${line}" line)
        list(APPEND violations "${f}: '${line}'")
      endif()
    endif()
  endforeach()
endforeach()
if(violations)
  string(REPLACE ";" "\n  " text "${violations}")
  message(FATAL_ERROR "module ${MODULE} may include only spherenet/{${ALLOWED}}; wrong-way includes:\n  ${text}\n"
                      "(see docs/ARCHITECTURE.md)")
endif()
