"""The bundled scenario files (`pathfollow scenarios`), found without the schema."""

from importlib import resources

BUNDLED = resources.files("pathfollow.scenario") / "bundled"


def bundled_names() -> list[str]:
    """The bundled scenarios' names, sorted."""
    return sorted(p.name[: -len(".toml")] for p in BUNDLED.iterdir() if p.name.endswith(".toml"))
