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
    eye = np.eye(m)
    for i, name in enumerate(externals):
        out.signals[name] = (np.zeros(n), eye[i])
    start = 0
    for b in blocks:
        nb = b.A.shape[0]
        sl = slice(start, start + nb)
        Cu, Du = _place_rows(out, b, sl)
        Cy = b.D @ Cu                    # y = C x_block + D u: C placed at the block's own states
        Cy[:, sl] += b.C
        Dy = b.D @ Du
        for j, sig in enumerate(b.outputs):
            if sig in out.signals:
                raise ValueError(f"signal {sig!r} defined twice (block {b.name!r})")
            out.signals[sig] = (Cy[j], Dy[j])
        start += nb
    return out


def _place_rows(out: Assembled, b: Block, sl: slice) -> tuple[np.ndarray, np.ndarray]:
    """Block ``b``'s rows ``sl`` of ``out.A`` and ``out.B`` (its inputs depend only on the blocks
    before it); returns its inputs' rows ``(C_u, D_u)``."""
    Cu, Du = out.rows(b.inputs)
    out.A[sl, :] = b.B @ Cu
    out.A[sl, sl] += b.A
    out.B[sl, :] = b.B @ Du
    return Cu, Du


def reassemble(previous: Assembled, previous_blocks: Sequence[Block], blocks: Sequence[Block],
               externals: Sequence[str]) -> Assembled | None:
    """``assemble(blocks, externals)`` from an earlier assembly of ``previous_blocks``, when the two
    differ only in the ``A`` and ``B`` of some blocks (the same objects or the same ``C``, ``D``,
    inputs and outputs): then every signal is unchanged and only those blocks' rows of ``A`` and
    ``B`` are computed again, as :func:`assemble` computes them (the same numbers).  An
    identification designs one task for thousands of parameter sets, of which only the
    neuromuscular block's ``A``, ``B`` change the plant.

    Returns
    -------
    Assembled or None
        ``None`` when the blocks differ otherwise (then call :func:`assemble`).
    """
    if tuple(externals) != previous.externals or len(blocks) != len(previous_blocks):
        return None
    changed = []
    for i, (b, o) in enumerate(zip(blocks, previous_blocks)):
        if b is o:
            continue
        if (b.A.shape != o.A.shape or b.B.shape != o.B.shape or b.C.shape != o.C.shape or b.D.shape != o.D.shape
                or list(b.outputs) != list(o.outputs) or [list(c) for c in b.inputs] != [list(c) for c in o.inputs]
                or not np.array_equal(b.C, o.C) or not np.array_equal(b.D, o.D)):
            return None
        changed.append(i)
    out = Assembled(previous.A.copy(), previous.B.copy(), previous.externals, previous.signals)
    start = 0
    for i, b in enumerate(blocks):
        nb = b.A.shape[0]
        if i in changed:
            _place_rows(out, b, slice(start, start + nb))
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
