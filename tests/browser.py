"""Headless Chromium for the viewer tests (Debian's chromium and chromedriver, via selenium)."""

from __future__ import annotations

import io
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"

# what works on these machines: software WebGL, no background networking
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--window-size=800,600",
    "--disable-dev-shm-usage",
]


def missing() -> str:
    """Why the browser tests cannot run here ('' when they can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install '.[test]')"
    if not shutil.which(CHROMIUM):
        return "chromium is not installed (apt-get install chromium chromium-driver)"
    if not shutil.which(CHROMEDRIVER):
        return "chromedriver is not installed (apt-get install chromium-driver)"
    return ""


@contextmanager
def chromium(*, offline: bool = False) -> Iterator[Any]:
    """A headless Chromium driven by selenium, with a fresh profile; quit and removed after."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="smcpin-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    if offline:
        # no name resolves and nothing may be fetched: the page must be self-contained
        options.add_argument("--host-resolver-rules=MAP * ~NOTFOUND")
        options.add_argument("--proxy-server=http://127.0.0.1:9")
    try:
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    except Exception:  # it did not start (e.g. under a low memory limit): nothing to quit
        shutil.rmtree(profile, ignore_errors=True)
        raise
    try:
        driver.set_script_timeout(30)
        if offline:
            driver.execute_cdp_cmd("Network.enable", {})
            driver.execute_cdp_cmd(
                "Network.emulateNetworkConditions",
                {"offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1},
            )
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def wait_for(predicate: Callable[[], Any], timeout: float = 30.0, interval: float = 0.2) -> Any:
    """Poll until ``predicate()`` is truthy; return its value (or raise after ``timeout``)."""
    deadline = time.monotonic() + timeout
    last: Any = None
    while time.monotonic() < deadline:
        try:
            last = predicate()
        except Exception as err:
            last = err
        if last and not isinstance(last, Exception):
            return last
        time.sleep(interval)
    raise TimeoutError(f"condition not met within {timeout} s (last: {last!r})")


def node_children(driver: Any, path: list[str]) -> list[str]:
    """Names of the children of a meshcat scene-tree node."""
    return list(
        driver.execute_script(
            "const n = viewer.scene_tree.find(arguments[0]); return n ? Object.keys(n.children) : null;", path
        )
        or []
    )


def world_matrix(driver: Any, path: list[str]) -> np.ndarray:
    """4x4 three.js world transform of a scene node's object (after updating the matrices)."""
    value = driver.execute_script(
        """const n = viewer.scene_tree.find(arguments[0]);
           if (!n) { return null; }
           n.object.updateWorldMatrix(true, false);
           return Array.from(n.object.matrixWorld.elements);""",
        path,
    )
    if value is None:
        raise KeyError(f"no scene node {'/'.join(path)}")
    return np.array(value, dtype=float).reshape(4, 4).T  # three.js stores column-major


def world_position(driver: Any, path: list[str]) -> np.ndarray:
    return world_matrix(driver, path)[:3, 3]


def screenshot(driver: Any) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"), dtype=np.int16)


def changed_fraction(a: np.ndarray, b: np.ndarray, threshold: int = 30) -> float:
    """Fraction of pixels whose colour differs by more than ``threshold`` in some channel."""
    return float(np.mean(np.abs(a - b).max(axis=2) > threshold))


#: meshcat's scene is z-up under a rotated root: three.js axes are (x, z, -y) of ours
THREE_FROM_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def three_from_world(p: np.ndarray) -> np.ndarray:
    return THREE_FROM_WORLD @ np.asarray(p)


def three_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation part of a node's three.js world matrix for a body at world rotation R
    (the root's axis change, then the body's own rotation)."""
    return THREE_FROM_WORLD @ R


def projected_extent(driver: Any, path: list[str]) -> dict[str, Any]:
    """Where the page's camera puts every vertex of the meshes and lines below a scene node,
    now: ``lo`` and ``hi`` (x, y) in normalized device coordinates (the window is -1..1
    both ways), ``count`` vertices, ``behind`` of them behind the camera."""
    return dict(
        driver.execute_script(
            """const node = viewer.scene_tree.find(arguments[0]);
               const camera = viewer.camera;
               node.object.updateWorldMatrix(true, true);
               camera.updateWorldMatrix(true, false);
               camera.matrixWorldInverse.copy(camera.matrixWorld).invert();
               camera.updateProjectionMatrix();
               const v = new MeshCat.THREE.Vector3();
               const lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
               let count = 0, behind = 0;
               node.object.traverseVisible(o => {
                 if (!(o.isMesh || o.isLine) || !o.geometry || !o.geometry.attributes.position) { return; }
                 const position = o.geometry.attributes.position;
                 for (let i = 0; i < position.count; i++) {
                   v.fromBufferAttribute(position, i).applyMatrix4(o.matrixWorld);
                   v.applyMatrix4(camera.matrixWorldInverse);
                   if (v.z >= -camera.near) { behind++; }
                   v.applyMatrix4(camera.projectionMatrix);
                   lo[0] = Math.min(lo[0], v.x); lo[1] = Math.min(lo[1], v.y);
                   hi[0] = Math.max(hi[0], v.x); hi[1] = Math.max(hi[1], v.y);
                   count++;
                 }
               });
               return {lo: lo, hi: hi, count: count, behind: behind};""",
            path,
        )
    )


def shown_time(driver: Any) -> tuple[float, float] | None:
    """The time and duration [s] the page's time box shows (None if it shows none)."""
    import re

    text = driver.execute_script(
        "const e = document.getElementById('smcpin-time'); return e && e.style.display !== 'none' ? e.textContent : '';"
    )
    match = re.fullmatch(r"t = (\d+\.\d{3}) s / (\d+\.\d{3}) s", text or "")
    return (float(match.group(1)), float(match.group(2))) if match else None
