"""Direction to the largest cluster of points the camera has not yet inspected."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import BuildContext, ComponentKey, Params, Sensor, Signals
from plugins.inspection.chief import SphericalChief
from plugins.inspection.clustering_kernel import largest_cluster_direction_compiled


class ClusterParams(Params):
    camera: ComponentKey = Field(description="key of the inspection camera sensor")
    points_per_cluster: int = Field(ge=1, description="k = ceil(uninspected / points_per_cluster)")
    max_iterations: int = Field(ge=1, description="cap on Lloyd iterations")


class UninspectedCluster(Sensor):
    """Unit vector (E, 3) from the chief's centre toward the centroid of the largest k-means
    cluster of uninspected points; zeros when all are inspected. Recomputed only for copies
    whose uninspected set changed (a new episode or a newly inspected point), by the compiled
    kernel (`clustering_kernel`); `clustering` holds the batched numpy reference it is tested
    against."""

    name = "uninspected_cluster"
    Params = ClusterParams
    simulator_interface = SphericalChief

    def __init__(self, params: ClusterParams, context: BuildContext) -> None:
        super().__init__(params, context)
        self._points = context.simulator.points
        self._direction = np.zeros((context.num_envs, 3))
        self._count = np.full(context.num_envs, -1.0)

    @classmethod
    def inputs(cls, params: ClusterParams) -> dict[str, str]:
        return {"camera": f"{params.camera}.inspected"}

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"direction": spaces.Box(-1.0, 1.0, (3,), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        camera = signals[self.params.camera]
        count = camera["inspected_count"]
        changed = started | (count != self._count)
        if changed.any():
            self._direction = self._direction.copy()
            self._direction[changed] = largest_cluster_direction_compiled(
                self._points, ~camera["inspected"][changed], self.params.points_per_cluster, self.params.max_iterations
            )
            self._count = count.copy()
        return {"direction": self._direction}
