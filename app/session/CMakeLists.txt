# SPDX-License-Identifier: GPL-2.0-or-later
# The session layer: one craniotomy session for the GUI, replays and benchmarks (no Qt, VTK or
# ITK: it builds in TREPHINE_CORE_ONLY too, for bench_integrated_core on the GPU machine).
add_library(trephine_session STATIC craniotomy_setup.cpp simulation_session.cpp quality_governor.cpp)
target_include_directories(trephine_session PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_session PUBLIC trephine_brain_sim trephine_drill trephine_image)
trephine_warnings(trephine_session)
