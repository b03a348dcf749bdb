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
