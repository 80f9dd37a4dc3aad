"""Nearest-neighbour state abstraction with split and merge (Sec. 3.1).

Abstract regions are sets of labelled prototype observations; an observation belongs to
the region of its nearest prototype in a normalised observation space
``z = (o - offset) / scale``. Regions are numbered ``0 .. n_regions - 1`` without gaps,
so a region id is directly an SMDP state index; a merge renumbers the regions above the
removed one and records the old-to-new mapping in its event.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from sporadic._checks import check_id

__all__ = ["AbstractionEvent", "EVENT_KINDS", "NearestNeighbourAbstraction"]

#: Kinds of :class:`AbstractionEvent`.
EVENT_KINDS = ("add_prototype", "remove_prototypes", "split", "merge")

_CHUNK = 2048  # observations per block in log_emission, bounds memory to _CHUNK x n_proto


@dataclass(frozen=True)
class AbstractionEvent:
    """One change of a :class:`NearestNeighbourAbstraction`.

    Attributes
    ----------
    kind : {"add_prototype", "remove_prototypes", "split", "merge"}
    version : int
        The abstraction's ``version_`` after the change.
    regions : tuple of int
        ``add_prototype``: ``(region,)``; ``split``: ``(region, new_1, ...)`` (the first part
        keeps ``region``); ``merge``: ``(kept, removed)`` in the ids before the merge.
    prototypes : tuple of int
        Prototype indices involved (the added one; the removed ones, in the indices
        before the removal, after which later prototypes shift down; the moved ones).
    mapping : tuple of int or None
        ``merge`` only: ``mapping[old_region] = new_region``.
    new_region : bool
        ``add_prototype`` only: whether the prototype opened a new region.
    """

    kind: str
    version: int
    regions: tuple[int, ...]
    prototypes: tuple[int, ...] = ()
    mapping: tuple[int, ...] | None = None
    new_region: bool = False

    def to_dict(self) -> dict:
        """JSON-ready form (see :func:`sporadic.strategy.save_strategy`)."""
        return {
            "kind": self.kind,
            "version": self.version,
            "regions": list(self.regions),
            "prototypes": list(self.prototypes),
            "mapping": None if self.mapping is None else list(self.mapping),
            "new_region": self.new_region,
        }

    @classmethod
    def from_dict(cls, d: dict) -> AbstractionEvent:
        """Inverse of :meth:`to_dict`."""
        return cls(
            kind=str(d["kind"]),
            version=int(d["version"]),
            regions=tuple(int(r) for r in d["regions"]),
            prototypes=tuple(int(p) for p in d["prototypes"]),
            mapping=None if d["mapping"] is None else tuple(int(m) for m in d["mapping"]),
            new_region=bool(d["new_region"]),
        )


@dataclass
class _State:
    protos: np.ndarray  # (n, d) raw observations
    labels: np.ndarray  # (n,) region of each prototype
    n_regions: int
    events: list[AbstractionEvent] = field(default_factory=list)
    version: int = 0


class NearestNeighbourAbstraction:
    r"""Abstract regions as labelled prototypes; nearest prototype decides the region.

    Parameters
    ----------
    scale : array_like of shape (d,)
        Per-dimension scale of the normalisation ``z = (o - offset) / scale`` (> 0), e.g.
        each observation dimension's range, so that distances are comparable across
        dimensions.
    offset : array_like of shape (d,), optional
        Subtracted before scaling; default 0 (distances do not depend on it).
    novelty_radius : float, default 0.25
        In normalised units: :meth:`extend` adds an observation as a new prototype if it is
        farther than this from every prototype.
    bandwidth : float, optional
        Standard deviation ``h`` of the emission kernel in normalised units; default
        ``novelty_radius`` (an observation at the novelty radius from a lone prototype has
        ``exp(-1/2)`` of the peak density).

    Attributes
    ----------
    prototypes_ : ndarray of shape (n_prototypes, d)
        Prototype observations (raw, not normalised).
    labels_ : ndarray of shape (n_prototypes,)
        Region of each prototype.
    n_regions_ : int
    events_ : list of AbstractionEvent
        Every change, in order.
    version_ : int
        Incremented by every change; models built on the abstraction compare it.

    Examples
    --------
    >>> import numpy as np
    >>> ab = NearestNeighbourAbstraction(scale=[1.0, 1.0], novelty_radius=0.5)
    >>> ab.extend(np.array([[0.0, 0.0], [0.1, 0.0], [2.0, 0.0]])).tolist()
    [0, 1]
    >>> ab.region_of(np.array([1.9, 0.2])), ab.region_of(np.array([[0.2, 0.0]])).tolist()
    (1, [0])
    >>> np.exp(ab.log_region_posterior(np.array([[1.0, 0.0]]))).round(3).tolist()
    [[0.5, 0.5]]
    """

    def __init__(
        self,
        scale: Sequence[float] | np.ndarray,
        offset: Sequence[float] | np.ndarray | None = None,
        *,
        novelty_radius: float = 0.25,
        bandwidth: float | None = None,
    ) -> None:
        self.scale = scale
        self.offset = offset
        self.novelty_radius = novelty_radius
        self.bandwidth = bandwidth
        sc = np.asarray(scale, dtype=np.float64)
        if sc.ndim != 1 or sc.size == 0:
            raise ValueError(
                f"scale: expected a 1-D array of per-dimension scales; got shape {sc.shape}"
            )
        if not np.all(np.isfinite(sc)) or sc.min() <= 0:
            raise ValueError(f"scale: every entry must be finite and > 0; got {sc.tolist()}")
        off = np.zeros_like(sc) if offset is None else np.asarray(offset, dtype=np.float64)
        if off.shape != sc.shape or not np.all(np.isfinite(off)):
            raise ValueError(
                f"offset: expected a finite array of shape {sc.shape} like scale; got {off.shape}"
            )
        r = float(novelty_radius)
        if not np.isfinite(r) or r <= 0:
            raise ValueError(f"novelty_radius: expected a positive float; got {novelty_radius!r}")
        h = r if bandwidth is None else float(bandwidth)
        if not np.isfinite(h) or h <= 0:
            raise ValueError(f"bandwidth: expected a positive float or None; got {bandwidth!r}")
        self._scale, self._offset, self._radius, self._h = sc, off, r, h
        self._s = _State(protos=np.empty((0, sc.size)), labels=np.empty(0, np.int64), n_regions=0)
        self._tree: cKDTree | None = None

    @classmethod
    def from_ranges(
        cls, low: Sequence[float] | np.ndarray, high: Sequence[float] | np.ndarray, **kwargs
    ) -> NearestNeighbourAbstraction:
        """Normalise each dimension by its range: ``offset=low``, ``scale=high-low``."""
        lo, hi = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        if lo.shape != hi.shape or not np.all(hi > lo):
            raise ValueError(
                f"from_ranges: need high > low elementwise with equal shapes; got "
                f"low={lo.tolist()}, high={hi.tolist()}"
            )
        return cls(scale=hi - lo, offset=lo, **kwargs)

    # ------------------------------------------------------------------ attributes
    @property
    def dim(self) -> int:
        """Observation dimension ``d``."""
        return int(self._scale.size)

    @property
    def prototypes_(self) -> np.ndarray:
        """Prototype observations (raw), shape (n_prototypes, d)."""
        return self._s.protos

    @property
    def labels_(self) -> np.ndarray:
        """Region of each prototype, shape (n_prototypes,)."""
        return self._s.labels

    @property
    def n_regions_(self) -> int:
        """Number of regions."""
        return self._s.n_regions

    @property
    def n_prototypes_(self) -> int:
        """Number of prototypes."""
        return int(self._s.labels.size)

    @property
    def events_(self) -> list[AbstractionEvent]:
        """Every change so far, in order."""
        return self._s.events

    @property
    def version_(self) -> int:
        """Number of changes so far."""
        return self._s.version

    @property
    def effective_bandwidth(self) -> float:
        """The emission kernel's ``h`` (``bandwidth`` or its default)."""
        return self._h

    # ------------------------------------------------------------------ queries
    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """``z = (o - offset) / scale`` for an array whose last axis has length ``d``."""
        return (np.asarray(obs, dtype=np.float64) - self._offset) / self._scale

    def denormalise(self, z: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`normalise`."""
        return np.asarray(z, dtype=np.float64) * self._scale + self._offset

    def _check_obs(self, obs: object, name: str = "obs") -> tuple[np.ndarray, bool]:
        o = np.asarray(obs, dtype=np.float64)
        single = o.ndim == 1
        o2 = o[None, :] if single else o
        if o2.ndim != 2 or o2.shape[1] != self.dim:
            raise ValueError(
                f"{name}: expected shape ({self.dim},) or (n, {self.dim}); got {o.shape}"
            )
        if not np.all(np.isfinite(o2)):
            raise ValueError(
                f"{name}: contains NaN or inf; encode a missing percept with an "
                f"explicit flag dimension, not NaN"
            )
        return o2, single

    def _require_prototypes(self) -> None:
        if self.n_prototypes_ == 0:
            raise ValueError(
                "the abstraction has no prototypes yet; call extend(obs) or "
                "add_prototype(obs) first"
            )

    def _get_tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.normalise(self._s.protos))
        return self._tree

    def nearest_prototype(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (normalised units) to, and index of, the nearest prototype.

        Parameters
        ----------
        obs : ndarray of shape (d,) or (n, d)
            Raw observations.

        Returns
        -------
        dist, index : ndarray of shape () or (n,)
        """
        o2, single = self._check_obs(obs)
        self._require_prototypes()
        d, i = self._get_tree().query(self.normalise(o2), k=1)
        d, i = np.asarray(d, dtype=np.float64), np.asarray(i, dtype=np.int64)
        return (d[0], i[0]) if single else (d, i)

    def region_of(self, obs: np.ndarray) -> int | np.ndarray:
        """Region of the nearest prototype.

        Parameters
        ----------
        obs : ndarray of shape (d,) or (n, d)
            Raw observations.

        Returns
        -------
        int for one observation, ndarray of shape (n,) of int64 for many
        """
        o2, single = self._check_obs(obs)
        self._require_prototypes()
        _, idx = self._get_tree().query(self.normalise(o2), k=1)
        reg = self._s.labels[np.asarray(idx, dtype=np.int64)]
        return int(reg[0]) if single else reg

    def region_prototypes(self, region: int) -> np.ndarray:
        """Indices of the prototypes of ``region``."""
        self._check_region(region, "region")
        return np.flatnonzero(self._s.labels == region)

    def representative(self, region: int) -> np.ndarray:
        """The region's medoid prototype (nearest to its prototypes' mean), raw, shape (d,)."""
        idx = self.region_prototypes(region)
        z = self.normalise(self._s.protos[idx])
        k = int(np.argmin(((z - z.mean(0)) ** 2).sum(1)))
        return self._s.protos[idx[k]].copy()

    def neighbours(self, radius: float | None = None) -> np.ndarray:
        """Pairs of regions with prototypes within ``radius`` of each other.

        Parameters
        ----------
        radius : float, optional
            Normalised units; default ``2 * novelty_radius``.

        Returns
        -------
        ndarray of shape (K, 2)
            Sorted unique pairs ``r1 < r2``.
        """
        rad = 2.0 * self._radius if radius is None else float(radius)
        if self.n_prototypes_ < 2:
            return np.empty((0, 2), dtype=np.int64)
        pairs = self._get_tree().query_pairs(rad, output_type="ndarray")
        if pairs.size == 0:
            return np.empty((0, 2), dtype=np.int64)
        reg = self._s.labels[pairs]
        reg = reg[reg[:, 0] != reg[:, 1]]
        return np.unique(np.sort(reg, axis=1), axis=0).astype(np.int64)

    # ------------------------------------------------------------------ emissions
    def log_emission(self, obs: np.ndarray) -> np.ndarray:
        r"""Log emission density ``log P(o | s)`` of every observation under every region.

        Each region is a proper density over the observation space: an equal-weight
        mixture of isotropic Gaussians of standard deviation ``h`` (``effective_bandwidth``)
        in normalised units, one at each of its prototypes ``μ_k``:

            P(o | s) = (1/|K_s|) Σ_{k∈K_s} N(z; μ_k, h² I) / Π_i scale_i,   z = (o - offset)/scale

        It falls with the distance to the region's prototypes and is dominated by the
        nearest one. A proper density (rather than weights normalised over regions) keeps
        an observation that is far from *every* prototype visibly unlikely, which is what
        a recogniser needs to notice that the demonstrator is somewhere it has never been;
        :meth:`log_region_posterior` gives the normalised-over-regions version.

        Parameters
        ----------
        obs : ndarray of shape (T, d) or (d,)
            Raw observations.

        Returns
        -------
        ndarray of shape (T, n_regions) (or (n_regions,) for one observation)
        """
        o2, single = self._check_obs(obs)
        self._require_prototypes()
        z = self.normalise(o2)
        mu = self.normalise(self._s.protos)
        order = np.argsort(self._s.labels, kind="stable")
        mu, lab = mu[order], self._s.labels[order]
        starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
        counts = np.diff(np.r_[starts, lab.size])
        d, h = self.dim, self._h
        const = -0.5 * d * np.log(2.0 * np.pi * h * h) - np.log(self._scale).sum()
        out = np.empty((z.shape[0], self.n_regions_))
        for a in range(0, z.shape[0], _CHUNK):
            L = cdist(z[a : a + _CHUNK], mu, "sqeuclidean") * (-0.5 / (h * h))
            m = np.maximum.reduceat(L, starts, axis=1)
            s = np.add.reduceat(np.exp(L - np.repeat(m, counts, axis=1)), starts, axis=1)
            out[a : a + _CHUNK] = m + np.log(s) - np.log(counts) + const
        return out[0] if single else out

    def log_region_posterior(self, obs: np.ndarray) -> np.ndarray:
        """``log P(s | o)`` under a uniform prior over regions.

        :meth:`log_emission` normalised so that each row's ``logsumexp`` is 0; same shape.
        """
        le = self.log_emission(obs)
        m = le.max(axis=-1, keepdims=True)
        return le - (m + np.log(np.exp(le - m).sum(axis=-1, keepdims=True)))

    # ------------------------------------------------------------------ changes
    def _check_region(self, region: object, name: str) -> int:
        n = self.n_regions_
        return check_id(name, region, n, "region", lambda: (
            f"unknown region {region}; the abstraction has {n} regions (0..{n - 1})"))

    def _bump(self, event_kw: dict) -> AbstractionEvent:
        self._s.version += 1
        ev = AbstractionEvent(version=self._s.version, **event_kw)
        self._s.events.append(ev)
        self._tree = None
        return ev

    def add_prototype(self, obs: np.ndarray, region: int | None = None) -> tuple[int, int]:
        """Add one prototype to ``region``, or to a new region if ``region`` is None.

        Parameters
        ----------
        obs : ndarray of shape (d,)
            The prototype observation (raw).
        region : int, optional
            Existing region to add it to.

        Returns
        -------
        (prototype index, region)
        """
        o2, single = self._check_obs(obs)
        if not single:
            raise ValueError(
                f"obs: add_prototype takes one observation of shape ({self.dim},); "
                f"got {np.shape(obs)}; use extend() for many"
            )
        new = region is None
        r = self._s.n_regions if new else self._check_region(region, "region")
        self._s.protos = np.vstack([self._s.protos, o2])
        self._s.labels = np.r_[self._s.labels, r].astype(np.int64)
        if new:
            self._s.n_regions += 1
        idx = self.n_prototypes_ - 1
        self._bump(
            {"kind": "add_prototype", "regions": (r,), "prototypes": (idx,), "new_region": new}
        )
        return idx, r

    def extend(self, obs: np.ndarray, *, new_region: bool = True) -> np.ndarray:
        """Add the novel observations as prototypes.

        In order, every observation farther than ``novelty_radius`` from all prototypes
        (including those added earlier in the same call) becomes a prototype.

        Parameters
        ----------
        obs : ndarray of shape (n, d) or (d,)
            Raw observations.
        new_region : bool, default True
            True: each novel observation opens a region of its own (a novel situation is
            a new abstract state until merges say otherwise). False: it joins the region
            of its nearest prototype.

        Returns
        -------
        ndarray of int64
            Indices of the added prototypes.
        """
        o2, _ = self._check_obs(obs)
        z = self.normalise(o2)
        if self.n_prototypes_:
            dist, nn = self._get_tree().query(z, k=1)
            cand = np.flatnonzero(dist > self._radius)
        else:
            cand = np.arange(z.shape[0])
            dist = np.full(z.shape[0], np.inf)
            nn = np.zeros(z.shape[0], dtype=np.int64)
        added: list[int] = []
        for i in cand:  # only the novel ones; each is checked against those added before it
            best_d, best_r = float(dist[i]), None
            if self.n_prototypes_ and np.isfinite(best_d):
                best_r = int(self._s.labels[nn[i]])
            if added:
                za = self.normalise(self._s.protos[added])
                dd = np.sqrt(((za - z[i]) ** 2).sum(1))
                j = int(np.argmin(dd))
                if dd[j] <= self._radius:
                    continue
                if dd[j] < best_d:
                    best_d, best_r = float(dd[j]), int(self._s.labels[added[j]])
            idx, _ = self.add_prototype(o2[i], None if (new_region or best_r is None) else best_r)
            added.append(idx)
        return np.asarray(added, dtype=np.int64)

    def remove_prototypes(self, indices: Sequence[int]) -> None:
        """Remove prototypes; every region must keep at least one.

        Prototypes after a removed one shift down (their order is kept). Region ids do
        not change.

        Parameters
        ----------
        indices : sequence of int
            Prototype indices to remove.
        """
        idx = np.unique(np.asarray(indices, dtype=np.int64).ravel())
        if idx.size == 0:
            return
        if idx.min() < 0 or idx.max() >= self.n_prototypes_:
            raise ValueError(
                f"indices: prototype indices must be in 0..{self.n_prototypes_ - 1}; "
                f"got {idx.tolist()}"
            )
        keep = np.ones(self.n_prototypes_, dtype=bool)
        keep[idx] = False
        left = np.bincount(self._s.labels[keep], minlength=self.n_regions_)
        if (left == 0).any():
            r = int(np.flatnonzero(left == 0)[0])
            raise ValueError(
                f"indices: removing {idx.tolist()} would leave region {r} without "
                f"prototypes; merge the region away instead"
            )
        regions = tuple(int(r) for r in np.unique(self._s.labels[idx]))
        self._s.protos = self._s.protos[keep]
        self._s.labels = self._s.labels[keep]
        self._bump(
            {"kind": "remove_prototypes", "regions": regions, "prototypes": tuple(idx.tolist())}
        )

    def split(self, region: int, prototype_groups: Sequence[Sequence[int]]) -> list[int]:
        """Split ``region`` into parts given as groups of its prototype indices.

        Parameters
        ----------
        region : int
            The region to split.
        prototype_groups : sequence of >= 2 sequences of int
            A partition of ``region_prototypes(region)`` into non-empty groups.
            The first group keeps the id ``region``; the others get new ids
            ``n_regions_, n_regions_ + 1, ...`` (other ids do not change).

        Returns
        -------
        list of int
            The region ids of the parts, in the order of the groups.
        """
        r = self._check_region(region, "region")
        if len(prototype_groups) < 2:
            raise ValueError(
                f"prototype_groups: a split needs >= 2 groups; got {len(prototype_groups)}"
            )
        groups = [np.asarray(g, dtype=np.int64).ravel() for g in prototype_groups]
        if any(g.size == 0 for g in groups):
            raise ValueError("prototype_groups: every group must contain >= 1 prototype")
        allg = np.concatenate(groups)
        mine = self.region_prototypes(r)
        if allg.size != np.unique(allg).size or not np.array_equal(np.sort(allg), mine):
            raise ValueError(
                f"prototype_groups: must partition the {mine.size} prototypes of region {r} "
                f"({mine.tolist()}) exactly, each once; got {[g.tolist() for g in groups]}"
            )
        ids = [r] + list(range(self._s.n_regions, self._s.n_regions + len(groups) - 1))
        labels = self._s.labels.copy()
        for g, rid in zip(groups[1:], ids[1:], strict=True):
            labels[g] = rid
        self._s.labels = labels
        self._s.n_regions += len(groups) - 1
        self._bump({"kind": "split", "regions": tuple(ids), "prototypes": tuple(mine.tolist())})
        return ids

    def merge(self, r1: int, r2: int) -> tuple[int, np.ndarray]:
        """Merge two regions into the lower id; ids above the higher one shift down by 1.

        Returns
        -------
        kept : int
            The id of the merged region.
        mapping : ndarray of shape (old n_regions,)
            ``mapping[old_id] = new_id``; also stored in the event.
        """
        a, b = self._check_region(r1, "r1"), self._check_region(r2, "r2")
        if a == b:
            raise ValueError(f"merge: r1 and r2 are the same region {a}; nothing to merge")
        kept, gone = min(a, b), max(a, b)
        moved = np.flatnonzero(self._s.labels == gone)
        mapping = np.arange(self._s.n_regions, dtype=np.int64)
        mapping[gone] = kept
        mapping[gone + 1 :] -= 1
        self._s.labels = mapping[self._s.labels]
        self._s.n_regions -= 1
        self._bump(
            {
                "kind": "merge",
                "regions": (kept, gone),
                "prototypes": tuple(moved.tolist()),
                "mapping": tuple(mapping.tolist()),
            }
        )
        return kept, mapping

    # ------------------------------------------------------------------ persistence
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """(JSON-ready metadata, arrays) for :func:`sporadic.strategy.save_strategy`."""
        meta = {
            "novelty_radius": self._radius,
            "bandwidth": self.bandwidth,
            "n_regions": self.n_regions_,
            "version": self.version_,
            "events": [e.to_dict() for e in self.events_],
        }
        arrays = {
            "scale": self._scale.copy(),
            "offset": self._offset.copy(),
            "prototypes": self._s.protos.copy(),
            "labels": self._s.labels.copy(),
        }
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict[str, np.ndarray]) -> NearestNeighbourAbstraction:
        """Inverse of :meth:`get_state`."""
        ab = cls(
            scale=arrays["scale"],
            offset=arrays["offset"],
            novelty_radius=float(meta["novelty_radius"]),
            bandwidth=None if meta["bandwidth"] is None else float(meta["bandwidth"]),
        )
        protos = np.asarray(arrays["prototypes"], dtype=np.float64).reshape(-1, ab.dim)
        labels = np.asarray(arrays["labels"], dtype=np.int64)
        n_regions = int(meta["n_regions"])
        if labels.shape != (protos.shape[0],) or (
            labels.size and not np.array_equal(np.unique(labels), np.arange(n_regions))
        ):
            raise ValueError(
                "abstraction state: labels must cover regions 0..n_regions-1 "
                "with one label per prototype; the saved state is inconsistent"
            )
        ab._s = _State(
            protos=protos,
            labels=labels,
            n_regions=n_regions,
            events=[AbstractionEvent.from_dict(e) for e in meta["events"]],
            version=int(meta["version"]),
        )
        return ab
