"""The first hardening round's hostile inputs (``-o`` a directory, a file that is the MCAP magic then
noise, scenario durations outside their range, a log too short to fit) as probes, so that
``tests/fuzz/test_hostile.py`` asserts them with this round's: one line, exit 2, nothing written.

The rows that need a recorded fixture or a whole run (reach never settling, an excitation that
cannot meet its limits, the report's warnings) keep their regression tests in ``tests/cli/``.
"""

from __future__ import annotations

from pathlib import Path

from tests.fuzz.probe import Probe

__all__ = ["PROBES"]


def _folder_d(folder: Path) -> None:
    (folder / "d").mkdir()


def _magic_then_noise(folder: Path) -> None:
    """The MCAP magic, then 3000 bytes of (seeded) noise: a MemoryError traceback once."""
    import numpy as np

    noise = np.random.default_rng(14).integers(0, 256, 3000, dtype=np.uint8).tobytes()
    (folder / "m.mcap").write_bytes(b"\x89MCAP0\r\n" + noise)


def _short_log(folder: Path) -> None:
    """A 30-sample CSV of ever6's identified joints (the fit once advised a --trim that does not exist)."""
    import numpy as np

    joints = ("l_joint1", "l_joint2", "l_joint4", "r_joint1", "r_joint2", "r_joint4")
    t = np.arange(30) * 0.01
    cols = [t] + [0.1 * np.sin(t + k) for k in range(6)] + [0.2 * np.cos(t + k) for k in range(6)]
    header = ["t"] + [f"{j}.q" for j in joints] + [f"{j}.i" for j in joints]
    rows = "\n".join(",".join(f"{v:.6g}" for v in r) for r in np.column_stack(cols))
    (folder / "short.csv").write_text(",".join(header) + "\n" + rows + "\n")


_DIR = ("is a directory",)
PROBES = [
    Probe("issue14_fit_o_dir", ("fit", "ever6", "{tmp}/x.mcap", "-o", "{tmp}/d"), _folder_d, stderr_has=_DIR),
    Probe("issue14_export_o_dir", ("export", "{tmp}/x.json", "--format", "urdf", "-o", "{tmp}/d"), _folder_d,
          stderr_has=_DIR),
    Probe("issue14_import_o_dir", ("import", "{tmp}/x.csv", "--robot", "ever6", "-o", "{tmp}/d"), _folder_d,
          stderr_has=_DIR),
    Probe("issue14_replay_o_dir", ("replay", "ever6", "{tmp}/x.mcap", "--model", "nominal", "-o", "{tmp}/d"),
          _folder_d, stderr_has=_DIR),
    Probe("issue14_scenario_o_dir", ("scenario", "alpha", "ever6", "--model", "nominal", "-o", "{tmp}/d"), _folder_d,
          stderr_has=_DIR),
    Probe("issue14_mcap_magic_then_noise", ("fit", "ever6", "{tmp}/m.mcap", "-o", "{tmp}/p.json"), _magic_then_noise,
          stderr_has=("m.mcap",), outputs=("p.json",), unchanged=("m.mcap",)),
    Probe("issue14_scenario_duration_negative", ("scenario", "alpha", "ever6", "--model", "nominal", "--duration", "-5",
                                                 "-o", "{tmp}/s.mcap"), stderr_has=("--duration",), outputs=("s.mcap",)),
    Probe("issue14_scenario_duration_huge", ("scenario", "alpha", "ever6", "--model", "nominal", "--duration", "1e9",
                                             "-o", "{tmp}/s.mcap"), stderr_has=("--duration",), outputs=("s.mcap",)),
    Probe("issue14_thirty_sample_log", ("fit", "ever6", "{tmp}/short.csv", "-q", "-o", "{tmp}/p.json"), _short_log,
          stderr_has=("record longer",), outputs=("p.json",), unchanged=("short.csv",)),
]
