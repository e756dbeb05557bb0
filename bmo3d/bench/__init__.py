"""``bmo3d bench``: the benchmarks of every layer (algorithm, coverage, physics, mission, viewer, MAVLink,
sweeps), each printing a table and, with ``--json``, one object.
"""
