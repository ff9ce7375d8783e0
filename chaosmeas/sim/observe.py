"""Observers of a stick-slip run: what the engine records, and where.

All observers write into preallocated buffers from inside the compiled integration loop
(:mod:`chaosmeas.sim.engine`): a :class:`Recorder` for samples and section points, an
:class:`EventBuffer` for the event log. A full buffer hands control back to Python, which
grows it and resumes the kernel from (t, y, modes). Three records:

* uniform samples on the grid t_k = t0 + k/rate (k integer, never accumulated), taken
  from the integrator's dense output;
* a section: either stroboscopic, at the forcing phases eta t_m = phi + 2 pi m of a
  forced model (the Poincare section x3 = phi mod 2 pi of eq. 9), or an event section,
  the state at each stick -> slip transition of one contact (autonomous models);
* the event log: every mode transition (t, contact, mode before, mode after, state).

Modes: -1 slip with v_r < 0, 0 stick, +1 slip with v_r > 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.sim.compiled import COMPILED_ONLY
from chaosmeas.sim.integrator import dense_value

SECTION_NONE = 0
SECTION_STROBOSCOPIC = 1
SECTION_EVENT = 2

# integer counters shared by the kernel and its Python driver
C_STEPS = 0
C_REJECTED = 1
C_EVENTS = 2
C_SAMPLES = 3
C_SAMPLE_NEXT = 4
C_SECTIONS = 5
C_SECTION_NEXT = 6
C_LOGGED = 7
C_WINDOW_EVENTS = 8
C_SMALL_STEPS = 9  # accepted steps in a row below the stiffness guard's limit
N_COUNTERS = 10


class Recorder(NamedTuple):
    """What to record and where (the kernel's view): uniform samples at t0 + k/rate
    (rate 0: none) and the section (``section_kind``: stroboscopic at eta t = phi + 2 pi m,
    or the stick -> slip events of ``section_contact``)."""

    t0: float
    rate: float
    section_kind: np.int64
    phi: float
    eta: float  # forcing frequency of the stroboscopic section (1 if none)
    section_contact: np.int64
    samples_t: np.ndarray
    samples_y: np.ndarray
    sections_t: np.ndarray
    sections_y: np.ndarray


class EventBuffer(NamedTuple):
    """The event log's buffers (``enabled`` 0: transitions are counted, not logged)."""

    enabled: np.int64
    t: np.ndarray
    contact: np.ndarray
    mode_from: np.ndarray
    mode_to: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class EventLog:
    """Every mode transition: arrays of equal length, in time order.

    ``y`` is the state at the located event *before* it was snapped onto a stick
    constraint, so it shows how well the switching condition was met.
    """

    t: np.ndarray
    contact: np.ndarray
    mode_from: np.ndarray
    mode_to: np.ndarray
    y: np.ndarray

    def __len__(self) -> int:
        return self.t.size

    def stick_onsets(self, contact: int) -> np.ndarray:
        """Times at which ``contact`` starts sticking."""
        chosen = (self.contact == contact) & (self.mode_to == 0)
        return self.t[chosen]

    def breakaways(self, contact: int) -> np.ndarray:
        """Times at which ``contact`` breaks away (stick -> slip)."""
        chosen = (self.contact == contact) & (self.mode_from == 0)
        return self.t[chosen]


def stick_intervals(
    events: EventLog, contact: int, t0: float, t_end: float, initial_mode: int
) -> np.ndarray:
    """Stick intervals [start, end] of one contact, shape (m, 2), clipped to [t0, t_end]."""
    chosen = events.contact == contact
    times = events.t[chosen]
    to = events.mode_to[chosen]
    intervals = []
    start = t0 if initial_mode == 0 else None
    for time, mode in zip(times, to):
        if mode == 0 and start is None:
            start = time
        elif mode != 0 and start is not None:
            intervals.append((start, time))
            start = None
    if start is not None:
        intervals.append((start, t_end))
    return np.array(intervals, dtype=np.float64).reshape(-1, 2)


@njit(**COMPILED_ONLY)
def _store_row(rows, n, values):
    """rows[n] <- values, element by element: a slice assignment would compile numba's
    broadcast checks and their error-message formatting into the kernel (about a sixth
    of the engine's first-run compile time) for rows that always match."""
    for i in range(values.size):
        rows[n, i] = values[i]


@njit(cache=True, error_model="numpy", inline="always")
def next_record_time(rec, counters):
    """Earliest time at which :func:`record_interval` has something to record (inf if
    nothing): the integrator skips the call for steps that end before it."""
    t_next = np.inf
    if rec.rate > 0.0:
        t_next = rec.t0 + counters[C_SAMPLE_NEXT] / rec.rate
    if rec.section_kind == SECTION_STROBOSCOPIC:
        t_next = min(t_next, (rec.phi + 2.0 * np.pi * counters[C_SECTION_NEXT]) / rec.eta)
    return t_next


@njit(**COMPILED_ONLY)
def record_interval(rc, t_a, h, t_b, rec, counters, scratch):
    """Record the uniform samples and stroboscopic points in (t_a, t_b] (t_a itself for
    k = 0) from the interpolant ``rc`` of the phase [t_a, t_a + h]. Returns True when a
    buffer is full (the caller then redoes the phase after the buffer has grown).
    """
    rate = rec.rate
    if rate > 0.0:
        samples_t, samples_y = rec.samples_t, rec.samples_y
        while True:
            k = counters[C_SAMPLE_NEXT]
            ts = rec.t0 + k / rate
            if ts > t_b:
                break
            n = counters[C_SAMPLES]
            if n >= samples_t.size:
                return True
            theta = (ts - t_a) / h if h > 0.0 else 0.0
            dense_value(rc, min(max(theta, 0.0), 1.0), scratch)
            samples_t[n] = ts
            _store_row(samples_y, n, scratch)
            counters[C_SAMPLES] = n + 1
            counters[C_SAMPLE_NEXT] = k + 1
    if rec.section_kind == SECTION_STROBOSCOPIC:
        sections_t, sections_y = rec.sections_t, rec.sections_y
        while True:
            m = counters[C_SECTION_NEXT]
            ts = (rec.phi + 2.0 * np.pi * m) / rec.eta
            if ts > t_b:
                break
            n = counters[C_SECTIONS]
            if n >= sections_t.size:
                return True
            theta = (ts - t_a) / h if h > 0.0 else 0.0
            dense_value(rc, min(max(theta, 0.0), 1.0), scratch)
            sections_t[n] = ts
            _store_row(sections_y, n, scratch)
            counters[C_SECTIONS] = n + 1
            counters[C_SECTION_NEXT] = m + 1
    return False


@njit(**COMPILED_ONLY)
def record_until(rc, t_a, h, t_b, rec, counters, scratch):
    """:func:`record_interval` of (t_a, t_b], then the time of the next point to record
    (:func:`next_record_time`; inf: none), or -1 when a buffer is full. The drivers' one
    call after a phase or a step that reached a recording time: one compiled function,
    not the recorder's next-time logic inlined at each site of each driver (issue 16)."""
    if record_interval(rc, t_a, h, t_b, rec, counters, scratch):
        return -1.0
    return next_record_time(rec, counters)


@njit(**COMPILED_ONLY)
def log_changes(t, y_event, y, before, modes, rec, log, counters):
    """Count, log and section the mode changes before -> modes at time t: the log keeps
    the state y_event on the switching surface, the event section the state y after it."""
    for j in range(modes.size):
        if modes[j] == before[j]:
            continue
        counters[C_EVENTS] += 1
        counters[C_WINDOW_EVENTS] += 1
        if log.enabled == 1:
            n = counters[C_LOGGED]
            log.t[n] = t
            log.contact[n] = j
            log.mode_from[n] = before[j]
            log.mode_to[n] = modes[j]
            _store_row(log.y, n, y_event)
            counters[C_LOGGED] = n + 1
        if rec.section_kind == SECTION_EVENT and j == rec.section_contact and before[j] == 0:
            n = counters[C_SECTIONS]
            rec.sections_t[n] = t
            _store_row(rec.sections_y, n, y)
            counters[C_SECTIONS] = n + 1
