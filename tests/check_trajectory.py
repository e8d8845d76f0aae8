#!/usr/bin/env python3
"""Checks an H5MD trajectory jamdem wrote, and its XDMF sidecar (tests/test_trajectory.cpp).

usage: check_trajectory.py TRAJECTORY.h5 RUN.h5

The H5MD 1.1 structure (h5md version, author, creator; particles/all with box, position,
velocity, force and their step/time, the step/time of every element hard-linked to those of
position, growing steps, time = step * dt), jamdem's extensions (/frames, /contacts,
/observables/walls), the last frame equal to the run's /state and /contacts bit for bit, and
FILE.xdmf parsed as XML (XDMF 2, ParaView's XDMF Reader): every HDF DataItem names a dataset
of the trajectory with the stated dimensions and number type, every hyperslab selects inside
it, one spatial collection per frame at its time holding the grid "particles" (N polyvertices
0 .. N-1, the frame's positions and point data) and, when the frame has disk-disk contacts,
"contacts" (one line a contact, its points the rows of i and j by /particles/all/id, the
frame's fn, ft, ut, sliding as cell data); /xdmf/pairs holds the rows of every contact. Prints "trajectory ok: ..." and exits 0, or names each failure and exits 1.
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
    undescribed = []
    t.visititems(lambda name, o: undescribed.append(name)
                 if isinstance(o, h5py.Dataset) and not {"unit", "description"} <= set(o.attrs) else None)
    check(not undescribed, f"datasets without a unit or a description: {undescribed}")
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


def hyperslab(item, t, h5name):
    """The selection (start, stride, count) of a HyperSlab DataItem and its target dataset."""
    sel, target = item.findall("DataItem")
    ds = check_hdf_item(target, t, h5name)
    s = np.array([int(x) for x in sel.text.split()]).reshape(dims(sel))
    check(s.shape == (3, len(dims(target))), f"hyperslab of {target.text.strip()}: selection of shape {s.shape}")
    start, stride, count = s
    if ds is not None:
        check(bool(np.all(start >= 0) and np.all(stride >= 1) and np.all(start + stride * (count - 1) < ds.shape)),
              f"hyperslab outside {ds.name}: start {start}, stride {stride}, count {count}")
    check(int(np.prod(count)) == int(np.prod(dims(item))), f"hyperslab of {target.text.strip()}: size disagrees")
    return start, stride, count, ds, (sel, target)


def values(item, t, h5name, nested):
    """What a DataItem holds, read from the file as a reader would (None if it names nothing)."""
    if not check(item is not None, "an element without its DataItem"):
        return None
    if item.get("ItemType") == "HyperSlab":
        start, stride, count, ds, inner = hyperslab(item, t, h5name)
        nested.update(id(x) for x in inner)
        if ds is None:
            return None
        sl = tuple(slice(a, a + b * (c - 1) + 1, b) for a, b, c in zip(start, stride, count))
        return ds[sl].reshape(dims(item))
    check(item.get("Format") == "HDF", f"DataItem of format {item.get('Format')}")
    ds = check_hdf_item(item, t, h5name)
    return None if ds is None else ds[()]


def same(got, want, what):
    return check(got is not None and got.shape == want.shape and np.array_equal(got, want), what)


def check_xdmf(path, t, F, N, times):
    """FILE.xdmf against the file: every DataItem names a dataset of it with its dimensions and
    type, every hyperslab selects inside it, and what each grid reads is the frame's data."""
    h5name = os.path.basename(t.filename)
    with open(path) as f:
        first = f.readline()
    check(first == "<!-- written by jamdem trajectory -->\n", f"XDMF first line: {first!r}")
    root = ET.parse(path).getroot()
    check(root.tag == "Xdmf" and root.get("Version") == "2.0", "not an XDMF 2 document (ParaView's XDMF Reader)")
    series = {g.get("Name"): g for g in root.findall("Domain/Grid")}
    for name, g in series.items():
        check(g.get("GridType") == "Collection" and g.get("CollectionType") == "Temporal",
              f"{name} is not a temporal collection")
    allp, ct = t["particles/all"], t["contacts"]
    ids = allp["id"][()]
    check(bool(np.all(np.diff(ids) > 0)), "particles/all/id is not ascending")
    check(t["xdmf/vertices"].dtype == np.int64 and np.array_equal(t["xdmf/vertices"][()], np.arange(N)),
          "/xdmf/vertices is not the int64 rows 0 .. N-1")
    for name in ("xdmf/vertices", "xdmf/pairs"):
        check("unit" in t[name].attrs and "description" in t[name].attrs, f"/{name} has no unit or description")
    start, count = ct["start"][()], ct["count"][()]
    ci, cj = ct["i"][()], ct["j"][()]
    pairs = t["xdmf/pairs"][()]
    check(pairs.shape == (ci.shape[0], 2) and pairs.dtype == np.int64, f"/xdmf/pairs has shape {pairs.shape}")
    if pairs.shape == (ci.shape[0], 2):
        # every contact row's point rows: those of its ids, a wall's j that of i
        rows_i = np.searchsorted(ids, ci)
        rows_j = np.where(cj >= 0, np.searchsorted(ids, np.maximum(cj, 0)), rows_i)
        same(pairs[:, 0], rows_i, "/xdmf/pairs[:, 0] are not the rows of /contacts/i")
        same(pairs[:, 1], rows_j, "/xdmf/pairs[:, 1] are not the rows of /contacts/j (a wall's: i's)")
    items = 0
    nested = set()  # the data items inside a hyperslab, checked with it
    point_data = {"vx": ("velocity", 0), "vy": ("velocity", 1), "fx": ("force", 0), "fy": ("force", 1),
                  "theta": ("angle", None), "omega": ("angular_velocity", None), "torque": ("torque", None),
                  "rattler": ("rattler", None)}
    pair_counts = []
    for k in range(F):
        a, c = int(start[k]), int(count[k])
        P = int(np.sum(cj[a:a + c] >= 0))
        check(bool(np.all(cj[a:a + P] >= 0)), f"frame {k}: the disk-disk contacts are not the frame's first rows")
        pair_counts.append(P)
    with_pairs = [k for k in range(F) if pair_counts[k] > 0]
    check(set(series) == ({"particles", "contacts"} if with_pairs else {"particles"} if F else set()),
          f"collections {sorted(series)} (frames with disk-disk contacts: {len(with_pairs)})")
    frames = [("particles", k, g) for k, g in enumerate(series["particles"].findall("Grid"))] if "particles" in series else []
    check(len(frames) == F, f"{len(frames)} particle grids for {F} frames")
    if "contacts" in series:
        grids = series["contacts"].findall("Grid")
        check(len(grids) == len(with_pairs), f"{len(grids)} contact grids for {len(with_pairs)} frames with contacts")
        frames += [("contacts", k, g) for k, g in zip(with_pairs, grids)]
    for name, k, grid in frames:
        where = f"frame {k}"
        check(grid.get("Name") == f"{name}_{k}", f"{where}: grid {grid.get('Name')}, not {name}_{k}")
        check(grid.find("Time") is not None and float(grid.find("Time").get("Value")) == times[k], f"{where}: time")
        a, P = int(start[k]), pair_counts[k]
        position = allp["position/value"][k]
        check(grid.get("GridType") == "Uniform", f"{where}: grid {name} is not uniform")
        geo = grid.find("Geometry")
        check(geo.get("GeometryType") == "XY", f"{where}: {name}'s geometry is not XY")
        same(values(geo.find("DataItem"), t, h5name, nested), position, f"{where}: {name}'s points are not position[{k}]")
        top = grid.find("Topology")
        conn = values(top.find("DataItem"), t, h5name, nested)
        attrs = {x.get("Name"): x for x in grid.findall("Attribute")}
        if name == "particles":
            check(top.get("TopologyType") == "Polyvertex" and top.get("NumberOfElements") == str(N)
                  and top.get("NodesPerElement") == "1", f"{where}: topology is not {N} polyvertices")
            same(conn, np.arange(N), f"{where}: the polyvertices are not the points 0 .. N-1")
            check({"id", "species", "diameter", "vx", "vy", "fx", "fy", "theta", "omega", "torque", "rattler"}
                  <= set(attrs), f"{where}: point attributes {sorted(attrs)}")
            want = {n: (allp[e + "/value"][k] if comp is None else allp[e + "/value"][k, :, comp])
                    for n, (e, comp) in point_data.items()}
            want.update({n: allp[n][()] for n in ("id", "species", "diameter")})
            center = "Node"
        else:
            check(top.get("TopologyType") == "Polyline" and top.get("NumberOfElements") == str(P)
                  and top.get("NodesPerElement") == "2", f"{where}: topology is not {P} two-point polylines")
            if check(conn is not None and conn.shape == (P, 2) and bool(np.all((conn >= 0) & (conn < N))),
                     f"{where}: the lines' point rows are not P x 2 rows of 0 .. N-1"):
                same(ids[conn[:, 0]], ci[a:a + P], f"{where}: the lines' first points are not the disks i")
                same(ids[conn[:, 1]], cj[a:a + P], f"{where}: the lines' second points are not the disks j")
            check({"i", "j", "fn", "ft", "ut", "sliding"} <= set(attrs), f"{where}: cell attributes {sorted(attrs)}")
            want = {n: ct[n][a:a + P] for n in ("i", "j", "fn", "ft", "ut", "sliding")}
            center = "Cell"
        for n, at in attrs.items():
            check(at.get("Center") == center and at.get("AttributeType") == "Scalar",
                  f"{where}: {name}'s {n} is not a {center} scalar")
            if check(n in want, f"{where}: {name} has an unknown attribute {n}"):
                same(values(at.find("DataItem"), t, h5name, nested), want[n], f"{where}: {name}'s {n} differs")
        items += sum(1 for item in grid.iter("DataItem") if id(item) not in nested)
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
