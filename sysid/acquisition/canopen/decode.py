"""CAN frames of a CiA 402 run → samples: one decoder for the live recorder and for CAN traces.

The recorder feeds every frame it sees to a :class:`CycleDecoder` and writes what comes out;
``sysid import trace.asc --drives drives.yaml`` feeds the trace's frames to the same decoder,
so a trace of a run and the run's own recording hold the same samples.

A SYNC frame opens a period; the TPDO1 (statusword, position) and TPDO2 (velocity,
current) of every drive that follow it, before the next SYNC, are that period's sample,
timed at the SYNC. The reference is what the drives interpolate: the RPDO1 targets and
velocity offsets mirrored as the drives activate them (at each SYNC the latest
received pair becomes current and the previous current one the start of the period's
curve), so ``q_ref(t_k)``, ``dq_ref(t_k)`` are the pair activated at the previous SYNC. A
period is kept when every drive answered and every drive is powered ("operation enabled"
or "quick stop active"): samples with a drive off (before enabling, after a fault) carry no
torque and are left out. The samples are the first unbroken run of kept periods: after a
period that is not kept, or a SYNC that never came, nothing more is (a fit needs a uniform
grid; every frame stays in the recording's ``/can/frames``). Times are counted from the
first frame seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysid.acquisition.canopen import cia402 as c
from sysid.acquisition.canopen.cia402 import JointScale
from sysid.dataset.can_frames import CanFrames
from sysid.model.drives_yaml import DrivesSpec

__all__ = ["Samples", "CycleDecoder"]


@dataclass(frozen=True, eq=False)
class Samples:
    """M decoded periods of n drives.

    Attributes:
        t: (M,) SYNC time [s] since the first frame.
        cycle: (M,) SYNC period index (counted from the first SYNC decoded, gaps included:
            the SYNC counter byte says how many periods passed).
        q, dq, current: (M, n) [rad], [rad/s], [A] (joint direction).
        q_ref, dq_ref: (M, n) the reference the drives interpolate [rad], [rad/s].
        statusword: (M, n) int.
    """

    t: np.ndarray
    cycle: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    current: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    statusword: np.ndarray

    @staticmethod
    def concat(parts: list[Samples], n: int) -> Samples:
        """One block of many (possibly none)."""
        if not parts:
            e = np.zeros((0, n))
            return Samples(np.zeros(0), np.zeros(0, dtype=np.int64), e, e, e, e, e, np.zeros((0, n), dtype=np.int64))
        return Samples(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                         ("t", "cycle", "q", "dq", "current", "q_ref", "dq_ref", "statusword")))

    def __len__(self) -> int:
        return len(self.t)


class CycleDecoder:
    """Turn a stream of frames into kept samples (see the module docstring).

    Args:
        drives: the drives file (node ids, joint order, SYNC period).
        scale: their unit conversion.
    """

    def __init__(self, drives: DrivesSpec, scale: JointScale) -> None:
        self.n = len(drives.drives)
        self.scale = scale
        self.period = drives.sync_period
        ids = [d.node_id for d in drives.drives]
        self._index = {**{c.TPDO1 + i: (1, k) for k, i in enumerate(ids)},
                       **{c.TPDO2 + i: (2, k) for k, i in enumerate(ids)},
                       **{c.RPDO1 + i: (0, k) for k, i in enumerate(ids)}}
        self.t_origin: float | None = None
        self._p_prev = np.zeros(self.n, dtype=np.int64)
        self._p_cur = np.zeros(self.n, dtype=np.int64)
        self._p_next = np.zeros(self.n, dtype=np.int64)
        self._v_prev = np.zeros(self.n, dtype=np.int64)
        self._v_cur = np.zeros(self.n, dtype=np.int64)
        self._v_next = np.zeros(self.n, dtype=np.int64)
        self._seen_target = np.zeros(self.n, dtype=bool)
        self._open: dict | None = None
        self._cycle = -1
        self._last_counter: int | None = None
        self.syncs = 0
        self.kept = 0
        self.ended = False  # the run of kept periods is over

    def _activate(self) -> None:
        self._p_prev, self._p_cur = self._p_cur.copy(), self._p_next.copy()
        self._v_prev, self._v_cur = self._v_cur.copy(), self._v_next.copy()

    def _close(self) -> Samples | None:
        cyc = self._open
        self._open = None
        if cyc is None:
            return None
        sw = cyc["sw"]
        keep = bool(cyc["tp1"].all() and cyc["tp2"].all()) and all(c.is_enabled(s) or c.is_quick_stop(s) for s in sw)
        if not keep or self.ended:
            self.ended = self.ended or self.kept > 0
            return None
        self.kept += 1
        one = lambda a: a[None, :]  # noqa: E731
        return Samples(np.array([cyc["t"]]), np.array([cyc["cycle"]]), one(self.scale.q(cyc["pos"])),
                       one(self.scale.dq(cyc["vel"])), one(self.scale.current(cyc["ma"])),
                       one(self.scale.q(cyc["p_prev"])), one(self.scale.dq(cyc["v_prev"])), one(sw.copy()))

    def _sync(self, t: float, data: bytes) -> Samples | None:
        done = self._close()
        counter = data[0] if len(data) else None
        if counter is not None and self._last_counter is not None:
            step = (counter - self._last_counter) % c.SYNC_OVERFLOW or c.SYNC_OVERFLOW
        else:
            step = 1
        self._cycle += step
        if step > 1 and self.kept:
            self.ended = True  # a SYNC period was lost: the grid breaks here
        self._last_counter = counter
        self.syncs += 1
        self._activate()
        n = self.n
        self._open = {"t": t - self.t_origin, "cycle": self._cycle, "tp1": np.zeros(n, dtype=bool),
                      "tp2": np.zeros(n, dtype=bool), "sw": np.zeros(n, dtype=np.int64),
                      "pos": np.zeros(n, dtype=np.int64), "vel": np.zeros(n, dtype=np.int64),
                      "ma": np.zeros(n, dtype=np.int64), "p_prev": self._p_prev.copy(), "v_prev": self._v_prev.copy()}
        return done

    def feed(self, frames: CanFrames) -> Samples:
        """Decode frames (in bus order); return the samples of the periods they closed."""
        out: list[Samples] = []
        if len(frames) and self.t_origin is None:
            self.t_origin = float(frames.t[0])
        for k in range(len(frames)):
            cid = int(frames.can_id[k])
            data = frames.payload(k)
            if cid == c.SYNC_ID:
                done = self._sync(float(frames.t[k]), data)
                if done is not None:
                    out.append(done)
                continue
            kind = self._index.get(cid)
            if kind is None:
                continue
            which, j = kind
            if which == 0 and len(data) >= 8:
                self._p_next[j], self._v_next[j] = c.unpack_rpdo(data)
            elif self._open is not None and which == 1 and len(data) >= 6:
                self._open["sw"][j], self._open["pos"][j] = c.unpack_tpdo1(data)
                self._open["tp1"][j] = True
            elif self._open is not None and which == 2 and len(data) >= 8:
                self._open["vel"][j], self._open["ma"][j] = c.unpack_tpdo2(data)
                self._open["tp2"][j] = True
        return Samples.concat(out, self.n)

    def finish(self) -> Samples:
        """The sample of the last open period, if it is kept."""
        done = self._close()
        return Samples.concat([done] if done is not None else [], self.n)
