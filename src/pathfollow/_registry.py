"""A registry of named kinds: the values a scenario key chooses from (`[robot] model`, `[path]
frame`, `[plant] engine`), each with the factory that builds it and the section's keys it takes.

A leaf module: the layers keep their own registries (`robots.ARMS`, `geometry.FRAMES`,
`plants.PLANTS`, each filled with the built-in kinds at import), the scenario's schema
validates a name and its keys against them and `scenario.build` calls the factory, so that a new
arm, frame or plant is a new class and one `register` call, with no edit to the package
(docs/design.md, "How to add an arm, a frame, a plant, a law"; tests/test_extension.py)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

from ._errors import PathfollowError


@dataclasses.dataclass(frozen=True)
class Kind:
    """One registered name: `factory` builds it (its arguments: the registry's documentation),
    `keys` are the section's keys it takes (others of the section are bad input for it),
    `defaults` fill keys left out, `required` must be given; `options` says what the package
    needs to know of it besides (e.g. a plant's `batched`; `refuses`: {key: why it is not used
    here}, for a better message than "not used with"); `doc` is one line for the reference."""

    name: str
    factory: Callable[..., Any]
    keys: tuple[str, ...] = ()
    defaults: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    required: tuple[str, ...] = ()
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    doc: str = ""

    def option(self, name: str, default=None):
        return self.options.get(name, default)


class UnknownKind(PathfollowError, KeyError):
    """A name nobody registered; `str(err)` is one line listing the valid names."""

    def __str__(self) -> str:
        return str(self.args[0])


def check_value(key: str, value) -> None:
    """A value of a registered kind's own key, as TOML gives it: finite numbers (ValueError "key: ...")."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{key}: must be finite, got {value!r}")
    if isinstance(value, list | tuple):
        for v in value:
            check_value(key, v)
    if isinstance(value, dict):
        for k, v in value.items():
            check_value(f"{key}.{k}", v)


class Registry:
    """The kinds of one scenario key (`key`, e.g. "robot.model"), in the order registered."""

    def __init__(self, key: str):
        self.key = key
        self._kinds: dict[str, Kind] = {}

    def register(self, name: str, factory: Callable[..., Any], *, keys=(), defaults: Mapping[str, Any] | None = None,
                 required=(), doc: str = "", replace: bool = False, **options) -> Kind:
        """Register `name` (`replace`: allow re-registering it); returns its Kind."""
        if not isinstance(name, str) or not name or name != name.strip():
            raise ValueError(f"{self.key}: a registered name is a non-empty string without surrounding blanks, got {name!r}")
        if name in self._kinds and not replace:
            raise ValueError(f"{self.key} = {name!r} is registered already (replace=True to replace it)")
        defaults = dict(defaults or {})
        keys = tuple(dict.fromkeys((*keys, *defaults, *required)))
        kind = Kind(name, factory, keys, defaults, tuple(required), dict(options), doc)
        self._kinds[name] = kind
        return kind

    def unregister(self, name: str) -> None:
        self._kinds.pop(name, None)

    def names(self) -> tuple[str, ...]:
        return tuple(self._kinds)

    def valid(self) -> str:
        """The names as a validation error lists them: 'a', 'b' or 'c'."""
        quoted = [repr(n) for n in self._kinds]
        return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + f" or {quoted[-1]}"

    def __contains__(self, name) -> bool:
        return name in self._kinds

    def __getitem__(self, name: str) -> Kind:
        try:
            return self._kinds[name]
        except (KeyError, TypeError):
            raise UnknownKind(f"{self.key} = {name!r} is not registered; valid: {', '.join(self._kinds)}") from None

    def __iter__(self):
        return iter(self._kinds.values())

    def __repr__(self) -> str:
        return f"Registry({self.key!r}: {', '.join(self._kinds)})"
