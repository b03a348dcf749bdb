# SPDX-License-Identifier: GPL-2.0-or-later
# stylefx/core: lit-sphere styles, sphere-map synthesis, style transfer functions, library JSON
# (std + GLM + nlohmann_json). stylefx/io: library files with their PNG textures, the built-in
# default library, sphere-map PNG export (through viewer's PNG codec).
add_library(trephine_stylefx STATIC core/style.cpp core/library_document.cpp)
target_include_directories(trephine_stylefx PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_stylefx PUBLIC trephine_common trephine_glm PRIVATE nlohmann_json::nlohmann_json)
trephine_warnings(trephine_stylefx)

if(TREPHINE_CORE_ONLY)
  return() # a fuzzing core build needs only the library JSON
endif()
add_library(trephine_stylefx_io STATIC io/library_io.cpp)
target_link_libraries(trephine_stylefx_io PUBLIC trephine_stylefx PRIVATE trephine_viewer_vtk trephine_resources)
trephine_warnings(trephine_stylefx_io)

add_library(trephine_stylefx_render STATIC render/styled_render.cpp render/style_preview.cpp)
target_link_libraries(trephine_stylefx_render PUBLIC trephine_stylefx trephine_image trephine_tetray trephine_viewer_vtk)
trephine_warnings(trephine_stylefx_render)

# stylefx/ui: the designer (Qt widgets over the plain StyleLibrary).
add_library(trephine_stylefx_ui STATIC ui/designer_widget.cpp ui/designer_widget.h)
set_target_properties(trephine_stylefx_ui PROPERTIES AUTOMOC ON)
target_link_libraries(trephine_stylefx_ui PUBLIC trephine_stylefx_io trephine_stylefx_render Qt6::Widgets)
trephine_warnings(trephine_stylefx_ui)
