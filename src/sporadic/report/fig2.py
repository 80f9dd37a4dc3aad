"""The paper's Fig. 2: finding the simplest sufficient polynomial for one actuator.

One panel per polynomial degree tried by a fitted
:class:`~sporadic.skills.pipeline.SkillLearner`, from 0 up to the chosen degree: the
polynomial (fitted on the training part of the degree search) over two PCA dimensions as a
surface, the training representatives as points, and the held-out error in the title.
Drawn with matplotlib's Agg canvas (no display, no pyplot state).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sporadic.skills.pipeline import polynomial_design

__all__ = ["plot_fig2"]


def plot_fig2(
    learner: Any,
    path: str | os.PathLike[str],
    *,
    actuator: int | str = 0,
    dims: tuple[int, int] | str = "auto",
    grid: int = 30,
    dpi: int = 110,
) -> str:
    """Write Fig. 2 for one actuator of a fitted ``SkillLearner`` to a PNG file.

    Parameters
    ----------
    learner : SkillLearner
        Fitted.
    path : str or PathLike
        Output PNG path (its directory must exist).
    actuator : int or str
        Index or name (``learner.act_names_``) of the actuator component ``a_i``.
    dims : (int, int) or "auto"
        The two PCA dimensions on the axes; the others are held at 0 (their mean).
        ``"auto"``: the two along which the chosen polynomial varies most over the
        training points (each varied alone). With a single kept PCA dimension the panels
        show curves instead.
    grid : int
        Grid points per axis of the surface.
    dpi : int
        Resolution of the PNG (dots per inch).

    Returns
    -------
    str
        ``path``.
    """
    if not hasattr(learner, "selections_"):
        raise RuntimeError("plot_fig2 needs a fitted SkillLearner; call fit(traces, errors)")
    names = tuple(learner.act_names_)
    if isinstance(actuator, str):
        if actuator not in names:
            raise ValueError(f"actuator {actuator!r} is not one of {names}")
        i = names.index(actuator)
    else:
        i = int(actuator)
        if not 0 <= i < len(names):
            raise ValueError(f"actuator index {i} out of range for {len(names)} actuators")
    k = int(learner.n_components_)
    sel = learner.selections_[i]
    if k >= 2 and isinstance(dims, str):
        if dims != "auto":
            raise ValueError(f"dims must be two PCA dimensions or 'auto'; got {dims!r}")
        spread = []
        for j in range(k):
            Zj = np.zeros_like(learner.Z_)
            Zj[:, j] = learner.Z_[:, j]
            spread.append(float(np.var(polynomial_design(Zj, learner.powers_[i])
                                       @ learner.coefs_[i])))
        d0, d1 = sorted(int(j) for j in np.argsort(spread)[::-1][:2])
    elif k >= 2:
        d0, d1 = (int(d) for d in dims)
        if d0 == d1 or not (0 <= d0 < k and 0 <= d1 < k):
            raise ValueError(f"dims must be two different PCA dimensions below {k}; got {dims}")
    trials = sel.trials[: sel.degree + 1]
    Z, y, train = learner.Z_, learner.targets_[:, i], learner.train_mask_
    n = len(trials)
    fig = Figure(figsize=(3.6 * n, 3.6 if k >= 2 else 3.0), dpi=dpi)
    FigureCanvasAgg(fig)
    for d, (powers, coef) in enumerate(trials):
        err = sel.heldout_errors[d]
        title = f"d = {d}   held-out RMSE {err:.3g}"
        if k >= 2:
            ax = fig.add_subplot(1, n, d + 1, projection="3d")
            g0 = np.linspace(Z[:, d0].min(), Z[:, d0].max(), grid)
            g1 = np.linspace(Z[:, d1].min(), Z[:, d1].max(), grid)
            G0, G1 = np.meshgrid(g0, g1)
            Zg = np.zeros((G0.size, k))
            Zg[:, d0], Zg[:, d1] = G0.ravel(), G1.ravel()
            F = (polynomial_design(Zg, powers) @ coef).reshape(G0.shape)
            ax.plot_surface(G0, G1, F, cmap="viridis", alpha=0.75, linewidth=0)
            ax.scatter(Z[train, d0], Z[train, d1], y[train], s=4, c="k", depthshade=False)
            ax.set_xlabel(f"PC {d0 + 1}")
            ax.set_ylabel(f"PC {d1 + 1}")
            ax.set_zlabel(names[i])
        else:
            ax = fig.add_subplot(1, n, d + 1)
            g = np.linspace(Z[:, 0].min(), Z[:, 0].max(), grid * 4)
            F = polynomial_design(g[:, None], powers) @ coef
            ax.scatter(Z[train, 0], y[train], s=4, c="k")
            ax.plot(g, F, c="C0")
            ax.set_xlabel("PC 1")
            ax.set_ylabel(names[i])
        chosen = " (chosen)" if d == sel.degree else ""
        ax.set_title(title + chosen, fontsize=8)
    fig.suptitle(
        f"Fig. 2: simplest polynomial for '{names[i]}' over the PCA space "
        f"({learner.n_clusters_} traces, {k} PCA dims)", fontsize=9,
    )
    out = os.fspath(path)
    fig.savefig(out, format="png")
    return out
