"""Figures of one planar landing: its time history and a strip of frames of the lander.

Used by ``vrd-gym simulate --planar --plot``; needs matplotlib (the ``plot`` extra).
"""

from __future__ import annotations

import math

import numpy as np

from .atomic import atomic_path
from .physics import planar_kernel as PK
from .simulation_planar import PlanarLandingResult

__all__ = ["lander_outline", "plot_landing"]


def lander_outline(params, state: np.ndarray) -> dict[str, np.ndarray]:
    """The lander drawn in its plane at ``state``: the chassis outline, and each leg from its
    hinge to its foot (legs 2 and 3 projected on the plane, where they coincide) [m]."""
    leg = params.leg
    x, y, psi = state[PK.STATE.X], state[PK.STATE.Y], state[PK.STATE.PITCH]
    c, s = math.cos(psi), math.sin(psi)

    def world(u, w):
        return np.array([x + u * c - w * s, y + u * s + w * c])

    rc, zb, zt = params.chassis_radius_m, params.chassis_bottom_m, params.chassis_top_m
    chassis = np.array([world(rc, zb), world(rc, zt), world(-rc, zt), world(-rc, zb),
                        world(rc, zb)])
    legs = {}
    for name, k, factor in (("leg1", PK.STATE.PHI1, 1.0), ("legs23", PK.STATE.PHI23, -0.5)):
        th = leg.rest_angle_rad + state[k]
        rh = params.hinge_radius_m
        hinge = world(factor * rh, 0.0)
        foot = world(factor * (rh + leg.leg_length_m * math.cos(th)),
                     leg.leg_length_m * math.sin(th))
        legs[name] = np.array([hinge, foot])
    return {"chassis": chassis, **legs}


def plot_landing(result: PlanarLandingResult, path: str, frames: int = 8) -> None:
    """Write a figure of ``result`` (recorded with ``record_every``) to ``path``: the payload's
    normal deceleration and height, the pitch, the legs' deflections and the stability margin
    against time, and ``frames`` snapshots of the lander on its slope."""
    import matplotlib  # noqa: PLC0415 (optional dependency)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    p, m = result.params, result.metrics
    t = result.time
    s = result.states
    if (t is None or s is None or result.acceleration is None or result.margin is None
            or result.ground_force is None or result.energy_error is None):
        raise ValueError("plot_landing needs a landing recorded with record_every")
    fig = plt.figure(figsize=(11, 8.5))
    grid = fig.add_gridspec(4, 2, height_ratios=[1, 1, 1, 1.3])
    ax_a = fig.add_subplot(grid[0, 0])
    ax_a.plot(t[1:], result.acceleration[1:], lw=0.8, color="C0")
    ax_a.axhline(m.theoretical_best, color="C3", ls="--",
                 label=f"theoretical best {m.theoretical_best:.1f}")
    ax_a.set_ylabel("payload n . C'' [m/s$^2$]")
    ax_a.legend(fontsize=7)
    ax_m = fig.add_subplot(grid[0, 1])
    ax_m.plot(t, result.margin * 1e3, color="C2")
    ax_m.axhline(0.0, color="k", lw=0.8)
    ax_m.set_ylabel("stability margin [mm]")
    ax_p = fig.add_subplot(grid[1, 0])
    ax_p.plot(t, np.degrees(s[:, PK.STATE.PITCH]), color="C1")
    ax_p.set_ylabel("pitch [deg]")
    ax_l = fig.add_subplot(grid[1, 1])
    ax_l.plot(t, np.degrees(s[:, PK.STATE.PHI1]), label="leg 1")
    ax_l.plot(t, np.degrees(s[:, PK.STATE.PHI23]), label="legs 2-3")
    ax_l.axhline(math.degrees(p.leg.stroke_angle_rad), color="k", ls=":", lw=0.8,
                 label="full stroke")
    ax_l.set_ylabel("deflection [deg]")
    ax_l.legend(fontsize=7)
    ax_f = fig.add_subplot(grid[2, 0])
    ax_f.plot(t[1:], result.ground_force[1:], lw=0.8, color="C4")
    ax_f.set_ylabel("normal ground force [N]")
    ax_e = fig.add_subplot(grid[2, 1])
    ax_e.plot(t, result.energy_error, color="C5")
    ax_e.set_ylabel("energy balance [J]")
    for ax in (ax_a, ax_m, ax_p, ax_l, ax_f, ax_e):
        ax.grid(alpha=0.3)
        ax.set_xlabel("time since touchdown [s]", fontsize=8)
    # a strip of frames: the lander at evenly spaced instants, side by side along the slope
    ax_s = fig.add_subplot(grid[3, :])
    alpha = p.slope_rad
    picks = np.linspace(0, len(t) - 1, frames).round().astype(int)
    spacing = 0.6
    for j, k in enumerate(picks):
        shape = lander_outline(p, s[k])
        # shift each frame along the slope so that the frames stand side by side
        shift = np.array([j * spacing * math.cos(alpha), -j * spacing * math.sin(alpha)])
        ax_s.plot(*(shape["chassis"] + shift).T, color="C0", lw=1.2)
        ax_s.plot(*(shape["leg1"] + shift).T, color="C3", lw=1.5)
        ax_s.plot(*(shape["legs23"] + shift).T, color="C1", lw=1.5)
        label_x, label_y = shape["chassis"][1] + shift + np.array([0.0, 0.05])
        ax_s.text(label_x, label_y, f"{t[k]:.2f} s",
                  fontsize=7, ha="center")
    xs = np.array([-0.4, frames * spacing])
    ground = np.column_stack([xs * math.cos(alpha), -xs * math.sin(alpha)])
    ax_s.plot(ground[:, 0], ground[:, 1], color="k", lw=1.0)
    ax_s.set_aspect("equal")
    ax_s.set_axis_off()
    ax_s.set_title("frames (leg 1 red, legs 2-3 projected, orange; shifted along the slope)",
                   fontsize=8)
    flags = ", ".join(name for name, on in (("tipped over", m.tipped_over),
                                            ("crashed", m.crashed),
                                            ("bottomed out", m.bottomed_out)) if on) or "landed"
    fig.suptitle(f"planar landing: {p.leg.spring_model}, slope {p.slope_deg:g} deg, v_x "
                 f"{p.touchdown_horizontal_velocity_m_s:g} m/s, pitch {p.touchdown_pitch_deg:g} "
                 f"deg, rate {p.touchdown_pitch_rate_deg_s:g} deg/s, mu "
                 f"{p.leg.ground_friction:g}, {p.soil_model} soil: {flags}")
    fig.tight_layout()
    with atomic_path(path) as tmp:  # (the suffix kept: the format follows it)
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
