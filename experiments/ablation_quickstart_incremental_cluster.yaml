# Issue 16's check that the incremental cluster method (O(N) per change instead of a fresh
# k-means) does not cost training results: the quickstart with only the cluster sensor's method
# changed, on four seeds (`make ablation-quickstart_incremental_cluster` trains the quickstart's
# four seeds beside it; docs/performance.md, "What changed, and where the time goes now").
name: ablation_quickstart_incremental_cluster
description: quickstart with the incremental cluster method, four seeds.
extends: quickstart.yaml

env:
  sensors:
    cluster: {method: incremental}

training:
  seeds: [0, 1, 2, 3]
