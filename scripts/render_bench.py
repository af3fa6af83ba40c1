#!/usr/bin/env python3
"""Renders the benchmark tables of README.md and bench/README.md from bench/results/*.json.

Each table sits between `<!-- bench:ID -->` and `<!-- /bench -->`; everything between the two
markers is generated: the table (every row names its result file) and, under it, the context
of each run used (date, machine, commit, command). Record runs with bench/run.sh.

    scripts/render_bench.py          rewrite the tables in place
    scripts/render_bench.py --check  exit 1 (and show a diff) when the docs differ from the results

Google Benchmark files: figures are min / median over the repetitions of a benchmark
(--benchmark_repetitions); "~" marks a median. Python 3 standard library only.
"""
import difflib
import json
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
DOCS = [ROOT / "README.md", ROOT / "bench" / "README.md", ROOT / "deploy" / "README.md"]
# Run settings Google Benchmark appends to a name (Iterations(), Repetitions(), MinTime()).
SUFFIX = re.compile(r"/(iterations|repeats|min_time):[\d.]+")
BLOCK = re.compile(r"(<!-- bench:([\w-]+) -->\n)(.*?)(<!-- /bench -->)", re.S)


def load(name):
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def fmt(x):
    if x is None:
        return "—"
    a = abs(x)
    return f"{x:.0f}" if a >= 100 else f"{x:.1f}" if a >= 10 else f"{x:.2f}" if a >= 1 else f"{x:.3g}"


class Runs:
    """Google Benchmark JSON files: per-repetition values by benchmark name (merged over files)."""

    def __init__(self, *names):
        self.reps, self.files = {}, {}
        for name in names:
            for b in (load(name) or {}).get("benchmarks", []):
                if b.get("run_type") == "iteration" and "error_occurred" not in b:
                    key = SUFFIX.sub("", b["run_name"])
                    self.reps.setdefault(key, []).append(b)
                    if name not in self.files.setdefault(key, []):
                        self.files[key].append(name)

    def values(self, bench, key):
        return [b[key] for b in self.reps.get(bench, []) if key in b]

    def min(self, bench, key="real_time"):
        v = self.values(bench, key)
        return min(v) if v else None

    def med(self, bench, key="real_time"):
        v = self.values(bench, key)
        return statistics.median(v) if v else None

    def min_med(self, bench, key="real_time"):
        return f"{fmt(self.min(bench, key))} / ~{fmt(self.med(bench, key))}"

    def has(self, bench):
        return bench in self.reps

    def source(self, bench):
        return ", ".join(f"`{f}`" for f in self.files.get(bench, []))


def context_line(name, ctx):
    date = ctx.get("date", "?")
    reps = ""
    if "benchmarks" in (load(name) or {}):
        n = sorted(set(map(len, Runs(name).reps.values())))
        reps = f", {n[0]}{'-' + str(n[-1]) if len(n) > 1 else ''} repetition(s)"
    note = f"; {ctx['note']}" if ctx.get("note") else ""
    load_avg = ctx.get("load_avg")
    if isinstance(load_avg, list):
        load_avg = " ".join(f"{x:.2f}" for x in load_avg)
    return (f"- `{name}.json`: {date}, {ctx.get('machine', ctx.get('host_name', '?'))}, commit "
            f"{ctx.get('commit', '?')}, load average {load_avg or '?'}{reps}{note}: "
            f"`{ctx.get('command', '?')}`")


def table(header, rows, sources):
    """Markdown table + the run context of every source file used."""
    used = [s for s in sources if load(s) is not None]
    if not rows:
        return "No saved results for this table (record them with bench/run.sh).\n"
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    out += ["", "Runs:"] + [context_line(s, load(s)["context"]) for s in used]
    return "\n".join(out) + "\n"


SCENARIOS = [("knight-dance", "knight", "core-knight"),
             ("armadillo-wave", "armadillo 43k", "core-armadillo-43k"),
             ("armadillo-173k-wave", "armadillo 173k", "core-armadillo-173k"),
             ("armadillo-692k-wave", "armadillo 692k", "core-armadillo-692k")]


def arap_iteration():
    rows, sources = [], []
    for scen, label, src in SCENARIOS:
        r = Runs(src)
        it = f"BM_ArapIteration/{scen}/threads:"
        if not r.has(it + "1"):
            continue
        sources.append(src)
        cells = [label, fmt(r.med(it + "1", "vertices"))]
        for t in "12":
            b = it + t
            cells.append(f"{r.min_med(b)} ({fmt(r.med(b, 'local_ms'))} / {fmt(r.med(b, 'rhs_ms'))}"
                         f" / {fmt(r.med(b, 'solve_ms'))})")
        p = f"BM_ArapPrecompute/{scen}"
        cells.append(f"{r.min_med(p)} ({fmt(r.med(p, 'model_ms'))} + {fmt(r.med(p, 'factorize_ms'))})"
                     if r.has(p) else "—")
        cells.append(fmt(r.med(it + "1", "bytes_per_vertex")))
        cells.append(f"`{src}`")
        rows.append(cells)
    return table(["mesh", "vertices", "iteration ms, 1 thread (local / rhs / back-subst.)",
                  "2 threads", "precompute ms (model + factorize)", "peak RSS growth B/vertex",
                  "source"], rows, sources)


def frame_codec():
    rows, sources = [], []
    for scen, label, src in SCENARIOS:
        r = Runs(src)
        b = f"BM_FrameCodec/{scen}/parts:"
        if not r.has(b + "1"):
            continue
        sources.append(src)
        cells = [label]
        for kind in ("keyframe", "delta"):
            for parts in "12":
                cells.append(f"{fmt(r.med(b + parts, kind + '_encode_ms'))} / "
                             f"{fmt(r.med(b + parts, kind + '_decode_ms'))}")
            cells.append(fmt(r.med(b + "1", kind + "_bits_per_vertex")))
        rows.append(cells + [f"`{src}`"])
    return table(["mesh", "keyframe, 1 part", "keyframe, 2 parts", "keyframe bits/vertex",
                  "delta, 1 part", "delta, 2 parts", "delta bits/vertex", "source"], rows, sources)


def rotation_fit():
    src, rows = "core-knight", []
    r = Runs(src)
    for b, what in [("BM_RotationFitCold", "cold (from the identity)"),
                    ("BM_RotationFitWarm/10000", "warm, previous rotation 10 mrad off"),
                    ("BM_RotationFitWarm/100", "warm, 100 urad off"),
                    ("BM_RotationFitWarm/1", "warm, 1 urad off"),
                    ("BM_RotationFitSvd", "Eigen JacobiSVD (reference)")]:
        if r.has(b):  # the counter is a rate inverted: seconds per fit
            ns = [1e9 * x for x in r.values(b, "ns_per_fit")]
            rows.append([f"`{b}`", what, f"{fmt(min(ns))} / ~{fmt(statistics.median(ns))}",
                         f"`{src}`"])
    return table(["benchmark", "what", "ns per fit", "source"], rows, [src] if rows else [])


FAIR = ["cholesky-fair", "cholesky-fair-692k"]  # the second: more repetitions at 692k


def cholesky_fair():
    rows, r = [], Runs(*FAIR)
    ratio = lambda a, b: f"{a / b:.2f}x" if a and b else "?"
    for scen, label in [("armadillo-wave", "armadillo 43k"),
                        ("armadillo-692k-wave", "armadillo 692k")]:
        for blas, threads in [(1, 1), (2, 2), (1, 2)]:
            base = f"BM_CholeskyFair/{scen}/"
            tail = f"/blas:{blas}/threads:{threads}"
            for who, relax, mem in [("ours", "none", "huge"), ("cholmod", "none", "huge"),
                                    ("ours", "cholmod", "huge"), ("cholmod", "cholmod", "huge"),
                                    ("cholmod", "cholmod", "malloc")]:
                b = f"{base}{who}/relax:{relax}/mem:{mem}{tail}"
                if not r.has(b):
                    continue
                ours = f"{base}ours/relax:{relax}/mem:huge{tail}"  # the same layout
                cells = [label, f"{blas} / {threads}", "ours" if who == "ours" else "CHOLMOD",
                         "ours (none)" if relax == "none" else "CHOLMOD's", mem,
                         str(len(r.values(b, "real_time")))]
                for key in ("factorize_ms", "solve3_ms", "solve3_cpu_ms"):
                    cells.append(r.min_med(b, key))
                for key in ("factorize_ms", "solve3_ms", "solve3_cpu_ms"):
                    ok = who != "ours" and r.has(ours)
                    cells.append(f"{ratio(r.min(b, key), r.min(ours, key))} / "
                                 f"~{ratio(r.med(b, key), r.med(ours, key))}" if ok else "")
                cells.append(fmt(r.med(b, "factor_nnz") / r.med(b, "rows")))
                cells.append(f"`{b.split('/', 2)[2]}` in {r.source(b)}")
                rows.append(cells)
    return table(["system", "BLAS / our threads", "solver", "amalgamation", "memory", "runs",
                  "numeric factorization ms", "3-column solve ms", "solve CPU ms",
                  "CHOLMOD / ours: factorization", "solve", "solve CPU",
                  "factor entries/row", "benchmark, source"], rows,
                 [f for f in FAIR if load(f)] if rows else [])


def peer():
    src, rows = "peer", []
    r = Runs(src)
    for scen, label, _ in SCENARIOS:
        b = f"BM_PeerArap/{scen}"
        if not r.has(b):
            continue
        m = lambda k: fmt(r.med(b, k))
        rows.append([label, m("cgal_ms_per_iteration"), m("ours_ms_per_iteration"),
                     m("ours_2threads_ms_per_iteration"),
                     f"{m('speedup')}x / {m('speedup_2threads')}x", f"{m('speedup_cold')}x",
                     m("cgal_preprocess_ms"), m("ours_precompute_ms"),
                     f"{r.med(b, 'rms_difference'):.1e}", f"`{src}`"])
    return table(["scenario", "CGAL ms/iteration", "ours, 1 thread", "ours, 2 threads",
                  "speedup 1 / 2 threads", "speedup, cold (1 thread)", "CGAL preprocess ms",
                  "our precompute ms", "rms difference / diagonal", "source"], rows,
                 [src] if rows else [])


# Streaming (deformctl load / replay against a local deformd): result file, what, target.
STREAMING = [
    ("load-armadillo-wave", "armadillo-wave (43k), ARAP 1 iteration/frame, 1 session, closed loop",
     ">= 60 frames/s, p50 <= 10 ms, p99 <= 25 ms"),
    ("replay-armadillo-wave", "the same as a replay of its 60 frames", "<= 16 bits/vertex"),
    ("load-armadillo-692k-wave", "armadillo-692k-wave, 1 iteration/frame, closed loop",
     ">= 8 frames/s"),
    ("load-knight-32-sessions", "32 sessions of knight-dance, open loop 30 updates/s each",
     "p99 <= 50 ms"),
]


def streaming():
    rows, sources = [], []
    for src, what, target in STREAMING:
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        rep, lat = d["report"], d["report"]["latency_ms"]
        res = f"p50 {fmt(lat['p50'])} ms, p99 {fmt(lat['p99'])} ms, {fmt(rep['bits_per_vertex'])} bits/vertex"
        if "frames_per_s" in rep:
            res = f"{fmt(rep['frames_per_s'])} frames/s, " + res
            if rep.get("client_cpu_percent"):
                res += f", client {fmt(rep['client_cpu_percent'])}% of a core"
            if rep.get("errors"):
                res += f", {rep['errors']} errors"
        rows.append([what, res, target, f"`{src}`"])
    return table(["what", "result", "target", "source"], rows, sources)


def frame_stages():
    """Where a replayed frame's time goes (medians of the per-frame fields of the report)."""
    rows, sources = [], []
    for src, label in [("replay-armadillo-wave", "armadillo 43k"),
                       ("replay-armadillo-692k-wave", "armadillo 692k")]:
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        frames = d["report"]["frames"]
        med = lambda k: fmt(statistics.median(f[k] for f in frames))
        rows.append([label, str(len(frames)), med("latency_ms"), med("solve_ms"), med("encode_ms"),
                     med("decode_ms"), med("queue_ms"), f"`{src}`"])
    return table(["scenario", "frames", "latency", "solve (server)", "encode (server)",
                  "decode (client)", "queue (server)", "source"], rows, sources)


def replay_result(rep):
    """A deformctl replay or load report in one cell: rate, latency, size, precompute."""
    lat = rep["latency_ms"]
    res = (f"{fmt(rep['frames_per_s'])} frames/s, p50 {fmt(lat['p50'])} ms, "
           f"p99 {fmt(lat['p99'])} ms, {fmt(rep['bits_per_vertex'])} bits/vertex")
    if "timings_ms" in rep:
        res += f"; precompute {fmt(rep['timings_ms']['precompute'])} ms"
    return res


def free_form():
    """The free-form methods on armadillo-cage-bend: weights, a frame, the whole replay."""
    r = Runs("ffd")
    rows, sources = [], []
    ms = lambda b: f"{r.min_med(b)} ms" if r.has(b) else None
    for bench, what, target in [
            ("BM_Mvc/armadillo/threads:2/real_time",
             "mvc weights, 43k vertices x 98-point (192-triangle) cage, 2 threads",
             "< 300 ms (10x the lectures' 3.3 s for 97k triangles / 98-triangle cage)"),
            ("BM_Mvc/armadillo/threads:1/real_time", "the same, 1 thread", ""),
            ("BM_Wachspress/armadillo/threads:2/real_time", "wachspress weights, same cage", ""),
            ("BM_MakeCage/armadillo", "cage checks (closed, oriented, self-intersection)", ""),
            ("BM_CageFrame/mvc/threads:2/real_time",
             "one frame at 43k vertices (41 of 98 points moved), 2 threads",
             "< 3 ms (lectures: 90 ms)"),
            ("BM_CageFrame/mvc/threads:1/real_time", "the same, 1 thread", "")]:
        if ms(bench):
            rows.append([what, ms(bench), target, r.source(bench)])
            sources.append("ffd")
    for src, what, target in [
            ("replay-armadillo-cage-bend", "armadillo-cage-bend replayed over gRPC (40 frames)",
             ">= 60 frames/s"),
            ("load-armadillo-cage-bend", "the same edit, closed loop for 10 s", ">= 60 frames/s"),
            ("replay-knight-lattice-twist", "knight-lattice-twist (502 vertices, 64 points)", ""),
            ("replay-woody-2d-cage-bend", "woody-2d-cage-bend (694 vertices, 20-point polygon)", "")]:
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        rows.append([what, replay_result(d["report"]), target, f"`{src}`"])
    return table(["what", "result", "target", "source"], rows, list(dict.fromkeys(sources)))


def harmonic_resolution():
    """Harmonic coordinates' precompute against the grid's resolution (armadillo box cage)."""
    r = Runs("ffd")
    rows = []
    for res in (16, 32, 48, 64):
        b = f"BM_Harmonic/resolution:{res}/real_time"
        if not r.has(b):
            continue
        c = r.reps[b][0]
        rows.append([str(res), f"{c['unknowns']:.0f}", r.min_med(b),
                     fmt(c["factor_bytes"] / 2**20), f"{c['linear_precision_error']:.2g}",
                     r.source(b)])
    return table(["resolution", "grid unknowns", "precompute ms (43k vertices)",
                  "factor MiB", "linear precision error / diagonal", "source"], rows, ["ffd"])


def time_to_quality():
    """Held after the last update (deformctl replay --settle): the streamed energy against the
    converged one, and the first frame of a fresh stream against the median frame."""
    rows, sources = [], []
    for src, label in [("settle-armadillo-wave", "Anderson (default)"),
                       ("settle-armadillo-wave-plain", "plain iterations")]:
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        rep = d["report"]
        s = rep["settle_summary"]
        first = rep["settle"][0]["t_ms"] if rep.get("settle") else None
        pct = lambda x: "—" if x is None else f"{100 * x:+.3g}%"
        frames = rep["frames"]
        rows.append([label, fmt(first), pct(s.get("excess_at_250ms")), pct(s.get("excess_at_1s")),
                     pct(s.get("final_excess")), str(s.get("refinement_iterations")),
                     f"{fmt(frames[0]['latency_ms'])} / {fmt(statistics.median(f['latency_ms'] for f in frames))}",
                     f"`{src}`"])
    return table(["armadillo-wave, held", "first refinement frame, ms after the last update",
                  "energy above converged at +250 ms", "at +1 s", "final",
                  "refinement iterations", "frame 0 / median frame latency, ms", "source"],
                 rows, sources)


def arap2d():
    """arap2d on woody-2d-drag: the core per-frame solve and precompute, and the gRPC replay."""
    r = Runs("arap2d")
    rows, sources = [], []
    frame = "BM_Arap2dFrame/woody-2d-drag"
    if r.has(frame):
        sources.append("arap2d")
        rows.append(["per-frame solve, woody-2d (694 vertices, 1267 triangles)",
                     f"{r.min_med(frame)} us ({fmt(1e6 / r.med(frame))} frames/s at the median; "
                     f"per-triangle passes {fmt(1e3 * r.med(frame, 'local_ms'))} us, "
                     f"back-substitutions {fmt(1e3 * r.med(frame, 'global_ms'))} us)",
                     ">= 500 frames/s", r.source(frame)])
    refit = "BM_Arap2dFrame/woody-2d-drag/refits:10"
    if r.has(refit):
        rows.append(["the same with `refits=10` (E2 of the last frame "
                     f"{r.med(frame, 'energy_final'):.4g} -> {r.med(refit, 'energy_final'):.4g})",
                     f"{r.min_med(refit)} us ({fmt(1e6 / r.med(refit))} frames/s at the median)",
                     "", r.source(refit)])
    pre = "BM_Arap2dPrecompute/woody-2d-drag"
    if r.has(pre):
        sources.append("arap2d")
        rows.append(["precompute: model + both factorizations",
                     f"{r.min_med(pre)} ms ({fmt(r.med(pre, 'model_ms'))} + "
                     f"{fmt(r.med(pre, 'factorize_ms'))})", "", r.source(pre)])
    for src, what in [("replay-woody-2d-drag-arap2d", "woody-2d-drag replayed over gRPC (30 frames)"),
                      ("load-woody-2d-drag-arap2d", "the same edit, closed loop for 10 s")]:
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        rows.append([what, replay_result(d["report"]), ">= 500 frames/s", f"`{src}`"])
    return table(["what", "result", "target", "source"], rows, list(dict.fromkeys(sources)))


def method_replays():
    """armadillo-wave replayed over gRPC with each vertex method of issue 15, against laplacian
    on the same server in the same session."""
    rows, sources = [], []
    for method, target in [("laplacian", ""), ("multiscale", ">= 30 frames/s"),
                           ("vgl", ">= 30 frames/s")]:
        src = f"replay-armadillo-wave-{method}"
        d = load(src)
        if d is None:
            continue
        sources.append(src)
        rows.append([f"`{method}`", replay_result(d["report"]), target, f"`{src}`"])
    return table(["method", "armadillo-wave replayed (60 frames, default options)", "target",
                  "source"], rows, sources)


SIM_SCENARIOS = [("knight-dance", "knight (502 points)"),
                 ("bunny-tet-push", "bunny-tet (5.4k points)"),
                 ("armadillo-wave", "armadillo (43k points)")]
INTEGRATORS = ["explicit_euler", "symplectic_euler", "implicit_euler", "rk4"]


def simulation():
    """shape_matching: core frames per second per integrator (against one ARAP iteration in the
    same run), and simulated sessions streamed end to end."""
    r = Runs("shape-matching")
    rows, sources = [], []
    for scen, label in SIM_SCENARIOS:
        cells = []
        for integ in INTEGRATORS:
            b = f"BM_ShapeMatchingFrame/{scen}/{integ}"
            med = r.med(b)
            cells.append(f"{fmt(1e3 / med)} (x{fmt(r.med(b, 'real_time_x'))})" if med else "—")
        base = r.med(f"BM_ArapFrame/{scen}")
        if any(c != "—" for c in cells):
            sources.append("shape-matching")
            rows.append([label] + cells + [f"{fmt(1e3 / base)}" if base else "—"])
    out = table(["core, frames/s (x real time)"] + [f"`{i}`" for i in INTEGRATORS] +
                ["ARAP iteration, frames/s"], rows, list(dict.fromkeys(sources)))
    rows, sources = [], []
    d = load("simulate-armadillo-wave")
    if d is not None:
        sources.append("simulate-armadillo-wave")
        rep = d["report"]
        rows.append(["armadillo-wave dragged on a simulated session (`deformctl simulate`, 6 s)",
                     f"{fmt(rep['frames_per_s'])} frames/s received, x{fmt(rep['real_time_factor'])}"
                     f" real time, {rep['frames_late']} of {rep['simulated_frames']} frames late, "
                     f"{rep['frames_dropped']} dropped; step p50 {fmt(rep['step_ms']['p50'])} ms; "
                     f"update latency p50 {fmt(rep['update_latency_ms']['p50'])} ms, p99 "
                     f"{fmt(rep['update_latency_ms']['p99'])} ms; {fmt(rep['bits_per_vertex'])} "
                     "bits/vertex", ">= 60 frames/s", "`simulate-armadillo-wave`"])
    d = load("load-knight-32-simulated")
    if d is not None:
        sources.append("load-knight-32-simulated")
        rep, sim = d["report"], d["report"]["simulation"]
        rows.append([f"{rep['sessions']} simulated knight-dance sessions, closed loop "
                     f"({fmt(rep['duration_s'])} s)",
                     f"{fmt(rep['frames_per_s'])} frames/s, x{sim['real_time_factor']:.3f} real time, "
                     f"{sim['frames_late']} of {sim['frames']} frames late, "
                     f"{sim['frames_dropped']} dropped; update latency p50 "
                     f"{fmt(rep['latency_ms']['p50'])} ms, p99 {fmt(rep['latency_ms']['p99'])} ms",
                     "real time", "`load-knight-32-simulated`"])
    return out + "\n" + table(["what", "result", "target", "source"], rows, sources)


def shape():
    """The shape-to-shape methods (deform_bench_shape), each against a baseline of the same run."""
    src = "shape"
    r = Runs(src)
    rows = []
    ratio = lambda a, b: f"{a / b:.3f}" if a and b else "—"

    def add(what, bench, parts, base_what, base, target):
        if not r.has(bench):
            return
        base_med = r.med(base) if base else None
        rows.append([what, r.min_med(bench), parts,
                     f"{base_what} {fmt(base_med)} ms" if base else "",
                     ratio(r.med(bench), base_med) if base else "", target, f"`{src}`"])

    pose, fact = "BM_TransferPose/horse-camel", "BM_TransferFactorize/horse-camel"
    add("transfer: one pose, horse -> camel (21,887 vertices), 1 thread", pose,
        f"gradients, right-hand side, energy, anti-inversion {fmt(r.med(pose, 'local_ms'))}; "
        + (f"back-substitutions ({fmt(r.med(pose, 'solves'))} per pose) "
           f"{fmt(r.med(pose, 'global_ms'))}; folded triangles {fmt(r.med(pose, 'folded'))}"
           if r.med(pose, 'solves') is not None else
           f"back-substitution {fmt(r.med(pose, 'global_ms'))}"),
        "its factorization", fact, "< 20 ms")
    corr = "BM_TransferCorrespondence/horse-camel"
    add("transfer: the correspondence phase from the 107 markers (once per session)", corr,
        f"deformation {fmt(r.med(corr, 'deformation_ms'))}, matching {fmt(r.med(corr, 'matching_ms'))}; "
        f"{fmt(r.med(corr, 'pairs'))} pairs", "", None, "")
    for t in "12":
        b = f"BM_InterpolateFrame/bunny-tet/threads:{t}"
        threads = "1 thread" if t == "1" else f"{t} threads"
        add(f"interpolate: one frame, bunny-tet (5,433 vertices, 34,055 tets), {threads}", b,
            f"element pass {fmt(r.med(b, 'local_ms'))}; back-substitution {fmt(r.med(b, 'global_ms'))}",
            "the precompute (with its factorization)", "BM_InterpolatePrecompute/bunny-tet", "< 5 ms")
    for t in "12":
        b = f"BM_RegisterIteration/armadillo/threads:{t}"
        threads = "1 thread" if t == "1" else f"{t} threads"
        add(f"register: one outer iteration, armadillo 43k, ARAP, fixed weight, {threads}", b,
            f"closest points, rotations, energy {fmt(r.med(b, 'local_ms'))}; solve "
            f"{fmt(r.med(b, 'global_ms'))}", "factorizing its system (2 L + I) and one solve",
            "BM_RegisterSystem/armadillo", "< 50 ms")
    return table(["what", "ms (min / ~median)", "parts (medians, ms)", "same-run baseline (median)",
                  "ratio to it", "target", "source"], rows, [src] if rows else [])


def replicas():
    """Replicas behind nginx: what a replica's death costs (scripts/failover.sh) and what the
    balancer costs (deformctl load to one replica, directly and through nginx, same run)."""
    rows, sources = [], []
    d = load("failover-armadillo-wave")
    if d is not None:
        sources.append("failover-armadillo-wave")
        rep, f = d["report"], d["report"]["failover"]
        p = rep["reconnections"]["pause_ms"]
        rows.append([f"{rep['sessions']} armadillo-wave sessions (43k vertices, {fmt(rep['rate_per_session'])} "
                     "updates/s each) through nginx to 3 replicas; the one holding the most "
                     "killed with SIGKILL mid-run",
                     f"{f['sessions_moved']} sessions moved, {rep['reconnections']['count']} "
                     f"streams reconnected, pause (stream broken -> first frame of the restored "
                     f"session) p50 {fmt(p['p50'])} ms, max {fmt(p['max'])} ms; "
                     f"{rep['errors']} errors", "p99 < 2 s", "`failover-armadillo-wave`"])
    direct, via = load("load-knight-8-direct"), load("load-knight-8-balancer")
    if direct is not None and via is not None:
        sources += ["load-knight-8-direct", "load-knight-8-balancer"]
        a, b = direct["report"], via["report"]
        rows.append([f"{a['sessions']} knight-dance sessions, closed loop, to one replica: "
                     "directly / through nginx",
                     f"latency p50 {fmt(a['latency_ms']['p50'])} / {fmt(b['latency_ms']['p50'])} ms, "
                     f"p99 {fmt(a['latency_ms']['p99'])} / {fmt(b['latency_ms']['p99'])} ms; "
                     f"{fmt(a['frames_per_s'])} / {fmt(b['frames_per_s'])} frames/s (nginx on "
                     "the same 2 cores)", "", "`load-knight-8-direct`, `load-knight-8-balancer`"])
    return table(["what", "result", "target", "source"], rows, sources)


TABLES = {"shape": shape, "arap-iteration": arap_iteration, "frame-codec": frame_codec,
          "rotation-fit": rotation_fit, "cholesky-fair": cholesky_fair, "peer": peer,
          "streaming": streaming, "frame-stages": frame_stages, "free-form": free_form,
          "harmonic-resolution": harmonic_resolution, "time-to-quality": time_to_quality,
          "arap2d": arap2d, "method-replays": method_replays, "simulation": simulation,
          "replicas": replicas}


def render(text):
    def block(m):
        if m.group(2) not in TABLES:
            sys.exit(f"render_bench: unknown table '{m.group(2)}'")
        return m.group(1) + TABLES[m.group(2)]() + m.group(4)
    return BLOCK.sub(block, text)


def main():
    check = sys.argv[1:] == ["--check"]
    if sys.argv[1:] not in ([], ["--check"]):
        sys.exit(__doc__)
    stale = False
    for doc in DOCS:
        old = doc.read_text()
        new = render(old)
        if new == old:
            continue
        if check:
            stale = True
            rel = str(doc.relative_to(ROOT))
            sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                       rel, rel + " (rendered)"))
        else:
            doc.write_text(new)
            print(f"rendered {doc.relative_to(ROOT)}")
    if stale:
        print("render_bench: the docs differ from bench/results; run scripts/render_bench.py",
              file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
