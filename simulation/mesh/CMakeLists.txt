# SPDX-License-Identifier: GPL-2.0-or-later
add_library(trephine_mesh STATIC tet_mesh.cpp mesh_io.cpp)
target_include_directories(trephine_mesh PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_mesh PUBLIC trephine_glm trephine_common)
trephine_warnings(trephine_mesh)

# TetGen meshing (libtet from Debian's libtet1.5-dev); not part of the GPU-only core build.
if(NOT TREPHINE_CORE_ONLY)
  find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
  find_library(TETGEN_LIBRARY tet REQUIRED)
  add_library(trephine_tetgen STATIC tetgen_mesher.cpp)
  target_include_directories(trephine_tetgen SYSTEM PRIVATE ${TETGEN_INCLUDE_DIR})
  target_compile_definitions(trephine_tetgen PRIVATE TETLIBRARY)
  target_link_libraries(trephine_tetgen PUBLIC trephine_mesh PRIVATE ${TETGEN_LIBRARY})
  trephine_warnings(trephine_tetgen)
endif()
