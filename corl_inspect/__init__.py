"""corl-inspect: assemble batched RL environments from YAML experiment files of plugins."""
from gymnasium.envs.registration import register, registry as _gym_registry

from corl_inspect.api import make_env
from corl_inspect.errors import ExperimentError, PluginOutputError
from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment
from corl_inspect.single_env import ExperimentEnv
from corl_inspect.vector_env import ExperimentVectorEnv

GYM_ID = "corl_inspect/Inspection-v0"
if GYM_ID not in _gym_registry:
    # gymnasium.make: one copy; gymnasium.make_vec(..., vectorization_mode="vector_entry_point"): the batched env
    register(id=GYM_ID, entry_point="corl_inspect.single_env:ExperimentEnv", vector_entry_point="corl_inspect.api:make_env")

__all__ = [
    "Experiment",
    "ExperimentEnv",
    "ExperimentError",
    "ExperimentVectorEnv",
    "PluginOutputError",
    "load_experiment",
    "make_env",
]
