"""Sensing graphs drawn from a shape's desired positions (complex, shape plane,
spacing units): adjacency[i, j] True when boat i senses boat j. Pure; the
shape file's `graph` block chooses one (onboard/formation/shapes.py).
"""
from __future__ import annotations

import numpy as np


def complete_graph(n: int) -> np.ndarray:
    return ~np.eye(n, dtype=bool)


def knn_graph(coords: np.ndarray, k: int) -> np.ndarray:
    """Each boat senses its k nearest; made mutual (union), as sensing is."""
    coords = np.asarray(coords, dtype=complex)
    n = len(coords)
    dist = np.abs(coords[:, None] - coords[None, :])
    np.fill_diagonal(dist, np.inf)
    adj = np.zeros((n, n), dtype=bool)
    for i in range(n):
        # stable sort so ties resolve by index, the same on every machine
        adj[i, np.argsort(dist[i], kind="stable")[:k]] = True
    return adj | adj.T


def visible_graph(coords: np.ndarray, range_: float, occlusion_radius: float) -> np.ndarray:
    """j is visible from i when within range_ and no other boat's centre is within
    occlusion_radius of the open segment i-j (its hull would hide j's tag)."""
    coords = np.asarray(coords, dtype=complex)
    n = len(coords)
    adj = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(i + 1, n):
            d = coords[j] - coords[i]
            length = abs(d)
            if length > range_ + 1e-9:
                continue
            hidden = False
            for k in range(n):
                if k in (i, j):
                    continue
                # position of k along the segment (0..1) and its distance from it
                s = ((coords[k] - coords[i]) * np.conj(d)).real / length**2
                if 0.0 < s < 1.0 and abs(coords[k] - (coords[i] + s * d)) < occlusion_radius:
                    hidden = True
                    break
            adj[i, j] = adj[j, i] = not hidden
    return adj
