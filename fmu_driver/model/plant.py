"""Assembly of interconnected discrete-time blocks into one state-space system.

The driver's internal plant (Figure 2 of the paper) and the true controlled element
are both built here from ZOH-discretised blocks, wired by signal name. Each block's
inputs are sums of external inputs and outputs of blocks listed before it, so the
wiring is acyclic and every signal is an affine function of the state and the
external inputs: ``s = C_s x + D_s u_ext``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

Combo = Sequence[tuple[str, float]]
"""A linear combination of named signals: ``[(signal, gain), ...]``."""


@dataclass
class Block:
    """One discrete block ``x(k+1) = A x + B u``, ``y = C x + D u`` with named outputs.

    ``inputs[i]`` is the combination of signals feeding block input ``i``.
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: Sequence[Combo]
    outputs: Sequence[str]


@dataclass
class Assembled:
    """The assembled system ``x(k+1) = A x + B u_ext`` and the map of every named signal."""

    A: np.ndarray
    B: np.ndarray
    externals: tuple[str, ...]
    signals: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def combo(self, combo: Combo) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``(C, D)`` with ``value = C x + D u_ext`` for a combination of signals."""
        C = np.zeros(self.n)
        D = np.zeros(len(self.externals))
        for name, gain in combo:
            c, d = self.signals[name]
            C += gain * c
            D += gain * d
        return C, D

    def rows(self, combos: Sequence[Combo]) -> tuple[np.ndarray, np.ndarray]:
        """Stacked ``(C, D)`` of several combinations."""
        pairs = [self.combo(c) for c in combos]
        return (np.array([p[0] for p in pairs]).reshape(len(pairs), self.n),
                np.array([p[1] for p in pairs]).reshape(len(pairs), len(self.externals)))


def assemble(blocks: Sequence[Block], externals: Sequence[str]) -> Assembled:
    """Wire ``blocks`` (in dependency order) driven by the named ``externals``."""
    n = sum(b.A.shape[0] for b in blocks)
    m = len(externals)
    out = Assembled(np.zeros((n, n)), np.zeros((n, m)), tuple(externals))
    for i, name in enumerate(externals):
        out.signals[name] = (np.zeros(n), np.eye(m)[i])
    start = 0
    for b in blocks:
        nb = b.A.shape[0]
        sl = slice(start, start + nb)
        Cu, Du = out.rows(b.inputs)
        out.A[sl, sl] += b.A
        out.A[sl, :] += b.B @ Cu
        out.B[sl, :] += b.B @ Du
        E = np.zeros((nb, n))
        E[:, sl] = np.eye(nb)
        Cy = b.C @ E + b.D @ Cu
        Dy = b.D @ Du
        for j, sig in enumerate(b.outputs):
            if sig in out.signals:
                raise ValueError(f"signal {sig!r} defined twice (block {b.name!r})")
            out.signals[sig] = (Cy[j], Dy[j])
        start += nb
    return out


def shift_register(length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A shift register (Pick 2004) of ``length`` cells fed at the far end, every cell an output.

    ``p_j(k+1) = p_{j+1}(k)`` for ``j < length - 1`` and ``p_{length-1}(k+1) = input(k)``.
    """
    A = np.eye(length, k=1)
    B = np.zeros((length, 1))
    B[-1, 0] = 1.0
    return A, B, np.eye(length), np.zeros((length, 1))
