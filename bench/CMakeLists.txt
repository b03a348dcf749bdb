# SPDX-License-Identifier: GPL-2.0-or-later
# Benchmarks are programs: each prints a table and a final summary line.
add_library(trephine_fem_bench STATIC fem_bench.cpp)
target_include_directories(trephine_fem_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_fem_bench PUBLIC trephine_fem trephine_integrated_bench) # --scene reads its brain
trephine_warnings(trephine_fem_bench)

add_executable(bench_fem bench_fem.cpp)
target_link_libraries(bench_fem PRIVATE trephine_fem_bench)

add_library(trephine_tetray_bench STATIC tetray_bench.cpp)
target_include_directories(trephine_tetray_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_tetray_bench PUBLIC trephine_tetray trephine_common)
trephine_warnings(trephine_tetray_bench)

add_library(trephine_integrated_bench STATIC integrated_core.cpp)
target_include_directories(trephine_integrated_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_integrated_bench PUBLIC trephine_session trephine_brain_sim trephine_tetray trephine_drill)
trephine_warnings(trephine_integrated_bench)
# The crossover reads the integrated bench's exported scene (the real brain and MRI).
target_link_libraries(trephine_tetray_bench PUBLIC trephine_integrated_bench)
add_executable(bench_tetray bench_tetray.cpp)
target_link_libraries(bench_tetray PRIVATE trephine_tetray_bench)
add_executable(bench_integrated_core bench_integrated_core.cpp)
target_link_libraries(bench_integrated_core PRIVATE trephine_integrated_bench)
# The quality governor on the brain's ray caster (core parts: the GPU machine), from --export.
add_executable(bench_governor_core bench_governor_core.cpp)
target_link_libraries(bench_governor_core PRIVATE trephine_integrated_bench)
# The risk map, CPU path against CUDA path, on a scene cut from the case (bench risk-map --export).
add_library(trephine_risk_bench STATIC risk_bench.cpp)
target_include_directories(trephine_risk_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_risk_bench PUBLIC trephine_risk trephine_common)
trephine_warnings(trephine_risk_bench)
add_executable(bench_risk_map bench_risk_map.cpp)
target_link_libraries(bench_risk_map PRIVATE trephine_risk_bench)

if(NOT TREPHINE_CORE_ONLY)
  add_executable(bench_style bench_style.cpp)
  target_link_libraries(bench_style PRIVATE trephine_stylefx_io)
  add_library(trephine_rigid_bench STATIC rigid_bench.cpp style_bench.cpp)
  target_include_directories(trephine_rigid_bench PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(trephine_rigid_bench PUBLIC trephine_viewer_vtk trephine_case trephine_stylefx_io trephine_stylefx_render)
  trephine_warnings(trephine_rigid_bench)
  add_executable(bench_rigid bench_rigid.cpp)
  target_link_libraries(bench_rigid PRIVATE trephine_rigid_bench)
  # `trephine bench …`: the verb family and the desktop half of the integrated benchmark.
  add_library(trephine_bench_verbs OBJECT bench_verbs.cpp integrated_desktop.cpp governor_bench.cpp)
  target_link_libraries(trephine_bench_verbs PUBLIC trephine_app trephine_fem_bench trephine_tetray_bench trephine_rigid_bench
    trephine_integrated_bench trephine_risk_bench)
  trephine_warnings(trephine_bench_verbs)
  add_executable(bench_mesh bench_mesh.cpp)
  target_link_libraries(bench_mesh PRIVATE trephine_brain)
endif()
