"""Excitation figures: the trajectories of each preset against the limits, and their spectrum."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sysid.render.fig_common import COLORS, new_figure

__all__ = ["plot_excitation", "plot_excitation_spectrum", "amplitude_spectrum", "preset_colors"]

#: Colours for presets the figure style does not name, in order (matplotlib's tab10 without the
#: named ones' blue, purple and red).
_SPARE = ("tab:green", "tab:brown", "tab:olive", "tab:cyan", "tab:pink", "tab:gray", "tab:orange")


def preset_colors(labels) -> dict[str, str]:
    """One distinct colour per excitation label: the preset's own where the style names it and no
    earlier label took it (``optimized (traj_env)`` is a preset ``optimized``), else the next spare one."""
    used: set[str] = set()
    out: dict[str, str] = {}
    for label in labels:
        named = COLORS.get(str(label).split(" (")[0])
        color = named if named is not None and named not in used else next(
            (c for c in _SPARE if c not in used), f"C{len(used) % 10}")
        used.add(color)
        out[label] = color
    return out


def plot_excitation(
    trajectories: Mapping[str, Any],
    limits: Mapping[str, Mapping[str, float]] | None = None,
) -> Any:
    """Position and velocity of every joint, one colour per preset (degrees).

    Args:
        trajectories: preset → :class:`sysid.model.trajectory.Trajectory` (t (M,) [s], q and dq (M, n)
            [rad, rad/s]); all must drive the same joints.
        limits: joint → ``{lower, upper, velocity}`` [rad, rad/s] (as ``traj.json``'s
            ``limits_check.limits``), drawn as dashed red lines.

    Returns:
        A Figure with one row per joint and columns position, velocity.
    """
    first = next(iter(trajectories.values()))
    joints = tuple(first.joints)
    fig = new_figure(11, 1.45 * len(joints) + 0.8)
    axes = fig.subplots(len(joints), 2, sharex=True, squeeze=False)
    colors = preset_colors(trajectories)
    for preset, traj in trajectories.items():
        for i, joint in enumerate(joints):
            col = traj.joints.index(joint)
            for c, values in enumerate((traj.q[:, col], traj.dq[:, col])):
                axes[i, c].plot(traj.t, np.degrees(values), lw=0.9, color=colors[preset],
                                label=preset if i == 0 else None)
    for i, joint in enumerate(joints):
        lim = (limits or {}).get(joint, {})
        for c, bounds in enumerate(((lim.get("lower"), lim.get("upper")),
                                    (-lim.get("velocity", math.inf), lim.get("velocity", math.inf)))):
            for b in bounds:
                if b is not None and math.isfinite(b):
                    axes[i, c].axhline(math.degrees(b), color=COLORS["bound"], ls="--", lw=0.8)
        axes[i, 0].set_ylabel(f"{joint}\n[deg]")
        axes[i, 1].set_ylabel("[deg/s]")
    axes[0, 0].set_title("position")
    axes[0, 1].set_title("velocity")
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=len(trajectories))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def amplitude_spectrum(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of uniformly sampled signals.

    Args:
        t: (M,) times [s]; x: (M, n) signals (any unit u).

    Returns:
        frequencies (M//2 + 1,) [Hz] and amplitudes (M//2 + 1, n) [u] (a sine of amplitude A
        whose period divides the record gives A at its frequency).
    """
    m = t.size
    dt = float(np.median(np.diff(t)))
    spec = np.fft.rfft(x - x.mean(axis=0), axis=0) / m
    amp = np.abs(spec)
    amp[1:] *= 2.0
    return np.fft.rfftfreq(m, dt), amp


def plot_excitation_spectrum(
    trajectories: Mapping[str, Any],
    omega_f: Mapping[str, float] | float,
    series: Mapping[str, tuple[float, float]] | None = None,
    n_harmonics: Mapping[str, int] | int = 5,
) -> Any:
    """Amplitude spectrum of each preset's joint positions, harmonics l·ω_f/2π marked.

    Args:
        trajectories: preset → :class:`sysid.model.trajectory.Trajectory`.
        omega_f: fundamental frequency [rad/s], per preset or shared.
        series: preset → (start, end) [s] of the periodic part (whole periods: the spectrum
            then has lines exactly at the harmonics); None uses the whole record.
        n_harmonics: N, per preset or shared.

    Returns:
        A Figure with one panel per preset; amplitude [deg] on a log axis.
    """
    fig = new_figure(11, 3.2)
    axes = fig.subplots(1, len(trajectories), sharey=True, squeeze=False)[0]
    for ax, (preset, traj) in zip(axes, trajectories.items()):
        t0, t1 = (series or {}).get(preset, (traj.t[0], traj.t[-1] + 1.0))
        mask = (traj.t >= t0 - 1e-9) & (traj.t < t1 - 1e-9)
        freq, amp = amplitude_spectrum(traj.t[mask], np.degrees(traj.q[mask]))
        wf = omega_f[preset] if isinstance(omega_f, Mapping) else omega_f
        nh = n_harmonics[preset] if isinstance(n_harmonics, Mapping) else n_harmonics
        top = (nh + 3) * wf / (2 * math.pi)
        keep = (freq > 0) & (freq <= top)
        step = float(freq[1] - freq[0])
        n = len(traj.joints)
        for i, joint in enumerate(traj.joints):  # stems side by side around each frequency bin
            f = freq[keep] + (i - (n - 1) / 2) * 0.7 * step / max(n, 1)
            a = np.maximum(amp[keep, i], 1e-4)
            ax.vlines(f, 1e-4, a, color=f"C{i}", lw=1.6)
            ax.plot(f, a, "o", ms=2.5, color=f"C{i}", label=joint)
        ax.set_yscale("log")
        for harmonic in range(1, nh + 1):
            ax.axvline(harmonic * wf / (2 * math.pi), color="0.8", lw=0.8, zorder=0)
        ax.set_title(f"{preset}: $\\omega_f$ = {wf:.3g} rad/s, N = {nh}")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylim(1e-3, None)
    axes[0].set_ylabel("amplitude of q [deg]")
    axes[-1].legend(fontsize=7, ncol=2, loc="upper right")
    return fig
