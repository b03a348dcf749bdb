# SPDX-License-Identifier: GPL-2.0-or-later
file(GLOB_RECURSE TREPHINE_RESOURCE_FILES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/*.json
  ${CMAKE_CURRENT_SOURCE_DIR}/styles/*.json
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.glsl)
trephine_embed(OUT ${CMAKE_CURRENT_BINARY_DIR}/resources_embedded.cpp
  BASE ${CMAKE_CURRENT_SOURCE_DIR} FILES ${TREPHINE_RESOURCE_FILES})
add_library(trephine_resources STATIC ${CMAKE_CURRENT_BINARY_DIR}/resources_embedded.cpp)
target_include_directories(trephine_resources PUBLIC ${CMAKE_SOURCE_DIR})
