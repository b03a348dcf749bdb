#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-2.0-or-later
"""The layering check (run by scripts/test through ctest, test `layering`).

Layers depend one way: simulation <- viewer <- planning / stylefx <- app <- bench. It fails, naming
the file, the line and the rule, when
  - a core (simulation/, viewer/tetray/, stylefx/core/, app/session/) includes Qt, VTK or ITK, or
    a project header outside the cores (a core builds with std, GLM and CUDA only, on the GPU
    machine too);
  - app/training/ (metrics, scores, the HTML report, the history: Qt-free, VTK-free) includes Qt,
    VTK or ITK, or a project header other than the cores' and its own;
  - a layer includes one above it, or a sibling (planning and stylefx know nothing of each other);
  - app/ includes bench/ (benchmarks register their verbs from bench/).
Tests and fuzz targets sit above everything and are not checked.

  scripts/check_layers.py [--root DIR]     exit 0: clean; 1: violations (listed); 2: usage
  scripts/check_layers.py --self-test      plants each kind of violation in a scratch tree and
                                           checks that every one is caught (and a clean tree passes)
"""
import argparse
import os
import re
import sys

CORES = ("simulation/", "viewer/tetray/", "stylefx/core/", "app/session/")
QT_FREE = CORES + ("app/training/",)  # no Qt, VTK or ITK (app/training/ may use other libraries)
# folder prefix -> the project folders it may include (longest prefix wins)
ALLOWED = {
    "simulation/": ("simulation/",),
    "resources/": ("resources/",),
    "viewer/tetray/": ("simulation/", "viewer/tetray/"),
    "viewer/": ("simulation/", "resources/", "viewer/"),
    "planning/": ("simulation/", "resources/", "viewer/", "planning/"),
    "stylefx/core/": ("simulation/", "viewer/tetray/", "stylefx/core/"),
    "stylefx/": ("simulation/", "resources/", "viewer/", "stylefx/"),
    "app/session/": CORES,
    "app/training/": CORES + ("app/training/",),
    "app/": ("simulation/", "resources/", "viewer/", "planning/", "stylefx/", "app/"),
    "bench/": ("simulation/", "resources/", "viewer/", "planning/", "stylefx/", "app/", "bench/"),
}
PROJECT = ("simulation/", "resources/", "viewer/", "planning/", "stylefx/", "app/", "bench/", "tests/", "fuzz/")
# Third-party headers a core must not see: Qt (QtCore/…, QWidget, …), VTK (vtk*.h), ITK (itk*.h).
FORBIDDEN_IN_CORE = re.compile(r"^(Qt[A-Za-z]*/|Q[A-Z][A-Za-z]+(\.h)?$|vtk[A-Za-z0-9_]*\.h|itk[A-Za-z0-9_]*\.h|ITK)")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
SOURCES = (".h", ".hpp", ".cpp", ".cc", ".cu", ".cuh")


def layer_of(path):
    best = None
    for prefix in ALLOWED:
        if path.startswith(prefix) and (best is None or len(prefix) > len(best)):
            best = prefix
    return best


def check_file(root, rel):
    problems = []
    layer = layer_of(rel)
    if layer is None:
        return problems
    core = rel.startswith(CORES)
    with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as f:
        for n, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            header = m.group(2)
            if header.startswith(PROJECT):
                if not header.startswith(ALLOWED[layer]):
                    why = "app/ includes bench/" if layer == "app/" and header.startswith("bench/") else (
                        f"the core {layer} includes {header.split('/')[0]}/ (cores include only cores)" if core
                        else f"{layer} includes a layer above it or beside it")
                    problems.append(f"{rel}:{n}: {why}: {header}")
            elif rel.startswith(QT_FREE) and FORBIDDEN_IN_CORE.match(header):
                what = "the core" if core else "the Qt-free layer"
                problems.append(f"{rel}:{n}: {what} {layer} includes a Qt, VTK or ITK header: {header}")
    return problems


def scan(root):
    problems, files = [], 0
    for top in ("simulation", "resources", "viewer", "planning", "stylefx", "app", "bench"):
        for d, _, names in os.walk(os.path.join(root, top)):
            for name in sorted(names):
                if name.endswith(SOURCES):
                    rel = os.path.relpath(os.path.join(d, name), root).replace(os.sep, "/")
                    files += 1
                    problems += check_file(root, rel)
    return problems, files


def self_test():
    import tempfile
    clean = {
        "simulation/a.h": '#include <vector>\n#include <glm/glm.hpp>\n#include "simulation/b.h"\n',
        "viewer/tetray/t.cu": '#include "simulation/a.h"\n#include "viewer/tetray/t.h"\n',
        "viewer/core/v.cpp": '#include <vtkActor.h>\n#include "viewer/tetray/t.h"\n#include "resources/r.h"\n',
        "app/session/s.cpp": '#include "app/session/s.h"\n#include "stylefx/core/st.h"\n',
        "app/m.cpp": '#include <QWidget>\n#include "app/session/s.h"\n#include "planning/p.h"\n',
        "bench/x.cpp": '#include "app/simulation.h"\n#include "bench/y.h"\n',
    }
    planted = {
        "simulation/up.cpp": '#include "viewer/core/scenes.h"\n',           # a layer includes one above
        "simulation/qt.cpp": "#include <QtCore/QString>\n",                  # Qt in a core
        "viewer/tetray/vtk.h": "#include <vtkSmartPointer.h>\n",            # VTK in a core
        "app/session/itk.cpp": "#include <itkImage.h>\n",                   # ITK in a core
        "app/session/planning.cpp": '#include "planning/case/patient_case.h"\n',  # a core includes a non-core
        "planning/side.cpp": '#include "stylefx/io/library_io.h"\n',        # a sibling
        "app/b.cpp": '#include "bench/integrated_core.h"\n',                 # app includes bench
        "app/training/q.cpp": "#include <QWidget>\n",                        # Qt in the Qt-free training layer
    }
    ok = True
    with tempfile.TemporaryDirectory() as d:
        for rel, text in clean.items():
            os.makedirs(os.path.dirname(os.path.join(d, rel)), exist_ok=True)
            with open(os.path.join(d, rel), "w") as f:
                f.write(text)
        problems, _ = scan(d)
        if problems:
            print("self-test: a clean tree was refused:", *problems, sep="\n  ")
            ok = False
        for rel, text in planted.items():
            path = os.path.join(d, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w") as f:
                f.write(text)
            problems, _ = scan(d)
            os.remove(path)
            if not any(p.startswith(rel + ":1:") for p in problems):
                print(f"self-test: not caught: {rel}: {text.strip()}")
                ok = False
            else:
                print(f"self-test: caught {[p for p in problems if p.startswith(rel)][0]}")
    print("self-test:", "passed" if ok else "FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    root = os.path.abspath(a.root)
    problems, files = scan(root)
    if files == 0:
        print(f"layering: no sources under {root}", file=sys.stderr)
        return 2
    for p in problems:
        print(p)
    print(f"layering: {files} files, {len(problems)} violation(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
