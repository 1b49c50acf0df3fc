"""Iso-surface peers: scikit-image marching_cubes (Lewiner) and VTK vtkFlyingEdges3D /
vtkMarchingCubes on the same CT volume and iso values as nodes/examples/bench_iso.rs.

usage: python iso_peers.py OUT [VOLUME]   -> OUT/iso_peers.json
Median wall time of 3 runs per tool after one untimed warm-up run; the int16 -> float32
conversion skimage needs is done once, outside the timing. Areas are computed with one numpy routine for all VTK/skimage meshes.
"""
import json
import os
import statistics
import sys
import time

import numpy as np

REPEATS = 3
ISOS = [300.0, -300.0]


def load(path):
    import nibabel

    img = nibabel.load(path)
    data = np.asanyarray(img.dataobj)  # raw stored values (int16 HU; no scaling in this file)
    slope, inter = img.header.get_slope_inter()
    if slope not in (None, 1.0) or inter not in (None, 0.0):
        data = data * (slope or 1.0) + (inter or 0.0)
    return data, tuple(float(z) for z in img.header.get_zooms()[:3])


def area(verts, faces):
    v = np.asarray(verts, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def timed(fn):
    fn()  # untimed warm-up (all tools, ours included)
    times, out = [], None
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return times, out


def skimage_cases(vol, spacing):
    from skimage import measure
    import skimage

    vf = vol.astype(np.float32)
    rows = []
    for iso in ISOS:
        times, (verts, faces, _n, _v) = timed(lambda: measure.marching_cubes(vf, level=iso, spacing=spacing))
        rows.append(dict(iso_hu=iso, times_s=times, median_s=statistics.median(times), n_vertices=len(verts),
                         n_triangles=len(faces), area_mm2=area(verts, faces)))
    return dict(tool="scikit-image measure.marching_cubes (lewiner)", version=skimage.__version__, threads=1,
                cases=rows)


def vtk_cases(vol, spacing):
    import vtk
    from vtk.util import numpy_support

    nx, ny, nz = vol.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*spacing)
    arr = numpy_support.numpy_to_vtk(np.ascontiguousarray(vol.ravel(order="F")), deep=True,
                                     array_type=vtk.VTK_SHORT)
    img.GetPointData().SetScalars(arr)

    def poly_stats(poly):
        pts = numpy_support.vtk_to_numpy(poly.GetPoints().GetData())
        polys = numpy_support.vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
        return len(pts), len(polys), area(pts, polys)

    def run(make, iso):
        def go():
            f = make()
            f.SetInputData(img)
            f.SetValue(0, iso)
            f.ComputeNormalsOn()
            f.Update()
            return f.GetOutput()
        return go

    smp = vtk.vtkSMPTools()
    backend = smp.GetBackend()
    out = []
    configs = [("vtkFlyingEdges3D", vtk.vtkFlyingEdges3D, 0)]
    if backend != "Sequential":  # threaded build: also time it on one thread
        configs.append(("vtkFlyingEdges3D", vtk.vtkFlyingEdges3D, 1))
    configs.append(("vtkMarchingCubes", vtk.vtkMarchingCubes, 0))
    for name, make, threads in configs:
        smp.Initialize(threads)  # 0 = backend default
        n_threads = smp.GetEstimatedNumberOfThreads()
        rows = []
        for iso in ISOS:
            times, poly = timed(run(make, iso))
            nv, nt, a = poly_stats(poly)
            rows.append(dict(iso_hu=iso, times_s=times, median_s=statistics.median(times), n_vertices=nv,
                             n_triangles=nt, area_mm2=a))
        out.append(dict(tool=f"VTK {name}", version=vtk.vtkVersion.GetVTKVersion(), smp_backend=backend,
                        threads=n_threads if name == "vtkFlyingEdges3D" else 1, cases=rows))
    smp.Initialize(0)
    return out


def main():
    out_dir = sys.argv[1]
    path = sys.argv[2] if len(sys.argv) > 2 else "../shared/data/cthead/cthead_hu.nii.gz"
    os.makedirs(out_dir, exist_ok=True)
    vol, spacing = load(path)
    result = dict(volume=path, dims=list(vol.shape), spacing_mm=list(spacing), dtype=str(vol.dtype),
                  repeats=REPEATS, tools=[])
    for name, fn in [("skimage", skimage_cases), ("vtk", vtk_cases)]:
        try:
            r = fn(vol, spacing)
            result["tools"].extend(r if isinstance(r, list) else [r])
        except Exception as e:  # record a missing/broken peer instead of failing the whole run
            result["tools"].append(dict(tool=name, error=repr(e)))
    text = json.dumps(result, indent=2)
    with open(os.path.join(out_dir, "iso_peers.json"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
