"""Model variants of the LQG pilot for the real-data gap (issue 16, part 6), and their screening.

The paper's model (``"paper"``, the default everywhere else) trails the quasi-linear baseline by
0.6-1.4 points of condition-mean VAF on the AE2224-I data (docs/identification.md, Section 4).
Each variant changes one thing, as an option:

``rate``
    Visual rate perception: the displayed error's rate as a second visual channel with its own
    noise ``V_r`` (Optimal Control Model, Kleinman, Baron & Levison 1970;
    ``PilotTask(rate=True)``): one parameter more.
``hc_delay``
    The measured controlled element's pure delay (``ControlledElement.tau``, 13-18 ms on these
    data, which the baseline keeps) in the true controlled element and the driver's internal model,
    as a first-order Pade approximation ``(1 - tau s/2)/(1 + tau s/2)`` (at the highest excited
    frequency, 17.6 rad/s, and 18 ms its phase error is 2e-4 rad): no parameter more.
``rate+hc_delay``
    Both.
``noise_ratio``
    The remnant as noise-to-signal ratios (Optimal Control Model; Kleinman, Baron & Levison 1970,
    whose observation noise intensity is proportional to the variance of the observed signal, one
    ratio for every displayed and sensed quantity, and the motor noise proportional to the
    control's variance): each observation noise intensity (``V_e``, ``V_x``, ``V_r``,
    ``V_omega``) is ``rho_y`` times the RMS of the signal its channel senses in the data (the
    displayed error or target, the output, the error rate, the output rate), with one common
    ``rho_y`` (searched over the bounds of ``V_e``), and ``W`` is ``rho_u`` times the control's
    RMS (as already: ``fit.UNITS``). Without motion on a compensatory display (one observation
    channel) it is a reparameterisation of the same model set (a shifted search box); with motion,
    ``V_e`` and ``V_omega`` tied: one parameter fewer.
``weighted``
    The fit criterion: the periodic residuals at the excited bins weighted by the inverse remnant
    standard deviation there (``fit(method="weighted")``, the maximum-likelihood weighting for
    Gaussian remnant) instead of the time-domain VAF's equal weights; no parameter more.

Information criterion: BIC over the ``m`` real residuals at the excited bins (both models are fitted
there), ``BIC = m ln(SSE/m) + k ln m``; ``SSE`` is ``(1 - VAF_exc/100)`` times the same constant
for both models, so ``dBIC = m ln((100 - VAF_exc,LQG)/(100 - VAF_exc,QL)) + (k_LQG - k_QL) ln m``
(Schwarz 1978); negative favours the LQG variant.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import control
import numpy as np

from ..errors import FmuDriverError, ModelError
from ..model import DriverParams, PilotTask
from .ae2224i import VISUAL_FIXED, WINDOW
from .fit import BOUNDS, FitCase, FitResult, ParamSpace, _rms_through, fit, free_parameters
from .quasilinear import fit_quasilinear
from .vaf import excited_bins

VARIANTS = {"paper": {}, "rate": {"rate": True}, "hc_delay": {"hc_delay": True},
            "rate+hc_delay": {"rate": True, "hc_delay": True}, "noise_ratio": {"noise_ratio": True},
            "weighted": {"method": "weighted"}}
#: the observation noises tied by ``noise_ratio`` (one common ratio ``rho_y``)
OBSERVATION_NOISES = ("V_e", "V_x", "V_r", "V_omega")


def _options(variant: str) -> dict:
    if variant not in VARIANTS:
        raise ModelError(f"LQG variant must be one of {sorted(VARIANTS)}, got {variant!r}")
    return VARIANTS[variant]


def pade_delay(tau: float) -> control.TransferFunction:
    """First-order Pade approximation of ``exp(-tau s)`` (1 for ``tau = 0``).

    Parameters
    ----------
    tau : float
        Delay [s], >= 0.

    Returns
    -------
    control.TransferFunction
    """
    if tau <= 0:
        return control.tf([1.0], [1.0])
    return control.tf([-tau / 2.0, 1.0], [tau / 2.0, 1.0])


def variant_task(data, ce, motion: bool, variant: str = "paper", display: str = "compensatory") -> PilotTask:
    """The LQG pilot task of ``variant`` for measured data and an estimated controlled element.

    Parameters
    ----------
    data : TrackingData
        One run or the run average (the forcing's RMS sets ``W_t``, ``W_d``; ``fit.pilot_task_for``).
    ce : ControlledElement
        The estimated controlled element (its rational part, and its delay for ``hc_delay``).
    motion : bool
    variant : str
        A key of :data:`VARIANTS`.
    display : str
        ``"compensatory"`` or ``"pursuit"``.

    Returns
    -------
    PilotTask

    Raises
    ------
    ModelError
        For an unknown variant, or a task the model rejects.
    """
    opt = _options(variant)
    num, den = ce.tf()
    Hc = control.tf(list(num), list(den))
    base = PilotTask.delft(Hc, _rms_through(data.f_t, data.dt), _rms_through(data.f_d, data.dt, Hc),
                           motion=motion, display=display, rate=bool(opt.get("rate")))
    if not opt.get("hc_delay"):
        return base
    # the forcing model stays that of the rational part: Hf^2 / (Hc Pade) would have the Pade
    # zero as an unstable pole
    return PilotTask(Hc * pade_delay(float(ce.tau)), base.ft_shaping, base.fd_shaping, base.W_t, base.W_d,
                     motion=motion, display=display, rate=bool(opt.get("rate")))


@dataclass(frozen=True)
class RatioSpace(ParamSpace):
    """A :class:`ParamSpace` whose observation noises are one noise-to-signal ratio (``noise_ratio``).

    ``ties`` maps a free name (``"rho_y"``) to the parameters it sets; each is the ratio times its
    own scale, the RMS of the signal its channel senses in the data (:func:`sensed_rms`).  The
    ratio is reported as such (its scale is 1).
    """

    ties: dict = field(default_factory=dict)

    def for_cases(self, cases) -> "RatioSpace":
        """This space with the scales of ``cases``: :data:`fit.UNITS`, the tied noises by :func:`sensed_rms`.

        Parameters
        ----------
        cases : sequence of FitCase

        Returns
        -------
        RatioSpace
        """
        scales = dict(ParamSpace.for_cases(self, cases).scales)
        scales.update(sensed_rms(cases))
        return replace(self, scales=scales)

    def to_params(self, v):
        vals = dict(self.fixed)
        for n, x in zip(self.free, v):
            norm = 10.0 ** x if self.bounds[n][2] else float(x)
            for target in self.ties.get(n, (n,)):
                vals[target] = (self.scale(target) if n in self.ties else self.scale(n)) * norm
        return DriverParams(**vals)

    def to_vector(self, p):
        out = []
        for n in self.free:
            target = self.ties.get(n, (n,))[0]
            x = getattr(p, target) / self.scale(target)
            out.append(math.log10(x) if self.bounds[n][2] else x)
        return np.array(out)


def sensed_rms(cases) -> dict[str, float]:
    """RMS over the compared windows of what each observation noise acts on, pooled over ``cases``.

    ``V_e``: the displayed error ``f_t - x`` (pursuit: the target ``f_t``); ``V_x``: the output
    ``x``; ``V_r``: the error rate; ``V_omega``: the output rate (central differences).

    Parameters
    ----------
    cases : sequence of FitCase

    Returns
    -------
    dict of str to float

    Raises
    ------
    DataError
        If one of them is zero over every window.
    """
    from ..errors import DataError

    sig: dict[str, list[float]] = {n: [] for n in OBSERVATION_NOISES}
    for c in cases:
        w = c.data.window(c.window)
        ft, x = w.f_t, c.x_win
        e = ft - x
        pursuit = getattr(c.task, "display", "compensatory") == "pursuit"
        for name, y in (("V_e", ft if pursuit else e), ("V_x", x), ("V_r", np.gradient(e, w.dt)),
                        ("V_omega", np.gradient(x, w.dt))):
            sig[name].append(float(np.mean(y ** 2)))
    out = {n: math.sqrt(float(np.mean(v))) for n, v in sig.items()}
    bad = [n for n, v in out.items() if not v > 0]
    if bad:
        raise DataError(f"{', '.join(c.data.source for c in cases)}: the signals sensed through {bad} are zero over the window")
    return out


def variant_space(motion: bool, variant: str = "paper", display: str = "compensatory") -> ParamSpace:
    """The free parameters of ``variant`` (``V_r`` added for visual rate perception; the observation
    noises as one ratio ``rho_y`` for ``noise_ratio``).

    Parameters
    ----------
    motion : bool
    variant : str
    display : str

    Returns
    -------
    ParamSpace
        Without data scales (``fit`` sets them).
    """
    opt = _options(variant)
    free = free_parameters(motion, display)
    if opt.get("rate"):
        free = (*free, "V_r")
    fixed = {} if motion else dict(VISUAL_FIXED)
    if not opt.get("noise_ratio"):
        return ParamSpace(free, fixed=fixed)
    tied = tuple(n for n in free if n in OBSERVATION_NOISES)
    first = free.index(tied[0])
    free = (*free[:first], "rho_y", *(n for n in free[first:] if n not in tied))
    return RatioSpace(free, fixed=fixed, bounds={**BOUNDS, "rho_y": BOUNDS["V_e"]}, ties={"rho_y": tied})


def variant_method(variant: str, method: str = "periodic") -> str:
    """The fit criterion of ``variant``: its own (``weighted``) or ``method``.

    Parameters
    ----------
    variant : str
    method : str
        The criterion asked for (``fit``'s ``method``).

    Returns
    -------
    str

    Raises
    ------
    ModelError
        For a variant with its own criterion and a ``method`` other than ``"periodic"``.
    """
    own = _options(variant).get("method")
    if own is None:
        return method
    if method != "periodic":
        raise ModelError(f"LQG variant {variant!r} fits by method {own!r}; expected method 'periodic', got {method!r}")
    return own


def fit_variant(data, ce, motion: bool, variant: str = "paper", display: str = "compensatory", window: float = WINDOW,
                **fit_kwargs) -> tuple[FitResult, ParamSpace]:
    """Fit the LQG pilot of ``variant`` to one run (or the run average).

    Parameters
    ----------
    data : TrackingData
        One run (its last ``window`` seconds are compared and set the forcing's RMS).
    ce : ControlledElement or GivenPlant
        The controlled element (``hc_delay`` needs an estimated one, with its delay ``tau``).
    motion : bool
    variant : str
        A key of :data:`VARIANTS`.
    display : str
    window : float
        The compared window [s].
    **fit_kwargs
        Passed to :func:`fit.fit` (``method`` through :func:`variant_method`; ``x0`` a start).

    Returns
    -------
    FitResult, ParamSpace
        The fit and its space (``len(space.free)`` free parameters).

    Raises
    ------
    ModelError
        For an unknown variant, ``hc_delay`` without a delay, or a task the model rejects.
    """
    if _options(variant).get("hc_delay") and not hasattr(ce, "tau"):
        raise ModelError(f"LQG variant {variant!r} needs the estimated controlled element's delay; "
                         f"a given plant {ce.describe()} has none")
    kw = dict(fit_kwargs)
    kw["method"] = variant_method(variant, kw.get("method", "periodic"))
    space = variant_space(motion, variant, display)
    task = variant_task(data.window(window), ce, motion, variant, display)  # W_t, W_d over whole periods
    res = fit([FitCase(task, data, window)], space, **kw)
    return res, space


def nested_start(paper: DriverParams, data, motion: bool, variant: str, display: str = "compensatory",
                 window: float = WINDOW, at: float = 1.0) -> DriverParams:
    """The paper model's optimum as a start of a variant that contains it (``rate``: ``V_r`` at its
    upper bound, the rate channel drowned in its noise; or, ``at < 1``, a weaker rate noise).

    Parameters
    ----------
    paper : DriverParams
        The paper model's fit.
    data : TrackingData
    motion : bool
    variant : str
    display : str
    window : float
    at : float
        Where ``V_r`` starts in its (logarithmic) search box: 1 the upper bound (the paper's model
        up to a drowned channel), 0 the lower bound, 0.5 the geometric mean of the bounds.

    Returns
    -------
    DriverParams

    Raises
    ------
    ModelError
        For ``at`` outside [0, 1].
    """
    if not 0.0 <= at <= 1.0:
        raise ModelError(f"nested_start: at must be in [0, 1] (position of V_r in its log box), got {at!r}")
    if not _options(variant).get("rate"):
        return paper
    case = FitCase(None, data, window)  # the data scales need no task
    lo, hi = variant_space(motion, variant, display).for_cases([case]).limits("V_r")
    return paper.replace(V_r=float(lo * (hi / lo) ** at))


def delta_bic(vaf_exc_lqg: float, vaf_exc_ql: float, k_lqg: int, k_ql: int, m: int) -> float:
    """``BIC_LQG - BIC_QL`` over ``m`` residuals at the excited bins (module docstring).

    Parameters
    ----------
    vaf_exc_lqg, vaf_exc_ql : float
        VAF at the excited bins [%].
    k_lqg, k_ql : int
        Free parameters.
    m : int
        Real residuals (twice the excited bins).

    Returns
    -------
    float
    """
    return m * math.log((100.0 - vaf_exc_lqg) / (100.0 - vaf_exc_ql)) + (k_lqg - k_ql) * math.log(m)


def screen(folder: str | Path, variants: Sequence[str] = tuple(VARIANTS), subjects: Sequence[int] = (1, 2, 3, 4),
           conditions: Sequence[int] = (1, 2, 3, 4, 5, 6), signals: Sequence = ("avg",),
           fit_kwargs: dict | None = None, progress=None, seed_nested: bool = True,
           pattern: str | None = None, starts: dict | None = None, runs_from_avg: bool = False,
           on_row=None, nested_at: Sequence[float] = (1.0,)) -> list[dict]:
    """Fit the baseline and every variant to the AE2224-I signals; one row per signal.

    Parameters
    ----------
    folder : path-like
        The data set's folder (file names by ``pattern``).
    variants : sequence of str
        Keys of :data:`VARIANTS`.
    subjects, conditions : sequence of int
    signals : sequence
        ``"avg"`` (the 5-run average) and/or 0-based run indices.
    fit_kwargs : dict, optional
        Passed to :func:`fit.fit` (``progress`` is forced off).
    progress : callable, optional
        Called with one line per signal.
    seed_nested : bool
        Start a variant that contains the paper's model (``rate``) from the paper's optimum
        (:func:`nested_start`; ``"paper"`` listed before it), so it cannot end below it.
    pattern : str, optional
        File names (:func:`ae2224i.find_file`; default its ``DEFAULT_PATTERN``).
    starts : dict, optional
        ``{(subject, condition): DriverParams}``: a start (``fit``'s ``x0``, put into DE's initial
        population) of the ``"paper"`` fit of every signal of that subject and condition, e.g. the
        paper optimum of the same subject's run-average fit, for cheap single-run fits (a variant
        containing the paper's model is then seeded from the paper fit by ``seed_nested``).
    runs_from_avg : bool
        Start the ``"paper"`` fit of each single run from the paper optimum of the run average fitted
        in the same call (``"avg"`` listed before the runs in ``signals``); overrides ``starts`` for
        the runs.
    on_row : callable, optional
        Called with each row as soon as it is done (e.g. to append it to a JSON-lines file).
    nested_at : sequence of float
        With ``seed_nested``: the starts of a variant containing the paper's model, the paper fit
        with ``V_r`` at these positions of its log box (:func:`nested_start`'s ``at``; all put into
        DE's initial population). The default, the upper bound alone, leaves a short search
        (few generations) on the paper's optimum where the rate channel's noise is flat; adding
        e.g. 0.7 and 0.5 starts it where the channel acts too.

    Returns
    -------
    list of dict
        ``subject``, ``condition``, ``signal``, ``m`` (real residuals), ``ql`` (VAF, VAF_exc, k) and
        per variant its VAF, VAF_exc, k, ``not_identified``, ``converged``, ``params``, ``seconds``,
        ``nfev`` and ``seeded`` (a start was given: ``starts``, ``runs_from_avg`` or ``seed_nested``;
        or ``error``).
    """
    from .ae2224i import DEFAULT_PATTERN, find_file
    from .controlled_element import fit_controlled_element
    from .data import load_ae2224i

    kw = {**(fit_kwargs or {}), "progress": None}
    rows = []
    for s in subjects:
        for c in conditions:
            d = load_ae2224i(find_file(folder, s, c, pattern or DEFAULT_PATTERN))
            ce = fit_controlled_element(d)
            motion = c > 3
            avg_paper = None
            for sig in signals:
                r = d.average() if sig == "avg" else d.run(int(sig))
                ql = fit_quasilinear(r, ce.freq_response, motion=motion, sigma=float(np.sign(ce.K)))
                m = 2 * excited_bins(r.f_t, r.f_d).size
                row = {"subject": s, "condition": c, "signal": sig, "m": m,
                       "ql": {"vaf": ql.vaf, "vaf_excited": ql.vaf_excited, "k": 6 + 2 * motion}}
                paper = None
                start = (starts or {}).get((s, c))
                if runs_from_avg and sig != "avg" and avg_paper is not None:
                    start = avg_paper
                for v in variants:
                    t0 = time.perf_counter()
                    try:
                        if seed_nested and paper is not None and _options(v).get("rate"):
                            x0 = [nested_start(paper, r, motion, v, at=a) for a in nested_at]
                        else:
                            x0 = start if v == "paper" else None
                        res, space = fit_variant(r, ce, motion, v, x0=x0, **kw)
                        if v == "paper":
                            paper = res.params
                            if sig == "avg":
                                avg_paper = res.params
                        row[v] = {"vaf": res.vaf[0], "vaf_excited": res.vaf_excited[0], "k": len(space.free),
                                  "not_identified": res.not_identified, "converged": res.converged,
                                  "params": res.params.as_dict(), "seconds": time.perf_counter() - t0,
                                  "seeded": x0 is not None, "nfev": res.nfev}
                    except FmuDriverError as exc:
                        row[v] = {"error": str(exc)}
                rows.append(row)
                if on_row:
                    on_row(row)
                if progress:
                    progress(f"subj{s} C{c} {sig}: QL {ql.vaf:.1f} | " + " | ".join(
                        f"{v} {row[v].get('vaf', float('nan')):.1f}" for v in variants))
    return rows


def markdown(rows: list[dict], variants: Sequence[str]) -> str:
    """Condition means (QL and each variant), mean per-fit differences, parameter counts and dBIC.

    Parameters
    ----------
    rows : list of dict
        From :func:`screen`.
    variants : sequence of str

    Returns
    -------
    str
        A Markdown table, one row per condition and signal kind.
    """
    head = "| C | signal | n | QL VAF (k) | " + " | ".join(f"{v} VAF (k) | {v} - QL [min, max] | {v} mean dBIC" for v in variants) + " |"
    out = [head, "|" + "---|" * (4 + 3 * len(variants))]
    for c in sorted({r["condition"] for r in rows}):
        for kind in ("avg", "single"):
            rc = [r for r in rows if r["condition"] == c and ((r["signal"] == "avg") == (kind == "avg"))]
            if not rc:
                continue
            ql = [r["ql"]["vaf"] for r in rc]
            cells = [f"C{c}", kind, str(len(rc)), f"{np.mean(ql):.2f} ({rc[0]['ql']['k']})"]
            for v in variants:
                ok = [r for r in rc if "vaf" in r.get(v, {})]
                if not ok:
                    cells += ["-", "-", "-"]
                    continue
                dv = [r[v]["vaf"] - r["ql"]["vaf"] for r in ok]
                bic = [delta_bic(r[v]["vaf_excited"], r["ql"]["vaf_excited"], r[v]["k"], r["ql"]["k"], r["m"]) for r in ok]
                cells += [f"{np.mean([r[v]['vaf'] for r in ok]):.2f} ({ok[0][v]['k']})",
                          f"{np.mean(dv):+.2f} [{min(dv):+.1f}, {max(dv):+.1f}]", f"{np.mean(bic):+.1f}"]
            out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)
