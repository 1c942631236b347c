"""Ground-truth contacts of a kitchen scene: which groups of bodies touch, frame by frame.

A contact group is the hand, the table, each task body, each kind of particle (all milk drops
are one group, all cereal flakes another); clutter and the world are in none. Two groups touch
when MuJoCo reports a contact between them, plus what MuJoCo cannot see:

- the hand is kinematic and grasps without pressing: a hand geom closer than ``max_distance``
  to a geom of a group touches it, and a held object always touches the hand;
- MuJoCo has no threads: a cap that rises by the pitch while it is turned is still counted as
  touching the bottle (:func:`cap_on_thread`);
- MuJoCo has no fluids: the milk is drops (:mod:`core.sim.kitchen.liquid`), and while the
  stream leaves the spout the milk touches the carton (the drops leave it one by one).

The milk's visual-only geoms (stream and pool) belong to the ``milk`` group, so the camera's
view of the milk and its contacts are counted as one thing.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from core.sim.kitchen.mjcf import CAP_HALF_HEIGHT, LIQUID_BODIES, NECK_RADIUS, NECK_TOP

__all__ = ["THREAD_ENGAGEMENT", "ContactSensor", "contact_groups", "cap_on_thread"]

THREAD_ENGAGEMENT = 0.006  # [m] a cap this far above its seat is still on the thread


def contact_groups(model: mujoco.MjModel) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    """Each geom's contact group (ngeom,), -1 for none, and the group names (hand first)."""
    names = ["hand", "table"]
    group = np.full(model.ngeom, -1, dtype=np.int64)
    for g in range(model.ngeom):
        gname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        if bname == "hand":
            key = "hand"
        elif gname == "table":
            key = "table"
        elif bname.startswith(("milk", "cereal")) and bname[-1].isdigit():
            key = bname.rstrip("0123456789")
        elif bname in LIQUID_BODIES:
            key = "milk"
        elif bname.startswith("clutter") or bname == "world":
            continue
        else:
            key = bname
        if key not in names:
            names.append(key)
        group[g] = names.index(key)
    return group, tuple(names)


def cap_on_thread(cap: NDArray[np.float64], bottle: NDArray[np.float64]) -> bool:
    """Whether the cap (its body position (3,) [m]) is still on the bottle's thread.

    A real cap touches the neck through its thread while it is turned; the simulated cap
    rises off the flat seat by the thread pitch on every turn and would make contact
    changes no sensor could see. It is on the thread while its bottom is less than
    :data:`THREAD_ENGAGEMENT` above the seat and its axis within the neck's radius of the
    bottle's (body position (3,) [m]).
    """
    gap = cap[2] - CAP_HALF_HEIGHT - NECK_TOP
    return bool(-0.002 < gap < THREAD_ENGAGEMENT
                and np.hypot(*(cap[:2] - bottle[:2])) < NECK_RADIUS)


class ContactSensor:
    """The contact matrix of one scene's model (see the module docstring).

    Args:
        model: the scene's model.
        task: its task (the bottle's thread is checked for ``"bottle"``).

    Attributes:
        groups: (ngeom,) each geom's group, -1 for none.
        names: the group names, ``"hand"`` first.
    """

    def __init__(self, model: mujoco.MjModel, task: str) -> None:
        self.model, self.task = model, task
        self.groups, self.names = contact_groups(model)
        self._hand_pairs: list[tuple[int, int, int]] | None = None
        if task == "bottle":
            self._cap = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "cap")
            self._bottle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "bottle")

    def hand_pairs(self) -> list[tuple[int, int, int]]:
        """(hand geom, other geom, its group) for every geom the hand may near-touch."""
        if self._hand_pairs is None:
            hand = np.flatnonzero(self.groups == 0)
            others = [g for g in range(self.model.ngeom)
                      if self.groups[g] > 0 and self.names[self.groups[g]]
                      not in ("milk", "cereal")]
            self._hand_pairs = [(int(h), int(g), int(self.groups[g]))
                                for h in hand for g in others]
        return self._hand_pairs

    def matrix(self, data: mujoco.MjData, grasped: str | None,
               max_distance: float = 0.002, pouring: bool = False) -> NDArray[np.bool_]:
        """Which contact groups touch in ``data`` now: (G, G) symmetric.

        Args:
            data: the scene's state, after ``mj_forward`` (contacts and positions).
            grasped: the object welded to the hand, if any.
            max_distance: the hand's near-contact distance [m] (``mj_geomDistance``).
            pouring: milk is leaving the carton's spout now (the stream touches the carton).
        """
        n = len(self.names)
        out = np.zeros((n, n), dtype=bool)
        ncon = data.ncon
        if ncon:
            a = self.groups[data.contact.geom1[:ncon]]
            b = self.groups[data.contact.geom2[:ncon]]
            ok = (a >= 0) & (b >= 0) & (a != b)
            out[a[ok], b[ok]] = True
        for hg, g, grp in self.hand_pairs():
            if not out[0, grp] and mujoco.mj_geomDistance(
                self.model, data, hg, g, max_distance, None
            ) < max_distance:
                out[0, grp] = True
        if grasped is not None:  # a held object touches the hand
            g = self.names.index(grasped)
            out[0, g] = True
        if self.task == "bottle" and cap_on_thread(data.xpos[self._cap], data.xpos[self._bottle]):
            b, c = self.names.index("bottle"), self.names.index("cap")
            out[b, c] = True
        if pouring and self.task == "milk":
            out[self.names.index("milkbox"), self.names.index("milk")] = True
        return out | out.T
