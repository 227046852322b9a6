"""rivermetry: photogrammetry-first river hydrometry from Python.

The C++ stages of the `rivermetry` command line (sfm, refraction, water_level, surface, section, ptv, lspiv,
stiv, discharge, rating, calibrate, simulate, run) and its data types (Camera, Pose, PointCloud, TriangleMesh, GCPs,
tracks, profiles, discharge results) with numpy arrays in and out. Every stage takes its options as keyword
arguments with the names and defaults of the CLI flags (``rivermetry.options("ptv")`` lists them), releases
the GIL while it runs, reports progress to an optional ``progress(label, done, total)`` callback and stops on
Ctrl-C. Errors are ``InputError`` (a ``ValueError``: the message names the file, line, field and value) and
``ProcessingError`` (a ``RuntimeError``). See docs/python.md.
"""
from ._rivermetry import *  # noqa: F401,F403
from . import _frames  # noqa: F401,E402  (to_pandas() on the data types; pandas imported lazily)
from ._frames import (cloud_to_pandas, gcps_to_pandas, observations_to_pandas,  # noqa: F401,E402
                      profile_to_pandas, stations_to_pandas, table_to_pandas, tracks_to_pandas)
