# SPDX-License-Identifier: GPL-2.0-or-later
# One libFuzzer target per parser (scripts/fuzz runs them; scripts/test --sanitize runs each for a
# few seconds on its seed corpus in fuzz/corpus/<target>/ as the "fuzz" tests).
function(trephine_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  if(TREPHINE_BUILD_TESTS)
    add_test(NAME fuzz.${name}
             COMMAND ${CMAKE_SOURCE_DIR}/fuzz/smoke.sh $<TARGET_FILE:${name}> ${CMAKE_SOURCE_DIR}/fuzz/corpus/${name} ${TREPHINE_FUZZ_SMOKE_S})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS "fuzz" TIMEOUT 300)
  endif()
endfunction()
set(TREPHINE_FUZZ_SMOKE_S 8 CACHE STRING "Seconds each fuzz target runs in the test suite")

trephine_fuzzer(fuzz_trajectory_csv trephine_drill)
trephine_fuzzer(fuzz_hid_report trephine_drill)
trephine_fuzzer(fuzz_tetgen_mesh trephine_mesh)
trephine_fuzzer(fuzz_vtu_mesh trephine_mesh_vtu VTK::CommonCore)
trephine_fuzzer(fuzz_plan_json trephine_plan)
trephine_fuzzer(fuzz_markups_json trephine_plan)
trephine_fuzzer(fuzz_style_json trephine_stylefx)
trephine_fuzzer(fuzz_case_json trephine_case)
trephine_fuzzer(fuzz_plist trephine_case)
trephine_fuzzer(fuzz_inv3 trephine_case)
trephine_fuzzer(fuzz_itk_image trephine_case)
trephine_fuzzer(fuzz_session_metrics trephine_training)
