# SPDX-License-Identifier: GPL-2.0-or-later
# Tests of the desktop layers (ITK, VTK, Qt). OpenGL/GUI tests need an X server: scripts/test
# runs ctest under Xvfb (Mesa llvmpipe).

add_library(trephine_test_support STATIC support/test_data.cpp)
target_include_directories(trephine_test_support PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_test_support PUBLIC LibArchive::LibArchive)

set(TREPHINE_TEST_CASE_DIR ${CMAKE_BINARY_DIR}/test-cases/default)
set(TREPHINE_TEST_ENV "TREPHINE_TEST_CASE=${TREPHINE_TEST_CASE_DIR}")

# Fixture: the default case, built once from the packaged scans (reused while up to date).
add_test(NAME default_case_build
  COMMAND trephine case build --default --out ${TREPHINE_TEST_CASE_DIR})
set_tests_properties(default_case_build PROPERTIES FIXTURES_SETUP default_case LABELS "case")

function(trephine_gtest name)
  cmake_parse_arguments(T "NEEDS_CASE;NEEDS_DISPLAY" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} trephine_test_support GTest::gtest_main)
  set(props ENVIRONMENT "${TREPHINE_TEST_ENV}")
  set(labels "desktop")
  if(T_NEEDS_DISPLAY)
    list(APPEND labels "display")
  endif()
  if(T_NEEDS_CASE)
    list(APPEND props FIXTURES_REQUIRED default_case)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props} LABELS "${labels}")
endfunction()

trephine_gtest(test_planning_readers SOURCES planning/test_readers.cpp LIBS trephine_case)
target_compile_definitions(test_planning_readers PRIVATE TREPHINE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
trephine_gtest(test_planning_case SOURCES planning/test_case.cpp NEEDS_CASE
  LIBS trephine_case nlohmann_json::nlohmann_json)
trephine_gtest(test_viewer_render SOURCES viewer/test_render.cpp NEEDS_CASE NEEDS_DISPLAY
  LIBS trephine_case trephine_brain trephine_viewer_vtk)
trephine_gtest(test_app_cli SOURCES app/test_cli.cpp NEEDS_CASE NEEDS_DISPLAY
  LIBS trephine_viewer_vtk)
target_compile_definitions(test_app_cli PRIVATE TREPHINE_BINARY="$<TARGET_FILE:trephine>")
add_dependencies(test_app_cli trephine)
trephine_gtest(test_app_crash_session SOURCES app/test_crash_session.cpp NEEDS_CASE NEEDS_DISPLAY LIBS trephine_app)
target_compile_definitions(test_app_crash_session PRIVATE TREPHINE_BINARY="$<TARGET_FILE:trephine>")
add_dependencies(test_app_crash_session trephine)

# Qt Test: the real main window.
add_executable(test_app_gui app/test_gui.cpp)
set_target_properties(test_app_gui PROPERTIES AUTOMOC ON)
target_link_libraries(test_app_gui PRIVATE trephine_app trephine_test_support Qt6::Test)
add_test(NAME gui.MainWindow COMMAND test_app_gui startsWithThreeModes threeDViewRendersTheCase mouseDragRotatesAndWheelZooms
  badFileShowsADialogAndKeepsTheCase screenshotIsWritten brainVolumeIsDrawnByTheTetrahedralRayCaster
  planningPlacesTargetAndEntryByClicksAndUndoes planningDragPickLayoutAndZoom planningShowsClearanceAndSuggestsAnEntry
  anUnfinishedSessionIsOfferedAndNotLostWhenDeclined qualityGovernorSetsThe3DPaneFromTheBudget
  styleDesignerLightDragUpdatesEveryStyleAndThePreview viewStylesShadeThe3DPaneWithTheDesignersLibrary)
# The session in the GUI, default tier: the craniotomy replayed at full speed as the session's
# prelude, then live with the mouse into the brain (the session's behaviour itself is tested
# without a display in test_session).
add_test(NAME gui.Session COMMAND test_app_gui sessionGoesOnFromAReplayedCraniotomyToTheBrain)
# The whole session by mouse (plan, the craniotomy cut lap after lap with the mouse and wheel, the
# flap, the brain touched): 4-5 min alone on 2 cores, so it is in the full tier (label full,
# scripts/test --full).
add_test(NAME gui.WholeSession COMMAND test_app_gui wholeSessionPlanDrillOpenAndTouchTheBrain)
# Training: two sessions, their reports at the end, the history comparing them.
add_test(NAME gui.Training COMMAND test_app_gui trainingTwoSessionsEachWithItsReportThenTheHistory)
set_tests_properties(gui.Training PROPERTIES ENVIRONMENT "${TREPHINE_TEST_ENV};QTEST_FUNCTION_TIMEOUT=1140000"
  FIXTURES_REQUIRED default_case LABELS "desktop;display" TIMEOUT 1200)
# Random input in every mode (seeded): a minute in the default tier, five in the full one.
add_test(NAME gui.Monkey COMMAND test_app_gui monkeyRandomInputInEveryMode)
add_test(NAME gui.MonkeyLong COMMAND test_app_gui monkeyRandomInputInEveryMode)
set_tests_properties(gui.Monkey gui.MonkeyLong PROPERTIES FIXTURES_REQUIRED default_case TIMEOUT 1200)
set_tests_properties(gui.Monkey PROPERTIES ENVIRONMENT "${TREPHINE_TEST_ENV};TREPHINE_MONKEY_SECONDS=60" LABELS "desktop;display")
set_tests_properties(gui.MonkeyLong PROPERTIES ENVIRONMENT "${TREPHINE_TEST_ENV};TREPHINE_MONKEY_SECONDS=300;QTEST_FUNCTION_TIMEOUT=1140000"
  LABELS "desktop;display;full")
# QtTest stops a test function after 5 min by default; under load the functions above take longer.
set_tests_properties(gui.MainWindow gui.Session gui.WholeSession PROPERTIES ENVIRONMENT "${TREPHINE_TEST_ENV};QTEST_FUNCTION_TIMEOUT=1140000"
  FIXTURES_REQUIRED default_case LABELS "desktop;display" TIMEOUT 1200)
set_tests_properties(gui.WholeSession PROPERTIES LABELS "desktop;display;full")
trephine_gtest(test_planning_brain SOURCES planning/test_brain.cpp NEEDS_CASE LIBS trephine_brain nlohmann_json::nlohmann_json)
trephine_gtest(test_planning_plan SOURCES planning/test_plan.cpp LIBS trephine_plan nlohmann_json::nlohmann_json)
trephine_gtest(test_planning_risk_case SOURCES planning/test_risk_case.cpp NEEDS_CASE LIBS trephine_brain nlohmann_json::nlohmann_json)
trephine_gtest(test_stylefx SOURCES stylefx/test_style.cpp NEEDS_CASE LIBS trephine_stylefx_io trephine_stylefx_render trephine_case trephine_viewer_vtk)
trephine_gtest(test_viewer_rigid SOURCES viewer/test_rigid.cpp NEEDS_DISPLAY LIBS trephine_viewer_vtk trephine_stylefx)
trephine_gtest(test_viewer_styles SOURCES viewer/test_styles_vtk.cpp NEEDS_CASE NEEDS_DISPLAY
  LIBS trephine_stylefx_io trephine_stylefx_render trephine_case trephine_viewer_vtk)
trephine_gtest(test_planning_faults SOURCES planning/test_faults.cpp LIBS trephine_case trephine_plan trephine_stylefx_io)
target_compile_definitions(test_planning_faults PRIVATE TREPHINE_BINARY="$<TARGET_FILE:trephine>")
add_dependencies(test_planning_faults trephine)
trephine_gtest(test_simulation_brain_case SOURCES simulation/test_brain_touch_case.cpp NEEDS_CASE
  LIBS trephine_brain_sim trephine_case trephine_mesh_vtu trephine_tetray)
trephine_gtest(test_session_case SOURCES session/test_session_case.cpp NEEDS_CASE LIBS trephine_app)
trephine_gtest(test_stylefx_document SOURCES stylefx/test_library_document.cpp LIBS trephine_stylefx trephine_plan)
# Training (app/training/): metrics of scripted sessions with known answers on the synthetic head,
# scores, the history with unfinished and broken entries, the report page.
trephine_gtest(test_training SOURCES session/test_training.cpp LIBS trephine_training)
# The quality governor's tables on disk (no display) and with the real renderer (display, case).
trephine_gtest(test_app_quality SOURCES app/test_quality.cpp LIBS trephine_app)
trephine_gtest(test_app_quality_render SOURCES app/test_quality_render.cpp NEEDS_CASE NEEDS_DISPLAY LIBS trephine_app)
target_compile_definitions(test_app_quality_render PRIVATE TREPHINE_BINARY="$<TARGET_FILE:trephine>")
add_dependencies(test_app_quality_render trephine)

# The portable package without the system's Qt/VTK/ITK: staged from this build, run in a chroot
# (needs root; skipped with its reason otherwise). scripts/package builds the tarball itself.
add_test(NAME package.RunsWithoutSystemLibraries
  COMMAND bash ${CMAKE_SOURCE_DIR}/tests/package/test_package.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(package.RunsWithoutSystemLibraries PROPERTIES LABELS "desktop;package" SKIP_RETURN_CODE 77 TIMEOUT 300)
