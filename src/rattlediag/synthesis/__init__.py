"""Synthesis: impacts -> contact force pulses -> transfer path -> sound pressure [Pa] -> WAV.

Modules (imported lazily by the functions below, so ``import rattlediag.synthesis`` is light):

* :mod:`.transfer`: contact pulses, the modal housing path with radiation, measured paths;
* :mod:`.render`: exact-time rendering of impacts, in blocks;
* :mod:`.engine_noise`: firing-order harmonics and cycle-modulated combustion noise;
* :mod:`.wav`: streaming a render (rattle + engine noise) to a float WAV with its JSON sidecar.
"""

from __future__ import annotations

__all__ = ["render_impacts", "build_path", "engine_noise", "write_render"]


def render_impacts(events, transfer_path_cfg, *, fs, duration_s, t0_s=0.0, restitution=None):
    """Sound pressure [Pa] of tooth impacts; see :func:`rattlediag.synthesis.render.render_impacts`."""
    from .render import render_impacts as _r

    return _r(events, transfer_path_cfg, fs=fs, duration_s=duration_s, t0_s=t0_s, restitution=restitution)


def build_path(tp_cfg, *, fs):
    """Transfer path of a configuration; see :func:`rattlediag.synthesis.transfer.build_path`."""
    from .transfer import build_path as _b

    return _b(tp_cfg, fs=fs)


def engine_noise(**kw):
    """Engine noise [Pa]; see :func:`rattlediag.synthesis.engine_noise.engine_noise`."""
    from .engine_noise import engine_noise as _e

    return _e(**kw)


def write_render(*args, **kw):
    """Stream a render to WAV + JSON; see :func:`rattlediag.synthesis.wav.write_render`."""
    from .wav import write_render as _w

    return _w(*args, **kw)
