"""mhhi: the core shared by every package of the suite.

Actor model (skeleton, kinematics, skinning, procedural and glTF actors, markers,
clothing), cameras and calibration files, and the on-disk sequence format. The core
imports no other package of the suite (synth, tracker, metrics, benchmark, leaderboards).
"""
__version__ = "0.1.0"
