"""Mission-file types for the application fields: ``fire``, ``seismic`` (and ``north_pole``), ``ships``, ``drift``.

Importing this module registers the types with :mod:`bmo3d.fields.factory`. Each ``[field]`` table
maps onto a typed ``*Cfg`` variant of :class:`~bmo3d.fields.factory.FieldCfg`, checked on load
(unknown keys, wrong types, ranges: one error naming the key, e.g. ``field.wind_speed``); its
builder takes the config and the mission, and the field it returns carries a
``mission_metrics(records, positions, alive, detection_radius)`` method (the run's iteration
records, the robots' positions now, the working ones, ``success.detection_radius``) whose figures
the mission loop adds to ``bmo3d run --json``.

Coordinates are the mission frame: the arena's lower-left corner is ``arena.origin``, and every
position in a field table (ignitions, patches) is in that frame. On a sphere arena the field lives
on the sphere of ``arena.radius`` (any unit; the km figures always use the earth's radius).
"""

from bmo3d.fields.mission_types import drift, fire, seismic, ships  # noqa: F401  (they register)
