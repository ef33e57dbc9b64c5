# Issue 16's check that the incremental cluster method (O(N) per change instead of a fresh
# k-means) does not cost training results: the quickstart, both seeds, with only the cluster
# sensor's method changed (compare with results/quickstart; docs/performance.md, "k-means").
name: ablation_quickstart_incremental_cluster
description: quickstart with the incremental cluster method.
extends: quickstart.yaml

env:
  sensors:
    cluster: {method: incremental}
