"""tf chains: compose the transforms from one frame to another out of `/tf` and `/tf_static`."""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.adapters import Series
from contactlog.reconstruct.align import clean_stamps, interp_linear
from contactlog.reconstruct.quat import normalize, quat_conj, quat_mul, rotate, slerp

__all__ = ["Transform", "compose_chain", "tf_path"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Transform:
    """`parent_T_child` over time: translation (N, 3) and rotation (N, 4, x y z w)."""

    stamp_ns: NDArray[np.int64]
    position: FloatArray
    orientation: FloatArray

    def inverse(self) -> Transform:
        """`child_T_parent`."""
        q_inv = quat_conj(normalize(self.orientation))
        return Transform(self.stamp_ns, -rotate(q_inv, self.position), q_inv)

    def at(self, stamp_ns: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        """Translation and rotation at `stamp_ns` (linear and slerp; ends held)."""
        if self.stamp_ns.size == 1:
            n = stamp_ns.size
            return np.repeat(self.position, n, axis=0), np.repeat(self.orientation, n, axis=0)
        t0 = int(self.stamp_ns.min())
        clean = clean_stamps(self.stamp_ns, t0, "tf", max_backwards_s=np.inf)
        t_ref = (stamp_ns - t0).astype(np.float64) / 1e9
        pos = interp_linear(clean.t, self.position[clean.order], t_ref)
        quat = slerp(clean.t, self.orientation[clean.order], t_ref)
        return pos, quat


def _edges(series: Sequence[Series]) -> dict[tuple[str, str], Transform]:
    """(parent, child) -> its transform; several topics' messages of one edge are merged."""
    out: dict[tuple[str, str], Transform] = {}
    for s in series:
        key = (s.names[0], s.names[1])
        tr = Transform(
            np.asarray(s.stamp_ns, dtype=np.int64),
            np.asarray(s.values["position"], dtype=np.float64),
            np.asarray(s.values["orientation"], dtype=np.float64),
        )
        old = out.get(key)
        if old is not None:
            tr = Transform(
                np.concatenate([old.stamp_ns, tr.stamp_ns]),
                np.concatenate([old.position, tr.position]),
                np.concatenate([old.orientation, tr.orientation]),
            )
        out[key] = tr
    return out


def tf_path(
    edges: Sequence[tuple[str, str]], parent: str, child: str
) -> list[tuple[str, str, bool]] | None:
    """The edges from `parent` to `child` as (a, b, forward): forward means the stored
    transform is a_T_b; backward means it is stored as b_T_a. None when not connected."""
    links: dict[str, list[tuple[str, tuple[str, str], bool]]] = {}
    for a, b in edges:
        links.setdefault(a, []).append((b, (a, b), True))
        links.setdefault(b, []).append((a, (a, b), False))
    if parent not in links or child not in links:
        return None
    prev: dict[str, tuple[str, tuple[str, str], bool]] = {}
    queue = deque([parent])
    seen = {parent}
    while queue:
        frame = queue.popleft()
        if frame == child:
            break
        for nxt, edge, forward in links[frame]:
            if nxt not in seen:
                seen.add(nxt)
                prev[nxt] = (frame, edge, forward)
                queue.append(nxt)
    if child not in seen:
        return None
    path: list[tuple[str, str, bool]] = []
    frame = child
    while frame != parent:
        before, (a, b), forward = prev[frame]
        path.append((a, b, forward))
        frame = before
    return path[::-1]


def compose_chain(series: Sequence[Series], parent: str, child: str, label: str) -> Series:
    """`parent_T_child` composed along the tf tree, on the stamps of its busiest dynamic edge.

    Transforms of the other edges are interpolated (linear, slerp) onto those stamps; an
    edge with a single message (a static transform) is constant. The result is a "pose"
    series (position and orientation of `child` in `parent`)."""
    parent, child = parent.lstrip("/"), child.lstrip("/")
    edges = _edges(series)
    path = tf_path(list(edges), parent, child)
    if path is None or not path:
        listed = ", ".join(f"{a}->{b}" for a, b in sorted(edges)[:12])
        raise DataError(
            f"{label}: no chain of transforms from {parent} to {child}; transforms in the "
            f"log: {listed or 'none'}; set topics.tf_parent / topics.tf_child (or the mocap "
            "frame) to frames of this tree"
        )
    used = [edges[(a, b)] for a, b, _ in path]
    dynamic = [tr for tr in used if np.unique(tr.stamp_ns).size > 1]
    ref = max(dynamic, key=lambda tr: tr.stamp_ns.size) if dynamic else used[-1]
    stamps = np.unique(ref.stamp_ns)
    pos = np.zeros((stamps.size, 3))
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (stamps.size, 1))
    for (_, _, forward), tr in zip(path, used, strict=True):
        step = tr if forward else tr.inverse()
        p_step, q_step = step.at(stamps)
        pos = pos + rotate(quat, p_step)
        quat = normalize(quat_mul(quat, q_step))
    chain = " -> ".join([parent, *(b if fwd else a for a, b, fwd in path)])
    topics = sorted({s.topic for s in series})
    return Series(
        "pose",
        ", ".join(topics),
        series[0].msgtype if series else "tf2_msgs/msg/TFMessage",
        stamps,
        {"position": pos, "orientation": quat},
        (chain,),
        clock=series[0].clock if series else "header",
    )
