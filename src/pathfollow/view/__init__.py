"""Interactive, offline HTML pages (plotly.js inlined): the 3-D view of a run (view.html: the arm
moving along the path, its trace coloured by the distance to the path, the errors with a time
cursor) and the report of a sweep (report.html)."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._page import page_data, plotly_gz, view_html, write_view
from ._report import DEFAULT_METRIC, METRIC_PREFIXES, report_data, report_html, report_kind, rerun_commands, write_report
from ._run import RUN_FILES, ViewError, read_csv, run_scene, scene_of_folder, write_folder_view
from ._scene import MAX_SAMPLES, PATH_POINTS, TRANSPORT_POINTS, arm_meshes, quaternions, sample_indices, scene, transported_normals

__all__ = [
    "DEFAULT_METRIC",
    "MAX_SAMPLES",
    "METRIC_PREFIXES",
    "PATH_POINTS",
    "RUN_FILES",
    "TRANSPORT_POINTS",
    "ViewError",
    "arm_meshes",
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
