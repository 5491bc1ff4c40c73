"""mhhi: the core shared by every package of the suite.

Actor model (skeleton, kinematics, skinning, markers, the clothing description, glTF
actors), cameras and calibration files, the on-disk sequence format (metadata, reader,
ground truth, writer, validation), tracker runs, atomic writes, interpenetration, a small
rasteriser and the job executor. The core imports no other package of the suite (synth,
tracker, metrics, benchmark, leaderboards, app); procedural actors are
:mod:`mhhi.synth.actors`.
"""
__version__ = "0.1.0"
