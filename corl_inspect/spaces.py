"""Small helpers on gymnasium Box spaces."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces


def concat_boxes(boxes: list[spaces.Box]) -> spaces.Box:
    """One flat float32 Box holding the given boxes side by side."""
    low = np.concatenate([np.ravel(b.low) for b in boxes]).astype(np.float32)
    high = np.concatenate([np.ravel(b.high) for b in boxes]).astype(np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)
