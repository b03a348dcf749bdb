# SPDX-License-Identifier: GPL-2.0-or-later
# The craniotomy: bone field, burr collision and removal, trajectories, session report.
add_library(trephine_drill STATIC bone_field.cpp drill_sim.cpp trajectory.cpp session.cpp
  ../devices/spacemouse.cpp ../haptics/haptic_loop.cpp)
target_include_directories(trephine_drill PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_drill PUBLIC trephine_image trephine_common)
find_package(Threads REQUIRED)
target_link_libraries(trephine_drill PUBLIC Threads::Threads)
trephine_warnings(trephine_drill)
