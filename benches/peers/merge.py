"""Merges the per-tool JSON of one run_all.sh run into OUT/peers.json (with ratios against the
baselines measured in the same run) and prints the results as Markdown tables.

usage: python merge.py OUT INSTALL_STATUS_JSON
"""
import json
import os
import platform
import sys
import time


def load(out, name):
    p = os.path.join(out, name)
    if not os.path.exists(p):
        return {"error": f"{name} missing (its step failed; see run_all.sh output)"}
    with open(p) as f:
        return json.load(f)


def ratio(a, b):
    return a / b if a is not None and b else None


def fmt(x, nd=3):
    if x is None:
        return "–"
    if isinstance(x, float):
        if x != 0 and (abs(x) < 1e-2 or abs(x) >= 1e7):
            return f"{x:.2e}"
        return f"{x:.{nd}f}"
    return f"{x:,}" if isinstance(x, int) else str(x)


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(cpu=cpu, cores=os.cpu_count(), load_avg_at_merge=list(os.getloadavg()),
                platform=platform.platform(), python=platform.python_version(),
                note="2 cores shared with other agents; Rust side built with the cargo dev profile "
                     "(faceflow-nodes opt-level 2, faer/nalgebra opt-level 3), not --release")


def iso_section(out, md):
    ours, peers = load(out, "iso_ours.json"), load(out, "iso_peers.json")
    rows = []
    if "cases" not in ours:
        return dict(ours=ours, peers=peers)
    tools = [t for t in peers.get("tools", []) if "cases" in t]
    md.append("### Iso-surface (CT head 256×256×113, median of 3)\n")
    md.append("\"ours / tool\" is faceflow's default (marching cubes, all cores) over that row.\n")
    md.append("| iso (HU) | tool | threads | time (s) | ours / tool | triangles | vertices | area (mm²) |")
    md.append("|---|---|---|---|---|---|---|---|")
    isos = sorted({c["iso_hu"] for c in ours["cases"]}, reverse=True)
    for iso in isos:
        mine = [c for c in ours["cases"] if c["iso_hu"] == iso]
        # Ratios are of the default method on all cores (the node as shipped).
        oc = next((c for c in mine if c.get("default") and c.get("threads", 1) > 1), mine[0])
        row = dict(iso_hu=iso, ours=mine, peers=[])
        for c in mine:
            r = ratio(oc["median_s"], c["median_s"])
            md.append(f"| {iso:g} | faceflow ({c['method'].split(' (')[0]}) | {c.get('threads', 1)} | "
                      f"{fmt(c['median_s'])} | {fmt(r, 2)} | "
                      f"{fmt(c['n_triangles'])} | {fmt(c['n_vertices'])} | {fmt(c['area_mm2'], 0)} |")
        for t in tools:
            pc = next(c for c in t["cases"] if c["iso_hu"] == iso)
            r = ratio(oc["median_s"], pc["median_s"])
            row["peers"].append(dict(tool=t["tool"], threads=t.get("threads"), **pc, time_ratio_ours_over_peer=r,
                                     triangle_ratio_ours_over_peer=ratio(oc["n_triangles"], pc["n_triangles"]),
                                     area_ratio_ours_over_peer=ratio(oc["area_mm2"], pc["area_mm2"])))
            md.append(f"| {iso:g} | {t['tool']} | {t.get('threads')} | {fmt(pc['median_s'])} | {fmt(r, 2)} | "
                      f"{fmt(pc['n_triangles'])} | {fmt(pc['n_vertices'])} | {fmt(pc['area_mm2'], 0)} |")
        rows.append(row)
    errors = [t for t in peers.get("tools", []) if "error" in t]
    md.append("")
    return dict(volume=ours.get("volume"), dims=ours.get("dims"), spacing_mm=ours.get("spacing_mm"),
                ours_build=ours.get("build"), rows=rows, peer_errors=errors)


def decimate_section(out, md):
    cases, peers, dist = load(out, "decimate_cases.json"), load(out, "decimate_peers.json"), \
        load(out, "decimate_distances.json")
    if "cases" not in cases:
        return dict(cases=cases, peers=peers, distances=dist)
    dist_rows = dist.get("rows", [])
    md.append("### Decimation (same input, same target vertex count; median of 3)\n")
    md.append(f"Distances: {dist.get('method', 'missing')}.\n")
    md.append("| case | tool | time (s) | ours / tool | vertices | triangles | Hausdorff (mm) | RMS (mm) | "
              "area ratio | manifold |")
    md.append("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for c in cases["cases"]:
        name = c["case"]
        entries = [("ours", c["ours"]["tool"], c["ours"]["median_s"])]
        for p in peers.get("rows", []):
            if p["case"] == name and "error" not in p:
                entries.append((p["key"], p["tool"], p["median_s"]))
        row = dict(case=name, n_vertices_in=c["n_vertices_in"], n_triangles_in=c["n_triangles_in"],
                   target_vertex_count=c["target_vertex_count"], ours_setting=c["ours"]["setting"], tools=[])
        md.append(f"| {name} (input {fmt(c['n_vertices_in'])} v; ours: {c['ours']['setting']}) | | | | | | | | | |")
        for key, tool, t in entries:
            d = next((r for r in dist_rows if r["case"] == name and r["tool"] == key), {})
            r = ratio(c["ours"]["median_s"], t)
            d = {k: v for k, v in d.items() if k not in ("case", "tool")}
            row["tools"].append(dict(key=key, tool=tool, median_s=t, time_ratio_ours_over_tool=r, **d))
            md.append(f"| | {tool.split(' (')[0]} | {fmt(t)} | {fmt(r, 2)} | {fmt(d.get('n_vertices'))} | "
                      f"{fmt(d.get('n_triangles'))} | {fmt(d.get('hausdorff_mm'))} | "
                      f"{fmt(d.get('rms_input_to_decimated_mm'))} | {fmt(d.get('area_ratio'))} | "
                      f"{d.get('manifold', '–')} |")
        rows.append(row)
    md.append("")
    settings = {p["key"]: p.get("settings") for p in peers.get("rows", []) if "settings" in p}
    return dict(ours_build=cases.get("build"), distance_method=dist.get("method"), peer_settings=settings,
                rows=rows, peer_errors=[p for p in peers.get("rows", []) if "error" in p])


def fem_section(out, md):
    ours, peers = load(out, "fem_ours.json"), load(out, "fem_peers.json")
    if "rows" not in ours:
        return dict(ours=ours, peers=peers)
    md.append("### FEM: plane-strain Lamé cylinder (r 1→2 mm, inner u_r = 0.01 mm), median of 3\n")
    md.append("Error = max over nodes |u_r − (A r + B/r)| / u_i. Ours: one layer of P6 prisms, u_z = 0; "
              "skfem: 2D plane strain on the same polar grid.\n")
    md.append("| grid n_φ×n_r | ν | solver | DOFs (free) | nnz(K) | assembly (s) | factor+solve (s) | total (s) | "
              "max error | total: ours P6-disp / this |")
    md.append("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    peer_rows = peers.get("rows", [])
    for o in ours["rows"]:
        if o["formulation"] != "Displacement":
            continue
        key = (o["n_phi"], o["n_r"], o["nu"])
        mixed = next(r for r in ours["rows"] if (r["n_phi"], r["n_r"], r["nu"]) == key and r is not o)
        same = [p for p in peer_rows if (p["n_phi"], p["n_r"], p["nu"]) == key]
        entry = dict(n_phi=key[0], n_r=key[1], nu=key[2], ours_displacement=o, ours_mixed=mixed, skfem=[])
        for lbl, r in [("faceflow P6 displacement", o), ("faceflow P6 mixed u–p", mixed)]:
            fs = r["dirichlet_s"] + r["factorisation_s"] + r["solve_s"]
            md.append(f"| {key[0]}×{key[1]} | {key[2]} | {lbl} | {fmt(r['n_dofs'])} ({fmt(r['n_free_dofs'])}) | "
                      f"{fmt(r['nnz_k'])} | {fmt(r['assembly_s'])} | {fmt(fs)} | {fmt(r['total_s'])} | "
                      f"{fmt(r['max_rel_error_ur'])} | {fmt(ratio(o['total_s'], r['total_s']), 2)} |")
        for p in same:
            rr = ratio(o["total_s"], p["total_s"])
            entry["skfem"].append(dict(**p, total_ratio_ours_displacement_over_skfem=rr,
                                       total_ratio_ours_mixed_over_skfem=ratio(mixed["total_s"], p["total_s"])))
            md.append(f"| {key[0]}×{key[1]} | {key[2]} | skfem {p['element'].split(' ')[0]} | "
                      f"{fmt(p['n_dofs'])} ({fmt(p['n_free_dofs'])}) | {fmt(p['nnz_k'])} | {fmt(p['assembly_s'])} | "
                      f"{fmt(p['solve_s'])} | {fmt(p['total_s'])} | {fmt(p['max_rel_error_ur'])} | {fmt(rr, 2)} |")
        rows.append(entry)
    md.append("")
    big = [r for r in ours["rows"] if r["n_prisms"] >= 25000]
    if big:
        md.append("Our ~30,000-prism shell (300×50 grid, 30,000 P6 prisms):\n")
        md.append("| ν | formulation | DOFs | free DOFs | nnz(K) | nnz(K_ff) | assembly (s) | Dirichlet (s) | "
                  "factorisation (s) | solve (s) |")
        md.append("|---|---|---|---|---|---|---|---|---|---|")
        for r in big:
            md.append(f"| {r['nu']} | {r['formulation']} ({r['factorisation']}) | {fmt(r['n_dofs'])} | "
                      f"{fmt(r['n_free_dofs'])} | {fmt(r['nnz_k'])} | {fmt(r['nnz_k_ff'])} | {fmt(r['assembly_s'])} | "
                      f"{fmt(r['dirichlet_s'])} | {fmt(r['factorisation_s'])} | {fmt(r['solve_s'])} |")
        md.append("")
    return dict(problem=ours.get("problem"), ours_build=ours.get("build"), ours_threads=ours.get("threads"),
                skfem_version=peers.get("version"), skfem_error=peers.get("error"), rows=rows, shell_30k=big)


def goals_section(out, md, iso, dec):
    """The table of issue #17's goals, every figure from this run (bench-surgery and the peers)."""
    bs = load(out, "bench-surgery.json")
    if "cold" not in bs:
        return dict(error=bs.get("error"))
    w = bs["what_if"]
    top = sorted(w["executed"], key=lambda x: -x["secs"])
    secs = {x["node"]: x["secs"] for x in w["executed"]}
    sv = bs["solvers"]
    rows = []

    def row(what, measured, goal, met):
        rows.append(dict(what=what, measured=measured, goal=goal, met=met))
        md.append(f"| {what} | {measured} | {goal} | {'yes' if met else 'no'} |")

    md.append("### Goals of issue #17 (all from this run)\n")
    md.append("| what | measured | goal | met |")
    md.append("|---|---|---|---|")
    cold = bs["cold"]["wall_s"]
    row("surgery.ron cold, one engine", f"{fmt(cold, 2)} s", "< 10 s", cold < 10)
    row("what-if after a plan edit, one engine (watch)",
        f"{fmt(w['wall_s'], 2)} s ({fmt(w['ratio_vs_cold'], 3)} × cold; C¹ face {fmt(secs.get('predicted_face'), 2)} s, "
        f"PLY {fmt(secs.get('write_prediction'), 2)} s, slowest {top[0]['node']})", "< 0.5 s", w["wall_s"] < 0.5)
    npr = bs.get("new_process")
    if npr:
        slowest = max(npr["ran"], key=lambda x: x["secs"] or 0, default={"node": "?"})
        row("plan edit, then `faceflow run` in a new process (disk cache)",
            f"{fmt(npr['what_if_s'], 2)} s wall, {len(npr['ran'])} nodes ran (slowest {slowest['node']}); "
            f"that process's cold run {fmt(npr['cold_s'], 2)} s", "< 1 s", npr["what_if_s"] < 1)
    r = sv["mixed_condensed_over_displacement"]
    row("mixed condensed Cholesky / displacement Cholesky (assemble + factorise)", f"{fmt(r, 2)} ×", "≤ 1.5 ×", r <= 1.5)
    for case in iso.get("rows", []):
        ours = next((c for c in case["ours"] if c.get("default") and c.get("threads", 1) > 1), None)
        fe = next((p for p in case["peers"] if "FlyingEdges" in p["tool"]), None)
        if ours and fe:
            t = ours["median_s"] / fe["median_s"]
            row(f"IsoSurface cthead {case['iso_hu']:g} HU, all cores / vtkFlyingEdges3D",
                f"{fmt(t, 2)} × time, {fmt(ours['n_triangles'] / fe['n_triangles'], 4)} × triangles", "≤ 1 × time",
                t <= 1.0)
    for case in dec.get("rows", []):
        if case.get("case") != "phantom_face_10k":
            continue
        ours = next((t for t in case["tools"] if t["key"] == "ours"), None)
        vtk = next((t for t in case["tools"] if t["key"] == "vtk_decimatepro"), None)
        if ours and vtk and ours.get("median_s") and vtk.get("median_s"):
            t = ours["median_s"] / vtk["median_s"]
            a = ours.get("area_ratio")
            row("Decimate phantom face to 10k / vtkDecimatePro", f"{fmt(t, 2)} × time, area ratio {fmt(a, 3)}",
                "< 1 × time, area within 2 %", t < 1 and a is not None and abs(a - 1) <= 0.02)
    md.append("")
    return dict(rows=rows, bench_surgery=dict(cold_s=cold, what_if_s=w["wall_s"], solvers=sv))


def main():
    out, install = sys.argv[1], sys.argv[2]
    with open(install) as f:
        installed = json.load(f)
    md = []
    result = dict(generated_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), machine=machine(),
                  peers_installed=installed,
                  isosurface=iso_section(out, md), decimation=decimate_section(out, md), fem=fem_section(out, md))
    result["goals"] = goals_section(out, md, result["isosurface"], result["decimation"])
    with open(os.path.join(out, "peers.json"), "w") as f:
        json.dump(result, f, indent=2)
    text = "\n".join(md)
    with open(os.path.join(out, "peers.md"), "w") as f:
        f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
