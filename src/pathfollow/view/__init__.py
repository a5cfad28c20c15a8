"""Interactive, offline HTML pages (plotly.js inlined): the 3-D view of a run (view.html: the arm
moving along the path, its trace coloured by the distance to the path, the errors with a time
cursor) and the report of a sweep (report.html)."""

from typing import TYPE_CHECKING

from ._folder import RUN_FILES, ViewError, check_folder

if TYPE_CHECKING:
    from ._page import page_data, plotly_gz, view_html, write_view
    from ._report import (
        DEFAULT_METRIC,
        METRIC_PREFIXES,
        report_data,
        report_html,
        report_kind,
        rerun_commands,
        write_report,
    )
    from ._run import read_csv, run_scene, scene_of_folder, write_folder_view
    from ._scene import (
        MAX_SAMPLES,
        PATH_POINTS,
        TRANSPORT_POINTS,
        arm_meshes,
        floor_grid,
        nice_step,
        quaternions,
        sample_indices,
        scene,
        transported_normals,
    )


def __getattr__(name: str):
    # the pages on first use, JAX with 64-bit floats first: a folder that holds no run is one line
    # without JAX (`pathfollow view`'s bad input, issue 21)
    if name in __all__:
        from importlib import import_module

        from .. import _jax  # noqa: F401

        for module in ("._page", "._report", "._run", "._scene"):
            if hasattr(found := import_module(module, __name__), name):
                return getattr(found, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_METRIC",
    "MAX_SAMPLES",
    "METRIC_PREFIXES",
    "PATH_POINTS",
    "RUN_FILES",
    "TRANSPORT_POINTS",
    "ViewError",
    "arm_meshes",
    "check_folder",
    "floor_grid",
    "nice_step",
    "page_data",
    "plotly_gz",
    "quaternions",
    "read_csv",
    "report_data",
    "report_html",
    "report_kind",
    "rerun_commands",
    "run_scene",
    "sample_indices",
    "transported_normals",
    "scene",
    "scene_of_folder",
    "view_html",
    "write_folder_view",
    "write_report",
    "write_view",
]
