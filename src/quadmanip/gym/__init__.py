"""Gymnasium environments of the aerial manipulator (optional extra ``quadmanip[rl]``).

Importing this package registers ``"quadmanip/EEReach-v0"`` and
``"quadmanip/EEPickPlace-v0"`` with gymnasium (no ``gymnasium.envs`` entry point:
gymnasium loads those plugins while it is itself being imported, which would import
numba on every ``import gymnasium`` and import circularly), so
``gymnasium.make("quadmanip/EEReach-v0", action="residual")`` works after
``import quadmanip.gym``.  :func:`make_vec` gives a batched
:class:`gymnasium.vector.VectorEnv`.  ``docs/gym.md`` describes the tasks, the
observation, the action modes, the options and the measured speeds.
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
except ImportError as err:  # pragma: no cover - depends on the installed extras
    raise ImportError("quadmanip.gym needs gymnasium: pip install 'quadmanip[rl]'") from err

from .env import ACTIONS, REWARD_TERMS, EEPickPlaceEnv, EEReachEnv, QuadmanipEnv
from .vector import QuadmanipVectorEnv, make_vec

__all__ = ["ACTIONS", "ENV_IDS", "REWARD_TERMS", "EEPickPlaceEnv", "EEReachEnv",
           "QuadmanipEnv", "QuadmanipVectorEnv", "make_vec", "register_envs"]

#: The registered ids and their classes.
ENV_IDS: dict[str, str] = {
    "quadmanip/EEReach-v0": "quadmanip.gym.env:EEReachEnv",
    "quadmanip/EEPickPlace-v0": "quadmanip.gym.env:EEPickPlaceEnv",
}


def register_envs() -> None:
    """Register :data:`ENV_IDS` with gymnasium (idempotent; run on import)."""
    from gymnasium.envs.registration import register, registry

    for env_id, entry in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry, disable_env_checker=False)


register_envs()
