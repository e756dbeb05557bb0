"""Reinforcement-learning environments over any mission (the ``[rl]`` extra: pettingzoo, gymnasium).

- :func:`parallel_env`: a PettingZoo ``ParallelEnv``, one agent per robot (:mod:`bmo3d.envs.parallel`);
- :func:`swarm_env`: a Gymnasium ``Env`` for the whole swarm as one agent (:mod:`bmo3d.envs.swarm`).

Both step the mission's own loop (:mod:`bmo3d.envs.core`); docs/envs.md says what an observation,
an action and a reward are.
"""

from __future__ import annotations


def parallel_env(mission, **options):
    """A PettingZoo ``ParallelEnv`` over ``mission`` (a built-in name, a path or a loaded Mission)."""
    from bmo3d.envs.parallel import SwarmParallelEnv

    return SwarmParallelEnv(mission, **options)


def swarm_env(mission, **options):
    """A Gymnasium ``Env`` over ``mission``: the whole swarm as one agent, observations and actions stacked."""
    from bmo3d.envs.swarm import SwarmEnv

    return SwarmEnv(mission, **options)


__all__ = ["parallel_env", "swarm_env"]
