#!/bin/bash
# The GPU machine's driver for the device tool: builds the core trees (HEAD, and the older trees
# under .gpu/ for same-call comparisons) and runs the GPU tests and benchmarks. Phases run in the
# order given; outputs go to $OUT (log.txt, tests.txt, integrated.txt, crossover.txt, risk.txt, study.*, governor.txt,
# femstudy.txt, femprev.txt). IARGS passes options to bench_integrated_core (e.g. --assembly sliced-ell).
#   DEADLINE=secs bash scripts/gpu/run.sh buildall test integrated crossover risk study fem
# (prepare .gpu/ here first with scripts/gpu/prepare; the device run carries [".gpu"])
# Needs .gpu/glm, .gpu/googletest; the older trees .gpu/tree-3226256 and .gpu/tree-3e9f849 for
# buildall/buildmin/integrated;
# .gpu/scene (bench integrated --export) and .gpu/risk (bench risk-map --export) for those phases.
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"; LOGNAME_=log.txt
ROOT=$PWD; G=$ROOT/.gpu; START=$(date +%s); DEADLINE=${DEADLINE:-560}
. "$(dirname "$0")/common.sh"
cfg() { # src build
  cmake -S "$1" -B "$2" -G Ninja -DTREPHINE_CORE_ONLY=ON -DCMAKE_BUILD_TYPE=Release -DTREPHINE_BUILD_BENCH=ON \
    -DGLM_INCLUDE_DIR=$G -DTREPHINE_GTEST_SOURCE_DIR=$G/googletest -DCMAKE_CUDA_ARCHITECTURES=90 > "$OUT/cfg_$(basename $2).txt" 2>&1
}
nvidia-smi --query-gpu=name,memory.total,clocks.max.sm --format=csv | tee -a "$OUT/log.txt"
# A finer brain's scene (.gpu/scene500k, .gpu/scene1m) carries only its brain.bin and scene.txt
# (the carry's 64 MiB): the MRI and the skull's depth are the default scene's.
for d in "$G"/scene?*; do for x in mri.bin depth.bin; do [ -f "$d/$x" ] || cp "$G/scene/$x" "$d/$x"; done; done
for ph in "$@"; do
  log "phase $ph"
  case $ph in
    build) cfg "$ROOT" /tmp/b && tmo cmake --build /tmp/b -j16 > "$OUT/build.txt" 2>&1; log "build rc=$?"; tail -3 "$OUT/build.txt" | tee -a "$OUT/log.txt";;
    buildall) cfg "$ROOT" /tmp/b; cfg "$G/tree-3226256" /tmp/bo; cfg "$G/tree-3e9f849" /tmp/bp
      ( tmo cmake --build /tmp/b -j8 > "$OUT/build.txt" 2>&1; echo "new rc=$?" >> "$OUT/log.txt" ) &
      ( tmo cmake --build /tmp/bo -j4 --target bench_integrated_core > "$OUT/buildold.txt" 2>&1; echo "old rc=$?" >> "$OUT/log.txt" ) &
      ( tmo cmake --build /tmp/bp -j4 --target bench_integrated_core > "$OUT/buildprev.txt" 2>&1; echo "prev rc=$?" >> "$OUT/log.txt" ) &
      wait; log "builds done"; tail -2 "$OUT/build.txt" | tee -a "$OUT/log.txt";;
    buildmin) cfg "$ROOT" /tmp/b; cfg "$G/tree-3226256" /tmp/bo; cfg "$G/tree-3e9f849" /tmp/bp
      ( tmo cmake --build /tmp/b -j8 --target bench_integrated_core bench_governor_core bench_tetray bench_risk_map test_simulation_fem_cuda test_viewer_tetray_cuda test_planning_risk_cuda > "$OUT/build.txt" 2>&1; echo "new rc=$?" >> "$OUT/log.txt" ) &
      ( tmo cmake --build /tmp/bo -j4 --target bench_integrated_core > "$OUT/buildold.txt" 2>&1; echo "old rc=$?" >> "$OUT/log.txt" ) &
      ( tmo cmake --build /tmp/bp -j4 --target bench_integrated_core > "$OUT/buildprev.txt" 2>&1; echo "prev rc=$?" >> "$OUT/log.txt" ) &
      wait; log "builds done"; tail -2 "$OUT/build.txt" | tee -a "$OUT/log.txt";;
    buildnew) cfg "$ROOT" /tmp/b && tmo cmake --build /tmp/b -j16 --target bench_integrated_core test_simulation_fem_cuda test_simulation_brain_cuda > "$OUT/build.txt" 2>&1; log "buildnew rc=$?"; tail -2 "$OUT/build.txt" | tee -a "$OUT/log.txt";;
    buildprevmain) # HEAD and the previous main (PREV, default b4043f4) for the same-call ratio
      P=${PREV:-b4043f4}; cfg "$ROOT" /tmp/b; cfg "$G/tree-$P" /tmp/bm
      ( tmo cmake --build /tmp/b -j10 --target bench_integrated_core bench_fem test_simulation_fem_cuda test_simulation_brain_cuda > "$OUT/build.txt" 2>&1; echo "new rc=$?" >> "$OUT/log.txt" ) &
      ( tmo cmake --build /tmp/bm -j6 --target ${PREVTARGETS:-bench_integrated_core} > "$OUT/buildprev.txt" 2>&1; echo "prev main rc=$?" >> "$OUT/log.txt" ) &
      wait; log "builds done"; tail -2 "$OUT/build.txt" | tee -a "$OUT/log.txt";;
    buildold) cfg "$G/tree-3226256" /tmp/bo && tmo cmake --build /tmp/bo -j16 --target bench_integrated_core > "$OUT/buildold.txt" 2>&1; log "buildold rc=$?"; tail -3 "$OUT/buildold.txt" | tee -a "$OUT/log.txt";;
    test) TREPHINE_GPU_SCENE=$G/scene tmo ctest --test-dir /tmp/b -L gpu --output-on-failure -V > "$OUT/tests.txt" 2>&1; log "gpu tests rc=$?"; tail -5 "$OUT/tests.txt" | tee -a "$OUT/log.txt";;
    alltests) tmo ctest --test-dir /tmp/b -j16 --output-on-failure > "$OUT/alltests.txt" 2>&1; log "all core tests rc=$?"; tail -5 "$OUT/alltests.txt" | tee -a "$OUT/log.txt";;
    study) tmo /tmp/b/bench/bench_tetray --svg "$OUT/study.svg" --csv "$OUT/study.csv" > "$OUT/study.txt" 2>&1; log "study rc=$?"; tail -3 "$OUT/study.txt" | tee -a "$OUT/log.txt";;
    crossover) S=""; [ -d "$G/scene" ] && S="--scene $G/scene"
      tmo /tmp/b/bench/bench_tetray --crossover --crossover-volumes 181,256,512 $S --csv "$OUT/crossover.csv" > "$OUT/crossover.txt" 2>&1; log "crossover rc=$?"; tail -3 "$OUT/crossover.txt" | tee -a "$OUT/log.txt";;
    femstudy) for sc in "$G"/scene "$G"/scene?*; do [ -f "$sc/brain.bin" ] && tmo /tmp/b/bench/bench_fem --scene "$sc" --seconds ${FSECONDS:-0.3}; done > "$OUT/femstudy.txt" 2>&1
      log "femstudy rc=$?"; cat "$OUT/femstudy.txt" >> "$OUT/log.txt";;
    ncu) # the step kernels of the renumbered brain and of a box of as many tets (sliced ELL), counters and stall reasons
      M=gpu__time_duration.sum,launch__registers_per_thread,sm__warps_active.avg.pct_of_peak_sustained_active,smsp__inst_executed.sum
      M=$M,l1tex__t_requests_pipe_lsu_mem_global_op_ld.sum,l1tex__t_sectors_pipe_lsu_mem_global_op_ld.sum,l1tex__t_requests_pipe_lsu_mem_global_op_st.sum
      M=$M,l1tex__t_sectors_pipe_lsu_mem_global_op_st.sum,l1tex__t_sector_hit_rate.pct,lts__t_sectors_op_read.sum,lts__t_sectors_op_write.sum,lts__t_sector_hit_rate.pct,dram__bytes_read.sum,dram__bytes_write.sum
      [ "${NCU_METRICS:-0}" = 1 ] && { for sk in ${NCU_SKIP:-120 380}; do tmo ncu --clock-control none -k regex:"elementKernel|nodeKernel" --launch-skip $sk --launch-count 2 --csv --metrics $M \
        /tmp/b/bench/bench_fem --scene "${SCENE:-$G/scene}" --profile ${NCU_ASM:-sliced-ell}; done > "$OUT/ncu.csv" 2>&1; log "ncu metrics rc=$?"; }
      for sk in ${NCU_SKIP:-120 380}; do tmo ncu --clock-control none -k regex:"elementKernel|nodeKernel" --launch-skip $sk --launch-count 2 \
        --section SpeedOfLight --section MemoryWorkloadAnalysis --section WarpStateStats --section Occupancy --section SchedulerStats \
        /tmp/b/bench/bench_fem --scene "${SCENE:-$G/scene}" --profile ${NCU_ASM:-sliced-ell}; done > "$OUT/ncu.txt" 2>&1; log "ncu sections rc=$?"
      grep -E "elementKernel|nodeKernel|Duration|Registers|Achieved Occupancy|Warp Cycles Per Issued|L1/TEX Hit|L2 Hit|Mem Busy|Stall" "$OUT/ncu.txt" | head -60 >> "$OUT/log.txt";;
    ncubatch) # how long each kernel of a whole-brain contact batch takes (the integrated bench's first FEM row, mid-push)
      CAP=${CAP:-150} tmo ncu --clock-control none -k regex:"contact|elementKernel|nodeKernel" --launch-skip ${NCU_BSKIP:-4000} --launch-count 39 --csv \
        --metrics gpu__time_duration.sum,launch__grid_size,launch__block_size /tmp/b/bench/bench_integrated_core "${SCENE:-$G/scene}" --seconds 0.2 > "$OUT/ncu_batch.txt" 2>&1
      log "ncubatch rc=$?"; grep -E "contact|elementKernel|nodeKernel" "$OUT/ncu_batch.txt" | grep duration | awk -F'","' '{print $5, $(NF)}' | head -40 >> "$OUT/log.txt";;
    femprev) # box meshes, HEAD against the previous main (PREVTARGETS must hold bench_fem), no scene needed
      for d in b bm; do echo "== /tmp/$d"; tmo /tmp/$d/bench/bench_fem --quick --no-cpu; done > "$OUT/femprev.txt" 2>&1; log "femprev rc=$?"; cat "$OUT/femprev.txt" >> "$OUT/log.txt";;
    fem) tmo /tmp/b/bench/bench_fem --quick > "$OUT/fem.txt" 2>&1; log "fem rc=$?"; tail -3 "$OUT/fem.txt" | tee -a "$OUT/log.txt";;
    integrated) for t in ${ITREES:-b:new bo:tree-3226256 bp:tree-3e9f849}; do d=${t%%:*}; n=${t#*:}; echo "== $n"
        if [ -x /tmp/$d/bench/bench_integrated_core ]; then A=""; [ $d = b ] && [ "${IAUTO:-1}" = 1 ] && A="--auto-region"; A="$A ${IARGS:-}"; CAP=${ICAP:-150} tmo stdbuf -oL /tmp/$d/bench/bench_integrated_core "${SCENE:-$G/scene}" --seconds ${ISECONDS:-1} $A; else echo "(not built)"; fi
      done > "$OUT/${IOUT:-integrated}.txt" 2>&1; log "integrated rc=$?"; grep -i "^== \|summary\|zero-copy\|chosen\|# whole brain" "$OUT/${IOUT:-integrated}.txt" | tee -a "$OUT/log.txt";;
    governor) tmo /tmp/b/bench/bench_governor_core "$G/scene" > "$OUT/governor.txt" 2>&1; log "governor rc=$?"; tail -6 "$OUT/governor.txt" | tee -a "$OUT/log.txt";;
    risk) tmo /tmp/b/bench/bench_risk_map "$G/risk" > "$OUT/risk.txt" 2>&1; log "risk rc=$?"; tail -6 "$OUT/risk.txt" | tee -a "$OUT/log.txt";;
    *) log "unknown phase $ph";;
  esac
done
log "end"
[ "${PACK:-1}" = 1 ] && pack
