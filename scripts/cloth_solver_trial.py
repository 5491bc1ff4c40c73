"""Cloth solver trial: a skirt on a walking actor, MuJoCo flex (mhhi.synth.cloth_sim) vs Blender cloth.

Measures seconds per 25 fps frame, stability (finite, largest vertex speed, penetration of the
skirt into the REAL posed body mesh per frame) and run-to-run determinism (two runs, byte-identical
vertex arrays). Blender (bpy, GPL-3) runs in a separate interpreter given by ``--bpy-python``
(e.g. a venv made with ``python3 -m venv /tmp/bpyvenv && /tmp/bpyvenv/bin/pip install bpy``); it never
enters the suite's environment.

    .venv/bin/python scripts/cloth_solver_trial.py --frames 25 --bpy-python /tmp/bpyvenv/bin/python
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mhhi.synth.actors.generator import generate_actor
from mhhi.synth.cloth_sim import ClothConfig, penetration_mm, simulate_garments
from mhhi.synth.garments import fit_garment
from mhhi.synth.interactions import generate_interaction
from mhhi.kinematics import forward_kinematics

BPY_SCRIPT = r'''
import sys, time, json, numpy as np, bpy
d = np.load(sys.argv[1]); out = sys.argv[2]
BV, BF, SV, SF, PIN = d["body"], d["body_faces"], d["skirt"], d["skirt_faces"], d["pin"]
RT, TT = d["root_R"], d["root_t"]
T = len(BV)
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.fps = 25; sc.frame_start = 0; sc.frame_end = T - 1
def mesh_obj(name, V, F):
    me = bpy.data.meshes.new(name); me.from_pydata(V.tolist(), [], F.tolist()); me.update()
    ob = bpy.data.objects.new(name, me); sc.collection.objects.link(ob); return ob
body = mesh_obj("body", BV[0], BF)
body.shape_key_add(name="basis")
for t in range(T):
    k = body.shape_key_add(name=f"f{t}"); k.data.foreach_set("co", BV[t].ravel())
    for f in (t - 1, t, t + 1):
        if 0 <= f < T:
            k.value = 1.0 if f == t else 0.0; k.keyframe_insert("value", frame=f)
body.modifiers.new("col", "COLLISION")
body.collision.thickness_outer = 0.004
skirt = mesh_obj("skirt", SV, SF)
vg = skirt.vertex_groups.new(name="pin"); vg.add([int(i) for i in np.flatnonzero(PIN)], 1.0, "REPLACE")
from mathutils import Matrix
skirt.rotation_mode = "QUATERNION"
for t in range(T):
    M = np.eye(4); M[:3, :3] = RT[t]; M[:3, 3] = TT[t]
    skirt.matrix_world = Matrix(M.tolist())
    skirt.keyframe_insert("location", frame=t); skirt.keyframe_insert("rotation_quaternion", frame=t)
cl = skirt.modifiers.new("cloth", "CLOTH")
cl.settings.vertex_group_mass = "pin"; cl.settings.quality = 5; cl.settings.mass = 0.15 * 0.025 ** 2
cl.collision_settings.use_collision = True; cl.collision_settings.distance_min = 0.004
cl.point_cache.frame_start = 0; cl.point_cache.frame_end = T - 1
res = np.zeros((T, len(SV), 3)); t0 = time.perf_counter(); times = []
for t in range(T):
    s = time.perf_counter(); sc.frame_set(t)
    dg = bpy.context.evaluated_depsgraph_get(); ev = skirt.evaluated_get(dg)
    M = np.array(ev.matrix_world)
    co = np.zeros(len(SV) * 3); ev.data.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3); res[t] = co @ M[:3, :3].T + M[:3, 3]; times.append(time.perf_counter() - s)
np.save(out, res)
print(json.dumps({"bpy_version": bpy.app.version_string, "frame_seconds": times, "threads": sc.render.threads}))
'''


def run_mujoco(actor, skirt, bv, poses, fps):
    st = {}
    t = time.perf_counter()
    out = simulate_garments([actor], [[skirt]], [bv], poses, fps, ClothConfig(), stats=st)
    total = time.perf_counter() - t
    return out[0][0], st, total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=25)
    ap.add_argument("--bpy-python", default="/tmp/bpyvenv/bin/python")
    ap.add_argument("--json", default=None, help="write the results here")
    args = ap.parse_args(argv)
    fps = 25.0
    a = generate_actor("A", seed=0, target_faces=5000, texture_size=256)
    b = generate_actor("B", seed=1, target_faces=5000, texture_size=256)
    clip = generate_interaction("walk-around", [a, b], args.frames, fps, 0)
    poses = clip.poses[:, :1]
    skirt = fit_garment("skirt", a, np.random.default_rng(np.random.SeedSequence(7)))
    bv = a.skin(poses[:, 0])
    res = {"frames": args.frames, "skirt_vertices": len(skirt.vertices), "body_faces": len(a.faces)}

    fk = forward_kinematics(a.skeleton, poses[:, 0])
    R, t = fk.skinning_transforms(a.skeleton)
    free = skirt.pin_bone < 0

    def motion_mm(x):
        """Largest, over free vertices, std (mm) over frames of the position in the pelvis frame
        (0 for a skirt rigid with the pelvis)."""
        local = np.einsum("tji,tvj->tvi", R[:, 0], x - t[:, None, 0])
        return float(local[:, free].std(0).max() * 1e3)

    m1, st1, tot1 = run_mujoco(a, skirt, bv, poses, fps)
    m2, _, _ = run_mujoco(a, skirt, bv, poses, fps)
    speed = np.linalg.norm(np.diff(m1, axis=0), axis=2).max() * fps
    res["mujoco"] = {"version": __import__("mujoco").__version__, "seconds_per_frame": st1["seconds_per_frame"],
                     "total_seconds_with_settle_and_build": tot1, "finite": bool(np.isfinite(m1).all()),
                     "max_vertex_speed_m_s": float(speed), "hem_motion_rel_pelvis_mm": motion_mm(m1),
                     "max_penetration_mm_after_pushout": float(st1["penetration_mm"].max()),
                     "vertices_pushed_per_frame": float(st1["pushed"].mean()),
                     "byte_identical_two_runs": m1.tobytes() == m2.tobytes()}

    py = Path(args.bpy_python)
    if not py.exists():
        res["blender"] = {"error": f"no bpy interpreter at {py}"}
    else:
        with tempfile.TemporaryDirectory() as tmp:
            npz = Path(tmp) / "in.npz"
            # Blender animates the object: store the skirt relative to the pelvis bone transform
            R0, t0 = R[:, 0], t[:, 0]
            np.savez(npz, body=bv, body_faces=a.faces, skirt=skirt.vertices, skirt_faces=skirt.faces,
                     pin=(skirt.pin_bone >= 0), root_R=R0, root_t=t0)
            (Path(tmp) / "run.py").write_text(BPY_SCRIPT)
            runs, infos = [], []
            for i in range(2):
                o = Path(tmp) / f"out{i}.npy"
                p = subprocess.run([str(py), str(Path(tmp) / "run.py"), str(npz), str(o)], capture_output=True,
                                   text=True, timeout=1800)
                if p.returncode != 0:
                    res["blender"] = {"error": p.stderr[-2000:]}
                    break
                infos.append(json.loads(p.stdout.strip().splitlines()[-1]))
                runs.append(np.load(o))
            else:
                b1 = runs[0]
                pen = [penetration_mm(b1[f], bv[f], a.faces) for f in range(len(b1))]
                ft = infos[0]["frame_seconds"]
                res["blender"] = {"version": infos[0]["bpy_version"], "seconds_per_frame": float(np.mean(ft[1:])),
                                  "finite": bool(np.isfinite(b1).all()), "hem_motion_rel_pelvis_mm": motion_mm(b1),
                                  "max_vertex_speed_m_s": float(np.linalg.norm(np.diff(b1, axis=0), axis=2).max() * fps),
                                  "max_penetration_mm": float(max(pen)),
                                  "frames_with_penetration_over_5mm": int(np.sum(np.array(pen) > 5)),
                                  "byte_identical_two_runs": runs[0].tobytes() == runs[1].tobytes()}
    text = json.dumps(res, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text)


if __name__ == "__main__":
    sys.exit(main())
