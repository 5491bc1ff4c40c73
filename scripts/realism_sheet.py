"""Contact sheets of synthesized sequences, to look at the realism levels.

    python scripts/realism_sheet.py SEQ [SEQ ...] --frame 5 --cams 0 3 6 9 --out sheet.jpg
        one row per sequence: the chosen cameras' images of one frame, labelled
    python scripts/realism_sheet.py SEQ --actors --out actors.jpg
        per actor: the performer (gt/performers, or actors/) and the template of actors/
        (the scan), front and back at rest, textured and coloured by part
"""
from __future__ import annotations

import argparse
import sys

import cv2
import numpy as np

from mhhi.app.preview import actor_sheet, label
from mhhi.sequence import Sequence


def frame_row(path: str, frame: int, cams: list[int], height: int) -> np.ndarray:
    seq = Sequence.open(path)
    cells = []
    for c in cams:
        img = seq.image(c, frame)
        s = height / img.shape[0]
        img = cv2.resize(img, (int(round(img.shape[1] * s)), height), interpolation=cv2.INTER_AREA)
        cells.append(label(img, f"{seq.meta.name} {seq.camera_names[c]} f{frame}"))
    return np.concatenate(cells, axis=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="+")
    ap.add_argument("--frame", type=int, default=0)
    ap.add_argument("--cams", type=int, nargs="+", default=[0, 3, 6, 9])
    ap.add_argument("--height", type=int, default=243)
    ap.add_argument("--actors", action="store_true", help="performer vs template sheet of the first sequence")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    if a.actors:
        seq = Sequence.open(a.sequences[0])
        people = []
        for name in seq.meta.actors:
            perf = seq.gt.performer(name)
            perf.name = f"{name} performer"
            tmpl = seq.actor(name)
            tmpl.name = f"{name} template"
            people += [perf, tmpl]
        sheet = actor_sheet(people)
    else:
        rows = [frame_row(p, a.frame, a.cams, a.height) for p in a.sequences]
        w = max(r.shape[1] for r in rows)
        sheet = np.concatenate([np.pad(r, ((0, 0), (0, w - r.shape[1]), (0, 0))) for r in rows], axis=0)
    ok, buf = cv2.imencode(".jpg" if a.out.endswith(".jpg") else ".png", np.ascontiguousarray(sheet[..., ::-1]))
    if not ok:
        print(f"cannot encode {a.out}", file=sys.stderr)
        return 1
    with open(a.out, "wb") as fh:
        fh.write(buf.tobytes())
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
