"""How cost grows (issue 25, item 4): the synthesizer and ``liu2011`` against image size, number
of cameras, number of frames and samples per pixel, with peak memory.

Each point runs in a fresh process (``python growth.py --point ...``), so its peak resident set
(``ru_maxrss``) is its own; the wall and CPU seconds are those of the work alone (not the imports
or the actors' generation, which do not grow with the axis):

- synth: seconds per frame of :func:`mhhi.synth.pipeline.synthesize`'s frame stages (``skin``,
  ``color``, ``labels``, ``derive``, ``io`` of its ``timings``), summed over the frames and
  divided by them;
- track: one ``liu2011`` step as ``tests/benchmarks/test_bench_tracker.py`` times it (a fresh
  tracker starts on frame 0, steps it, and ``step(1)`` is timed); the frames axis tracks 2-8
  frames and divides.

The axes vary one thing from the `small` rig (12 cameras at 324x243, the suite's default),
the others at the base values: width 216-1296 (the paper rig scaled; 1296 is the paper's), cameras
2-12, frames 2-8, spp 1-16 (synth only). The synth points render 8000-face actors with 512 px
textures (the CI suite's) at spp 4 unless the axis is spp. Writes ``OUT/growth.csv`` and
``OUT/growth.png`` (four panels, seconds against the axis, log-log, with peak memory)::

    python scripts/growth.py --out docs/images/growth          # about 20 min on 2 cores
    python scripts/growth.py --out /tmp/growth --quick         # fewer points
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

BASE = {"width": 324, "cameras": 12, "frames": 2, "spp": 4}
AXES = {"width": [216, 324, 648, 1296], "cameras": [2, 4, 8, 12], "frames": [2, 4, 8], "spp": [1, 4, 16]}
QUICK = {"width": [216, 324, 648], "cameras": [2, 6, 12], "frames": [2, 4], "spp": [1, 4, 16]}


def _config(width: int, cameras: int, frames: int, spp: int):
    from mhhi.rig import rig_preset
    from mhhi.synth.pipeline import SynthConfig

    rig = rig_preset("studio").scaled(width / 1296.0)  # the paper's rig; small is its quarter
    rig = rig.subset(rig.names[:: max(1, len(rig) // cameras)][:cameras])
    return SynthConfig(preset="small", interaction="handshake", seed=0, n_frames=frames, spp=spp,
                       actor_faces=8000, texture_size=512, calibration=rig.to_dict(),
                       name=f"growth-w{width}-c{cameras}-f{frames}-s{spp}")


def point(kind: str, width: int, cameras: int, frames: int, spp: int, root: Path) -> dict:
    """One measurement (in this process): seconds and peak memory."""
    from mhhi.synth.pipeline import synthesize

    cfg = _config(width, cameras, max(frames, 2), spp)
    seq_dir = root / cfg.name
    if kind == "synth":
        import shutil

        shutil.rmtree(seq_dir, ignore_errors=True)  # rendered here, not resumed
        t: dict = {}
        c0 = time.process_time()
        synthesize(cfg, seq_dir, workers=1, progress=False, timings=t, overwrite=True)
        per = sum(t.get(k, 0.0) for k in ("skin", "color", "labels", "derive", "io")) / cfg.n_frames
        out = {"seconds": per, "cpu_total": time.process_time() - c0}
    else:
        from mhhi.sequence import Sequence
        from mhhi.tracker.registry import make_tracker

        seq = Sequence.open(synthesize(cfg, seq_dir, workers=1, progress=False))  # resumes a synth point's
        trk = make_tracker("liu2011")
        trk.start(seq, 0, seq.gt.frame(0).poses)
        trk.step(0)
        steps = range(1, frames) if frames > 2 else [1]
        c0, t0 = time.process_time(), time.perf_counter()
        for f in steps:
            trk.step(f)
        n = len(steps)
        out = {"seconds": (time.perf_counter() - t0) / n, "cpu": (time.process_time() - c0) / n}
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, NullFormatter, ScalarFormatter

    axes = [a for a in AXES if any(r["axis"] == a for r in rows)]
    fig, ax = plt.subplots(1, len(axes), figsize=(4 * len(axes), 3.6), squeeze=False)
    for a, name in zip(ax[0], axes):
        for kind, colour in (("synth", "tab:blue"), ("track", "tab:red")):
            pts = sorted((r[name], r["seconds"], r["peak_mb"]) for r in rows if r["axis"] == name and r["kind"] == kind)
            if not pts:
                continue
            x, s, m = zip(*pts)
            a.loglog(x, s, "o-", color=colour, label=f"{kind} s/frame")
            for xi, si, mi in pts:
                a.annotate(f"{mi / 1024:.1f} GB", (xi, si), textcoords="offset points", xytext=(3, 5), fontsize=7,
                           color=colour)
        a.set_xlabel(name + ("  (px wide)" if name == "width" else ""))
        a.set_xticks(AXES[name])
        a.set_xticklabels([str(v) for v in AXES[name]])
        a.xaxis.set_minor_formatter(NullFormatter())
        a.yaxis.set_major_formatter(ScalarFormatter())
        lo, hi = a.get_ylim()
        if hi / lo < 10:  # within a decade: label the minor ticks too
            a.yaxis.set_minor_formatter(FormatStrFormatter("%.1f"))
        else:
            a.yaxis.set_minor_formatter(NullFormatter())
        a.grid(True, which="both", alpha=0.3)
        a.set_title(f"against {name} (others: {', '.join(f'{k} {v}' for k, v in BASE.items() if k != name)})", fontsize=8)
    ax[0][0].set_ylabel("seconds per frame (labels: peak memory)")
    ax[0][0].legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--kinds", default="synth,track")
    ap.add_argument("--point", nargs=5, metavar=("KIND", "WIDTH", "CAMERAS", "FRAMES", "SPP"))
    ap.add_argument("--plot-only", action="store_true", help="redraw OUT/growth.png from OUT/growth.csv")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    work = args.out / "work"
    if args.point:
        k, *vals = args.point
        print(json.dumps(point(k, *map(int, vals), work)))
        return 0
    if args.plot_only:
        import pandas as pd

        _plot(pd.read_csv(args.out / "growth.csv").to_dict("records"), args.out / "growth.png")
        return 0
    import pandas as pd

    rows = []
    measured: dict[tuple, dict] = {}  # the base point is on every axis: measured once
    axes = QUICK if args.quick else AXES
    todo = [(kind, name, v) for kind in args.kinds.split(",") for name, vals in axes.items() for v in vals
            if not (kind == "track" and name == "spp")]
    for i, (kind, name, v) in enumerate(todo):
        p = {**BASE, name: v}
        key = (kind, *(p[k] for k in ("width", "cameras", "frames", "spp")))
        if key in measured:
            rows.append({"kind": kind, "axis": name, **p, **measured[key]})
            continue
        cmd = [sys.executable, __file__, "--out", str(args.out), "--point", kind,
               *(str(p[k]) for k in ("width", "cameras", "frames", "spp"))]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"{kind} {name}={v}: failed\n{r.stderr[-2000:]}", file=sys.stderr)
            continue
        res = json.loads(r.stdout.strip().splitlines()[-1])
        measured[key] = res
        rows.append({"kind": kind, "axis": name, **p, **res})
        print(f"[{i + 1}/{len(todo)}] {kind} {name}={v}: {res['seconds']:.2f} s/frame, {res['peak_mb']:.0f} MB", flush=True)
        csv = args.out / "growth.csv"
        pd.DataFrame(rows).to_csv(csv.with_suffix(".tmp"), index=False)
        csv.with_suffix(".tmp").replace(csv)
    _plot(rows, args.out / "growth.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
