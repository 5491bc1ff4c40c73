"""The path-tracing noise of the studio light variants on the floor in front of cam00 of the
`small` rig (std of a 16-spp render against a 256-spp one of another seed, relative to its mean):
the single rectangle light, the overhead panel as a mesh emitter of constant radiance, and the
softboxes / all panels (docs/experiments.md, the ladder). Run: python scripts/emitter_noise.py"""
import numpy as np
import mitsuba as mi
from mhhi.synth.render import _mitsuba, studio_scene_dict, camera_to_sensor_dict
from mhhi.synth import studio as S
from mhhi.rig import rig_preset
_mitsuba()
cam = rig_preset("small")[0]
sensor = mi.load_dict(camera_to_sensor_dict(cam))
def noise(d, spp=16):
    sc = mi.load_dict(d)
    a = np.array(mi.render(sc, sensor=sensor, spp=spp, seed=1))[..., :3]
    b = np.array(mi.render(sc, sensor=sensor, spp=256, seed=2))[..., :3]
    p = (slice(200, 240), slice(20, 120))
    return b[p].mean(), np.std(a[p] - b[p]) / b[p].mean()
base = studio_scene_dict()
print("single rectangle", noise(base))
panels = S.studio_panels(0)
for sel, name in [([0], "overhead only"), ([1,2,3,4], "softboxes"), (list(range(5)), "all")]:
    d = studio_scene_dict()
    d["light"] = S.lights_shape([panels[i] for i in sel], 4.4)
    print(name, noise(d))
d = studio_scene_dict(); d["light"] = S.lights_shape(panels, 4.4, housing_albedo=0.0)
print("all, black housing", noise(d))
