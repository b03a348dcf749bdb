#!/bin/bash
# SPDX-License-Identifier: GPL-2.0-or-later
# The whole application on the GPU machine, from the portable package (scripts/gpu/package-payload
# cuts it into .pkgrun/a and .pkgrun/b; one device run can carry only one of them). Phases run in
# the order given; outputs go to $OUT (pkglog.txt and one file per phase). unpack:X unpacks
# .pkgrun/X/*.tar.xz into /tmp/tp, which a warm machine keeps between runs (see package-payload).
set -u
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"; LOGNAME_=pkglog.txt
START=$(date +%s); DEADLINE=${DEADLINE:-560}; T=${TP:-/tmp/tp}
. "$(dirname "$0")/common.sh"
P=$(ls -d $T/trephine-[0-9]*-linux-x86_64 2>/dev/null | head -1)
X=$(ls -d $T/trephine-xserver-*-linux-x86_64 2>/dev/null | head -1)
CASE=$T/default
XPID=""
startx() {
  [ -n "$XPID" ] && return 0
  [ -n "$X" ] || { log "no X server bundle unpacked"; return 1; }
  for pair in "bin/xkbcomp:/usr/bin/xkbcomp" "share/X11/xkb:/usr/share/X11/xkb" "dri:/usr/lib/x86_64-linux-gnu/dri"; do
    src=$X/${pair%%:*}; dst=${pair#*:}; [ -e "$dst" ] || { mkdir -p "$(dirname "$dst")"; ln -s "$src" "$dst"; }
  done
  LD_LIBRARY_PATH="$X/lib:$P/lib:$P/lib/gl-loader" "$X/bin/Xvfb" :99 -screen 0 1920x1200x24 -nolisten tcp +extension GLX > "$OUT/xvfb.txt" 2>&1 &
  XPID=$!
  for i in $(seq 100); do [ -e /tmp/.X11-unix/X99 ] && break; sleep 0.1; done
  [ -e /tmp/.X11-unix/X99 ] || { log "Xvfb did not start"; tail -5 "$OUT/xvfb.txt" | tee -a "$OUT/pkglog.txt"; XPID=""; return 1; }
  export DISPLAY=:99 __GLX_VENDOR_LIBRARY_NAME=${GLX_VENDOR:-nvidia}
  log "Xvfb up on :99 (vendor library: $(ldconfig -p | grep -o 'libGLX_nvidia[^ ]*' | head -1))"
}
# OpenGL for info/render/rigid/integrated: GLMODE=egl (default: no X server, NVIDIA's EGL device;
# viewer/core/gl_context.h) or glx (Xvfb + __GLX_VENDOR_LIBRARY_NAME). The GUI always needs X.
GLMODE=${GLMODE:-egl}
# eglfsenv WxH: Qt's eglfs on the EGL device with a W×H pbuffer for its screen (no X server)
eglfsenv() {
  GENV=(env -u DISPLAY QT_QPA_PLATFORM=eglfs QT_QPA_EGLFS_INTEGRATION=none QT_QPA_EGLFS_FB=/dev/zero
        QT_QPA_EGLFS_WIDTH=${1%x*} QT_QPA_EGLFS_HEIGHT=${1#*x} QT_QPA_EGLFS_PHYSICAL_WIDTH=480 QT_QPA_EGLFS_PHYSICAL_HEIGHT=270
        TREPHINE_EGL_SCREEN=$1)
}
glenv() {
  if [ "$GLMODE" = egl ]; then GLENV=(env -u DISPLAY TREPHINE_GL=egl); else startx || return 1; GLENV=(env TREPHINE_GL=glx); fi
}
nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,driver_version --format=csv | tee -a "$OUT/pkglog.txt"
for ph in "$@"; do
  log "phase $ph"
  case $ph in unpack:*) ;; check|fem) [ -n "$P" ] || { log "phase $ph needs the package in $T"; continue; };;
    *) [ -n "$P" ] && [ -f $CASE/case.json ] || { log "phase $ph needs the package and the case in $T: $(ls $T 2>/dev/null | tr '\n' ' ')"; continue; };; esac
  case $ph in
    unpack:*) d=.pkgrun/${ph#unpack:}; ls $d/*.tar.xz > /dev/null 2>&1 || { log "nothing carried in $d"; continue; }
      mkdir -p $T; for f in $d/*.tar.xz; do tar -C $T -xJf "$f" || log "cannot unpack $f"; done
      P=$(ls -d $T/trephine-[0-9]*-linux-x86_64 2>/dev/null | head -1); X=$(ls -d $T/trephine-xserver-*-linux-x86_64 2>/dev/null | head -1)
      log "unpacked $d: $(ls $T | tr '\n' ' ')($(du -sh $T | cut -f1)); $(grep PRETTY /etc/os-release); glibc $(ldd --version | head -1 | sed 's/.* //')";;
    check) { echo "## ldd: libraries from outside the package"; ldd $P/bin/trephine | grep -v "$P/";
        echo "## trephine --version"; $P/trephine --version; } > "$OUT/check.txt" 2>&1; log "check"; cat "$OUT/check.txt" | tee -a "$OUT/pkglog.txt";;
    fem) CAP=${FEMCAP:-120} tmo $P/trephine bench fem --quick > "$OUT/fem_app.txt" 2>&1; log "fem rc=$?"; tail -8 "$OUT/fem_app.txt" | tee -a "$OUT/pkglog.txt";;
    info) glenv || continue; "${GLENV[@]}" $P/trephine info --gl $CASE/ct.nrrd > "$OUT/info.txt" 2>&1; log "info rc=$?"; cat "$OUT/info.txt" | tee -a "$OUT/pkglog.txt"
      ls /usr/share/glvnd/egl_vendor.d /etc/glvnd/egl_vendor.d /usr/local/nvidia/share/glvnd/egl_vendor.d 2>&1 | tee -a "$OUT/pkglog.txt";;
    glxprobe) startx || continue
      for v in nvidia mesa; do echo "## __GLX_VENDOR_LIBRARY_NAME=$v"; LD_LIBRARY_PATH=$X/lib/mesa-client:$X/lib __GLX_VENDOR_LIBRARY_NAME=$v CAP=30 tmo $P/trephine info --glx-probe; echo "rc=$?"; done > "$OUT/glxprobe.txt" 2>&1
      log "glxprobe"; cat "$OUT/glxprobe.txt" | tee -a "$OUT/pkglog.txt";;
    gl) startx || continue; tmo $P/trephine info --gl > "$OUT/gl.txt" 2>&1; log "gl rc=$?"; cat "$OUT/gl.txt" | tee -a "$OUT/pkglog.txt";;
    render) glenv || continue
      for m in fvr iso; do
        s=$(date +%s.%N); tmo "${GLENV[@]}" $P/trephine render --case $CASE --size 1000x1000 --skull-mode $m --out "$OUT/render_$m.png" >> "$OUT/render.txt" 2>&1
        log "render $m rc=$? $(awk -v a=$s -v b=$(date +%s.%N) "BEGIN{printf \"%.1f\", b-a}") s (process, load and one frame)"
      done;;
    rigid) glenv || continue; CAP=${RIGIDCAP:-200} tmo "${GLENV[@]}" $P/trephine bench rigid --case $CASE --no-analytic --frames 5 --csv "$OUT/rigid.csv" > "$OUT/rigid.txt" 2>&1
      log "rigid rc=$?"; tail -4 "$OUT/rigid.txt" | tee -a "$OUT/pkglog.txt";;
    integrated) glenv || continue; ( cd /tmp && CAP=${INTCAP:-150} tmo "${GLENV[@]}" stdbuf -oL $P/trephine bench integrated --case $CASE --seconds ${INTSECONDS:-2} ) > "$OUT/integrated_app.txt" 2>&1
      log "integrated rc=$?"; grep "^# \|summary" "$OUT/integrated_app.txt" | tee -a "$OUT/pkglog.txt"
      [ -f /tmp/bench_integrated_frame.png ] && cp /tmp/bench_integrated_frame.png "$OUT/integrated_frame.png";;
    gui) # GUIPLATFORM=eglfs (default): Qt's eglfs on the EGL device with a pbuffer for a screen
      # (TREPHINE_EGL_SCREEN, viewer/core/gl_context.cpp), no X server; xcb: Xvfb, whose GLX
      # NVIDIA's client cannot use (GUIVENDOR=mesa: Qt's context in software)
      GP=${GUIPLATFORM:-eglfs}; W=${GUISIZE:-1920x1080}
      if [ "$GP" = eglfs ]; then
        eglfsenv $W
      else
        startx || continue
        GV=${GUIVENDOR:-nvidia}; GL_LP=""; [ "$GV" = mesa ] && GL_LP=$X/lib/mesa-client:$X/lib
        GENV=(env __GLX_VENDOR_LIBRARY_NAME=$GV LD_LIBRARY_PATH=$GL_LP)
      fi
      G=/tmp/guicase; rm -rf $G; cp -r $CASE $G
      tmo $P/trephine plan new --case $G --name "Right frontal" --entry -40,-45,62 --target -18,0,12 --out $G/plan.json > "$OUT/gui.txt" 2>&1 || log "plan new failed: $(tail -2 $OUT/gui.txt)"
      # 3 s a turn: drilling frames soon (too fast for the burr to cut through: the flap holds;
      # guibrain has the brain)
      tmo $P/trephine sim demo-trajectory --case $G --out /tmp/demo.csv --flap --touch --seconds 3 >> "$OUT/gui.txt" 2>&1
      log "gui on $GP at $W: ${GENV[*]}"
      s=$(date +%s.%N)
      # one run: frame times all along, a screenshot GUISHOT seconds in (by then the flap is up
      # and the brain pressed), then it quits
      CAP=${GUICAP:-90} tmo "${GENV[@]}" $P/trephine --case $G --simulate --script /tmp/demo.csv --print-frame-times --print-session-clock \
        --unfinished set-aside --screenshot "$OUT/gui_$GP.png" --screenshot-after ${GUISHOT:-60} > /tmp/gui_clock.txt 2>> "$OUT/gui.txt"
      log "gui rc=$? after $(awk -v a=$s -v b=$(date +%s.%N) "BEGIN{printf \"%.1f\", b-a}") s"
      grep -c "^frame" /tmp/gui_clock.txt | sed 's/^/frames printed: /' | tee -a "$OUT/pkglog.txt"
      grep "^frame" /tmp/gui_clock.txt | tail -2 | tee -a "$OUT/pkglog.txt"; cp /tmp/gui_clock.txt "$OUT/gui_clock.txt"
      grep "^session" /tmp/gui_clock.txt | tail -1 | tee -a "$OUT/pkglog.txt"
      grep -v "LLVMpipe\|XDG_RUNTIME" "$OUT/gui.txt" | tail -4 | tee -a "$OUT/pkglog.txt";;
    guibrain) # the GUI resuming an unfinished session at the brain (the case's session_unfinished/:
      # a demo craniotomy at the vertex, 20 s a turn, replayed to after the flap is lifted, made by
      # scripts/gpu/brain-session-case): frame times with the brain layer, and a screenshot
      [ -d $CASE/session_unfinished ] || { log "guibrain needs $CASE/session_unfinished (scripts/gpu/brain-session-case)"; continue; }
      eglfsenv ${GUISIZE:-1920x1080}
      G=/tmp/guibrain; rm -rf $G; cp -r $CASE $G
      s=$(date +%s.%N)
      CAP=${GUICAP:-90} tmo "${GENV[@]}" $P/trephine --case $G --unfinished resume --print-frame-times --print-session-clock \
        --screenshot "$OUT/guibrain.png" --screenshot-after ${GUISHOT:-60} > /tmp/guibrain_clock.txt 2> "$OUT/guibrain.txt"
      log "guibrain rc=$? after $(awk -v a=$s -v b=$(date +%s.%N) "BEGIN{printf \"%.1f\", b-a}") s"
      grep -c "^frame" /tmp/guibrain_clock.txt | sed 's/^/frames printed: /' | tee -a "$OUT/pkglog.txt"
      grep "^resumed" /tmp/guibrain_clock.txt | tee -a "$OUT/pkglog.txt"; grep "^frame" /tmp/guibrain_clock.txt | tail -2 | tee -a "$OUT/pkglog.txt"
      cp /tmp/guibrain_clock.txt "$OUT/guibrain_clock.txt";;
    *) log "unknown phase $ph";;
  esac
done
[ -n "$XPID" ] && kill $XPID 2>/dev/null
log "end"
[ "${PACK:-1}" = 1 ] && pack
