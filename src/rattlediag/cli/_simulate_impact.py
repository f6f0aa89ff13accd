"""`simulate --model impact`: dimensionless (--gamma/--eta or --cm/--cs) or from a CONFIG."""

from __future__ import annotations

import math
from pathlib import Path

from ._app import emit_json, load_config, out_dir

TRAJECTORY_CYCLES = 20
"""Forcing cycles written to trajectory.csv and plotted (the last ones)."""


def _flag_number(flag: str, v: float | None, *, positive: bool = False) -> None:
    from ..errors import ParameterError

    if v is None:
        return
    if not math.isfinite(v):
        raise ParameterError(f"{flag}={v} must be finite")
    if positive and not v > 0:
        raise ParameterError(f"{flag}={v} must be > 0")


def run_impact(
    *,
    config_file: Path | None = None,
    gamma: float | None = None,
    eta: float | None = None,
    cm: float | None = None,
    cs: float | None = None,
    restitution: float | None = None,
    cycles: int | None = None,
    transient_cycles: int | None = None,
    speed_rpm: float | None = None,
    duration: float | None = None,
    as_json: bool = False,
    out: Path | None = None,
) -> None:
    """Run the impact model and report (JSON, summary, --out artefacts)."""
    from ..errors import ParameterError

    for flag, v in (("--gamma", gamma), ("--eta", eta), ("--cm", cm), ("--cs", cs)):
        _flag_number(flag, v, positive=True)
    _flag_number("--restitution", restitution)
    _flag_number("--speed-rpm", speed_rpm, positive=True)
    _flag_number("--duration", duration, positive=True)
    if restitution is not None and not 0.0 <= restitution <= 1.0:
        raise ParameterError(f"--restitution={restitution} must be in [0, 1]")
    dimless = any(v is not None for v in (gamma, eta, cm, cs))
    if dimless:
        if (gamma is not None or eta is not None) and (cm is not None or cs is not None):
            raise ParameterError("give either --gamma/--eta or --cm/--cs, not both")
        if (gamma is None) != (eta is None):
            raise ParameterError("--gamma and --eta go together" + (" (--eta missing)" if eta is None else " (--gamma missing)"))
        if (cm is None) != (cs is None):
            raise ParameterError("--cm and --cs go together" + (" (--cs missing)" if cs is None else " (--cm missing)"))
        if speed_rpm is not None:
            raise ParameterError("--speed-rpm needs a physical run (a CONFIG), not --gamma/--eta or --cm/--cs")
        if duration is not None:
            raise ParameterError("--duration needs a physical run (a CONFIG); use --cycles with --gamma/--eta")
    cfg = load_config(config_file)
    icfg = cfg.impact
    n_cyc = icfg.cycles if cycles is None else cycles
    n_tr = icfg.transient_cycles if transient_cycles is None else transient_cycles
    if cycles is not None and cycles < 1:
        raise ParameterError(f"--cycles={cycles} must be >= 1")
    if transient_cycles is not None and transient_cycles < 0:
        raise ParameterError(f"--transient-cycles={transient_cycles} must be >= 0")
    folder = out_dir(out)

    from ..models import impact

    if dimless:
        if cm is not None:
            g, h = impact.gamma_eta_from(cm, cs)
        else:
            g, h = gamma, eta
        e = cfg.gear.restitution if restitution is None else restitution
        if n_tr >= n_cyc:
            raise ParameterError(_cycles_msg(cycles, transient_cycles, n_cyc, n_tr))
        res = impact.simulate_dimless(
            g, h, e, cycles=n_cyc, transient_cycles=n_tr, v_tol=icfg.chatter_speed_tol,
            trajectory=folder is not None, trajectory_cycles=TRAJECTORY_CYCLES,
        )
    else:
        if duration is not None:
            prm = impact.physical_params(cfg, speed_rpm=speed_rpm)
            n_cyc = n_tr + max(1, math.ceil(duration * prm.omega_rad_s / (2.0 * math.pi)))
        if n_tr >= n_cyc:
            raise ParameterError(_cycles_msg(cycles, transient_cycles, n_cyc, n_tr))
        res = impact.simulate(
            cfg, speed_rpm=speed_rpm, cycles=n_cyc, transient_cycles=n_tr, restitution=restitution,
            trajectory=folder is not None, trajectory_cycles=TRAJECTORY_CYCLES,
        )
    doc = res.to_dict()
    if folder is not None:
        doc["files"] = _write_outputs(res, folder)
    if as_json:
        emit_json(doc)
    else:
        _summary(res, doc)


def _cycles_msg(cycles, transient_cycles, n_cyc, n_tr) -> str:
    c = f"--cycles={cycles}" if cycles is not None else f"impact.cycles={n_cyc}"
    t = f"--transient-cycles={transient_cycles}" if transient_cycles is not None else f"impact.transient_cycles={n_tr}"
    return f"{c} must exceed {t}"


def _summary(res, doc: dict) -> None:
    import typer

    lines = [
        f"impact model: gamma={res.gamma:.6g} eta={res.eta:.6g} restitution={res.restitution:g}"
        f" (C_M={doc['C_M'] if doc['C_M'] is None else round(doc['C_M'], 6)}, C_s={res.eta:.6g})",
        f"regime: {res.regime}, period: {res.period_cycles if res.period_cycles is not None else 'none'} cycle(s)",
        f"impacts per cycle: {res.impacts_per_cycle:.6g} over {res.observed_cycles} cycles after "
        f"{res.transient_cycles} transient",
        f"rattle power p_R: {res.rattle_power_dimless:.6g}",
    ]
    if res.rattle_power_W is not None:
        lines.append(f"rattle power P_R: {res.rattle_power_W:.6g} W, impacts per second: {res.events.impacts_per_s:.6g}")
    for i, imp in enumerate(doc["impacts"][:8]):
        lines.append(
            f"  {imp['phase_deg']:9.4f} deg  cycle {imp['cycle']:6d}  {imp['flank']:5s}  "
            f"speed {imp['speed_rel']:.6g}{'  sticks' if imp['sticks'] else ''}"
        )
    if len(doc["impacts"]) > 8:
        lines.append(f"  ... {len(doc['impacts']) - 8} more (--json lists all)")
    if "files" in doc:
        lines.append("wrote: " + ", ".join(doc["files"]))
    typer.echo("\n".join(lines))


def _write_outputs(res, folder: Path) -> list[str]:
    """events.csv, trajectory.csv, result.json and the PNG plots."""
    import numpy as np

    from .._files import write_csv, write_json
    from ..display import impact as dimpact
    from ..models.results import flank_name

    ts = res.time_scale_s
    ev = res.events
    rows = (
        (
            float(res.impact_tau[i] * ts), int(res.impact_cycle[i]), float(np.degrees(res.impact_phase_rad[i])),
            flank_name(int(res.impact_flank[i])), float(res.impact_speed[i]), float(ev.speed_m_s[i]),
            float(ev.impulse_N_s[i]), float(ev.energy_J[i]), bool(res.impact_sticks[i]),
        )
        for i in range(res.impact_tau.size)
    )
    files = []
    write_csv(
        folder / "events.csv",
        ["t_s", "cycle", "phase_deg", "flank", "speed_rel", "speed_m_s", "impulse_N_s", "energy_J", "sticks"],
        rows,
    )
    files.append("events.csv")
    tr = res.trajectory
    if tr is not None:
        # dimensionless columns (X1, X1 omega); a physical run adds metres and m/s
        cols = ["tau", "t_s", "x1", "x2", "zeta", "zeta_dot", "v1", "v2"]
        data = [tr["tau"], tr["tau"] * ts, tr["x1"], tr["x2"], tr["zeta"], tr["zeta_dot"], tr["v1"], tr["v2"]]
        if res.params is not None:
            X1, v = res.params.X1_m, res.params.X1_m * res.params.omega_rad_s
            cols += ["x1_m", "x2_m", "gap_m", "v1_m_s", "v2_m_s"]
            data += [tr["x1"] * X1, tr["x2"] * X1, tr["zeta"] * X1, tr["v1"] * v, tr["v2"] * v]
        table = np.column_stack(data)
        write_csv(folder / "trajectory.csv", cols, ([float(x) for x in row] for row in table))
        files.append("trajectory.csv")
    write_json(folder / "result.json", res.to_dict())
    files.append("result.json")
    files += dimpact.save_all(res, folder)
    return files
