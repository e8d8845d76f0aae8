#!/usr/bin/env python3
"""Checks an H5MD trajectory jamdem wrote, and its XDMF sidecar (tests/test_trajectory.cpp).

usage: check_trajectory.py TRAJECTORY.h5 RUN.h5

The H5MD 1.1 structure (h5md version, author, creator; particles/all with box, position,
velocity, force and their step/time, the step/time of every element hard-linked to those of
position, growing steps, time = step * dt), jamdem's extensions (/frames, /contacts,
/observables/walls), the last frame equal to the run's /state and /contacts bit for bit, and
FILE.xdmf parsed as XML: every HDF DataItem names a dataset of the trajectory with the stated
dimensions and number type, every hyperslab selects inside it, one grid per frame at its
time. Prints "trajectory ok: ..." and exits 0, or names each failure and exits 1.
"""
import os
import sys
import tomllib
import xml.etree.ElementTree as ET

import h5py
import numpy as np

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def text(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.shape == ():
        return text(v[()])
    return str(v)


def same_object(a, b):
    """Whether two h5py objects are one HDF5 object (a hard link)."""
    try:
        return h5py.h5o.get_info(a.id).addr == h5py.h5o.get_info(b.id).addr
    except AttributeError:  # HDF5 >= 1.12 names objects by token
        return h5py.h5o.get_info(a.id).token == h5py.h5o.get_info(b.id).token


def check_h5md(t, run):
    h = t["h5md"]
    check(list(h.attrs["version"]) == [1, 1], "h5md/version is not [1, 1]")
    check("name" in h["author"].attrs and text(h["author"].attrs["name"]) != "", "h5md/author has no name")
    check(text(h["creator"].attrs["name"]) == "jamdem", "h5md/creator name is not jamdem")
    check(text(h["creator"].attrs["version"]) != "", "h5md/creator has no version")
    allp = t["particles/all"]
    box = allp["box"]
    check(int(box.attrs["dimension"]) == 2, "box dimension is not 2")
    check([text(b) for b in box.attrs["boundary"]] == ["none", "none"], "box boundary is not [none, none]")
    pos = allp["position"]
    step, time, value = pos["step"], pos["time"], pos["value"]
    F = step.shape[0]
    N = value.shape[1]
    check(step.dtype.kind == "i" and time.dtype.kind == "f", "position step is not integer or time not float")
    check(step.shape == (F,) and time.shape == (F,) and value.shape == (F, N, 2), "position shapes disagree")
    steps = step[()]
    check(bool(np.all(np.diff(steps) >= 0)), "position/step does not grow")
    scene = tomllib.loads(text(t["parameters/scene"][()]))
    dt = scene["run"]["dt"]
    check(np.allclose(time[()], steps * dt, rtol=1e-15, atol=0), "time is not step * dt")
    elements = {"box/edges": (2,), "velocity": (N, 2), "force": (N, 2), "angle": (N,), "angular_velocity": (N,),
                "torque": (N,), "rattler": (N,)}
    for name, shape in elements.items():
        e = allp[name]
        check(e["value"].shape == (F,) + shape, f"{name}/value has shape {e['value'].shape}")
        for k in ("step", "time"):
            check(same_object(e[k], pos[k]), f"{name}/{k} is not a hard link to position/{k}")
    for group in ("observables/walls", "frames", "contacts"):
        for k in ("step", "time"):
            check(same_object(t[group][k], pos[k]), f"{group}/{k} is not a hard link to position/{k}")
    for name in ("id", "species", "diameter"):
        check(allp[name].shape == (N,), f"{name} has shape {allp[name].shape}")
    walls = t["observables/walls/value"][()]
    edges = allp["box/edges/value"][()]
    check(np.array_equal(edges[:, 0], walls[:, 1] - walls[:, 0]) and np.array_equal(edges[:, 1], walls[:, 3] - walls[:, 2]),
          "box edges are not the walls' distances")
    fr = t["frames"]
    reasons = [text(r) for r in fr["reason"][()]]
    check(len(reasons) == F and reasons[0] == "start" and "end" in reasons[-1].split(","),
          f"frames/reason: {reasons[:3]} ... {reasons[-1:]}")
    check(fr["state_step"].shape == (F,) and fr["state_hash"].shape == (F,), "frames arrays are not one per frame")
    ct = t["contacts"]
    start, count = ct["start"][()], ct["count"][()]
    check(start.shape == (F,) and count.shape == (F,), "contacts start/count are not one per frame")
    check(bool(np.all(start[1:] == start[:-1] + count[:-1])) and start[0] == 0, "contacts start/count do not tile")
    M = int(start[-1] + count[-1])
    for k in ("i", "j", "fn", "ft", "ut", "sliding"):
        check(ct[k].shape == (M,), f"contacts/{k} has {ct[k].shape[0]} rows, not {M}")
    check(text(t["parameters"].attrs["status"]) == "complete", "parameters status is not complete")

    # the last frame is the run's final state, bit for bit
    st = run["state"]
    last = {"x": value[-1, :, 0], "y": value[-1, :, 1], "vx": allp["velocity/value"][-1, :, 0],
            "vy": allp["velocity/value"][-1, :, 1], "fx": allp["force/value"][-1, :, 0],
            "fy": allp["force/value"][-1, :, 1], "theta": allp["angle/value"][-1], "omega": allp["angular_velocity/value"][-1],
            "torque": allp["torque/value"][-1], "rattler": allp["rattler/value"][-1], "diameter": allp["diameter"][()],
            "id": allp["id"][()], "box": walls[-1]}
    for k, v in last.items():
        check(np.array_equal(np.asarray(v), st[k][()]), f"last frame's {k} differs from the run's /state/{k}")
    check(text(fr["state_hash"][-1]) == text(st.attrs["state_hash"]), "last frame's state hash is not the run's")
    a, b = int(start[-1]), int(start[-1] + count[-1])
    for k in ("i", "j", "fn", "ft", "ut", "sliding"):
        check(np.array_equal(ct[k][a:b], run["contacts"][k][()]), f"last frame's contacts/{k} differ from /contacts/{k}")
    return F, N, time[()]


TYPES = {("Float", "8"): "f8", ("Float", "4"): "f4", ("Int", "8"): "i8", ("Int", "4"): "i4", ("UInt", "4"): "u4",
         ("UInt", "8"): "u8"}


def dims(item):
    return tuple(int(x) for x in item.get("Dimensions").split())


def check_hdf_item(item, t, h5name):
    file, _, path = item.text.strip().partition(":")
    check(file == h5name, f"DataItem names file {file}, not {h5name}")
    if not check(path in t and isinstance(t[path], h5py.Dataset), f"DataItem {path}: no such dataset"):
        return None
    ds = t[path]
    check(dims(item) == ds.shape, f"DataItem {path}: Dimensions {dims(item)}, dataset {ds.shape}")
    want = TYPES.get((item.get("NumberType", "Float"), item.get("Precision", "4")))
    check(want is not None and np.dtype(want) == ds.dtype.newbyteorder("="),
          f"DataItem {path}: {item.get('NumberType')} {item.get('Precision')} for a {ds.dtype} dataset")
    return ds


def check_xdmf(path, t, F, N, times):
    h5name = os.path.basename(t.filename)
    with open(path) as f:
        first = f.readline()
    check(first == "<!-- written by jamdem trajectory -->\n", f"XDMF first line: {first!r}")
    root = ET.parse(path).getroot()
    check(root.tag == "Xdmf" and root.get("Version") == "3.0", "not an XDMF 3 document")
    series = root.find("Domain/Grid")
    check(series is not None and series.get("GridType") == "Collection" and series.get("CollectionType") == "Temporal",
          "no temporal collection")
    grids = series.findall("Grid")
    check(len(grids) == F, f"{len(grids)} grids for {F} frames")
    items = 0
    nested = set()  # the data items inside a hyperslab, checked with it
    for k, g in enumerate(grids):
        check(float(g.find("Time").get("Value")) == times[k], f"grid {k}: time {g.find('Time').get('Value')}")
        top = g.find("Topology")
        check(top.get("TopologyType") == "Polyvertex" and int(top.get("NumberOfElements")) == N,
              f"grid {k}: topology is not {N} polyvertices")
        check(g.find("Geometry").get("GeometryType") == "XY", f"grid {k}: geometry is not XY")
        names = {a.get("Name") for a in g.findall("Attribute")}
        check({"diameter", "vx", "vy", "fx", "fy", "omega", "id", "species"} <= names, f"grid {k}: attributes {names}")
        for item in g.iter("DataItem"):
            if item.get("ItemType") == "HyperSlab":
                sel, target = item.findall("DataItem")
                nested.update((id(sel), id(target)))
                ds = check_hdf_item(target, t, h5name)
                s = np.array([int(x) for x in sel.text.split()]).reshape(dims(sel))
                start, stride, count = s
                if ds is not None:
                    check(bool(np.all(start + stride * (count - 1) < ds.shape)), f"grid {k}: hyperslab outside {ds.name}")
                check(start[0] == k and count[0] == 1, f"grid {k}: hyperslab selects frame {start[0]}")
                check(int(np.prod(count)) == int(np.prod(dims(item))), f"grid {k}: hyperslab size disagrees")
                items += 1
            elif item.get("Format") == "HDF" and id(item) not in nested:
                check_hdf_item(item, t, h5name)
                items += 1
    return items


def main():
    traj, run = sys.argv[1], sys.argv[2]
    with open(traj, "rb") as f:
        check(f.read(18) == b"jamdem trajectory\n", "no jamdem seal at the start of the trajectory file")
    with h5py.File(traj, "r") as t, h5py.File(run, "r") as r:
        F, N, times = check_h5md(t, r)
        items = check_xdmf(traj + ".xdmf", t, F, N, times)
    for f in failures:
        print("FAIL:", f)
    if failures:
        return 1
    print(f"trajectory ok: {F} frames of {N} disks, {items} XDMF data items checked")
    return 0


if __name__ == "__main__":
    sys.exit(main())
