#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-2.0-or-later
# The chart in the README's brain section from this folder's integrated runs (figures copied by
# hand from the "whole brain" FEM-alone rows named beside each bar). Writes the SVG to argv[1].
import sys
groups = [("default brain, 47,895 tets", [("main 5804afa, H100", 6.48), ("this round, H100 (same call)", 10.51), ("this round, H200", 10.97)]),
          ("500k brain, 503,635 tets", [("main 5804afa, H100", 1.01), ("this round, H100 (same call)", 1.99), ("this round, H200", 2.17)])]
colours = ["#999", "#1f77b4", "#2ca02c"]
W, H, ml, mb, mt = 720, 380, 70, 70, 40
top = 12.0
y = lambda v: H - mb - v / top * (H - mb - mt)
s = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{W}' height='{H}' font-family='sans-serif' font-size='13'>",
     f"<rect width='100%' height='100%' fill='white'/>",
     f"<text x='{W/2}' y='22' text-anchor='middle' font-size='15'>Whole-brain FEM with tool contact, alone: x real time (2026-12-22)</text>"]
for v in range(0, int(top) + 1, 2):
    s.append(f"<line x1='{ml}' x2='{W-20}' y1='{y(v)}' y2='{y(v)}' stroke='#ddd'/><text x='{ml-8}' y='{y(v)+4}' text-anchor='end'>{v}</text>")
for v, label in ((10, "target 10x (default brain)"), (1, "real time")):
    s.append(f"<line x1='{ml}' x2='{W-20}' y1='{y(v)}' y2='{y(v)}' stroke='#c33' stroke-dasharray='5,4'/>"
             f"<text x='{W-24}' y='{y(v)-4}' text-anchor='end' fill='#c33'>{label}</text>")
gw = (W - ml - 40) / len(groups)
for g, (name, bars) in enumerate(groups):
    x0 = ml + 20 + g * gw
    bw = (gw - 60) / len(bars)
    for i, (label, v) in enumerate(bars):
        x = x0 + i * bw
        s.append(f"<rect x='{x}' y='{y(v)}' width='{bw-8}' height='{y(0)-y(v)}' fill='{colours[i]}'/>"
                 f"<text x='{x+(bw-8)/2}' y='{y(v)-5}' text-anchor='middle'>{v:.2f}x</text>")
    s.append(f"<text x='{x0+(gw-60)/2}' y='{H-mb+20}' text-anchor='middle'>{name}</text>")
for i, (label, _) in enumerate(groups[0][1]):
    s.append(f"<rect x='{ml+20+i*215}' y='{H-28}' width='12' height='12' fill='{colours[i]}'/><text x='{ml+38+i*215}' y='{H-18}'>{label}</text>")
s.append("</svg>")
open(sys.argv[1], "w").write("\n".join(s) + "\n")
