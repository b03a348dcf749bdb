# SPDX-License-Identifier: GPL-2.0-or-later
add_subdirectory(training)
add_library(trephine_app STATIC main_window.cpp main_window.h cli.cpp simulation.cpp simulation_widget.cpp simulation_widget.h
  burr_menu.cpp burr_menu.h clearance_plot.cpp clearance_plot.h unfinished_session.cpp unfinished_session.h
  training_report.cpp training_report.h skull_view.h report_view.cpp report_view.h
  quality_calibration.cpp quality_calibration.h quality_cli.cpp quality_control.cpp quality_control.h glx_probe.cpp glx_probe.h)
set_target_properties(trephine_app PROPERTIES AUTOMOC ON)
target_compile_definitions(trephine_app PUBLIC TREPHINE_VERSION="${PROJECT_VERSION}")
target_link_libraries(trephine_app PUBLIC trephine_session trephine_training trephine_case trephine_brain trephine_viewer_qt trephine_plan trephine_stylefx_io trephine_stylefx_render trephine_stylefx_ui trephine_drill trephine_devices trephine_brain_sim Qt6::Widgets Qt6::Svg
  PRIVATE nlohmann_json::nlohmann_json)
# info --glx-probe talks to GLX and Xlib directly (VTK links them already).
find_package(OpenGL REQUIRED COMPONENTS GLX OpenGL)
find_package(X11 REQUIRED)
target_link_libraries(trephine_app PRIVATE OpenGL::GLX OpenGL::OpenGL X11::X11)
trephine_warnings(trephine_app)

add_executable(trephine main.cpp)
# The benchmarks' verbs register themselves from bench/ (an object library, so that its static
# registration is linked in); app/ itself never includes bench/.
target_link_libraries(trephine PRIVATE trephine_app trephine_bench_verbs)
trephine_warnings(trephine)
