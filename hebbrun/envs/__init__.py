"""Environments: the RAAHN car track (batched core + gymnasium views), the double pendulum on
a cart (one env + a batched vector env) and gymnasium's CartPole.

Registered with gymnasium on ``import hebbrun`` (lazy entry points: nothing heavy is imported
until ``gymnasium.make``). Both of ours have a native vector env as their
``vector_entry_point``: ``gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point")``.
Each env's module or package (``conf/env/<name>.yaml`` <-> ``hebbrun/envs/<name>``) registers
its schema and its :class:`~hebbrun.core.declarations.EnvDeclaration`.

Adding an env takes one Python file and one YAML (``tests/plugins/acrobot.py`` and
``tests/plugins/conf/env/acrobot.yaml`` are a complete example, loaded with
``HEBBRUN_PLUGINS``): a schema dataclass (``register_schema("env", name)``), a declaration
function (``register_env_declaration(name)``) that says what the env offers, and a YAML that
selects the schema. Protocols read only the declaration: its capabilities
(``step_reward``, ``episodic``, ``settable_start``, ``native_batch``, ``tick_sim``), its
factories (``make_env``, ``make_vector_env``, ``make_sim``) and its sizes, never its name;
a protocol that needs what an env does not declare refuses it in one line.
"""

from gymnasium.envs.registration import register, registry

_ENVS = {
    "hebbrun/CarTrack-v0": ("hebbrun.envs.car_track.gym:CarTrackEnv",
                            "hebbrun.envs.car_track.gym:CarTrackVectorEnv"),
    "hebbrun/DoublePendulumCart-v0": ("hebbrun.envs.double_pendulum.env:DoublePendulumCartEnv",
                                      "hebbrun.envs.double_pendulum.vector:"
                                      "DoublePendulumVectorEnv"),
}

for _env_id, (_entry_point, _vector_entry_point) in _ENVS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, vector_entry_point=_vector_entry_point)

#: public classes, importable from here without importing every env up front (PEP 562)
_PUBLIC = {
    "CarTrackConfig": "hebbrun.envs.car_track",
    "CarTrackEnv": "hebbrun.envs.car_track",
    "CarTrackSim": "hebbrun.envs.car_track",
    "CarTrackVectorEnv": "hebbrun.envs.car_track",
    "CartPoleConfig": "hebbrun.envs.cartpole",
    "DoublePendulumCartEnv": "hebbrun.envs.double_pendulum",
    "DoublePendulumConfig": "hebbrun.envs.double_pendulum",
    "DoublePendulumDynamics": "hebbrun.envs.double_pendulum",
    "DoublePendulumVectorEnv": "hebbrun.envs.double_pendulum",
    "Track": "hebbrun.envs.tracks",
}


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'hebbrun.envs' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])
