"""Notebooks: the example notebook run by a real Jupyter kernel, and what a cell shows of a
result (its summary, its recording) checked as text."""

from __future__ import annotations

import base64
import dataclasses
import html
import re
import time
from pathlib import Path

import pytest

import smcpin

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "notebooks" / "quickstart.ipynb"


@pytest.fixture(scope="module")
def ctm_run():
    return smcpin.simulate("lee1991", "ctm", duration=0.2)


def _scene_commands(page: str) -> list[dict]:
    """The meshcat commands a self-contained page replays (base64 msgpack in fetch calls)."""
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _robot_paths(page: str) -> set[str]:
    return {c["path"] for c in _scene_commands(page) if c.get("type") == "set_object"}


def _srcdoc(fragment: str) -> str:
    match = re.fullmatch(r'<iframe srcdoc="([^"]*)" [^>]*></iframe>', fragment)
    assert match, fragment[:200]
    return html.unescape(match.group(1))


def _servers_of(pid: int | None = None) -> set[int]:
    """The meshcat servers smcpin started from process ``pid`` (default: this one)."""
    import psutil

    children = psutil.Process(pid).children(recursive=True)
    return {p.pid for p in children if "smcpin._meshcat_server" in " ".join(p.cmdline())}


def _gone(pids: set[int], timeout: float = 10.0) -> bool:
    import psutil

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        if not alive:
            return True
        time.sleep(0.2)
    return False


# -- the example notebook, in a real kernel -----------------------------------------------------
@pytest.mark.slow
def test_quickstart_notebook_runs_in_a_kernel_and_shows_its_tables_figure_and_recording(tmp_path):
    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient

    nb = nbformat.read(NOTEBOOK, as_version=4)
    stored = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs for c in stored)  # committed without outputs
    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(tmp_path / "kernel"))
    client = NotebookClient(nb, km=km, timeout=120, resources={"metadata": {"path": str(tmp_path)}})
    started = time.monotonic()
    servers: set[int] = set()
    try:
        client.execute()
        servers = _servers_of(km.provisioner.pid)  # the one play() started
    finally:
        if km.has_kernel:  # a kernel manager given to the client is ours to shut down
            km.shutdown_kernel()
    assert time.monotonic() - started < 60
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html_out = [o.data["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    text_out = "".join(o.text for o in outputs if o.output_type == "stream")

    # the run's summary: robot, law, status, and its metrics table with units
    summary = next(h for h in html_out if "smcpin-metrics" in h)
    assert "<b>lee1991</b>" in summary and "<b>smc-thm2</b>" in summary and "completed" in summary
    assert re.search(r"<td[^>]*>error_max</td><td[^>]*>rad</td><td>[0-9.e-]+</td><td>[0-9.e-]+</td>", summary)
    # the comparison: one row per metric, both laws
    header = next(line for line in text_out.splitlines() if line.startswith("metric"))
    assert header.split() == ["metric", "unit", "ctm", "smc-thm2"]
    rows = {
        line.split()[0]: line.split()[2:] for line in text_out.splitlines() if line.startswith(("error", "control"))
    }
    ctm_max, smc_max = (max(map(float, rows["error_max"][i : i + 2])) for i in (0, 2))
    assert smc_max < ctm_max  # the observer rejects the payload that computed torque does not know
    # the figure, inline
    assert any("image/png" in o.get("data", {}) for o in outputs)
    # the recording: an iframe holding meshcat's page and the scene of the run
    page = _srcdoc(next(h for h in html_out if h.startswith("<iframe srcdoc=")))
    assert "MeshCat.Viewer" in page and 'id="smcpin-page"' in page
    assert "/meshcat/smcpin/smc-thm2/robot/visuals/link2_0" in _robot_paths(page)
    # play() returned at once (it loops: blocking would have hit the cell timeout) and the
    # player shows the live viewer, served on loopback
    assert any(re.fullmatch(r'<iframe src="http://127\.0\.0\.1:\d+/static/" [^>]*></iframe>', h) for h in html_out)
    assert "playing: True\nplaying: False" in text_out
    # the kernel's server went with the kernel
    assert len(servers) == 1 and _gone(servers)


# -- what a cell shows of a result ----------------------------------------------------------
def _hostile(run):
    settings = {**run.settings}
    settings["robot"] = {**settings["robot"], "name": "<script>alert('robot')</script>"}
    settings["controller"] = {**settings["controller"], "name": "<img src=x onerror=alert(1)>"}
    settings["output"] = {**settings["output"], "names": ["<b>j1</b>", "j2&"]}
    return dataclasses.replace(
        run,
        settings=settings,
        signals={"<i>sig</i>": run.q.copy()},
        signal_units={"<i>sig</i>": "<u>rad</u>"},
        status="diverged",
        divergence={"time": 0.1, "joint": "<svg onload=x>", "quantity": "v", "value": 2e3, "bound": 1e3},
    )


def test_the_summary_escapes_every_name_from_the_result(ctm_run):
    page = _hostile(ctm_run)._repr_html_()
    for raw in ("<script", "<img", "<b>j1", "<i>sig", "<u>", "<svg"):
        assert raw not in page
    for shown in (
        "&lt;script&gt;alert(&#x27;robot&#x27;)&lt;/script&gt;",
        "&lt;img src=x onerror=alert(1)&gt;",
        "<th>&lt;b&gt;j1&lt;/b&gt;</th><th>j2&amp;</th>",
        "&lt;i&gt;sig&lt;/i&gt;_max</td>",
        "&lt;u&gt;rad&lt;/u&gt;",
        "&lt;svg onload=x&gt;",
    ):
        assert shown in page
    assert "diverged at t = 0.1 s: v of" in page and "reached 2000 (bound 1000)" in page


def test_the_summary_table_has_a_row_per_metric_and_a_column_per_channel(ctm_run):
    page = ctm_run._repr_html_()
    metrics = ctm_run.metrics()
    rows = re.findall(r"<tr><td[^>]*>([^<]+)</td><td[^>]*>([^<]*)</td>((?:<td>[^<]*</td>)+)</tr>", page)
    assert [r[0] for r in rows] == list(metrics)
    units = {r[0]: r[1] for r in rows}
    assert units["error_max"] == "rad" and units["control_tv"] == "N m/s" and units["torque_rms"] == "N m"
    for key, _, cells in rows:
        shown = re.findall(r"<td>([^<]*)</td>", cells)
        assert shown == [f"{v:.4g}" for v in metrics[key]]  # 4 significant figures
    assert "<th>joint1</th><th>joint2</th>" in page


def test_repr_is_one_short_line_and_equality_is_the_dataclass(ctm_run):
    text = repr(ctm_run)
    assert text == "Result(robot='lee1991', controller='ctm', duration=0.2 s, samples=201, status='completed')"
    long = _hostile(dataclasses.replace(ctm_run, settings={**ctm_run.settings, "robot": {"name": "x\n" * 5000}}))
    assert len(repr(long)) < 200 and "\n" not in repr(long) and "at 0.1 s" in repr(long)
    assert ctm_run == dataclasses.replace(ctm_run)  # field by field, as the dataclass compares
    assert ctm_run != dataclasses.replace(ctm_run, status="diverged")


@pytest.mark.slow
def test_to_html_returns_the_page_that_to_html_path_writes(ctm_run, tmp_path):
    page = ctm_run.to_html()
    assert isinstance(page, str)
    path, size = ctm_run.to_html(tmp_path / "run.html")
    assert path.read_text(encoding="utf-8") == page and size == path.stat().st_size
    assert "MeshCat.Viewer" in page and 'id="smcpin-caption"' in page and 'id="smcpin-page"' in page
    names = {obj.name for obj in smcpin.load_robot("lee1991").visual_model.geometryObjects}
    visuals = {p.rsplit("/", 1)[1] for p in _robot_paths(page) if p.startswith("/meshcat/smcpin/ctm/robot/visuals/")}
    assert visuals == names


@pytest.mark.slow
def test_show_returns_at_once_with_the_page_in_an_iframe(ctm_run):
    long = dataclasses.replace(ctm_run, time=ctm_run.time * 100)  # a 20 s run: playing it would take 20 s
    started = time.monotonic()
    shown = long.show(fps=2.0, height=300)
    assert time.monotonic() - started < 10
    fragment = shown._repr_html_()
    assert 'style="width: 100%; height: 300px; border: none"' in fragment
    assert _srcdoc(fragment) == shown.html == long.to_html(fps=2.0)
    assert "/meshcat/smcpin/ctm/robot/visuals/link2_0" in _robot_paths(shown.html)
    assert len(repr(shown)) < 200
    assert not _servers_of()  # nothing keeps running
