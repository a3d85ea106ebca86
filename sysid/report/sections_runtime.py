"""Runtime sections: the observer replay, one section per registered scenario (each scenario module
builds its own, :mod:`sysid.scenarios`) and the tick-to-tick roughness check of every scenario run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sysid.render.html import ReportFigure, Section, fmt, goal_text, metric_table, table
from sysid.report.scenario_runs import CHATTER_LIMIT_DEG_S, chatter
from sysid.report.sections import Context, kv

__all__ = ["default_section", "observer_section", "runs_scenario", "scenario_sections"]


def observer_section(ctx: Context) -> Section:
    """The momentum observer replayed over a log."""
    from sysid.report.fig_runtime import plot_observer_replay

    if not ctx.inputs.replays:
        return Section("observer", "Observer replay", (ctx.note("no replay log (sysid replay -o) in the folder"),))
    parts: list[str | ReportFigure] = []
    for k, rep in enumerate(ctx.inputs.replays):
        meta = rep.dataset.metadata.get("replay", {})
        model = str(meta.get("model", "?"))
        model = model.split(":", 1)[0] + ":" + Path(model.split(":", 1)[1]).name if ":" in model else model
        events = rep.dataset.metadata.get("tau_ext") or []
        parts.append(kv([("log", f"{rep.path.name} (replay of {Path(str(meta.get('source', '?'))).name})"),
                          ("observer model", model), ("gain L [1/s]", fmt(meta.get("observer_gain"))),
                          ("RMS of τ̂ₑₓₜ over the log, pulses included [N·m]", fmt(meta.get("residual_rms"))),
                          ("tracking RMSE [N·m]", fmt(meta.get("tracking_rmse"))),
                          ("delay [ms]", fmt(1e3 * meta["delay_s"]) if "delay_s" in meta else "–"),
                          ("injected torque", "; ".join(f"{e.get('kind')} {e.get('joint')} {fmt(e.get('amplitude_Nm'))} "
                                                        f"N·m at {fmt(e.get('t0_s'))} s" for e in events) or "none")]))
        caption = ("The momentum observer (eq. 11-16) with the identified model over a recording with known torque "
                   "pulses: away from the pulses τ̂ₑₓₜ is the model's residual, on them it should follow the injected "
                   "torque with a lag of about 1/L." if events else
                   "The momentum observer (eq. 11-16) with the identified model over a recording without external "
                   "torque: τ̂ₑₓₜ is the model's residual (what the observer would report with nobody touching the "
                   "arm); the smaller, the better the model.")
        parts.append(ReportFigure("fig-observer-replay" if k == 0 else f"fig-observer-replay-{rep.path.stem}",
                                  f"Observer replay ({rep.path.name})", caption,
                                  plot_observer_replay(rep.dataset, title=f"observer replay of "
                                                       f"{Path(str(meta.get('source', '?'))).name}: model {model}, "
                                                       f"L = {fmt(meta.get('observer_gain'))} 1/s")))
    return Section("observer", "Observer replay", tuple(parts))


def default_section(scenario: Any, ctx: Context, runs: dict[str, Any]) -> Section:
    """The section of a scenario that declares none: every scalar metric per run, and each run's
    torques and angles (:func:`sysid.scenarios.fig_interaction.plot_handshake` draws any admitted joints)."""
    from sysid.scenarios.fig_interaction import plot_handshake

    if not runs:
        return Section(scenario.name, scenario.title, (ctx.note(f"no {scenario.name} runs in the folder"),))
    keys = list(dict.fromkeys(k for run in runs.values() for k, v in run.metrics.items()
                              if isinstance(v, (int, float, str, list, dict))))
    parts: list[str | ReportFigure] = [metric_table(runs, [(k.replace("_", " "), k) for k in keys])]
    for key, run in runs.items():
        parts.append(ReportFigure(f"fig-{key.replace('_', '-')}", f"{scenario.title} ({key})",
                                  "(a) The person's torque estimated by the observer and the true one; (b) the "
                                  "angle, the command θₘ and the reference θ_d of each admitted joint.",
                                  plot_handshake(run, title=f"{scenario.title}: {key}")))
    return Section(scenario.name, scenario.title, tuple(parts))


def runs_scenario(robot: str | None, scenario: str) -> bool:
    """Whether ``robot`` can run ``scenario``: its registry entry lists arms for it (for a scenario
    played by paper arms), or any registry robot for one that needs none; unknown robot: yes."""
    from sysid.model.registry import BUNDLED, robot_entry

    if robot is None:
        return True
    entry = robot_entry(robot)
    if entry is None:
        return False
    played_by_arms = any(scenario in e.scenario_arms for e in BUNDLED.values())
    return not played_by_arms or scenario in entry.scenario_arms


def scenario_sections(ctx: Context) -> list[Section]:
    """One section per registered scenario (:mod:`sysid.scenarios.registry`, in its order) that has runs
    in the folder or that the fit's robot can run (a robot without scenarios gets none, and no
    'runs missing' warning), then the tick-to-tick roughness check of every run; a missed goal is a warning."""
    from sysid.scenarios.registry import registered

    sc = ctx.inputs.scenarios
    robot = (ctx.inputs.params or {}).get("robot")
    out = []
    for scenario in registered():
        runs = {k: r for k, r in sc.items() if r.spec.get("name") == scenario.name}
        if not runs and not runs_scenario(robot, scenario.name):
            continue
        build = scenario.section
        out.append(build(ctx, runs) if build is not None else default_section(scenario, ctx, runs))
    for key, run in sorted(sc.items()):
        if run.goal and not run.goal.get("met"):
            ctx.warnings.append(f"{key}: missed its goal ({goal_text(run.goal)})")
    rows, flagged = [], []
    for key, run in sorted(sc.items()):
        for joint, (value, when) in chatter(run).items():
            rows.append((key, joint, value, when, "jumps from tick to tick" if value > CHATTER_LIMIT_DEG_S else ""))
            if value > CHATTER_LIMIT_DEG_S:
                flagged.append(f"{key}: the velocity of {joint} jumps from tick to tick ({value:.1f} deg/s RMS "
                               f"around t = {when:.1f} s; see the roughness check)")
    if rows:
        ctx.warnings.extend(flagged)
        out.append(Section("roughness", "Tick-to-tick roughness check", (
            "<p class='note'>Worst 1-s RMS of θ̇ₖ − (θ̇ₖ₋₁ + θ̇ₖ₊₁)/2 of each admitted joint: a smooth motion "
            "gives a fraction of a deg/s; a velocity that alternates (the 10 ms loop oscillating at its Nyquist "
            "frequency) or steps from one tick to the next gives about the size of the jumps. Flagged above "
            f"{CHATTER_LIMIT_DEG_S:g} deg/s.</p>",
            table(["scenario", "joint", "worst RMS [deg/s]", "around t [s]", "flag"], rows,
                  row_classes=["flag" if r[-1] else "" for r in rows]))))
    return out
