"""Decimation peers: VTK vtkDecimatePro (Schroeder et al., the algorithm the thesis modified)
and fast-simplification (quadric edge collapse) on the SAME input meshes, to the SAME vertex
count as faceflow's result (read from OUT/decimate_cases.json written by
`bench_decimate OUT prepare`). Each output is written to OUT/decimate/<case>_<tool>.ply so that
`bench_decimate OUT measure` measures every tool's distances with one routine.

usage: python decimate_peers.py OUT   -> OUT/decimate_peers.json
"""
import json
import os
import statistics
import sys
import time

import numpy as np

REPEATS = 3
TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
         "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int32": "i4", "uint32": "u4",
         "float32": "f4", "float64": "f8"}


def read_ply(path):
    """Binary little-endian PLY with scalar vertex properties and one face list (triangles)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    assert "format binary_little_endian 1.0" in header, "only binary little endian PLY"
    elements, cur = [], None
    for line in header:
        w = line.split()
        if w and w[0] == "element":
            cur = [w[1], int(w[2]), []]
            elements.append(cur)
        elif w and w[0] == "property":
            cur[2].append(w[1:])
    off = end
    verts = faces = None
    for name, count, props in elements:
        if name == "vertex":
            dt = np.dtype([(p[-1], "<" + TYPES[p[0]]) for p in props])
            v = np.frombuffer(data, dtype=dt, count=count, offset=off)
            off += dt.itemsize * count
            verts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
        elif name == "face":
            (_, ct, it, _), = props
            dt = np.dtype([("n", "<" + TYPES[ct]), ("i", "<" + TYPES[it], (3,))])
            fa = np.frombuffer(data, dtype=dt, count=count, offset=off)
            assert (fa["n"] == 3).all(), "triangles only"
            off += dt.itemsize * count
            faces = fa["i"].astype(np.int64)
    return verts, faces


def write_ply(path, verts, faces):
    verts = np.asarray(verts, dtype="<f8")
    faces = np.asarray(faces, dtype=np.int64)
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(verts)}\n"
            "property double x\nproperty double y\nproperty double z\n"
            f"element face {len(faces)}\nproperty list uchar uint vertex_indices\nend_header\n").encode()
    fa = np.zeros(len(faces), dtype=np.dtype([("n", "u1"), ("i", "<u4", (3,))]))
    fa["n"], fa["i"] = 3, faces
    with open(path, "wb") as f:
        f.write(head + verts.tobytes() + fa.tobytes())


def used_vertices(faces):
    return int(len(np.unique(faces)))


def vtk_decimate_pro(verts, faces, reduction):
    import vtk
    from vtk.util import numpy_support

    pts = vtk.vtkPoints()
    pts.SetData(numpy_support.numpy_to_vtk(verts, deep=True))
    cells = vtk.vtkCellArray()
    conn = numpy_support.numpy_to_vtkIdTypeArray(faces.ravel().astype(np.int64), deep=True)
    offs = numpy_support.numpy_to_vtkIdTypeArray(np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64), deep=True)
    cells.SetData(offs, conn)
    poly = vtk.vtkPolyData()
    poly.SetPoints(pts)
    poly.SetPolys(cells)

    def go():
        d = vtk.vtkDecimatePro()
        d.SetInputData(poly)
        d.SetTargetReduction(reduction)
        d.PreserveTopologyOn()  # like ours: no splitting, no holes / non-manifold output
        d.SplittingOff()
        d.BoundaryVertexDeletionOn()  # ours removes boundary vertices too
        d.SetFeatureAngle(180.0)
        d.Update()
        return d.GetOutput()

    go()  # untimed warm-up (all tools, ours included)
    times, out = [], None
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = go()
        times.append(time.perf_counter() - t)
    v = numpy_support.vtk_to_numpy(out.GetPoints().GetData()).astype(np.float64)
    f = numpy_support.vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    return times, v, f, dict(tool="VTK vtkDecimatePro", version=vtk.vtkVersion.GetVTKVersion(),
                             settings="PreserveTopology on, Splitting off, BoundaryVertexDeletion on, "
                                      "FeatureAngle 180")


def fast_simpl(verts, faces, reduction):
    import fast_simplification
    from importlib.metadata import version

    fast_simplification.simplify(verts, faces.astype(np.int32), target_reduction=reduction)  # warm-up
    times, out = [], None
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = fast_simplification.simplify(verts, faces.astype(np.int32), target_reduction=reduction)
        times.append(time.perf_counter() - t)
    v, f = out
    return times, np.asarray(v, np.float64), np.asarray(f, np.int64), dict(
        tool="fast-simplification (quadric edge collapse)", version=version("fast-simplification"),
        settings="default aggressiveness 7")


def main():
    out_dir = sys.argv[1]
    cases = json.load(open(os.path.join(out_dir, "decimate_cases.json")))["cases"]
    rows = []
    for case in cases:
        name = case["case"]
        verts, faces = read_ply(os.path.join(out_dir, "decimate", f"{name}_input.ply"))
        n_in = used_vertices(faces)
        target = case["target_vertex_count"]
        reduction = 1.0 - target / n_in
        for key, fn in [("vtk_decimatepro", vtk_decimate_pro), ("fast_simplification", fast_simpl)]:
            try:
                times, v, f, info = fn(verts, faces, reduction)
                write_ply(os.path.join(out_dir, "decimate", f"{name}_{key}.ply"), v, f)
                rows.append(dict(case=name, key=key, **info, target_vertex_count=target,
                                 target_reduction=reduction, times_s=times, median_s=statistics.median(times),
                                 threads=1, n_vertices=used_vertices(f), n_triangles=len(f)))
            except Exception as e:
                rows.append(dict(case=name, key=key, error=repr(e)))
    text = json.dumps(dict(repeats=REPEATS, rows=rows), indent=2)
    with open(os.path.join(out_dir, "decimate_peers.json"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
