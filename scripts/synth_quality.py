"""Image quality and colour time of the synthesizer's rendering options against a high-sample
reference of the current renderer (docs/performance.md, "Synthesizer").

    python scripts/synth_quality.py [--preset small] [--cams 0-11] [--ref-spp 256] \\
        [--options path16,path4+oidn,...] [--rounds 2] [--sheet crops.png] [--cache DIR]

One pose of the ``wave`` clip (realism ``clean``: one light, the dim environment). The
reference is the current renderer (``path``, ``max_depth`` 3) at ``--ref-spp`` with its own
seed; every option renders the same pose with other seeds. Quality is measured on the 8-bit sRGB
images as written: PSNR (dB, over all pixels of all cameras), SSIM (mean over cameras; scikit-image,
Gaussian window) and the PSNR on two regions: ``edge`` (pixels within 3 px of an actor's
silhouette in the exact labels) and ``floor`` (floor pixels farther than 40 px from any actor).
The reference's own noise bounds what can be measured: the PSNR of a 16-spp render against a
256-spp one is ~0.26 dB lower than against the converged image.

Options, ``<integrator><spp>[+<denoiser>]``: integrator ``path`` (today's, ``max_depth`` 3) or
``direct``; denoiser ``oidn`` (OIDN ``high``, guided by albedo and normal rendered in the same
pass), ``oidn-balanced``, ``oidn-fast``, ``oidn-noaux`` (colour only), ``nlm``
(OpenCV's ``fastNlMeansDenoisingColored`` on the 8-bit image, h = 3, a comparison), ``guided``
(a comparison without OIDN: the irradiance ``colour / albedo`` smoothed by OpenCV's guided filter
with the shading normal as the guide, radius ``2 W / 324`` px, eps 1e-3, times the albedo).

The seconds are the colour stage alone (render + denoise), median of ``--rounds`` interleaved
rounds; ``--sheet`` writes 3x crops (an actor's edge and the floor of camera ``--sheet-cam``) of the
reference and every option, one row each.
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from mhhi.app.demo import wave_motion
from mhhi.synth import pipeline, render
from mhhi.synth.render import Renderer, _linear_to_srgb8

DEFAULT_OPTIONS = ("path16", "path64", "direct16", "path1+oidn", "path2+oidn", "path4+oidn", "path8+oidn",
                   "path2+oidn-fast", "path4+oidn-fast", "path4+oidn-balanced", "path4+oidn-noaux", "direct4+oidn",
                   "path4+guided", "path16+guided", "path4+nlm", "path16+nlm")


def parse_option(opt: str) -> tuple[str, int, str | None]:
    head, _, den = opt.partition("+")
    for integ in ("path", "direct"):
        if head.startswith(integ) and head[len(integ):].isdigit():
            return integ, int(head[len(integ):]), den or None
    raise ValueError(f"bad option {opt!r} (e.g. path16, path4+oidn, direct4+oidn-fast)")


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """10 log10(255^2 / MSE) over the pixels (and channels) of ``mask``."""
    d = a.astype(np.float64) - b.astype(np.float64)
    if mask is not None:
        d = d[mask]
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    from skimage.metrics import structural_similarity

    return float(structural_similarity(a, b, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                       use_sample_covariance=False, data_range=255))


def regions(person: np.ndarray) -> dict[str, np.ndarray]:
    """``edge``: within 3 px of a silhouette boundary; ``floor``: farther than 40 px from any actor."""
    import cv2

    fg = (person > 0).astype(np.uint8)
    dist_out = cv2.distanceTransform(1 - fg, cv2.DIST_L2, 3)
    dist_in = cv2.distanceTransform(fg, cv2.DIST_L2, 3)
    edge = ((fg == 0) & (dist_out <= 3)) | ((fg == 1) & (dist_in <= 3))
    return {"edge": edge, "floor": dist_out > 40}


def guided(view: dict, radius: int, eps: float = 1e-3) -> np.ndarray:
    """Demodulate by the albedo, guided-filter the irradiance with the normal as guide, remodulate."""
    import cv2

    al = np.maximum(view["albedo"], 0.02)
    return cv2.ximgproc.guidedFilter(view["normal"], view["color"] / al, radius, eps) * al


def nlm(img8: np.ndarray, h: float = 3.0) -> np.ndarray:
    import cv2

    bgr = np.ascontiguousarray(img8[..., ::-1])
    return cv2.fastNlMeansDenoisingColored(bgr, None, h, h, 7, 21)[..., ::-1].copy()


class Setup:
    def __init__(self, preset: str, cams: list[int], pose_index: int = 5):
        cfg = pipeline.SynthConfig(preset=preset, interaction="wave", n_frames=8)
        rig = cfg.rig()
        self.rig = rig.subset([rig.names[c] for c in cams]) if cams else rig
        self.actors = pipeline.generate_actors(cfg)
        self.pose = wave_motion(self.actors, 8)[pose_index]
        self.verts = [a.skin(p) for a, p in zip(self.actors, self.pose)]
        self.renderers: dict[str, Renderer] = {}

    def renderer(self, integrator: str) -> Renderer:
        if integrator not in self.renderers:
            r = Renderer(self.rig, self.actors, studio={"integrator": integrator})
            r.set_poses(self.verts)
            self.renderers[integrator] = r
        return self.renderers[integrator]

    def render(self, opt: str, seed: int) -> list[np.ndarray]:
        """8-bit sRGB images of every camera with option ``opt``."""
        integ, spp, den = parse_option(opt)
        r = self.renderer(integ)
        if den is None:
            return r.render_colors(spp=spp, seed=seed)
        if den == "nlm":
            return [nlm(x) for x in r.render_colors(spp=spp, seed=seed)]
        if den == "guided":
            views = r.render_views(spp=spp, seed=seed, aux=True)
            return [_linear_to_srgb8(r._finish_linear(c, guided(v, max(1, round(2 * self.rig[c].width / 324)))))
                    for c, v in enumerate(views)]
        quality = {"oidn": "high", "oidn-balanced": "balanced", "oidn-fast": "fast", "oidn-noaux": "high"}[den]
        views = r.render_views(spp=spp, seed=seed, aux=den != "oidn-noaux")
        return [_linear_to_srgb8(r.finish_view(c, v, denoise=quality)) for c, v in enumerate(views)]


def reference(setup: Setup, spp: int, cache: Path | None, preset: str) -> tuple[list[np.ndarray], list[dict]]:
    key = f"ref-{preset}-{'-'.join(setup.rig.names)}-{spp}.npz"
    if cache is not None and (cache / key).is_file():
        z = np.load(cache / key)
        imgs = [z[f"img{c}"] for c in range(len(setup.rig))]
    else:
        r = setup.renderer("path")
        imgs = []
        for c in range(len(setup.rig)):  # one camera at a time: bounded memory at any spp
            acc = np.zeros((setup.rig[c].height, setup.rig[c].width, 3), np.float64)
            n = max(1, spp // 64)
            for k in range(n):
                acc += r.render_colors_linear(spp=spp // n, seed=10_000 + 97 * c + k, cams=[c])[0]
            imgs.append(_linear_to_srgb8((acc / n).astype(np.float32)))
        if cache is not None:
            cache.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(cache / key, **{f"img{c}": x for c, x in enumerate(imgs)})
    labels = setup.renderer("path").render_all_labels()
    return imgs, labels


def crops_sheet(ref: np.ndarray, results: dict[str, np.ndarray], person: np.ndarray, out: Path,
                columns: int = 4) -> None:
    """3x crops (nearest) of an actor's edge and of the floor beside it, reference first, in a grid
    of ``columns`` (edge, floor) pairs, each labelled."""
    import cv2

    ys, xs = np.nonzero(person > 0)
    H, W = person.shape
    s = max(40, H // 6)
    # edge: the left-most silhouette pixel at the actor's mid height; floor: below the actors' feet
    y0 = int(np.median(ys))
    row = np.abs(ys - y0) < 2
    x0 = int(xs[row].min()) if np.any(row) else int(xs.min())
    ey, ex = int(np.clip(y0 - s // 2, 0, H - s)), int(np.clip(x0 - s // 2, 0, W - s))
    fy, fx = int(np.clip(ys.max() + s // 4, 0, H - s)), int(np.clip(x0 - s, 0, W - s))
    cells = []
    for name, img in [("reference", ref)] + list(results.items()):
        pair = [cv2.resize(img[ey:ey + s, ex:ex + s], (3 * s, 3 * s), interpolation=cv2.INTER_NEAREST),
                np.full((3 * s, 4, 3), 255, np.uint8),
                cv2.resize(img[fy:fy + s, fx:fx + s], (3 * s, 3 * s), interpolation=cv2.INTER_NEAREST)]
        cell = np.concatenate(pair, 1)
        label = np.full((20, cell.shape[1], 3), 255, np.uint8)
        cv2.putText(label, name, (4, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        cell = np.concatenate([label, cell], 0)
        cells.append(np.pad(cell, ((4, 4), (4, 4), (0, 0)), constant_values=255))
    while len(cells) % columns:
        cells.append(np.full_like(cells[0], 255))
    sheet = np.concatenate([np.concatenate(cells[i:i + columns], 1) for i in range(0, len(cells), columns)], 0)
    cv2.imwrite(str(out), sheet[..., ::-1])


def _parse_cams(text: str) -> list[int]:
    out: list[int] = []
    for part in filter(None, text.split(",")):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="small", choices=("small", "paper"))
    ap.add_argument("--cams", default="", help="camera indices, e.g. 0-11 or 0,3 (default all)")
    ap.add_argument("--ref-spp", type=int, default=256)
    ap.add_argument("--options", default=",".join(DEFAULT_OPTIONS))
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--sheet", default="", help="write the crops sheet here (PNG)")
    ap.add_argument("--sheet-cam", type=int, default=0)
    ap.add_argument("--cache", default="", help="folder to keep the reference in")
    args = ap.parse_args(argv)
    mi, dr = render._mitsuba()
    options = [o for o in args.options.split(",") if o]
    for o in options:
        parse_option(o)
    setup = Setup(args.preset, _parse_cams(args.cams))
    t = time.perf_counter()
    ref, labels = reference(setup, args.ref_spp, Path(args.cache) if args.cache else None, args.preset)
    print(f"# {args.preset}, cameras {setup.rig.names}, {setup.rig[0].width}x{setup.rig[0].height}; reference "
          f"{args.ref_spp} spp ({time.perf_counter() - t:.0f} s); Mitsuba {mi.variant()}", flush=True)
    reg = [regions(lab["person"]) for lab in labels]
    for o in options:  # warm-up: kernels compile, the denoiser loads
        setup.render(o, 1)
    times: dict[str, list[float]] = {o: [] for o in options}
    results: dict[str, list[np.ndarray]] = {}
    for k in range(args.rounds):
        for o in options:
            t = time.perf_counter()
            imgs = setup.render(o, 100 + k)
            times[o].append(time.perf_counter() - t)
            if k == 0:
                results[o] = imgs
        print(f"#   round {k + 1}: " + ", ".join(f"{o} {times[o][-1]:.2f}" for o in options), flush=True)
    print()
    print("| option | colour s/frame | PSNR dB | SSIM | PSNR edge | PSNR floor |")
    print("|---|---|---|---|---|---|")
    R = np.stack(ref)
    for o in options:
        X = np.stack(results[o])
        p = psnr(X, R)
        s = statistics.mean(ssim(x, r) for x, r in zip(results[o], ref))
        pe = psnr(X, R, np.stack([g["edge"] for g in reg]))
        pf = psnr(X, R, np.stack([g["floor"] for g in reg]))
        print(f"| {o} | {statistics.median(times[o]):.2f} | {p:.2f} | {s:.4f} | {pe:.2f} | {pf:.2f} |", flush=True)
    if args.sheet:
        c = args.sheet_cam
        crops_sheet(ref[c], {o: results[o][c] for o in options}, labels[c]["person"], Path(args.sheet))
        print(f"\nwrote {args.sheet}")


if __name__ == "__main__":
    main()
