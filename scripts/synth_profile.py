"""Where the synthesizer's colour time goes: samples per second of the colour render of one
``small`` (or ``paper``) frame, scene part by scene part (docs/performance.md, "Synthesizer").

    python scripts/synth_profile.py [--preset small] [--spp 16] [--rounds 3] [--only real,direct]

Each variant is the renderer of :class:`mhhi.synth.render.Renderer` with one thing changed:

* ``real``: the scene as synthesized (realism ``clean``: floor, backdrop, one area light, the dim
  constant environment, ``path`` with ``max_depth`` 3, textured actors, a batch sensor);
* ``no_ambient``: without the constant environment emitter;
* ``depth2``: ``max_depth`` 2 (direct light only, no bounce);
* ``depth4``: ``max_depth`` 4 (two bounces);
* ``no_textures``: the actors in a plain grey instead of their 2048-px atlases;
* ``no_studio``: without floor and backdrop (the camera rays that miss the actors end at once);
* ``bare``: neither floor, backdrop nor environment (the platform note's two meshes under one light);
* ``per_camera``: the real scene, each camera its own ``mi.render`` call instead of one batch;
* ``direct``: Mitsuba's ``direct`` integrator (one emitter and one BSDF sample per hit);
* ``studio_level``: the ``studio`` realism level's lights and props (five panels, tripods, props).

The variants are timed interleaved (real, no_ambient, ..., real, no_ambient, ...) after one
untimed render each (kernel compilation); the table has the median seconds, samples per second
(cameras x W x H x spp / s) and the ratio to ``real`` of the same round. Every round renders
another pose and another seed. ``--threads`` sets Dr.Jit's thread count.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import statistics
import time


from mhhi.app.demo import wave_motion
from mhhi.synth import pipeline, render
from mhhi.synth.render import Renderer

VARIANTS = ("real", "no_ambient", "depth2", "depth4", "no_textures", "no_studio", "bare", "per_camera", "direct",
            "studio_level")


@contextlib.contextmanager
def _scene_edit(edit):
    """Renderer built inside sees ``edit(studio_scene_dict(...))`` as its scene."""
    orig = render.studio_scene_dict

    def patched(**kw):
        d = orig(**kw)
        edit(d)
        return d

    render.studio_scene_dict = patched
    try:
        yield
    finally:
        render.studio_scene_dict = orig


def _drop(*keys):
    def edit(d):
        for k in keys:
            d.pop(k, None)
    return edit


def build(variant: str, rig, actors):
    """(renderer, render function(spp, seed)) of ``variant``."""
    studio: dict = {}
    edit = None
    acts = actors
    if variant == "no_ambient":
        edit = _drop("ambient")
    elif variant == "depth2":
        studio["max_depth"] = 2
    elif variant == "depth4":
        studio["max_depth"] = 4
    elif variant == "no_textures":
        acts = [dataclasses.replace(a, texture=None) for a in actors]
    elif variant == "no_studio":
        edit = _drop("floor", "backdrop")
    elif variant == "bare":
        edit = _drop("floor", "backdrop", "ambient")
    elif variant == "direct":
        studio["integrator"] = "direct"
    elif variant == "studio_level":
        studio = dict(pipeline.SynthConfig(realism="studio").effective_studio())
    with _scene_edit(edit) if edit else contextlib.nullcontext():
        r = Renderer(rig, acts, studio=studio)
    if variant == "per_camera":
        def fn(spp, seed):
            return [r.render_colors_linear(spp=spp, seed=seed + c, cams=[c])[0] for c in range(len(rig))]
    else:
        def fn(spp, seed):
            return r.render_colors_linear(spp=spp, seed=seed)
    return r, fn


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="small", choices=("small", "paper"))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", default="", help="comma-separated variants (default all)")
    ap.add_argument("--threads", type=int, default=0, help="Dr.Jit threads (0 = its default)")
    args = ap.parse_args(argv)
    mi, dr = render._mitsuba()
    if args.threads:
        dr.set_thread_count(args.threads)
    variants = [v for v in args.only.split(",") if v] or list(VARIANTS)
    for v in variants:
        if v not in VARIANTS:
            ap.error(f"unknown variant {v!r} (known: {', '.join(VARIANTS)})")
    cfg = pipeline.SynthConfig(preset=args.preset, interaction="wave", n_frames=8)
    rig = cfg.rig()
    actors = pipeline.generate_actors(cfg)
    poses = wave_motion(actors, 8)
    n_samples = sum(c.width * c.height for c in rig) * args.spp
    print(f"# {args.preset}: {len(rig)} cameras, {rig[0].width}x{rig[0].height}, {args.spp} spp = "
          f"{n_samples / 1e6:.1f} M samples per frame; Mitsuba {mi.__version__} {mi.variant()}, "
          f"{dr.thread_count()} Dr.Jit threads", flush=True)
    built = {}
    for v in variants:
        r, fn = build(v, rig, actors)
        r.set_poses([a.skin(p) for a, p in zip(actors, poses[0])])
        t = time.perf_counter()
        fn(args.spp, 0)  # compile
        built[v] = (r, fn)
        print(f"#   {v}: first render (kernel compilation) {time.perf_counter() - t:.2f} s", flush=True)
    times: dict[str, list[float]] = {v: [] for v in variants}
    cpu: dict[str, list[float]] = {v: [] for v in variants}
    for k in range(args.rounds):
        verts = [a.skin(p) for a, p in zip(actors, poses[1 + k % 7])]
        for v in variants:
            r, fn = built[v]
            r.set_poses(verts)
            t, c = time.perf_counter(), time.process_time()
            fn(args.spp, 1 + k)
            times[v].append(time.perf_counter() - t)
            cpu[v].append(time.process_time() - c)
        print(f"#   round {k + 1}: " + ", ".join(f"{v} {times[v][-1]:.2f}" for v in variants), flush=True)
    if "real" in built:  # recompilation? one more render of the real scene with Dr.Jit's kernel history
        r, fn = built["real"]
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        fn(args.spp, 99)
        hist = [h for h in dr.kernel_history() if h.get("type") == dr.KernelType.JIT]
        dr.set_flag(dr.JitFlag.KernelHistory, False)
        print(f"#   real, kernel history: {len(hist)} JIT kernels, cache hits {sum(bool(h.get('cache_hit')) for h in hist)}, "
              f"codegen {sum(h.get('codegen_time', 0.0) for h in hist):.0f} ms, execution "
              f"{sum(h.get('execution_time', 0.0) for h in hist) / 1000:.2f} s (largest kernel: "
              f"{max(h.get('size', 0) for h in hist)} lanes)", flush=True)
    print()
    print("| variant | s/frame (median) | min - max | M samples/s | CPU s/frame | M samples per CPU s | "
          "/ real (median of rounds) |")
    print("|---|---|---|---|---|---|---|")
    for v in variants:
        ts = times[v]
        med, cmed = statistics.median(ts), statistics.median(cpu[v])
        ratio = (statistics.median([a / b for a, b in zip(ts, times["real"])]) if "real" in times else float("nan"))
        print(f"| {v} | {med:.2f} | {min(ts):.2f} - {max(ts):.2f} | {n_samples / med / 1e6:.2f} | {cmed:.2f} | "
              f"{n_samples / cmed / 1e6:.2f} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
