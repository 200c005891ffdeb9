"""What smcpin adds to meshcat's viewer page: the camera's target and the run's clock.

meshcat 0.3.2's viewer has neither a command to move the orbit controls' target (they
always look at the origin) nor text in the scene. Both travel as transforms of two empty
scene nodes, which the live scene and a recording's animation carry alike:

- ``smcpin/view/target``: its position is the point the camera looks at;
- ``smcpin/view/clock``: its ``x`` is the time [s] the scene shows, its ``y`` the run's
  duration [s] (a recording's animation moves it with the robots, a live player with
  each pose it sends).

A small script in the page (:data:`PAGE_SCRIPT`) applies the target to the orbit
controls when the node moves (so a user's own panning is kept), and writes the clock
into a fixed box at the bottom left, ``t = 0.433 s / 1.000 s``. The recordings carry it,
and so does the page of the server smcpin starts (:mod:`smcpin._meshcat_server`).

Kept free of heavy imports: the server launcher uses it too.
"""

from __future__ import annotations

#: the scene nodes the page script reads (paths below meshcat's root)
TARGET_NODE = "smcpin/view/target"
CLOCK_NODE = "smcpin/view/clock"

PAGE_SCRIPT = """<script id="smcpin-page">
(function () {
  "use strict";
  var TARGET = ["meshcat", "smcpin", "view", "target"];
  var CLOCK = ["meshcat", "smcpin", "view", "clock"];
  var label = document.createElement("div");
  label.id = "smcpin-time";
  label.style.cssText = "position:fixed;left:8px;bottom:8px;z-index:10;display:none;" +
    "font:14px monospace;color:#222;background:rgba(255,255,255,0.8);padding:2px 8px;border-radius:4px";
  document.body.appendChild(label);
  var applied = null;
  function find(path) {  // the node at path, or null (viewer.scene_tree.find would create it)
    var node = viewer.scene_tree;
    for (var i = 0; node && i < path.length; i++) { node = node.children[path[i]]; }
    return node || null;
  }
  function tick() {
    requestAnimationFrame(tick);
    if (typeof viewer === "undefined" || !viewer.scene_tree || !viewer.controls) { return; }
    var target = find(TARGET);
    if (target) {
      target.object.updateWorldMatrix(true, false);
      var e = target.object.matrixWorld.elements;
      var key = e[12] + "," + e[13] + "," + e[14];
      if (key !== applied) {  // a new target (a new scene): look there, from where the camera is
        viewer.controls.target.set(e[12], e[13], e[14]);
        viewer.controls.update();
        viewer.set_dirty();
        applied = key;
      }
    }
    var clock = find(CLOCK);
    if (clock) {
      var p = clock.object.position;
      var text = "t = " + p.x.toFixed(3) + " s / " + p.y.toFixed(3) + " s";
      if (label.textContent !== text) { label.textContent = text; }
      label.style.display = "";
    }
  }
  requestAnimationFrame(tick);
})();
</script>"""


def with_page_script(html: str) -> str:
    """meshcat's page ``html`` with :data:`PAGE_SCRIPT` at the end of its body."""
    head, sep, tail = html.rpartition("</body>")
    if not sep:
        raise ValueError("not a meshcat viewer page: it has no </body>")
    return f"{head}{PAGE_SCRIPT}\n{sep}{tail}"
