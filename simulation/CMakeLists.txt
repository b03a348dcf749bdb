# SPDX-License-Identifier: GPL-2.0-or-later
# Pure cores: std + GLM (+ CUDA). Nothing here may include Qt, VTK or ITK.
add_library(trephine_common STATIC common/atomic_file.cpp common/memory.cpp)
target_include_directories(trephine_common PUBLIC ${CMAKE_SOURCE_DIR})
trephine_warnings(trephine_common)

add_subdirectory(image)
add_subdirectory(mesh)
add_subdirectory(fem)
add_subdirectory(drill)
add_subdirectory(brain)
