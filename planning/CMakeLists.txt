# SPDX-License-Identifier: GPL-2.0-or-later
# The patient case: reading scans, the case folder. ITK lives only in case/itk_io.cpp.
add_library(trephine_case STATIC
  case/plist.cpp case/inv3_reader.cpp case/itk_io.cpp case/patient_case.cpp)
target_include_directories(trephine_case PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(trephine_case SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(trephine_case
  PUBLIC trephine_image
  PRIVATE ${ITK_LIBRARIES} LibArchive::LibArchive pugixml::pugixml nlohmann_json::nlohmann_json)
trephine_warnings(trephine_case)

# The brain model: cavity segmentation, registration (ITK, one translation unit), surface (VTK)
# and meshing (TetGen).
add_library(trephine_brain STATIC brain/masks.cpp brain/registration.cpp brain/surface.cpp brain/brain_model.cpp)
target_include_directories(trephine_brain PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(trephine_brain SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(trephine_brain PUBLIC trephine_case trephine_tetgen trephine_viewer_vtk PRIVATE ${ITK_LIBRARIES} nlohmann_json::nlohmann_json)
trephine_warnings(trephine_brain)

# The surgical plan: trajectories, craniotomy, plan files and 3D Slicer markups, undo history.
add_library(trephine_plan STATIC plan/plan.cpp)
target_include_directories(trephine_plan PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_plan PUBLIC trephine_common trephine_glm PRIVATE nlohmann_json::nlohmann_json)
trephine_warnings(trephine_plan)
