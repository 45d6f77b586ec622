"""Domains of landing conditions: which :class:`~vrd_gym.params.LanderParams` an episode gets.

A domain maps parameter names (the fields of :class:`~vrd_gym.params.LanderParams`) to

* a value: the parameter is fixed (gravity also takes a preset name of
  :data:`~vrd_gym.params.GRAVITY_PRESETS`, e.g. ``"mars"``),
* a ``(low, high)`` pair (a tuple, or a list of two as YAML and JSON give it): drawn uniformly
  from the closed range at every reset,
* ``{"choices": [...]}``: one of the values, drawn uniformly at every reset.

The named domains are ``"nominal"`` (Table 2 of the paper, nothing drawn), ``"table5"`` (the
paper's Table 5 ranges of chassis mass, gravity, ground stiffness and ground friction) and
``"bodies"`` (gravity drawn among the presets). Every draw uses the generator the environment
passes in (its ``np_random``), in a fixed order (the order of the LanderParams fields), so a
seeded environment always sees the same sequence of landings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar

import numpy as np

from ..params import GRAVITY_PRESETS, MAX_TOUCHDOWN_SPEED_M_S, LanderParams, resolve_gravity

__all__ = [
    "BODIES",
    "DOMAINS",
    "TABLE5_RANGES",
    "Domain",
    "DomainSpec",
    "reset_options",
]

#: The paper's Table 5: ranges of the parameters varied in its sensitivity study.
TABLE5_RANGES: dict[str, tuple[float, float]] = {
    "lander_mass_kg": (0.47, 1.88),
    "gravity_m_s2": (0.98, 11.77),
    "ground_stiffness_N_per_m": (2000.0, 8000.0),
    "ground_friction": (0.0, 0.6),
}

#: The gravity presets the ``"bodies"`` domain draws from (one at random each episode).
BODIES: tuple[str, ...] = tuple(GRAVITY_PRESETS)

#: Named domains: parameter -> value, (low, high) range or {"choices": [...]}.
DOMAINS: dict[str, dict[str, Any]] = {
    "nominal": {},
    "table5": dict(TABLE5_RANGES),
    "bodies": {"gravity_m_s2": {"choices": list(BODIES)}},
}

#: What a domain argument may be: a name of :data:`DOMAINS` or a mapping of parameters.
DomainSpec = str | Mapping[str, Any]

_FIELD_ORDER: tuple[str, ...] = tuple(f.name for f in fields(LanderParams))
_STRING_FIELDS = {"spring_model"}
_BOOL_FIELDS = {"damped"}


class _Entry:
    """One parameter of a domain: fixed, a uniform range, or uniform choices."""

    __slots__ = ("name", "kind", "value", "low", "high", "choices")

    def __init__(self, name: str, spec: Any, where: str):
        self.name = name
        self.value: Any = None
        self.low = self.high = math.nan
        self.choices: tuple[Any, ...] = ()
        if isinstance(spec, (tuple, list)):
            if len(spec) != 2:
                raise ValueError(
                    f"{where}[{name!r}] = {spec!r}: a range is a (low, high) pair; for a choice "
                    "among values give {'choices': [...]}"
                )
            low, high = (_convert(name, v, where) for v in spec)
            if not (isinstance(low, float) and isinstance(high, float)):
                raise ValueError(f"{where}[{name!r}] = {spec!r}: a range needs two numbers")
            if not low <= high:
                raise ValueError(f"{where}[{name!r}] = {spec!r}: low must not exceed high")
            self.kind = "range"
            self.low, self.high = low, high
        elif isinstance(spec, Mapping):
            choices = spec.get("choices")
            if set(spec) != {"choices"} or not isinstance(choices, (list, tuple)) or not choices:
                raise ValueError(
                    f"{where}[{name!r}] = {spec!r}: a choice is {{'choices': [v1, v2, ...]}}"
                )
            self.kind = "choice"
            self.choices = tuple(_convert(name, v, where) for v in choices)
        else:
            self.kind = "fixed"
            self.value = _convert(name, spec, where)

    def extremes(self) -> tuple[Any, ...]:
        """The values whose validity must be checked up front."""
        if self.kind == "range":
            return (self.low, self.high)
        if self.kind == "choice":
            return self.choices
        return (self.value,)

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "range":
            return float(rng.uniform(self.low, self.high))
        if self.kind == "choice":
            return self.choices[int(rng.integers(len(self.choices)))]
        return self.value


def _convert(name: str, value: Any, where: str) -> Any:
    if name in _STRING_FIELDS:
        return value
    if name in _BOOL_FIELDS:
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{where}[{name!r}] = {value!r} must be True or False")
        return bool(value)
    if value is None:
        return None
    if name == "gravity_m_s2":
        try:
            return resolve_gravity(value)
        except ValueError as exc:
            raise ValueError(f"{where}[{name!r}]: {exc}") from None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{where}[{name!r}] = {value!r} must be a number")
    return float(value)


def reset_options(options: Any) -> dict[str, Any]:
    """``reset(options=...)`` as a plain dict (None: empty), or ValueError naming ``options``."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a mapping (a dict of LanderParams fields and "
                         f"'params') or None; got {type(options).__name__} {options!r}")
    bad = [k for k in options if not isinstance(k, str)]
    if bad:
        raise ValueError(f"options keys must be names (strings); got {bad[0]!r}")
    return dict(options)



def _parse(spec: Mapping[str, Any], where: str) -> dict[str, _Entry]:
    if not isinstance(spec, Mapping):
        raise ValueError(f"{where} must be a mapping of LanderParams fields; got {spec!r}")
    unknown = [k for k in spec if k not in _FIELD_ORDER]
    if unknown:
        raise ValueError(
            f"{where} has unknown parameter(s) {', '.join(map(repr, unknown))}; valid names are "
            f"the fields of LanderParams: {', '.join(_FIELD_ORDER)}"
        )
    if "drop_height_m" in spec and "touchdown_velocity_m_s" in spec:
        if spec["touchdown_velocity_m_s"] is not None:
            raise ValueError(
                f"{where} sets both drop_height_m and touchdown_velocity_m_s; give one of them"
            )
    entries = {name: _Entry(name, spec[name], where) for name in _FIELD_ORDER if name in spec}
    return entries


def _require_drop(p: LanderParams, where: str) -> None:
    """ValueError unless ``p`` is a drop: the environments' reward is normalised by the best
    possible deceleration v^2 / (2 Y), zero for a set-down at rest."""
    if not p.touchdown_speed_m_s > 0.0:
        if p.touchdown_velocity_m_s is not None:
            name, high = "touchdown_velocity_m_s", f"{MAX_TOUCHDOWN_SPEED_M_S:g}]"
        else:
            name = "drop_height_m"
            high = f"{MAX_TOUCHDOWN_SPEED_M_S**2 / (2.0 * p.gravity_m_s2):.6g}]"
        raise ValueError(
            f"{where}: {name} = {getattr(p, name)!r} gives no drop (touchdown speed 0); the "
            f"environment's reward is normalised by the drop's best possible deceleration "
            f"v^2/(2 Y), which needs one: valid range of {name} (0, {high}"
        )


class _DomainBase:
    """What the landers' domains share: the named domain or mapping, the overrides on top of it,
    the corners checked when the domain is built, the draws of :meth:`sample` and the repr.

    A lander's domain names its parameter class, its named domains, its fields in draw order and
    how a mapping is parsed (``_parse``), a change applied (``_make``) and a drop required
    (``_require_drop``).
    """

    _named: ClassVar[Mapping[str, Mapping[str, Any]]]
    _params_class: ClassVar[type]
    _field_order: ClassVar[tuple[str, ...]]
    #: What a domain may be besides a name (the error of an unknown name ends with it).
    _spec_help: ClassVar[str]
    #: What the error of a bad ``params`` says the parameters must be.
    _params_help: ClassVar[str]

    def __init__(self, spec: DomainSpec, base: Any, overrides: Mapping[str, Any] | None,
                 where: str):
        if isinstance(spec, str):
            if spec not in self._named:
                raise ValueError(
                    f"{where} = {spec!r} is not a named domain; valid: {', '.join(self._named)} "
                    f"or {self._spec_help}"
                )
            self.name = spec
            spec = self._named[spec]
        else:
            self.name = "custom"
        self.base = self._params_class() if base is None else base
        if not isinstance(self.base, self._params_class):
            raise ValueError(f"params must be {self._params_help}; got "
                             f"{type(self.base).__name__}")
        entries = self._parse(spec, where)
        if overrides:
            extra = self._parse(overrides, where)
            if "drop_height_m" in extra:
                entries.pop("touchdown_velocity_m_s", None)
            if "touchdown_velocity_m_s" in extra:
                entries.pop("drop_height_m", None)
            entries.update(extra)
        self.entries: dict[str, _Entry] = {n: entries[n] for n in self._field_order
                                           if n in entries}
        self._check(where)

    @staticmethod
    def _parse(spec: Mapping[str, Any], where: str) -> dict[str, _Entry]:
        raise NotImplementedError

    @staticmethod
    def _make(base: Any, changes: dict[str, Any], where: str) -> Any:
        raise NotImplementedError

    @staticmethod
    def _require_drop(p: Any, where: str) -> None:
        raise NotImplementedError

    def _check(self, where: str) -> None:
        fixed = {n: e.value for n, e in self.entries.items() if e.kind == "fixed"}
        self._fixed_base = self._make(self.base, fixed, where)
        self._corners: list[tuple[str, Any]] = [("", self._fixed_base)]
        for name, entry in self.entries.items():
            if entry.kind == "fixed":
                continue
            for value in entry.extremes():
                label = f"{where}[{name!r}] = {value!r}"
                self._corners.append((label, self._make(self._fixed_base, {name: value},
                                                        f"{where}[{name!r}]")))

    @property
    def random_parameters(self) -> tuple[str, ...]:
        """The parameters drawn at every reset."""
        return tuple(n for n, e in self.entries.items() if e.kind != "fixed")

    def _sample(self, rng: np.random.Generator, options: Mapping[str, Any] | None) -> Any:
        changes: dict[str, Any] = {}
        for name, entry in self.entries.items():
            if entry.kind != "fixed":
                changes[name] = entry.draw(rng)
        base = self._fixed_base
        opts = reset_options(options)
        if opts:
            given = opts.pop("params", None)
            if given is not None:
                if not isinstance(given, self._params_class):
                    raise ValueError(f"options['params'] must be a "
                                     f"{self._params_class.__name__}; got {type(given).__name__}")
                self._require_drop(given, "options['params']")
                base = given
                changes = {}
            if opts:
                for name, entry in self._parse(opts, "options").items():
                    changes[name] = entry.draw(rng)
                    if name == "drop_height_m":
                        changes.pop("touchdown_velocity_m_s", None)
                    elif name == "touchdown_velocity_m_s":
                        changes.pop("drop_height_m", None)
        if not changes:
            return base
        where = "options" if options else "domain"
        return self._make(base, changes, where)

    def __repr__(self) -> str:
        parts = []
        for name, e in self.entries.items():
            if e.kind == "range":
                parts.append(f"{name}=({e.low:g}, {e.high:g})")
            elif e.kind == "choice":
                parts.append(f"{name}={list(e.choices)!r}")
            else:
                parts.append(f"{name}={e.value!r}")
        return f"{type(self).__name__}({self.name}: {', '.join(parts) or 'Table 2'})"


class Domain(_DomainBase):
    """A validated domain over a base :class:`LanderParams` (see the module docstring).

    ``spec`` is a name of :data:`DOMAINS` or a mapping; ``overrides`` (a mapping of the same
    form, e.g. from the environment's ``spring``, ``damped``, ``drop_height`` arguments) is
    applied on top of it. Every value, and both ends of every range, is checked against
    LanderParams' own validation when the domain is built, so that a bad domain fails at once
    with a ValueError naming the argument, never in the middle of training.
    """

    _named = DOMAINS
    _params_class = LanderParams
    _field_order = _FIELD_ORDER
    _spec_help = "a mapping of LanderParams fields to values, (low, high) ranges or lists"
    _params_help = "a LanderParams"
    _parse = staticmethod(_parse)
    _require_drop = staticmethod(_require_drop)

    def __init__(
        self,
        spec: DomainSpec = "nominal",
        base: LanderParams | None = None,
        overrides: Mapping[str, Any] | None = None,
        where: str = "domain",
    ):
        super().__init__(spec, base, overrides, where)

    def corners(self) -> list[tuple[str, LanderParams]]:
        """The parameters checked when the domain was built: ``("", fixed parameters)`` and,
        for each drawn parameter, its extreme values on the fixed ones (labelled)."""
        return list(self._corners)

    @staticmethod
    def _make(base: LanderParams, changes: dict[str, Any], where: str) -> LanderParams:
        if "drop_height_m" in changes and "touchdown_velocity_m_s" not in changes:
            changes = {**changes, "touchdown_velocity_m_s": None}
        try:
            p = base.replace(**changes)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        _require_drop(p, where)
        return p

    @property
    def fixed_params(self) -> LanderParams:
        """The base parameters with every fixed entry applied."""
        return self._fixed_base

    def sample(
        self, rng: np.random.Generator, options: Mapping[str, Any] | None = None
    ) -> LanderParams:
        """Draw one episode's parameters; ``options`` (reset options) fix or redraw some.

        ``options`` may hold ``"params"`` (a complete LanderParams to start from instead of the
        domain) and any LanderParams field with a value, range or list as in a domain. The
        domain's own draws are always made, so the generator advances the same way with or
        without options.
        """
        p: LanderParams = self._sample(rng, options)
        return p
