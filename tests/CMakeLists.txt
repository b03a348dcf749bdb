# SPDX-License-Identifier: GPL-2.0-or-later
include(GoogleTest)

# Pure cores (no display, no Qt/VTK/ITK): these run everywhere, also on the GPU machine.
add_executable(test_simulation_image simulation/test_image.cpp simulation/test_distance_map.cpp simulation/test_cell_crossing.cpp
  simulation/test_slice_filter.cpp)
target_link_libraries(test_simulation_image PRIVATE trephine_image GTest::gtest_main)
gtest_discover_tests(test_simulation_image DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

if(NOT TREPHINE_CORE_ONLY)
  include(${CMAKE_CURRENT_SOURCE_DIR}/desktop_tests.cmake)
endif()

add_executable(test_simulation_fem simulation/test_fem.cpp)
target_link_libraries(test_simulation_fem PRIVATE trephine_fem GTest::gtest_main)
gtest_discover_tests(test_simulation_fem DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

add_executable(test_simulation_drill simulation/test_drill.cpp simulation/test_drill_plunge.cpp simulation/test_drill_material.cpp
  simulation/test_journal.cpp)
target_link_libraries(test_simulation_drill PRIVATE trephine_drill trephine_devices trephine_fem GTest::gtest_main)
gtest_discover_tests(test_simulation_drill DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

find_package(OpenMP REQUIRED COMPONENTS CXX)
add_executable(test_viewer_tetray viewer/test_tetray.cpp viewer/test_tetray_deformed.cpp)
target_link_libraries(test_viewer_tetray PRIVATE trephine_tetray OpenMP::OpenMP_CXX GTest::gtest_main)
gtest_discover_tests(test_viewer_tetray DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

# Structures at risk on phantoms: clearance, the risk map's kernel, the suggested entry.
add_executable(test_planning_risk planning/test_risk.cpp)
target_link_libraries(test_planning_risk PRIVATE trephine_risk GTest::gtest_main)
gtest_discover_tests(test_planning_risk DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

if(TREPHINE_HAVE_CUDA)
  add_executable(test_planning_risk_cuda planning/test_risk_cuda.cpp)
  target_link_libraries(test_planning_risk_cuda PRIVATE trephine_risk GTest::gtest_main)
  gtest_discover_tests(test_planning_risk_cuda DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "gpu")
  add_executable(test_simulation_fem_cuda simulation/test_fem_cuda.cpp)
  target_link_libraries(test_simulation_fem_cuda PRIVATE trephine_fem GTest::gtest_main)
  gtest_discover_tests(test_simulation_fem_cuda DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "gpu")
  add_executable(test_simulation_brain_cuda simulation/test_brain_cuda.cpp)
  target_link_libraries(test_simulation_brain_cuda PRIVATE trephine_brain_sim GTest::gtest_main)
  gtest_discover_tests(test_simulation_brain_cuda DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "gpu")
  add_executable(test_viewer_tetray_cuda viewer/test_tetray_cuda.cpp)
  target_link_libraries(test_viewer_tetray_cuda PRIVATE trephine_tetray trephine_fem GTest::gtest_main)
  gtest_discover_tests(test_viewer_tetray_cuda DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "gpu")
endif()

add_executable(test_simulation_brain simulation/test_brain_sim.cpp)
target_link_libraries(test_simulation_brain PRIVATE trephine_brain_sim GTest::gtest_main)
gtest_discover_tests(test_simulation_brain DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

# The session layer (app/session/): the whole session on a synthetic head, no display or case.
add_executable(test_session session/test_session.cpp session/test_quality_governor.cpp)
target_link_libraries(test_session PRIVATE trephine_session trephine_devices GTest::gtest_main)
gtest_discover_tests(test_session DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")

# Training (app/training/) in the sanitizer build too (its JSON readers face files from disk); the
# desktop build has it in desktop_tests.cmake.
if(TREPHINE_CORE_ONLY AND TARGET trephine_training)
  add_executable(test_training session/test_training.cpp)
  target_link_libraries(test_training PRIVATE trephine_training GTest::gtest_main)
  gtest_discover_tests(test_training DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "core")
endif()

# The layering check (scripts/check_layers.py): cores free of Qt/VTK/ITK, layers pointing one way,
# app/ never including bench/; and its self-test (each kind of violation planted and caught).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME layering COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check_layers.py --root ${CMAKE_SOURCE_DIR})
  add_test(NAME layering.self_test COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check_layers.py --self-test)
  set_tests_properties(layering layering.self_test PROPERTIES LABELS "core")
elseif(TREPHINE_CORE_ONLY)
  message(WARNING "no python3: the layering check is not registered in this core build (the desktop build requires it)")
else()
  message(FATAL_ERROR "python3 is needed for the layering check (scripts/setup installs it)")
endif()
