"""The safety layer: barrier certificates between the planner and the robots (:mod:`~bmo3d.safety.layer`)
and its compiled kernels. Used by the simulator and by the MAVLink bridge alike.
"""
