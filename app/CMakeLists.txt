# SPDX-License-Identifier: GPL-2.0-or-later
add_library(trephine_app STATIC main_window.cpp main_window.h cli.cpp simulation.cpp simulation_widget.cpp simulation_widget.h
  burr_menu.cpp burr_menu.h)
set_target_properties(trephine_app PROPERTIES AUTOMOC ON)
target_compile_definitions(trephine_app PUBLIC TREPHINE_VERSION="${PROJECT_VERSION}")
target_link_libraries(trephine_app PUBLIC trephine_session trephine_case trephine_brain trephine_viewer_qt trephine_plan trephine_stylefx_io trephine_stylefx_render trephine_stylefx_ui trephine_fem_bench trephine_tetray_bench trephine_rigid_bench trephine_drill trephine_devices trephine_brain_sim trephine_integrated_bench Qt6::Widgets)
trephine_warnings(trephine_app)

add_executable(trephine main.cpp)
target_link_libraries(trephine PRIVATE trephine_app)
trephine_warnings(trephine)
