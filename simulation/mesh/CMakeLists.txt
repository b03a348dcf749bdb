# SPDX-License-Identifier: GPL-2.0-or-later
add_library(trephine_mesh STATIC tet_mesh.cpp)
target_include_directories(trephine_mesh PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_mesh PUBLIC trephine_glm trephine_common)
trephine_warnings(trephine_mesh)
