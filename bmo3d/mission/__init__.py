"""The mission layer: mission files (:mod:`~bmo3d.mission.schema`), their field types
(:mod:`~bmo3d.mission.fields`, :mod:`~bmo3d.mission.field_types`), a mission's world
(:mod:`~bmo3d.mission.world`), the mission loop (:mod:`~bmo3d.mission.run`), its output and plots, and the
ship-detection application.
"""
