"""`export`: each seed's trained actor as a plain PyTorch module (TorchScript) and as ONNX.

The exported actor maps observations (batch, obs_dim) float32 to the deterministic action
(batch, act_dim): the mean of the policy's Gaussian, exactly what evaluation applies. The
environment's actuators then turn it into commands (for the inspection thrusters: clip each axis
to [-1, 1], zero it below `deadband`, scale by `max_thrust`); `actor.json` copies the experiment's
`env.actuators` block, so the exported files say how their output is meant to be applied.
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import nn

from corl_inspect.errors import ExperimentError
from corl_inspect.policy import load_module, load_policy
from corl_inspect.run_folder import ACTOR_FILES, EXPORT_DIR, RunFolder, seed_dir_name
from corl_inspect.files import write_text


class PlainActor(nn.Module):
    """The actor network alone, copied out of an RLlib PPO module."""

    def __init__(self, layers: nn.Sequential, act_dim: int) -> None:
        super().__init__()
        self.layers = layers
        self.act_dim = act_dim

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.layers(obs)[:, : self.act_dim]


def plain_actor(checkpoint: Path) -> PlainActor:
    module = load_module(checkpoint)
    try:
        encoder = module.encoder.actor_encoder.net.mlp
        head = module.pi.net.mlp
    except AttributeError as exc:
        raise ExperimentError(f"the checkpoint's module is not RLlib's default PPO MLP ({exc})",
                              given=str(checkpoint)) from None
    layers = nn.Sequential(*[_copy(m) for m in encoder], *[_copy(m) for m in head]).eval()
    act_dim = int(np.prod(module.action_space.shape))
    return PlainActor(layers, act_dim).eval()


def _copy(layer: nn.Module) -> nn.Module:
    clone = type(layer)(layer.in_features, layer.out_features) if isinstance(layer, nn.Linear) else type(layer)()
    clone.load_state_dict(layer.state_dict())
    return clone


def export_run(run_dir: Path, checkpoint: str = "final", printer: Callable[[str], None] = print) -> list[Path]:
    run = RunFolder(Path(run_dir))
    plan = run.load_plan(checkpoint)  # a run folder, every checkpoint complete, before anything loads
    printer(plan.describe())
    seeds, chosen = run.seeds(), plan.checkpoints
    written = []
    for s in seeds:
        actor = plain_actor(chosen[s.seed])
        obs_dim = actor.layers[0].in_features
        out = run.output_dir(f"{EXPORT_DIR}/{seed_dir_name(s.seed)}")
        example = torch.zeros(1, obs_dim)
        scripted = torch.jit.trace(actor, example)
        scripted.save(str(out / ACTOR_FILES["torchscript"]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(actor, (example,), str(out / ACTOR_FILES["onnx"]), input_names=["obs"], output_names=["action"],
                              dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, dynamo=False)
        check = agreement(out, chosen[s.seed], obs_dim)
        write_text(out / ACTOR_FILES["record"], json.dumps({
            "seed": s.seed, "checkpoint": str(chosen[s.seed].relative_to(run.path)), "obs_dim": obs_dim,
            "act_dim": actor.act_dim, "output": "deterministic action (Gaussian mean), before the actuators below",
            "actuators": s.experiment().to_plain()["env"]["actuators"],
            "max_abs_difference_to_checkpoint": check}, indent=1))
        printer(f"seed {s.seed}: {out / ACTOR_FILES['torchscript']} and {out / ACTOR_FILES['onnx']} "
                f"(largest difference to the checkpoint's actions on 1000 observations: {max(check.values()):.2e})")
        written.append(out)
    return written


def agreement(folder: Path, checkpoint: Path, obs_dim: int, count: int = 1000) -> dict[str, float]:
    """Largest absolute action difference of the exported files to the checkpoint's policy."""
    obs = np.random.default_rng(0).normal(size=(count, obs_dim)).astype(np.float32)
    reference = load_policy(checkpoint)(obs)
    scripted = torch.jit.load(str(folder / ACTOR_FILES["torchscript"]))(torch.as_tensor(obs)).detach().numpy()
    out = {"torchscript": float(np.abs(scripted - reference).max())}
    try:
        import onnxruntime
    except ImportError:
        return out
    session = onnxruntime.InferenceSession(str(folder / ACTOR_FILES["onnx"]))
    out["onnx"] = float(np.abs(session.run(None, {"obs": obs})[0] - reference).max())
    return out
