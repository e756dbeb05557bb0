"""Mission-file field types: one module per ``[field] type`` (``lamps`` and ``gaussian`` in
:mod:`~bmo3d.mission.field_types.sources`; ``fire``, ``seismic`` and ``north_pole``, ``ships``, ``drift``),
each a typed ``*Cfg`` variant of :class:`~bmo3d.mission.field_types.common.FieldCfg` and its ``build``.
:data:`bmo3d.mission.fields.FIELD_TYPES` lists them all; nothing registers itself on import.

A ``[field]`` table is checked on load (unknown keys, wrong types, ranges: one error naming the key,
e.g. ``field.wind_speed``). An application field may carry a
``mission_metrics(records, positions, alive, detection_radius)`` method (the run's iteration records,
the robots' positions now, the working ones, ``success.detection_radius``) whose figures the mission
loop adds to ``bmo3d run --json``.

Coordinates are the mission frame: the arena's lower-left corner is ``arena.origin``, and every
position in a field table (ignitions, patches) is in that frame. On a sphere arena the field lives
on the sphere of ``arena.radius`` (any unit; the km figures always use the earth's radius).
"""
