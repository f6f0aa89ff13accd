"""`rattlediag simulate --model driveline [CONFIG] --duration S [--speed-rpm N]` (thin layer)."""

from __future__ import annotations

from pathlib import Path

HISTORY_CSV = "driveline_history.csv"
EVENTS_CSV = "driveline_impacts.csv"
RESULT_JSON = "driveline.json"
MODES_JSON = "driveline_modes.json"
PNG_FILES = ("driveline_phase_plane.png", "driveline_time_history.png", "driveline_clutch.png", "driveline_modes.png")
OUTPUT_FILES = (HISTORY_CSV, EVENTS_CSV, RESULT_JSON, MODES_JSON) + PNG_FILES


def run_driveline(
    *,
    config_file: Path | None,
    duration: float | None,
    speed_rpm: float | None,
    restitution: float | None,
    as_json: bool,
    out: Path | None,
) -> None:
    """Run the driveline model and report (JSON on stdout with ``--json``; files with ``--out``).

    ``--restitution`` replaces the restitution of every loose gear.
    """
    import dataclasses

    from ..errors import ParameterError
    from ._app import emit_json, load_config, out_dir, progress

    cfg = load_config(config_file)
    if restitution is not None:
        if not (0.0 <= restitution <= 1.0):
            raise ParameterError(f"--restitution={restitution} must be in [0, 1]")
        cfg = dataclasses.replace(
            cfg, loose_gears=tuple(dataclasses.replace(g, restitution=float(restitution)) for g in cfg.loose_gears)
        )
    if duration is not None and not duration > 0:
        raise ParameterError(f"--duration={duration} must be > 0")
    if duration is not None and duration > 3600:
        raise ParameterError(f"--duration={duration} must be <= 3600 s")
    if speed_rpm is not None and not (0 < speed_rpm <= 10000):
        raise ParameterError(f"--speed-rpm={speed_rpm} must be in (0, 10000]")
    folder = out_dir(out)
    if folder is not None:  # refuse before computing if an output would overwrite an input
        from .._files import guard_not_input

        for name in OUTPUT_FILES:
            guard_not_input(folder / name)

    from ..models import driveline

    with progress(1000, "driveline", enabled=not as_json) as bar:
        task = bar.add_task("driveline", total=1000)

        def tick(done, total):
            bar.update(task, completed=int(1000 * done / total))

        res = driveline.simulate(cfg, duration_s=duration, speed_rpm=speed_rpm, progress=tick)
    doc = res.to_dict()
    if folder is not None:
        doc["files"] = _write_outputs(res, cfg, folder, doc)
    if as_json:
        emit_json(doc)
    else:
        _summary(doc)


def _summary(doc: dict) -> None:
    import typer

    cf = doc["contact_fraction"]
    lines = [
        f"driveline at {doc['speed_rpm']:g} rpm ({doc['excitation']} excitation), "
        f"{doc['duration_s']:g} s after {doc['transient_s']:g} s transient",
        f"  regime         {doc['regime']} (gear {doc['gear']!r}, period {doc['period_cycles']} firing cycles)",
        f"  impacts        {doc['impacts_per_s']:.1f} /s",
        f"  contact        drive {cf['drive']:.3f}  separated {cf['separated']:.3f}  back {cf['back']:.3f}",
        f"  rattle power   {doc['rattle_power_W']:.4g} W",
        f"  Gamma, eta     {doc['gamma']:.4g}, {doc['eta']:.4g}   (C_M {doc['C_M']:.4g}, C_s {doc['C_s']:.4g})",
    ]
    for f in doc.get("files", []):
        lines.append(f"  wrote          {f}")
    typer.echo("\n".join(lines))


def _write_outputs(res, cfg, folder: Path, doc: dict) -> list[str]:
    """Histories, impacts, the result JSON and the PNG plots (all atomic)."""
    import numpy as np

    from .._files import write_csv, write_json
    from ..display import driveline as disp
    from ..models.driveline import linear_modes

    written = []
    # histories
    header = ["t_s"]
    cols = [res.t_s]
    for i, name in enumerate(res.dof_names):
        header += [f"{name}_angle_rad", f"{name}_velocity_rad_s", f"{name}_acceleration_rad_s2"]
        cols += [res.angle_rad[i], res.velocity_rad_s[i], res.acceleration_rad_s2[i]]
    for g, name in enumerate(res.gear_names):
        header += [f"{name}_mesh_displacement_m", f"{name}_gap_fraction", f"{name}_mesh_velocity_m_s",
                   f"{name}_mesh_force_N", f"{name}_contact"]
        cols += [res.mesh_displacement_m[g], res.gap_fraction[g], res.mesh_velocity_m_s[g], res.mesh_force_N[g],
                 res.contact_state[g]]
    mat = np.column_stack([np.asarray(c, dtype=float) for c in cols])
    icontact = [k for k, h in enumerate(header) if h.endswith("_contact")]

    def rows():
        for r in mat:
            row = [float(v) for v in r]
            for k in icontact:
                row[k] = int(row[k])
            yield row

    write_csv(folder / HISTORY_CSV, header, rows())
    written.append(str(folder / HISTORY_CSV))
    ev_rows = [
        [d["t_s"], d["gear"], d["cycle"], d["crank_angle_deg"], d["flank"], d["speed_m_s"], d["sticks"], d["energy_J"]]
        for d in sorted(
            (dict(row) for row in _all_impacts(res)), key=lambda d: d["t_s"]
        )
    ]
    write_csv(folder / EVENTS_CSV,
              ["t_s", "gear", "cycle", "crank_angle_deg", "flank", "speed_m_s", "sticks", "energy_J"], ev_rows)
    written.append(str(folder / EVENTS_CSV))
    modes = [linear_modes(cfg, clutch_stage=s) for s in (1, 2)]
    write_json(folder / MODES_JSON, {"stage1": modes[0].to_dict(), "stage2": modes[1].to_dict()})
    written.append(str(folder / MODES_JSON))
    for name, fn in (
        ("driveline_phase_plane.png", lambda p: disp.plot_phase_plane(res, path=p)),
        ("driveline_time_history.png", lambda p: disp.plot_time_history(res, path=p)),
        ("driveline_clutch.png", lambda p: disp.plot_clutch_characteristic(cfg.clutch, path=p)),
        ("driveline_modes.png", lambda p: disp.plot_modes(modes, path=p)),
    ):
        fn(folder / name)
        written.append(str(folder / name))
    written.append(str(folder / RESULT_JSON))
    full = dict(doc)
    full["files"] = written
    full["impacts"] = list(_all_impacts(res))
    full["impacts_truncated"] = False
    write_json(folder / RESULT_JSON, full)
    return written


def _all_impacts(res):
    d = res.to_dict(max_impacts=10**9)
    return d["impacts"]
