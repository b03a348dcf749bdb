# SPDX-License-Identifier: GPL-2.0-or-later
# viewer/tetray: the tetrahedral ray caster (pure core, also in TREPHINE_CORE_ONLY builds).
add_subdirectory(tetray)
if(TREPHINE_CORE_ONLY)
  return()
endif()

# viewer/core: scenes and off-screen rendering on VTK (no Qt).
add_library(trephine_viewer_vtk STATIC
  core/vtk_image.cpp core/volume_preset.cpp core/scenes.cpp core/offscreen.cpp core/gl_context.cpp core/brain_layer.cpp
  core/rigid_volume_mapper.cpp core/rigid_study.cpp core/tool_model.cpp)
target_include_directories(trephine_viewer_vtk PUBLIC ${CMAKE_SOURCE_DIR})
find_package(OpenGL REQUIRED) # RigidVolumeMapper calls GL 1.x entry points directly
find_package(X11 REQUIRED)    # one shared X connection for off-screen windows
find_package(OpenMP REQUIRED COMPONENTS CXX) # the brain layer's per-pixel depth and blend loops
target_link_libraries(trephine_viewer_vtk
  PUBLIC trephine_image trephine_mesh trephine_tetray trephine_drill ${VTK_LIBRARIES} OpenGL::GL X11::X11
  PRIVATE trephine_resources nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS} OpenMP::OpenMP_CXX)
# gl_context.cpp wraps glewInit for EGL windows: the executable must export it so that VTK's
# libraries bind to it (the wrapper calls GLEW's own through RTLD_NEXT).
target_link_options(trephine_viewer_vtk INTERFACE "LINKER:--export-dynamic-symbol=glewInit"
  "LINKER:--export-dynamic-symbol=eglChooseConfig" "LINKER:--export-dynamic-symbol=eglCreateWindowSurface")
trephine_warnings(trephine_viewer_vtk)
vtk_module_autoinit(TARGETS trephine_viewer_vtk MODULES ${VTK_LIBRARIES})

# viewer/qt: the Qt6 widget that hosts VTK (never VTK's own Qt module, which Debian builds for Qt5).
add_library(trephine_viewer_qt STATIC qt/vtk_view_widget.cpp qt/vtk_view_widget.h)
set_target_properties(trephine_viewer_qt PROPERTIES AUTOMOC ON)
target_link_libraries(trephine_viewer_qt PUBLIC trephine_viewer_vtk Qt6::Widgets Qt6::OpenGLWidgets)
trephine_warnings(trephine_viewer_qt)
