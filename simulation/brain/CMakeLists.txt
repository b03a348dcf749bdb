# SPDX-License-Identifier: GPL-2.0-or-later
# Touching the brain: the active region's FEM, tool contact, the FEM thread and the haptic side's
# local contact model (pure core: std, GLM, the FEM and the drill's coupling interface).
add_library(trephine_brain_sim STATIC brain_sim.cpp region_choice.cpp)
target_include_directories(trephine_brain_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_brain_sim PUBLIC trephine_fem trephine_drill)
trephine_warnings(trephine_brain_sim)
