"""AMPS-style split and merge of abstract regions (Sec. 3.1, after Kochenderfer's AMPS).

*Split* a region when the outcomes of one skill started there disagree in a way that
depends on *where* in the region it started: the same skill leads to different values or
different successors. *Merge* neighbouring regions whose greedy skill is the same for
every drive and whose values are within ``merge_epsilon``: the policy cannot tell them
apart, so keeping them separate only costs data.

Split test for a region ``s'`` and a skill ``b`` with at least ``min_samples`` own
experiences (outcome ``y_i``, start ``z_i`` in normalised observation space):

1. outcomes: the value sample ``y_i = r_{i,d} + γ^{τ_i} V_d(s_i)`` for each drive ``d``
   (``criterion`` "value") and the indicator "ended in the most frequent successor"
   (``criterion`` "successor");
2. candidate two-way partitions of the region, found by the exact optimal 2-means cut of
   a 1-D outcome: (a) of the region's prototypes by their experiences' mean outcome
   (weighted by counts), and (b) of the experiences themselves, whose two centroids become
   new prototypes (needed when the region has a single prototype), either beside the old
   prototypes or replacing those old prototypes that the experiences fall nearest to
   (a prototype in the middle of a region would otherwise keep a mixed cell);
3. the candidate is judged on the partition it *induces* (each experience goes to the
   part of its nearest prototype), so an outcome difference that does not depend on the
   starting place (pure noise) is not rewarded;
4. accept if both parts have ``min_part`` experiences, the variance reduction
   ``1 - SS_within / SS_total`` of the outcome is at least ``min_gain``, and the test is
   significant at ``alpha`` after a Bonferroni correction over the candidates tried for the
   region: Welch's t-test for values, a chi-square test of part versus successor region
   for successors.

At most one split (the most significant) per region per call.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from sporadic.strategy.abstraction import AbstractionEvent, NearestNeighbourAbstraction
from sporadic.strategy.smdp import SMDPModel

__all__ = ["SPLIT_CRITERIA", "MergeGroup", "SplitMergeRules", "SplitProposal"]

#: Outcome criteria accepted by :class:`SplitMergeRules`.
SPLIT_CRITERIA = ("value", "successor", "both")


@dataclass(frozen=True)
class SplitProposal:
    """A tested split of one region (see :meth:`SplitMergeRules.propose_splits`).

    Attributes
    ----------
    region, action : int
        The region and the skill whose outcomes disagree.
    criterion : str
        ``"value"`` or ``"successor"``.
    drive : int or None
        The drive whose value samples disagree (value criterion).
    p_value : float
        Uncorrected p-value of the test on the induced partition.
    gain : float
        Variance reduction of the outcome by the partition, in [0, 1].
    n_samples : int
    prototypes : tuple of int
        The region's prototype indices when the proposal was made.
    prototype_parts : tuple of int
        Part (0 or 1) of each of those prototypes.
    new_prototypes : ndarray of shape (k, d)
        Raw observations to add as prototypes, k = 0 or 2.
    new_parts : tuple of int
        Part of each new prototype.
    removed_prototypes : tuple of int
        Old prototypes the new ones replace (removed after the split).
    version : int
        ``version_`` of the abstraction the proposal was computed on.
    """

    region: int
    action: int
    criterion: str
    drive: int | None
    p_value: float
    gain: float
    n_samples: int
    prototypes: tuple[int, ...]
    prototype_parts: tuple[int, ...]
    new_prototypes: np.ndarray
    new_parts: tuple[int, ...]
    removed_prototypes: tuple[int, ...]
    version: int


@dataclass(frozen=True)
class MergeGroup:
    """Regions to merge into one (ids at proposal time), with their largest value gap."""

    regions: tuple[int, ...]
    value_gap: float
    version: int


@dataclass(frozen=True, kw_only=True)
class SplitMergeRules:
    """The split and merge rules (see the module docstring for the split test).

    Parameters
    ----------
    alpha : float, default 0.01
        Significance level of a split (before the Bonferroni correction).
    min_samples : int, default 10
        Own experiences of a (region, skill) needed before it is tested.
    min_part : int, default 3
        Experiences each part of a split must get.
    min_gain : float, default 0.25
        Variance reduction a split must achieve.
    criterion : {"value", "successor", "both"}, default "both"
    merge_epsilon : float, default 0.05
        Neighbouring regions merge if every drive's greedy skill is the same and every
        drive's value differs by at most this, across the whole merged group.
    merge_radius : float, optional
        Regions are neighbours if they have prototypes within this distance (normalised
        units); default ``2 * novelty_radius`` of the abstraction.
    """

    alpha: float = 0.01
    min_samples: int = 10
    min_part: int = 3
    min_gain: float = 0.25
    criterion: str = "both"
    merge_epsilon: float = 0.05
    merge_radius: float | None = None

    def __post_init__(self) -> None:
        alpha, min_samples, min_part = self.alpha, self.min_samples, self.min_part
        min_gain, criterion, merge_epsilon = self.min_gain, self.criterion, self.merge_epsilon
        if criterion not in SPLIT_CRITERIA:
            raise ValueError(f"criterion: expected one of {SPLIT_CRITERIA}; got {criterion!r}")
        if not 0 < alpha < 1:
            raise ValueError(f"alpha: expected a significance level in (0, 1); got {alpha!r}")
        if min_part < 2 or min_samples < 2 * min_part:
            raise ValueError(
                f"min_part must be >= 2 and min_samples >= 2 * min_part; got "
                f"min_part={min_part}, min_samples={min_samples}"
            )
        if not 0 <= min_gain < 1:
            raise ValueError(f"min_gain: expected a fraction in [0, 1); got {min_gain!r}")
        if not merge_epsilon >= 0:
            raise ValueError(f"merge_epsilon: expected >= 0; got {merge_epsilon!r}")

    # ------------------------------------------------------------------ splits
    def propose_splits(
        self, model: SMDPModel, values: np.ndarray, *, gamma: float
    ) -> list[SplitProposal]:
        """Test every (region, skill) and return the accepted splits, best per region.

        Parameters
        ----------
        model : SMDPModel
            Built on the current abstraction (``model.update()`` first).
        values : ndarray of shape (D, S)
            Value of each region for each drive (``DriveStrategies.values_``).
        gamma : float
            The discount per unit time used for the values.

        Returns
        -------
        list of SplitProposal
            Sorted by p-value.
        """
        model._check_fitted()
        ab, log = model.abstraction_, model.log_
        if model.abstraction_version_ != ab.version_ or model._n_seen != len(log):
            raise ValueError(
                "model is out of date with its abstraction or log; call "
                "model.update() (and replan) before proposing splits"
            )
        V = np.asarray(values, dtype=np.float64)
        S, D = model.n_states_, log.n_drives
        if V.shape != (D, S):
            raise ValueError(
                f"values: expected shape (n_drives, n_regions) = ({D}, {S}); got {V.shape}"
            )
        own = log.source_mask("own")
        sf, st = model.regions_from_, model.regions_to_
        z_from = ab.normalise(log.obs_from)
        z_proto = ab.normalise(ab.prototypes_)
        out = []
        # own experiences grouped by (region, skill), so that only tested groups cost time
        A = model.n_actions_
        own_idx = np.flatnonzero(own)
        key = sf[own_idx] * A + log.action[own_idx]
        order = own_idx[np.argsort(key, kind="stable")]
        bounds = np.searchsorted(np.sort(key), np.arange(S * A + 1))
        big = np.flatnonzero(np.diff(bounds) >= self.min_samples)
        for r in np.unique(big // A):
            r = int(r)
            best: SplitProposal | None = None
            trials: list[tuple[float, float, dict]] = []
            protos = ab.region_prototypes(r)
            for b in big[big // A == r] % A:
                b = int(b)
                idx = order[bounds[r * A + b] : bounds[r * A + b + 1]]
                outcomes: list[tuple[str, int | None, np.ndarray]] = []
                if self.criterion in ("value", "both"):
                    disc = gamma ** log.duration[idx]
                    for d in range(D):
                        y = log.rewards[idx, d] + disc * V[d, st[idx]]
                        outcomes.append(("value", d, y))
                if self.criterion in ("successor", "both"):
                    succ = st[idx]
                    if np.unique(succ).size > 1:
                        mode = np.bincount(succ).argmax()
                        outcomes.append(("successor", None, (succ == mode).astype(float)))
                X = z_from[idx]
                for kind, d, y in outcomes:
                    for cand in self._candidates(X, y, z_proto[protos]):
                        res = self._judge(kind, y, st[idx], cand["parts"])
                        if res is not None:
                            trials.append(
                                (
                                    res[0],
                                    res[1],
                                    {**cand, "kind": kind, "drive": d, "action": b, "n": idx.size},
                                )
                            )
                        else:
                            trials.append((1.0, 0.0, {}))
            m = max(1, len(trials))
            for p, gain, c in trials:
                if not c or p * m >= self.alpha or gain < self.min_gain:
                    continue
                if best is None or (p, -gain) < (best.p_value, -best.gain):
                    best = SplitProposal(
                        region=r,
                        action=int(c["action"]),
                        criterion=c["kind"],
                        drive=c["drive"],
                        p_value=float(p),
                        gain=float(gain),
                        n_samples=int(c["n"]),
                        prototypes=tuple(int(i) for i in protos),
                        prototype_parts=tuple(int(x) for x in c["proto_parts"]),
                        new_prototypes=ab.denormalise(c["new_z"]).reshape(-1, ab.dim),
                        new_parts=tuple(int(x) for x in c["new_parts"]),
                        removed_prototypes=tuple(int(protos[i]) for i in c["removed"]),
                        version=ab.version_,
                    )
            if best is not None:
                out.append(best)
        return sorted(out, key=lambda s: (s.p_value, -s.gain))

    @staticmethod
    def _candidates(X: np.ndarray, y: np.ndarray, P: np.ndarray) -> list[dict]:
        """Candidate partitions: of the prototypes (a) and by experience centroids (b)."""
        out = []
        near = cdist(X, P, "sqeuclidean").argmin(1)  # nearest prototype within the region
        counts = np.bincount(near, minlength=P.shape[0])
        has = np.flatnonzero(counts > 0)
        if has.size >= 2:
            means = np.bincount(near, weights=y, minlength=P.shape[0])[has] / counts[has]
            cut = _best_cut(means, counts[has].astype(float))
            if cut is not None:
                part_has = (means > cut).astype(np.int64)
                # prototypes without data follow their nearest prototype with data
                nn = cdist(P, P[has], "sqeuclidean").argmin(1)
                proto_parts = part_has[nn]
                proto_parts[has] = part_has
                out.append(
                    {
                        "parts": proto_parts[near],
                        "proto_parts": proto_parts,
                        "new_z": np.empty((0, X.shape[1])),
                        "new_parts": (),
                        "removed": np.empty(0, np.int64),
                    }
                )
        cut = _best_cut(y, np.ones_like(y))
        if cut is not None:
            g = y > cut
            c = np.stack([X[~g].mean(0), X[g].mean(0)])
            if not np.allclose(c[0], c[1]):
                proto_parts = cdist(P, c, "sqeuclidean").argmin(1)
                for removed in (np.empty(0, np.int64), has):
                    keep = np.setdiff1d(np.arange(P.shape[0]), removed)
                    allp = np.vstack([P[keep], c])
                    allparts = np.r_[proto_parts[keep], 0, 1]
                    parts = allparts[cdist(X, allp, "sqeuclidean").argmin(1)]
                    out.append(
                        {
                            "parts": parts,
                            "proto_parts": proto_parts,
                            "new_z": c,
                            "new_parts": (0, 1),
                            "removed": removed,
                        }
                    )
        return out

    def _judge(
        self, kind: str, y: np.ndarray, succ: np.ndarray, parts: np.ndarray
    ) -> tuple[float, float] | None:
        """(p-value, variance reduction) of the induced partition, or None if too small."""
        n1 = int(parts.sum())
        n0 = parts.size - n1
        if min(n0, n1) < self.min_part:
            return None
        sst = float(((y - y.mean()) ** 2).sum())
        if sst <= 0:
            return None
        a, b = y[parts == 0], y[parts == 1]
        ssw = float(((a - a.mean()) ** 2).sum() + ((b - b.mean()) ** 2).sum())
        gain = max(0.0, 1.0 - ssw / sst)
        if kind == "value":
            p = _welch_p(a, b)
        else:
            cols = np.unique(succ, return_inverse=True)[1]
            table = np.zeros((2, cols.max() + 1))
            np.add.at(table, (parts, cols), 1.0)
            from scipy import stats  # here, not at import: scipy.stats loads in about 1 s

            p = float(stats.chi2_contingency(table).pvalue)
        return p, gain

    def apply_splits(
        self, abstraction: NearestNeighbourAbstraction, proposals: Sequence[SplitProposal]
    ) -> list[AbstractionEvent]:
        """Apply proposals (from one :meth:`propose_splits` call) to the abstraction.

        Returns
        -------
        list of AbstractionEvent
            The events the splits logged (prototype additions and splits).
        """
        n0 = len(abstraction.events_)
        regions = [p.region for p in proposals]
        if len(set(regions)) != len(regions):
            raise ValueError("proposals: at most one split per region per round")
        for prop in proposals:
            current = tuple(int(i) for i in abstraction.region_prototypes(prop.region))
            if current != prop.prototypes:
                raise ValueError(
                    f"proposal for region {prop.region} is stale: the region's prototypes "
                    f"changed since it was made (version {prop.version}, now "
                    f"{abstraction.version_}); propose again"
                )
            groups: list[list[int]] = [[], []]
            for i, part in zip(prop.prototypes, prop.prototype_parts, strict=True):
                groups[part].append(i)
            for obs, part in zip(prop.new_prototypes, prop.new_parts, strict=True):
                idx, _ = abstraction.add_prototype(obs, region=prop.region)
                groups[part].append(idx)
            abstraction.split(prop.region, groups)
        # removals shift prototype indices, so they come after all the splits
        abstraction.remove_prototypes([i for p in proposals for i in p.removed_prototypes])
        return abstraction.events_[n0:]

    # ------------------------------------------------------------------ merges
    def propose_merges(
        self,
        abstraction: NearestNeighbourAbstraction,
        policies: np.ndarray,
        values: np.ndarray,
    ) -> list[MergeGroup]:
        """Groups of neighbouring regions with the same greedy skills and close values.

        Parameters
        ----------
        abstraction : NearestNeighbourAbstraction
            The regions (its neighbour pairs decide what may merge).
        policies : ndarray of shape (D, S)
            Greedy skill per drive and region (-1: nothing tried there; never merged).
        values : ndarray of shape (D, S)
            Value per drive and region.

        Returns
        -------
        list of MergeGroup
            Disjoint groups of >= 2 regions. Pairs are joined greedily from the closest
            values, and only while every drive's value range in the group stays within
            ``merge_epsilon``.
        """
        pol = np.asarray(policies)
        V = np.asarray(values, dtype=np.float64)
        S = abstraction.n_regions_
        if pol.ndim != 2 or pol.shape[1] != S or V.shape != pol.shape:
            raise ValueError(
                f"policies and values: expected equal shapes (D, {S}); got "
                f"{pol.shape} and {V.shape}"
            )
        pairs = abstraction.neighbours(self.merge_radius)
        if pairs.size == 0:
            return []
        a, b = pairs[:, 0], pairs[:, 1]
        same = np.all(pol[:, a] == pol[:, b], axis=0) & np.all(pol[:, a] >= 0, axis=0)
        gap = np.abs(V[:, a] - V[:, b]).max(axis=0)
        ok = same & (gap <= self.merge_epsilon)
        order = np.flatnonzero(ok)[np.argsort(gap[ok], kind="stable")]
        parent = np.arange(S)
        lo, hi = V.copy(), V.copy()  # per-drive value range of each group, at its root

        def root(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for k in order:
            ra, rb = root(int(a[k])), root(int(b[k]))
            if ra == rb:
                continue
            nlo = np.minimum(lo[:, ra], lo[:, rb])
            nhi = np.maximum(hi[:, ra], hi[:, rb])
            if np.all(nhi - nlo <= self.merge_epsilon):
                keep, gone = min(ra, rb), max(ra, rb)
                parent[gone] = keep
                lo[:, keep], hi[:, keep] = nlo, nhi
        roots = np.array([root(i) for i in range(S)])
        groups = []
        for rt in np.unique(roots):
            members = np.flatnonzero(roots == rt)
            if members.size >= 2:
                groups.append(
                    MergeGroup(
                        tuple(int(m) for m in members),
                        float((hi[:, rt] - lo[:, rt]).max()),
                        abstraction.version_,
                    )
                )
        return groups

    def apply_merges(
        self, abstraction: NearestNeighbourAbstraction, groups: Sequence[MergeGroup]
    ) -> np.ndarray:
        """Merge each group into its lowest id.

        Returns
        -------
        mapping : ndarray of shape (S_before,)
            ``mapping[old_region] = new_region`` over all the merges.
        """
        S0 = abstraction.n_regions_
        if groups and any(g.version != abstraction.version_ for g in groups):
            raise ValueError(
                "merge groups are stale: the abstraction changed since they "
                "were proposed; propose again"
            )
        cur = np.arange(S0)
        for g in groups:
            members = sorted(g.regions)
            for m in members[:0:-1]:
                _, mapping = abstraction.merge(int(cur[members[0]]), int(cur[m]))
                cur = mapping[cur]
        return cur


def _best_cut(v: np.ndarray, w: np.ndarray) -> float | None:
    """Threshold of the optimal weighted 2-means split of 1-D values (exact), or None."""
    order = np.argsort(v, kind="stable")
    vs, ws = v[order], w[order]
    distinct = np.flatnonzero(vs[1:] > vs[:-1])  # cut after position j
    if distinct.size == 0:
        return None
    cw, cs = np.cumsum(ws), np.cumsum(ws * vs)
    W, T = cw[-1], cs[-1]
    wl, sl = cw[distinct], cs[distinct]
    wr, sr = W - wl, T - sl
    between = wl * wr / W * (sl / wl - sr / wr) ** 2
    j = distinct[int(np.argmax(between))]
    return float(0.5 * (vs[j] + vs[j + 1]))


def _welch_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Welch t-test p-value; exact 0 or 1 when both groups are constant."""
    na, nb = a.size, b.size
    va, vb = a.var(ddof=1), b.var(ddof=1)
    diff = float(a.mean() - b.mean())
    se2 = va / na + vb / nb
    if se2 == 0.0:
        return 0.0 if diff != 0.0 else 1.0
    t = abs(diff) / np.sqrt(se2)
    df = se2**2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1))
    from scipy import stats

    return float(2.0 * stats.t.sf(t, df))
