#!/usr/bin/env python3
"""The driver's folders include only downward (ctest DriverLayers).

driver/README.md lists the folders from the bottom up as lines `N. `name/` ...`; a file in
a folder may include driver headers of its own folder and of the folders listed before it,
never of one after it. Also: every C++ and Python file of driver/ lies in a listed folder, a
header named *_internal.hpp is included only from its own folder, and kernels/ and
backends/ include nothing of driver/. Prints each violation with file and line; exit 1 if any.
"""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
readme = os.path.join(root, "driver", "README.md")
order = [m.group(1) for m in re.finditer(r"^\d+\. `([a-z]+)/`", open(readme).read(), re.M)]
if len(order) < 2:
    sys.exit(f"{readme}: no folder list (lines '1. `name/` ...') found")
rank = {name: k for k, name in enumerate(order)}
include = re.compile(r'^\s*#\s*include\s+"(driver|kernels|backends)/([^"]+)"')
bad = []

for top in ("kernels", "backends"):
    for dirpath, _, files in os.walk(os.path.join(root, top)):
        for f in files:
            path = os.path.join(dirpath, f)
            for n, line in enumerate(open(path, errors="replace"), 1):
                m = include.match(line)
                if m and m.group(1) == "driver":
                    bad.append(f"{os.path.relpath(path, root)}:{n}: {top}/ includes driver/{m.group(2)}")

driver = os.path.join(root, "driver")
data = {"scenes", "sweeps"}  # example inputs, no code
for dirpath, dirs, files in os.walk(driver):
    rel = os.path.relpath(dirpath, driver)
    folder = rel.split(os.sep)[0]
    if folder in data:
        continue
    for f in files:
        if not f.endswith((".cpp", ".hpp", ".py")):
            continue
        path = os.path.join(dirpath, f)
        where = os.path.relpath(path, root)
        if rel == "." or folder not in rank:
            bad.append(f"{where}: not in a folder listed in driver/README.md")
            continue
        for n, line in enumerate(open(path, errors="replace"), 1):
            m = include.match(line)
            if not m or m.group(1) != "driver":
                continue
            target = m.group(2).split("/")
            if len(target) < 2 or target[0] not in rank:
                bad.append(f"{where}:{n}: includes driver/{m.group(2)}, which is in no listed folder")
            elif rank[target[0]] > rank[folder]:
                bad.append(f"{where}:{n}: {folder}/ includes {target[0]}/ (after it in driver/README.md): "
                           f"driver/{m.group(2)}")
            elif target[-1].endswith("_internal.hpp") and target[0] != folder:
                bad.append(f"{where}:{n}: includes another folder's internal header driver/{m.group(2)}")

for b in bad:
    print(b)
print(f"driver layers {' < '.join(order)}: {len(bad)} violation(s)")
sys.exit(1 if bad else 0)
