"""Direction to the largest cluster of points the camera has not yet inspected."""
from __future__ import annotations

from typing import Literal

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import BuildContext, ComponentKey, Params, Sensor, Signals
from plugins.inspection.chief import SphericalChief
from plugins.inspection.clustering_kernel import full_set_clusters, incremental_update, largest_cluster_direction_compiled


class ClusterParams(Params):
    camera: ComponentKey = Field(description="key of the inspection camera sensor")
    points_per_cluster: int = Field(ge=1, description="k = ceil(uninspected / points_per_cluster)")
    max_iterations: int = Field(ge=1, description="cap on Lloyd iterations (of the full set, for incremental)")
    method: Literal["exact", "incremental"] = Field(
        "exact",
        description="exact: k-means of the uninspected set afresh at each change (the paper's); "
        "incremental: the full set's k-means at a start, then inspected points leave their clusters "
        "and the smallest clusters dissolve into their neighbours (docs/performance.md)",
    )


class UninspectedCluster(Sensor):
    """Unit vector (E, 3) from the chief's centre toward the centroid of the largest k-means
    cluster of uninspected points; zeros when all are inspected. Recomputed only for copies
    whose uninspected set changed (a new episode or a newly inspected point).

    `exact` reruns Lloyd's k-means on the changed copies' uninspected sets (the compiled kernel
    of `clustering_kernel`; `clustering` holds the batched numpy reference it is tested against):
    the direction depends only on the set, at O(n^2 / points_per_cluster) per change.
    `incremental` keeps each copy's clusters: a start begins from the exact clustering of all
    points (computed once), a newly inspected point leaves its cluster, and while more clusters
    hold members than k = ceil(n / points_per_cluster), the one with fewest members dissolves
    into the nearest remaining centroids. O(N) per change; the direction then depends on the
    order in which points were inspected, not only on the set.
    """

    name = "uninspected_cluster"
    Params = ClusterParams
    simulator_interface = SphericalChief

    def __init__(self, params: ClusterParams, context: BuildContext) -> None:
        super().__init__(params, context)
        self._points = np.ascontiguousarray(context.simulator.points, dtype=np.float64)
        self._direction = np.zeros((context.num_envs, 3))
        self._count = np.full(context.num_envs, -1.0)
        if params.method == "incremental":
            self._base = full_set_clusters(self._points, params.points_per_cluster, params.max_iterations)
            e, n, k = context.num_envs, len(self._points), len(self._base[2])
            self._labels = np.full((e, n), -1, dtype=np.int64)
            self._sums, self._counts = np.zeros((e, k, 3)), np.zeros((e, k), dtype=np.int64)

    @classmethod
    def inputs(cls, params: ClusterParams) -> dict[str, str]:
        return {"camera": f"{params.camera}.inspected"}

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"direction": spaces.Box(-1.0, 1.0, (3,), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        camera = signals[self.params.camera]
        count = camera["inspected_count"]
        if self.params.method == "incremental":  # one compiled pass finds the changed copies and updates them
            p = self.params
            self._direction = incremental_update(
                self._points, np.ascontiguousarray(camera["inspected"]), np.ascontiguousarray(started, dtype=np.bool_),
                np.ascontiguousarray(count, dtype=np.float64), self._count, *self._base, p.points_per_cluster,
                self._labels, self._sums, self._counts, self._direction)
            return {"direction": self._direction}
        changed = started | (count != self._count)
        if changed.any():
            rows = np.flatnonzero(changed)
            self._direction = self._direction.copy()
            self._direction[rows] = largest_cluster_direction_compiled(
                self._points, ~camera["inspected"][rows], self.params.points_per_cluster, self.params.max_iterations)
            self._count = count.copy()
        return {"direction": self._direction}
