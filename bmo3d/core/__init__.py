"""The core layer: what every other layer uses and which imports nothing of bmo3d above it.

Errors (:mod:`~bmo3d.core.errors`), conventions (gravity, the angle wrap), the TOML-to-dataclass
validator (:mod:`~bmo3d.core.validate`), the resource budget (:mod:`~bmo3d.core.budget`), the spaces robots
move in (:mod:`~bmo3d.core.spaces`), the cell list (:mod:`~bmo3d.core.cells`), the one numba helper
(:mod:`~bmo3d.core.jit`), progress bars and tables.
"""
