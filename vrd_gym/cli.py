"""The ``vrd-gym`` command line.

``vrd-gym simulate`` runs one drop and summarises it; ``vrd-gym evaluate`` runs policies on the
evaluation benchmark (:mod:`vrd_gym.benchmark`); ``vrd-gym oracle`` computes the oracle of every
landing of the benchmark's suite (cached) and prints its statistics; ``vrd-gym sweep`` runs a
sweep of training runs on Ray Tune.

The sweep is training, which sits above the library (``agents/`` of the repository, on top of
stable-baselines3): the library does not import it. ``vrd-gym sweep`` hands its arguments to
``agents.sweep`` when that package is importable (from a checkout's root, or with the checkout
on ``PYTHONPATH``) and otherwise says so in one line.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .atomic import atomic_path, check_writable_file
from .benchmark import cli as benchmark_cli
from .jsonsafe import json_safe
from .params import GRAVITY_PRESETS, SPRING_MODELS, LanderParams, resolve_gravity
from .params_planar import SOIL_MODELS, PlanarLanderParams
from .simulation import (
    DEFAULT_DURATION_S,
    DEFAULT_SIM_DT,
    ENERGY_TOLERANCE,
    EnergyBalanceWarning,
    SimulationError,
    energy_balance_message,
    simulate_drop,
)
from .simulation_planar import DEFAULT_PLANAR_SIM_DT, simulate_planar_landing

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad value in one line and exits with status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _float(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number; got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} must be finite; got {text!r}")
        return value

    return parse


def _gravity(text: str) -> float:
    try:
        return resolve_gravity(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: option -> LanderParams field
_OPTION_FIELDS = {
    "drop_height": "drop_height_m",
    "touchdown_velocity": "touchdown_velocity_m_s",
    "mass": "lander_mass_kg",
    "leg_mass": "leg_mass_kg",
    "leg_mass_position": "leg_mass_position",
    "gravity": "gravity_m_s2",
    "hinge_damping": "hinge_damping_Nms_per_rad",
    "ground_stiffness": "ground_stiffness_N_per_m",
    "ground_damping": "ground_damping_Ns_per_m",
    "ground_friction": "ground_friction",
}


#: option -> PlanarLanderParams field (the planar model's own; --planar only)
_PLANAR_OPTION_FIELDS = {
    "slope": "slope_deg",
    "horizontal_velocity": "touchdown_horizontal_velocity_m_s",
    "pitch": "touchdown_pitch_deg",
    "pitch_rate": "touchdown_pitch_rate_deg_s",
    "soil_restitution": "soil_restitution",
}


def _add_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="run one drop and print its metrics",
        description="Simulate one landing of the one-third lander model (Table 2 by default), "
                    "or with --planar of the three-legged lander on a slope. Every option is "
                    "checked before the simulation (the step against the lander's stiffest "
                    "vibration, the run's length, the --plot file); a one-third landing whose "
                    "energy balance is off by more than "
                    f"{ENERGY_TOLERANCE:.0%} of its initial energy is refused (exit status 2).",
    )
    p.add_argument("--spring", choices=SPRING_MODELS, default="vrd", help="spring model (Sec 3.3)")
    p.add_argument("--undamped", action="store_true", help="no hinge damping (c = 0)")
    p.add_argument("--drop-height", type=_float("--drop-height"), metavar="M",
                   help="foot height above the ground at release [m] (default 0.5)")
    p.add_argument("--touchdown-velocity", type=_float("--touchdown-velocity"), metavar="M/S",
                   help="touchdown speed [m/s]; overrides --drop-height")
    p.add_argument("--mass", type=_float("--mass"), metavar="KG",
                   help="whole chassis mass m [kg] (one leg carries m/3; default 0.9)")
    p.add_argument("--leg-mass", type=_float("--leg-mass"), metavar="KG", help="leg mass [kg]")
    p.add_argument("--leg-mass-position", type=_float("--leg-mass-position"), metavar="FRAC",
                   help="hinge-to-CoM distance of the leg as a fraction of its length (0, 1]")
    p.add_argument("--gravity", type=_gravity, metavar="G",
                   help=f"gravity [m/s^2] or one of {', '.join(GRAVITY_PRESETS)}")
    p.add_argument("--hinge-damping", type=_float("--hinge-damping"), metavar="NMS",
                   help="hinge damping c [N m s/rad] (default 0.01)")
    p.add_argument("--ground-stiffness", type=_float("--ground-stiffness"), metavar="N/M")
    p.add_argument("--ground-damping", type=_float("--ground-damping"), metavar="NS/M")
    p.add_argument("--ground-friction", type=_float("--ground-friction"), metavar="MU")
    p.add_argument("--ratchet", action="store_true",
                   help="ratchet engaged from touchdown on (the leg compresses but never returns)")
    planar = p.add_argument_group("the planar (3 d.o.f.) model, docs/planar_model.md")
    planar.add_argument("--planar", action="store_true",
                        help="the three-legged lander in its plane of symmetry (slopes, tip-over)")
    planar.add_argument("--slope", type=_float("--slope"), metavar="DEG",
                        help="ground slope [deg]; > 0 falls towards leg 1 (1-2 mode), < 0 towards "
                             "legs 2-3 (2-1 mode); default 0")
    planar.add_argument("--horizontal-velocity", type=_float("--horizontal-velocity"),
                        metavar="M/S", help="touchdown velocity towards leg 1 [m/s]; default 0")
    planar.add_argument("--pitch", type=_float("--pitch"), metavar="DEG",
                        help="touchdown pitch [deg], > 0 lifts leg 1; default 0")
    planar.add_argument("--pitch-rate", type=_float("--pitch-rate"), metavar="DEG/S",
                        help="pitch rate during the fall [deg/s]; default 0")
    planar.add_argument("--soil", choices=SOIL_MODELS, default=None,
                        help="ground model: the paper's spring-damper (default) or a plastic soil")
    planar.add_argument("--soil-restitution", type=_float("--soil-restitution"), metavar="E",
                        help="coefficient of restitution of the plastic soil (0, 1]; default 0.5")
    p.add_argument("--sim-dt", type=_float("--sim-dt"), default=None, metavar="S",
                   help=f"integrator step [s] (default {DEFAULT_SIM_DT:g}, with --planar "
                        f"{DEFAULT_PLANAR_SIM_DT:g})")
    p.add_argument("--duration", type=_float("--duration"), default=DEFAULT_DURATION_S,
                   metavar="S",
                   help=f"time simulated after touchdown [s] (default {DEFAULT_DURATION_S:g})")
    p.add_argument("--plot", metavar="FILE.png",
                   help="write y_G and y_G'' against time (with --planar: the time history and "
                        "a strip of frames of the landing); any format matplotlib writes (.png, "
                        ".pdf, .svg, ...), checked before the simulation")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _params_from_args(args: argparse.Namespace) -> LanderParams:
    changes = {"spring_model": args.spring, "damped": not args.undamped}
    for option, name in _OPTION_FIELDS.items():
        value = getattr(args, option)
        if value is not None:
            changes[name] = value
    try:
        return LanderParams(**changes)
    except ValueError as exc:
        raise _OptionError(_option_message(str(exc))) from None


class _OptionError(Exception):
    pass


def _option_message(message: str) -> str:
    """Name the command-line option alongside the parameter a ValueError names."""
    for option, name in {**_OPTION_FIELDS, **_PLANAR_OPTION_FIELDS}.items():
        if message.startswith(name):
            return f"--{option.replace('_', '-')}: {message}"
    return message


def _summary(m, params: LanderParams, args) -> str:
    rows = [
        ("spring model", f"{params.spring_model} ({'damped' if params.damped else 'undamped'})"),
        ("touchdown velocity", f"{m.touchdown_velocity:.4f} m/s at t = {m.touchdown_time:.4f} s"),
        ("inversion point", f"{m.deceleration_time * 1e3:.2f} ms after touchdown"),
        ("deceleration space Y_d",
         f"{m.Y_d * 1e3:.2f} mm (available {params.available_stroke_m * 1e3:.1f} mm)"),
        ("effective drop D", f"{m.D:.4f} m"),
        ("deceleration energy E_d", f"{m.E_d:.4f} J"),
        ("peak deceleration y_G''",
         f"{m.peak_deceleration:.2f} m/s^2 (stroke {m.peak_deceleration_stroke:.2f})"),
        ("peak specific force", f"{m.peak_specific_force:.2f} m/s^2 (accelerometer, y_G'' + g)"),
        ("theoretical best (Eq 30)", f"{m.theoretical_best:.2f} m/s^2"),
        ("best possible (full stroke)", f"{m.best_possible_deceleration:.2f} m/s^2"),
        ("peak / best possible", f"{m.peak_over_best:.3f}"),
        ("eta_E,eff", f"{m.eta_E_eff * 100:.2f} %"),
        ("rebound height", f"{m.rebound_height * 1e3:.2f} mm"),
        ("bottomed out", "yes" if m.bottomed_out else "no"),
        ("crashed", "yes" if m.crashed else "no"),
        ("energy balance error", f"{m.energy_balance_error:.3e} J of {m.energy_initial:.4f} J"),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _plot_format(path: str) -> str:
    """The file format of ``--plot`` from its suffix; _OptionError if matplotlib cannot write
    it or the file cannot be written (both checked before the simulation)."""
    try:
        import matplotlib  # noqa: PLC0415 (optional dependency)

        matplotlib.use("Agg")
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    except ImportError:
        raise _OptionError("--plot needs matplotlib (pip install -e '.[plot]')") from None
    formats = FigureCanvasAgg.get_supported_filetypes()
    fmt = Path(path).suffix.lstrip(".").lower()
    if fmt not in formats:
        raise _OptionError(f"--plot: {path!r} has no image suffix matplotlib writes; valid: "
                           f"{', '.join('.' + f for f in sorted(formats))}")
    try:
        check_writable_file(path, "--plot")
    except ValueError as exc:
        raise _OptionError(str(exc)) from None
    return fmt


def _plot(result, path: str, fmt: str) -> None:
    import matplotlib  # noqa: PLC0415 (optional dependency)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    m = result.metrics
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    ax1.plot(result.time, result.y, color="C0")
    ax1.set_ylabel("chassis height $y_G$ [m]")
    ax2.plot(result.time, result.acceleration, color="C0", lw=0.8, label=r"$\ddot y_G$")
    ax2.axhline(m.theoretical_best, color="C3", ls="--",
                label=f"theoretical best {m.theoretical_best:.1f}")
    ax2.axhline(m.best_possible_deceleration, color="C2", ls=":",
                label=f"best possible (full stroke) {m.best_possible_deceleration:.1f}")
    for ax in (ax1, ax2):
        ax.axvline(m.inversion_time, color="C3", lw=0.8, alpha=0.6)
        ax.grid(alpha=0.3)
    ax2.set_ylabel(r"$\ddot y_G$ [m/s$^2$]")
    ax2.set_xlabel("time from release [s]")
    ax2.legend(fontsize=8)
    p = result.params
    fig.suptitle(f"{p.spring_model} ({'damped' if p.damped else 'undamped'}), H = "
                 f"{p.effective_drop_height_m:.3f} m, g = {p.gravity_m_s2:g} m/s$^2$")
    fig.tight_layout()
    with atomic_path(path) as tmp:  # a half-written figure never appears under its name
        fig.savefig(tmp, dpi=120, format=fmt)
    plt.close(fig)


def _planar_params_from_args(args: argparse.Namespace) -> PlanarLanderParams:
    leg = _params_from_args(args)
    changes: dict[str, Any] = {"leg": leg}  # the fields of PlanarLanderParams
    if args.soil is not None:
        changes["soil_model"] = args.soil
    for option, name in _PLANAR_OPTION_FIELDS.items():
        value = getattr(args, option)
        if value is not None:
            changes[name] = value
    try:
        return PlanarLanderParams(**changes)
    except ValueError as exc:
        raise _OptionError(_option_message(str(exc))) from None


def _run_errors(exc: ValueError) -> _OptionError:
    msg = str(exc)
    if msg.startswith("sim_dt"):
        msg = "--sim-dt: " + msg
    elif msg.startswith("duration_s"):
        msg = "--duration (at --sim-dt): " + msg
    return _OptionError(_option_message(msg))


def _planar_summary(m, params: PlanarLanderParams) -> str:
    leg = params.leg
    flags = [name for name, on in (("tipped over", m.tipped_over), ("crashed", m.crashed),
                                   ("bottomed out", m.bottomed_out)) if on]
    rows = [
        ("spring model", f"{leg.spring_model} ({'damped' if leg.damped else 'undamped'}), "
                         f"{params.soil_model} soil, mu = {leg.ground_friction:g}"),
        ("slope", f"{params.slope_deg:g} deg"),
        ("touchdown", f"t = {m.touchdown_time:.4f} s, vertical {m.touchdown_vertical_velocity:.4f}"
                      f" m/s, horizontal {m.touchdown_horizontal_velocity:.4f} m/s, pitch "
                      f"{math.degrees(m.touchdown_pitch):.2f} deg at "
                      f"{math.degrees(m.touchdown_pitch_rate):.2f} deg/s"),
        ("normal touchdown speed", f"{m.touchdown_velocity:.4f} m/s"),
        ("inversion point", f"{m.deceleration_time * 1e3:.2f} ms after touchdown"),
        ("deceleration space Y_d", f"{m.Y_d * 1e3:.2f} mm (available "
                                   f"{leg.available_stroke_m * 1e3:.1f} mm)"),
        ("deceleration energy E_d", f"{m.E_d:.4f} J (whole lander)"),
        ("peak deceleration n.C''", f"{m.peak_deceleration:.2f} m/s^2 (stroke "
                                    f"{m.peak_deceleration_stroke:.2f})"),
        ("peak |C''|", f"{m.peak_acceleration_magnitude:.2f} m/s^2"),
        ("theoretical best (Eq 30)", f"{m.theoretical_best:.2f} m/s^2"),
        ("eta_E,eff", f"{m.eta_E_eff * 100:.2f} %"),
        ("rebound height", f"{m.rebound_height * 1e3:.2f} mm"),
        ("largest pitch / rate", f"{math.degrees(m.max_pitch):.2f} deg / "
                                 f"{math.degrees(m.max_pitch_rate):.2f} deg/s"),
        ("slide along the slope", f"{m.slide_distance * 1e3:.1f} mm"),
        ("smallest stability margin", f"{m.min_stability_margin * 1e3:.1f} mm"),
        ("settled", f"yes, at {m.settle_time:.3f} s" if m.settled else "no"),
        ("outcome", ", ".join(flags) if flags else "landed"),
        ("energy balance error", f"{m.energy_balance_error:.3e} J of {m.energy_initial:.4f} J"),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _simulate_planar(args: argparse.Namespace) -> int:
    params = _planar_params_from_args(args)
    if args.plot:
        _plot_format(args.plot)  # the file checked before the simulation
    try:
        result = simulate_planar_landing(
            params,
            sim_dt=DEFAULT_PLANAR_SIM_DT if args.sim_dt is None else args.sim_dt,
            duration_s=args.duration,
            ratchet=args.ratchet,
            record_every=10 if args.plot else None,
        )
    except ValueError as exc:
        raise _run_errors(exc) from None
    m = result.metrics
    if args.plot:
        from .plot_planar import plot_landing  # noqa: PLC0415 (matplotlib, optional)

        plot_landing(result, args.plot)
    if args.json:
        out: dict[str, Any] = m.to_dict()
        out["first_contact"] = result.touchdown.first_contact
        out["params"] = params.to_dict()
        print(json.dumps(json_safe(out), allow_nan=False))
    else:
        print(_planar_summary(m, params))
        if args.plot:
            print(f"plot written to {args.plot}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    if args.planar:
        return _simulate_planar(args)
    used = [f"--{o.replace('_', '-')}" for o in (*_PLANAR_OPTION_FIELDS, "soil")
            if getattr(args, o) is not None]
    if used:
        raise _OptionError(f"{', '.join(used)} {'needs' if len(used) == 1 else 'need'} --planar "
                           "(the one-third model lands vertically on flat ground)")
    params = _params_from_args(args)
    fmt = _plot_format(args.plot) if args.plot else ""
    sim_dt = DEFAULT_SIM_DT if args.sim_dt is None else args.sim_dt
    try:
        with warnings.catch_warnings():
            # (a landing beyond the energy tolerance is refused below, in one line)
            warnings.simplefilter("ignore", EnergyBalanceWarning)
            result = simulate_drop(
                params,
                sim_dt=sim_dt,
                duration_s=args.duration,
                ratchet=args.ratchet,
                record_every=1 if args.plot else None,
            )
    except ValueError as exc:
        raise _run_errors(exc) from None
    m = result.metrics
    energy = energy_balance_message(m, sim_dt)
    if energy is not None:  # the numbers are not the model's: refused (ENERGY_TOLERANCE)
        raise _OptionError(f"--sim-dt: {energy}")
    if args.plot:
        _plot(result, args.plot, fmt)
    if args.json:
        out: dict[str, Any] = m.to_dict()
        out["params"] = params.to_dict()
        print(json.dumps(json_safe(out), allow_nan=False))
    else:
        print(_summary(m, params, args))
        if args.plot:
            print(f"plot written to {args.plot}")
    return 0


def _add_evaluate(sub) -> None:
    p = sub.add_parser(
        "evaluate",
        help="run policies on the evaluation benchmark and print its tables",
        description="Run passive baselines, heuristic controllers and trained agents on the "
                    "fixed, seeded scenario suite; print one table per scenario group.",
    )
    benchmark_cli.add_arguments(p)


def _add_oracle(sub) -> None:
    p = sub.add_parser(
        "oracle",
        help="the oracle of every landing of the benchmark's suite, with its statistics",
        description="Optimise (or load from the cache) the oracle's schedule of every landing "
                    "of the scenario suite and print how it compares with the best heuristic.",
    )
    benchmark_cli.add_oracle_arguments(p)


def _evaluate(args: argparse.Namespace) -> int:
    try:
        return benchmark_cli.run_from_args(args)
    except ValueError as exc:
        raise _OptionError(str(exc)) from None


def _oracle(args: argparse.Namespace) -> int:
    try:
        return benchmark_cli.run_oracle_from_args(args)
    except ValueError as exc:
        raise _OptionError(str(exc)) from None


def _add_sweep(sub) -> None:
    # only listed here: its options are agents.sweep's, which parses them (see _sweep)
    sub.add_parser("sweep", add_help=False,
                   help="a sweep of training runs on Ray Tune (vrd-gym sweep CONFIG.yml "
                        "[--address ADDR] [--resume]; needs the repository's agents package)")


def _sweep(argv: Sequence[str]) -> int:
    """``vrd-gym sweep ...``: ``agents.sweep.main`` (training is above the library: it is
    imported here, when the repository's ``agents`` package is on the path)."""
    try:
        sweep = importlib.import_module("agents.sweep")
    except ModuleNotFoundError as exc:
        if exc.name not in ("agents", "agents.sweep"):
            raise
        print("vrd-gym sweep: error: needs the repository's agents package (run it from the "
              "root of a vrd-gym checkout, or put the checkout on PYTHONPATH)", file=sys.stderr)
        return 2
    return int(sweep.main(list(argv), prog="vrd-gym sweep"))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["sweep"]:
        return _sweep(argv[1:])
    parser = _Parser(prog="vrd-gym", description="Soft landing with Variable Radius Drum legs.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_simulate(sub)
    _add_evaluate(sub)
    _add_oracle(sub)
    _add_sweep(sub)
    args = parser.parse_args(argv)
    commands = {"simulate": _simulate, "evaluate": _evaluate, "oracle": _oracle}
    try:
        return commands[args.command](args)
    except _OptionError as exc:
        print(f"vrd-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"vrd-gym {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
