# SPDX-License-Identifier: GPL-2.0-or-later
add_library(trephine_image STATIC image.cpp ray_march.cpp reslice.cpp distance_map.cpp slice_filter.cpp)
target_include_directories(trephine_image PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_image PUBLIC trephine_glm trephine_common)
trephine_warnings(trephine_image)
