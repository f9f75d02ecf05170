"""A standalone HTML page with the grasp in 3D, drawn by MeshCat (three.js), offline.

:func:`write_html` records MeshCat drawing commands for a :class:`~grasp.viz.scene.Scene`
and writes one HTML file that inlines MeshCat's viewer script (from the installed ``meshcat``
package) and the commands themselves: it opens from disk, without a server or network.

Why no MeshCat server: ``meshcat.Visualizer()`` starts a ZMQ/tornado server subprocess,
binds ports and prints its URL on stdout (which would corrupt ``grasp solve --json``), only
for ``static_html()`` to ask that server for the scene it was sent. Here the visualizer is
given a *recording window* instead (``meshcat.Visualizer(window=...)`` accepts any object with
``send(command)``): each command is packed with msgpack exactly as the server would store
it, and the page replays the commands synchronously with ``viewer.handle_command_bytearray``
(the server's export uses asynchronous ``fetch("data:...")`` calls instead).

What is drawn (colours in :mod:`grasp.viz.colors`):

- the object, translucent orange;
- per contact, the force of the finger on the object as an arrow from the contact point
  (length ``|f| · scene.arrow_scale``, stated in the legend), and the contact patch to
  scale as a thin disk (radius a) or thin box (2a × 2b, a along contact x, b along y) in
  the tangent plane, both coloured by friction utilisation (viridis, 0 = dark purple,
  1 = yellow);
- per contact with a torsion m_z, a curved arrow about the contact normal (inside the object,
  ringing the force arrow) turning by ``270° · |m_z|/m_max``, counter-clockwise about the
  inward normal for ``m_z > 0``, same colour (:meth:`Scene.torsion_glyphs`);
- the external load at the object's origin as a red arrow, same scale;
- the hand's link meshes with their model colours, except the meshes on the tip frames of
  fingers with a mounted fingertip, which are drawn instead as their real hemisphere or
  hemicylinder (generated OBJ meshes with normals, pale blue-grey, :class:`TipView`).

The page also carries a legend (colour bar, arrow scale, one row per contact) and, for
tests, ``<body data-grasp-status="loaded">`` once the commands ran, with any script error
listed in ``<pre id="grasp-errors">``.
"""

from __future__ import annotations

import base64
import html
import math
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.errors import MissingDependencyError, ValidationError
from grasp.geometry import contact_frame
from grasp.viz import colors, shapes
from grasp.viz.scene import Scene

FloatArray = NDArray[np.float64]

#: Vertical field of view of MeshCat's default camera [deg].
CAMERA_FOV_DEG = 75.0

_BACKGROUND_TOP = (0.93, 0.93, 0.94)
_BACKGROUND_BOTTOM = (0.62, 0.64, 0.68)


def _meshcat() -> tuple[Any, Any, Any]:
    try:
        with warnings.catch_warnings():
            # meshcat imports its server module, which uses pyzmq's deprecated ioloop.
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.geometry as mg
            import umsgpack
    except ImportError as exn:
        raise MissingDependencyError("the 3D HTML view", "meshcat", "viz") from exn
    return meshcat, mg, umsgpack


class _RecordingWindow:
    """Stands in for MeshCat's server connection: keeps the packed commands, in order."""

    def __init__(self, packb: Any) -> None:
        self.commands: list[bytes] = []
        self._packb = packb

    def send(self, command: Any) -> None:
        self.commands.append(self._packb(command.lower()))


def _frame_along_y(direction: ArrayLike) -> FloatArray:
    """A rotation whose y column is the unit ``direction`` (MeshCat cylinders run along y).

    The contact frame of ``d`` (:func:`grasp.geometry.contact_frame`, z = d) with its
    columns turned to ``(-y, d, -x)``: right-handed, and the rotation drawn so far.
    """
    d = np.asarray(direction, dtype=float).reshape(3)
    d = d / np.linalg.norm(d)
    F = contact_frame(d)
    return np.column_stack([-F[:, 1], d, -F[:, 0]])


def _transform(R: ArrayLike, p: ArrayLike) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _node_name(name: str, i: int) -> str:
    return f"{i:02d}_" + (re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "contact")


def _arrow(vis: Any, mg: Any, tail: FloatArray, vec: FloatArray, radius: float, color: int) -> None:
    """Shaft and cone along ``vec`` from ``tail`` (MeshCat cylinders run along their y)."""
    length = float(np.linalg.norm(vec))
    if length <= 0.0:
        return
    head = min(0.35 * length, 6.0 * radius)
    shaft = length - head
    R = _frame_along_y(vec)
    d = vec / length
    material = mg.MeshLambertMaterial(color=color)
    if shaft > 0.0:
        vis["shaft"].set_object(mg.Cylinder(shaft, radius), material)
        vis["shaft"].set_transform(_transform(R, tail + 0.5 * shaft * d))
    cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.2 * radius)
    vis["head"].set_object(cone, material)
    vis["head"].set_transform(_transform(R, tail + (shaft + 0.5 * head) * d))


def _draw_object(vis: Any, mg: Any, scene: Scene) -> None:
    obj = scene.obj
    material = mg.MeshLambertMaterial(
        color=colors.rgb_to_hex(colors.OBJECT_RGB), opacity=colors.OBJECT_OPACITY
    )
    T = obj.transform
    if obj.shape == "mesh":  # its triangles, as OBJ text (object frame)
        lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in obj.vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in obj.faces]
        geometry = mg.MeshGeometry("\n".join(lines) + "\n", "obj")
    elif obj.shape == "sphere":
        geometry = mg.Sphere(obj.radius)
    elif obj.shape == "box":
        geometry = mg.Box(list(obj.size))
    elif obj.shape == "cylinder":
        geometry = mg.Cylinder(obj.height, obj.radius)
        # MeshCat's cylinder axis is its y; ours is the object z: local (x, y, z) -> (x, z, -y).
        T = T @ _transform(np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]), np.zeros(3))
    else:  # pragma: no cover - the four shapes are all there are
        raise ValidationError("object shape", obj.shape, "sphere, cylinder, box or mesh")
    vis["object"].set_object(geometry, material)
    vis["object"].set_transform(T)


def _draw_contacts(vis: Any, mg: Any, scene: Scene, radius: float, thickness: float) -> None:
    for i, (c, (tail, tip)) in enumerate(zip(scene.contacts, scene.arrow_segments(), strict=True)):
        node = vis["contacts"][_node_name(c.name, i)]
        color = colors.utilisation_hex(c.utilisation)
        _arrow(node["force"], mg, tail, tip - tail, radius, color)
        shape = c.patch_shape
        if shape is None:
            continue
        R = c.frame_world
        # The patch lies on the surface, on the finger's side (z points into the object).
        centre = c.point_world - 0.5 * thickness * R[:, 2]
        material = mg.MeshLambertMaterial(color=color)
        if shape == "disk":
            geometry = mg.Cylinder(thickness, c.half_width)
            # Cylinder y along the normal: local axes (x, y, z) -> (cx, cz, -cy).
            M = np.column_stack([R[:, 0], R[:, 2], -R[:, 1]])
        else:
            geometry = mg.Box([2.0 * c.half_width, 2.0 * c.half_length, thickness])
            M = R
        node["patch"].set_object(geometry, material)
        node["patch"].set_transform(_transform(M, centre))


def _draw_torsion(vis: Any, mg: Any, scene: Scene, radius: float) -> None:
    """Curved arrows for m_z: one OBJ mesh each, in world coordinates (no transform)."""
    for g in scene.torsion_glyphs():
        if g is None:
            continue
        c = scene.contacts[g.contact]
        arc_length = abs(g.sweep) * g.radius
        mesh = shapes.arc_arrow_mesh(
            g.centre, g.frame, g.radius, g.sweep, radius, min(6.0 * radius, 0.4 * arc_length)
        )
        material = mg.MeshLambertMaterial(color=colors.utilisation_hex(c.utilisation))
        node = vis["contacts"][_node_name(c.name, g.contact)]["torsion"]
        node.set_object(mg.MeshGeometry(shapes.obj_text(mesh), "obj"), material)


def _draw_tips(vis: Any, mg: Any, scene: Scene) -> None:
    """Mounted fingertips: their mesh in the tip frame, placed by the tip's transform."""
    material = mg.MeshLambertMaterial(color=colors.rgb_to_hex(colors.TIP_RGB))
    for i, t in enumerate(scene.tips):
        node = vis["tips"][_node_name(f"{t.finger}_{t.shape}", i)]
        node.set_object(mg.MeshGeometry(shapes.obj_text(t.mesh()), "obj"), material)
        node.set_transform(t.transform)


def _draw_hand(vis: Any, mg: Any, scene: Scene) -> None:
    for i, m in enumerate(scene.visible_meshes):
        suffix = m.path.suffix.lower()
        if suffix == ".stl":
            geometry = mg.StlMeshGeometry.from_file(str(m.path))
        elif suffix == ".obj":
            geometry = mg.ObjMeshGeometry.from_file(str(m.path))
        else:
            geometry = mg.DaeMeshGeometry.from_file(str(m.path))
        rgba = m.rgba or (*colors.HAND_RGB, 1.0)
        material = mg.MeshLambertMaterial(color=colors.rgb_to_hex(rgba[:3]), opacity=rgba[3])
        node = vis["hand"][_node_name(m.name or m.path.stem, i)]
        node.set_object(geometry, material)
        node.set_transform(m.matrix)


def _camera(vis: Any, scene: Scene, view: ArrayLike | None) -> None:
    lo, hi = scene.bounds()
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    if view is None:
        d = scene.view_direction()
    else:
        d = np.asarray(view, dtype=float).reshape(3)
        if not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0.0:
            raise ValidationError("view", view, "a non-zero finite direction (3 numbers)")
    d = d / np.linalg.norm(d)
    dist = 0.8 * radius / math.sin(math.radians(0.5 * CAMERA_FOV_DEG))
    offset = dist * d
    vis["/Cameras/default"].set_transform(_transform(np.eye(3), centre))
    cam = vis["/Cameras/default/rotated/<object>"]
    # The camera sits in MeshCat's y-up "rotated" frame: world (x, y, z) -> (x, z, -y).
    cam.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    cam.set_property("near", dist / 100.0)
    cam.set_property("far", dist * 100.0)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", list(_BACKGROUND_TOP))
    vis["/Background"].set_property("bottom_color", list(_BACKGROUND_BOTTOM))


def record_commands(scene: Scene, view: ArrayLike | None = None) -> list[bytes]:
    """The MeshCat commands (msgpack-packed, in order) that draw ``scene``.

    Args:
        scene: The scene.
        view: Direction from the scene's centre to the camera, world; default
            :meth:`Scene.view_direction`.
    """
    if not isinstance(scene, Scene):
        raise ValidationError("scene", type(scene).__name__, "a grasp.viz.Scene")
    meshcat, mg, umsgpack = _meshcat()
    window = _RecordingWindow(umsgpack.packb)
    vis = meshcat.Visualizer(window=window)["grasp"]
    size = scene.obj.bounding_radius
    _draw_object(vis, mg, scene)
    _draw_contacts(vis, mg, scene, radius=max(0.02 * size, 2e-4), thickness=max(0.02 * size, 2e-4))
    if scene.load_force_world is not None:
        _arrow(
            vis["load"],
            mg,
            scene.obj.origin_world,
            scene.arrow_scale * scene.load_force_world,
            max(0.02 * size, 2e-4),
            colors.rgb_to_hex(colors.LOAD_RGB),
        )
    _draw_torsion(vis, mg, scene, radius=max(0.02 * size, 2e-4))
    _draw_hand(vis, mg, scene)
    _draw_tips(vis, mg, scene)
    _camera(vis, scene, view)
    return window.commands


def _legend_row(color: str, name: str, force: float, m_z: float, u: float) -> str:
    swatch = f"<span class='sw' style='background:{color}'></span>"
    return (
        f"<tr><td>{swatch}{html.escape(name)}</td><td>{force:.3g}</td>"
        f"<td>{1e3 * m_z:+.3g}</td><td>{u:.0%}</td></tr>"
    )


def _legend(scene: Scene) -> str:
    rows = "".join(
        _legend_row(
            colors.css(colors.utilisation_rgb(c.utilisation)),
            c.name,
            float(np.linalg.norm(c.force_world)),
            c.torsion,
            c.utilisation,
        )
        for c in scene.contacts
    )
    load = (
        f"<div><span class='sw' style='background:{colors.css(colors.LOAD_RGB)}'></span>"
        f"external load at the object's origin, {np.linalg.norm(scene.load_force_world):.3g} N"
        "</div>"
        if scene.load_force_world is not None
        else ""
    )
    tips = (
        " Pale blue: the mounted fingertips ("
        + html.escape(", ".join(sorted({t.shape for t in scene.tips})))
        + "), real size."
        if scene.tips
        else ""
    )
    return f"""
<div id="grasp-legend">
  <div class="title">{html.escape(scene.title or "grasp")}</div>
  <div>Friction utilisation: &radic;((|f<sub>t</sub>|/&mu;f<sub>z</sub>)&sup2; +
       (m<sub>z</sub>/m<sub>max</sub>)&sup2;)</div>
  <div class="bar" style="background:{colors.colorbar_css_gradient()}"></div>
  <div class="ticks"><span>0 far from sliding</span><span>1 at the limit</span></div>
  <div>Arrows: force of each finger on the object, from the contact point.
       {html.escape(scene.scale_note)}</div>
  <div>Curved arrows: torsion m<sub>z</sub> about each contact normal, sweep
       270&deg; &times; |m<sub>z</sub>|/m<sub>max</sub>, counter-clockwise about the inward
       normal for m<sub>z</sub> &gt; 0.</div>
  <div>Disks/boxes: contact patches to scale. Object: translucent orange.{tips}</div>
  {load}
  <table><tr><th>contact</th><th>|f| [N]</th><th>m<sub>z</sub> [mN&middot;m]</th>
  <th>utilisation</th></tr>{rows}</table>
</div>"""


_STYLE = """
body { margin: 0; font: 12px sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#grasp-legend { position: absolute; left: 8px; bottom: 8px; max-width: 330px;
  background: rgba(255,255,255,0.85); padding: 6px 8px; border-radius: 4px; }
#grasp-legend .title { font-weight: bold; margin-bottom: 3px; }
#grasp-legend .bar { height: 10px; margin: 3px 0 1px 0; }
#grasp-legend .ticks { display: flex; justify-content: space-between; margin-bottom: 3px; }
#grasp-legend table { border-collapse: collapse; margin-top: 3px; }
#grasp-legend td, #grasp-legend th { padding: 0 6px 0 0; text-align: left; }
#grasp-legend .sw { display: inline-block; width: 9px; height: 9px; margin-right: 4px; }
#grasp-errors { display: none; }
"""

_ERRORS_JS = """
window.graspErrors = [];
function graspRecordError(msg) {
  window.graspErrors.push(String(msg));
  var el = document.getElementById("grasp-errors");
  if (el) { el.textContent = window.graspErrors.join("\\n"); }
  document.body.setAttribute("data-grasp-status", "error");
}
window.addEventListener("error", function (e) { graspRecordError(e.message); });
window.addEventListener("unhandledrejection", function (e) { graspRecordError(e.reason); });
"""

_REPLAY_JS = """
try {
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = document.getElementById("grasp-commands").textContent.trim().split("\\n");
  for (var k = 0; k < commands.length; k++) {
    var bin = atob(commands[k]);
    var bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) { bytes[i] = bin.charCodeAt(i); }
    viewer.handle_command_bytearray(bytes);
  }
  if (window.graspErrors.length === 0) {
    document.body.setAttribute("data-grasp-status", "loaded");
  }
} catch (e) {
  graspRecordError(e && e.stack ? e.stack : e);
}
"""


def scene_html(scene: Scene, view: ArrayLike | None = None) -> str:
    """The standalone HTML page of ``scene`` as a string (see :func:`write_html`)."""
    meshcat, _, _ = _meshcat()
    commands = record_commands(scene, view)
    script = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    viewer_js = script.read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():  # pragma: no cover - would end the inline script
        raise ValidationError("meshcat viewer script", str(script), "no '</script' inside")
    blobs = "\n".join(base64.b64encode(c).decode("ascii") for c in commands)
    title = html.escape(scene.title or "grasp")
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset='utf-8'>"
        f"<title>grasp view: {title}</title><style>{_STYLE}</style></head>\n"
        "<body data-grasp-status='loading'>\n"
        "<div id='meshcat-pane'></div>\n"
        f"{_legend(scene)}\n<pre id='grasp-errors'></pre>\n"
        f"<script>{_ERRORS_JS}</script>\n"
        f"<script>{viewer_js}</script>\n"
        f"<script type='application/octet-stream' id='grasp-commands'>\n{blobs}\n</script>\n"
        f"<script>{_REPLAY_JS}</script>\n"
        "</body>\n</html>\n"
    )


def write_html(scene: Scene, path: str | Path, view: ArrayLike | None = None) -> Path:
    """Write a standalone (offline) HTML page with the 3D view of ``scene``.

    Args:
        scene: What to draw (:func:`grasp.viz.scene_from_dict`).
        path: Output file (``.html`` or ``.htm``); its folder must exist.
        view: Direction from the scene's centre to the camera (world); default automatic.

    Returns:
        The path written.

    Raises:
        ValidationError: a bad scene, path or view.
        MissingDependencyError: ``meshcat`` is not installed (the ``grasp[viz]`` extra);
            nothing is written.
    """
    p = Path(path)
    if p.suffix.lower() not in (".html", ".htm"):
        raise ValidationError("path", str(p), "a file name ending in .html")
    if not p.parent.is_dir():
        raise ValidationError("path", str(p), "a file in an existing folder")
    p.write_text(scene_html(scene, view), encoding="utf-8")
    return p
