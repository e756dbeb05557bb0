"""The algorithm layer: BMO's four phases (:mod:`~bmo3d.algorithm.bmo`), the one planner iteration
(:mod:`~bmo3d.algorithm.planner`) with its variants (:mod:`~bmo3d.algorithm.niching`), GSO, the stateful
:class:`~bmo3d.algorithm.swarm.Swarm`, the optimizer and the one scoring module. Knows nothing of MuJoCo,
missions or MAVLink.
"""
