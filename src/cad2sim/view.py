"""The mechanism in a browser (viser): drag a slider per coordinate and watch it move.

Each link is a scene node at its body frame's pose; its mesh (or, without one, the segments
between its frames) and its frames (axis triads with their names, toggled by group) hang from it
with constant offsets, so one change of q moves one node per link.  Closed loops are solved by
the model's own solvers at every change; a configuration that cannot be assembled shows a banner
and leaves the last good pose.  viser is the ``cad2sim[view]`` extra.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import AssemblyError, ModelError
from cad2sim.ground.text import inert
from cad2sim.ground.transforms import Array, invert, matrix_to_quat
from cad2sim.model.graph import body_pose, entering_frame
from cad2sim.model.naming import JointFrameName, parse_frame_name
from cad2sim.model.placement import pair_deviation
from cad2sim.serving import serve

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

FREE_RANGE = {"angle": np.pi, "length": 1.0}  # ± slider range where a coordinate has no limits
PALETTE = [  # one colour per link, as in `cad2sim show` (matplotlib's tab10)
    (31, 119, 180, 255),
    (255, 127, 14, 255),
    (44, 160, 44, 255),
    (214, 39, 40, 255),
    (148, 103, 189, 255),
    (140, 86, 75, 255),
    (227, 119, 194, 255),
    (127, 127, 127, 255),
    (188, 189, 34, 255),
    (23, 190, 207, 255),
]


@dataclass
class LinkNode:
    """A link's scene node: where it is and what hangs from it."""

    index: int
    name: str
    node: Any  # viser FrameHandle at the link's body frame


class Viewer:
    """A running viewer of ``mech``; :meth:`set_q` moves it, :meth:`close` stops it."""

    def __init__(
        self,
        mech: Mechanism,
        host: str = "127.0.0.1",
        port: int = 8080,
        q: Array | None = None,
        served: tuple[Any, str] | None = None,
    ):
        self.server, self.url = served if served is not None else serve(host, port)
        self.last_update = 0.0  # seconds the last change took on the server
        self._closed = threading.Event()
        # held while the scene is rebuilt: from outside, a reloaded mechanism appears only
        # once its scene is built and posed (slider callbacks wait for it too)
        self._rebuilding = threading.RLock()
        self._build(mech)
        self.set_q(self.q if q is None else np.asarray(q, float))

    @property
    def mech(self) -> Mechanism:
        """The mechanism shown (after a reload, once its scene is posed)."""
        with self._rebuilding:
            return self._mech

    def _build(self, mech: Mechanism) -> None:
        """The scene and the controls of ``mech``, at its zero configuration."""
        self._mech = mech
        model = mech.model
        scale = _size(mech)
        _aim(self.server, np.array([f.pose[:3, 3] for f in model.frames]), scale)
        self.links: dict[int, LinkNode] = {}
        self._bodies = {link.index: body_pose(model, link.index) for link in model.links}
        self._entering = {link.index: entering_frame(model, link.index) for link in model.links}
        frame_groups: dict[str, list[Any]] = {
            "joint frames": [],
            "frames of interest": [],
            "joint axes": [],
        }
        for link in model.links:
            node = self.server.scene.add_frame(f"/links/{link.name}", show_axes=False)
            self.links[link.index] = LinkNode(link.index, link.name, node)
            inverse = invert(self._bodies[link.index])
            self._add_body(link.index, link.name, inverse, scale)
            for frame in model.frames:
                if frame.link != link.index:
                    continue
                T = inverse @ frame.pose
                parsed = parse_frame_name(frame.name)
                group = (
                    "joint frames" if isinstance(parsed, JointFrameName) else "frames of interest"
                )
                handle = self.server.scene.add_frame(
                    f"/links/{link.name}/{frame.name}",
                    axes_length=scale / 12,
                    axes_radius=scale / 400,
                    position=T[:3, 3],
                    wxyz=matrix_to_quat(T[:3, :3]),
                )
                self.server.scene.add_label(
                    f"/links/{link.name}/{frame.name}/name", frame.name, font_screen_scale=0.6
                )
                handle.on_click(partial(self._clicked, frame.name))
                frame_groups[group].append(handle)
                if group == "joint frames" and frame.name.endswith(f"_{link.index}"):
                    continue  # a joint's axis is drawn once, through its parent-side frame
                if group == "joint frames":
                    axis = np.array(
                        [[T[:3, 3] - T[:3, 2] * scale / 4, T[:3, 3] + T[:3, 2] * scale / 4]]
                    )
                    frame_groups["joint axes"].append(
                        self.server.scene.add_line_segments(
                            f"/links/{link.name}/{frame.name}/axis",
                            axis @ np.eye(3),
                            (0, 90, 200),
                            thickness=scale / 300,
                        )
                    )
        self.banner = self.server.gui.add_markdown("")
        self.picked = self.server.gui.add_markdown("click a frame for its pose")
        self.sliders = self._add_sliders()
        for group, handles in frame_groups.items():
            self._add_toggle(group, handles)
        self.q = np.zeros(mech.dof)

    def play(self, path: Array, record: Path | None = None) -> None:
        """Controls for a path of configurations (N, dof), SI: a time slider and play/pause;
        with ``record``, a button that appends the current configuration to that CSV file
        (model units, a header of coordinate names), the format ``--path`` reads."""
        path = np.asarray(path, dtype=float).reshape(-1, self.mech.dof)
        self.path = path
        with self.server.gui.add_folder("path"):
            step: Any = self.server.gui.add_slider("configuration", 0, max(len(path) - 1, 1), 1, 0)
            playing = self.server.gui.add_checkbox("play", False)

            def stepped(_event: object) -> None:
                self.set_q(path[min(int(step.value), len(path) - 1)])

            step.on_update(stepped)
            if record is not None:
                button = self.server.gui.add_button(f"record the pose into {record.name}")
                button.on_click(lambda _event: self.record(record))
        self._step, self._playing = step, playing

        def advance() -> None:
            while not self._closed.wait(1 / 30):
                if playing.value and len(path) > 1:
                    step.value = (int(step.value) + 1) % len(path)

        threading.Thread(target=advance, daemon=True).start()

    def record(self, file: Path) -> None:
        """Append the current configuration to ``file`` (model units; header when new)."""
        units = self.mech.model.units
        values = [
            value / units.factor(v.quantity)
            for v, value in zip(self.mech.model.coordinates, self.q, strict=True)
        ]
        new = not files.is_present(file)
        refused = None if new else files.problem(file, files.TEXT_LIMIT)
        if refused is not None:  # a FIFO would block the viewer, a device take the poses
            self.banner.content = f"**Not recording into {inert(str(file))}:** it {refused}"
            return
        with open(file, "a", encoding="utf-8") as handle:
            if new:
                handle.write(",".join(self.mech.coordinates) + "\n")
            handle.write(",".join(f"{v:.12g}" for v in values) + "\n")

    def watch(self, folder: Path, trust: bool = False, interval: float = 0.5) -> None:
        """Reload the model whenever a file of ``folder`` changes (frames.csv exported again,
        the spec edited), keeping the coordinates' values; a model that no longer loads shows
        its problems in the banner and the last good one stays."""
        folder = Path(folder)

        def changed() -> bool:
            self._reload(folder, trust)
            return False  # go on watching

        _follow(folder, self._closed, interval, changed, self)

    def _reload(self, folder: Path, trust: bool) -> None:
        from cad2sim.mechanism import Mechanism
        from cad2sim.validation import load_model

        try:
            mech = Mechanism(load_model(folder, trust))
        except ModelError as error:
            self.banner.content = f"**{inert(folder.name)} does not load:** " + "; ".join(
                inert(str(p)) for p in error.problems
            )
            return
        with self._rebuilding:
            kept = dict(zip(self._mech.coordinates, self.q, strict=True))
            self.server.scene.reset()
            self.server.gui.reset()
            self._build(mech)
            if not self.set_q(np.array([kept.get(name, 0.0) for name in mech.coordinates])):
                self.set_q(np.zeros(mech.dof))

    def set_q(self, q: Array) -> bool:
        """Move to coordinates ``q`` (SI); False, with a banner, when it cannot be assembled
        (the last good pose stays)."""
        start = time.perf_counter()
        q = np.asarray(q, dtype=float)
        try:
            poses = self.mech.fk(q, frames=[f for f in self._entering.values() if f])
        except AssemblyError as error:
            self.banner.content = f"**Cannot be assembled:** {error}"
            return False
        self.banner.content = ""
        for index, link in self.links.items():
            entering = self._entering[index]
            T = poses[entering] if entering else self._bodies[index]
            link.node.position = T[:3, 3]
            link.node.wxyz = matrix_to_quat(T[:3, :3])
        self.q = q
        for slider, value, factor in zip(self.sliders, q, self._factors, strict=True):
            if abs(slider.value - value / factor) > 1e-9:
                self._quiet = True
                slider.value = value / factor
                self._quiet = False
        self.last_update = time.perf_counter() - start
        return True

    def close(self) -> None:
        self._closed.set()
        self.server.stop()

    def _clicked(self, frame: str, _event: object) -> None:
        """Show the clicked frame's pose at the current configuration, in model units."""
        units = self.mech.model.units
        T = self.mech.fk(self.q, frames=[frame])[frame]
        position = ", ".join(f"{v / units.to_m:.6g}" for v in T[:3, 3])
        quaternion = ", ".join(f"{v:.6f}" for v in matrix_to_quat(T[:3, :3]))
        self.picked.content = (
            f"**{frame}** at ({position}) {units.length}, quaternion (w, x, y, z) ({quaternion})"
        )

    def _add_body(self, index: int, name: str, inverse: Array, scale: float) -> None:
        """The link's mesh in its body frame, or the segments between its frames."""
        model = self.mech.model
        if index in model.meshes:
            import trimesh

            mesh = cast(trimesh.Trimesh, trimesh.load(model.meshes[index], force="mesh"))
            mesh.apply_scale(model.units.to_m)
            mesh.apply_transform(inverse)
            mesh.visual = trimesh.visual.ColorVisuals(
                mesh, face_colors=PALETTE[(index - 1) % len(PALETTE)]
            )
            self.server.scene.add_mesh_trimesh(f"/links/{name}/mesh", mesh)
            return
        points = [inverse @ f.pose for f in model.frames if f.link == index]
        origins = np.array([T[:3, 3] for T in points])
        if len(origins) > 1:
            segments = np.array([[origins[0], p] for p in origins[1:]])
            self.server.scene.add_line_segments(
                f"/links/{name}/segments", segments, (90, 90, 90), thickness=scale / 150
            )

    def _add_sliders(self) -> list[Any]:
        model = self.mech.model
        units = model.units
        self._factors = []
        self._quiet = False
        sliders = []
        folder = self.server.gui.add_folder("coordinates")
        with folder:
            for n, v in enumerate(model.coordinates):
                factor = units.factor(v.quantity)
                low, high = self.mech.limits[n]
                if not np.isfinite(low):
                    low, high = -FREE_RANGE[v.quantity], FREE_RANGE[v.quantity]
                low, high = low / factor, high / factor
                slider = self.server.gui.add_slider(
                    f"{v.name} [{units.symbol(v.quantity)}]",
                    min=float(low),
                    max=float(high),
                    step=float((high - low) / 1000),
                    initial_value=float(np.clip(0.0, low, high)),
                )
                slider.on_update(lambda _event: self._slid())
                sliders.append(slider)
                self._factors.append(factor)
            reset = self.server.gui.add_button("reset to zero")
            reset.on_click(lambda _event: self._reset())
        return sliders

    def _reset(self) -> None:
        self.set_q(np.zeros(self.mech.dof))

    def _slid(self) -> None:
        if self._quiet:
            return
        q = np.array([s.value * f for s, f in zip(self.sliders, self._factors, strict=True)])
        self.set_q(q)

    def _add_toggle(self, group: str, handles: list[Any]) -> None:
        if not handles:
            return
        box = self.server.gui.add_checkbox(f"show {group}", True)

        def toggled(_event: object) -> None:
            for handle in handles:
                handle.visible = box.value

        box.on_update(toggled)


def _stamp(folder: Path) -> list[tuple[str, int, int]]:
    """What changes when a file of the model folder (or of its meshes/) changes."""
    paths = [p for p in folder.iterdir() if p.is_file()]
    if (folder / "meshes").is_dir():
        paths += [p for p in (folder / "meshes").iterdir() if p.is_file()]
    out = []
    for path in sorted(paths):
        stat = path.stat()
        out.append((path.name, stat.st_mtime_ns, stat.st_size))
    return out


def _follow(
    folder: Path,
    closed: threading.Event,
    interval: float,
    changed: Callable[[], bool],
    page: Viewer | ProblemView,
) -> None:
    """Call ``changed()`` in a thread whenever a file of ``folder`` changes, until it returns
    True or ``closed`` is set.  The folder is stamped now, not when the thread gets going, so
    no change slips past; an error goes to the page's banner (a watcher that died would leave
    the page stale)."""
    stamp = _stamp(folder)

    def run() -> None:
        nonlocal stamp
        while not closed.wait(interval):
            try:
                now = _stamp(folder)
                if now == stamp:
                    continue
                stamp = now
                if changed():
                    return
            except Exception as error:
                page.banner.content = f"**reloading {inert(folder.name)} failed:** {error}"

    threading.Thread(target=run, daemon=True).start()


def _aim(server: Any, origins: Array, scale: float) -> None:
    """The initial camera: the whole mechanism (its frames' origins) in view, z up."""
    centre = origins.mean(axis=0)
    camera = server.initial_camera
    camera.look_at = tuple(centre)
    camera.position = tuple(centre + scale * np.array([0.9, -1.2, 0.7]))
    camera.up = (0.0, 0.0, 1.0)


def _size(mech: Mechanism) -> float:
    """The mechanism's extent (m): the spread of its frames, at least 5 cm."""
    origins = np.array([f.pose[:3, 3] for f in mech.model.frames])
    return float(max(np.ptp(origins, axis=0).max(), 0.05))


class ProblemView:
    """A model that does not load, in the browser: its problems on the page, in red, and where
    its frames.csv and spec can be read, every frame and link mesh, with each joint whose two
    frames disagree drawn red with the gap between them.  :meth:`watch` redraws it when the
    folder changes and turns the page into the live :class:`Viewer` once the model loads."""

    def __init__(self, folder: Path, error: ModelError, host: str = "127.0.0.1", port: int = 8080):
        self.server, self.url = serve(host, port)
        self.viewer: Viewer | None = None  # the live viewer, once the model loads
        self._closed = threading.Event()
        self._show(folder, error)

    def _show(self, folder: Path, error: ModelError) -> None:
        listed = "\n".join(f"- {inert(str(p))}" for p in error.problems)
        self.banner = self.server.gui.add_markdown(
            f"<span style='color:#c00'>**{inert(folder.name)} does not load:**</span>\n\n{listed}"
        )
        self.meshes: list[int] = []  # the links whose meshes are drawn
        self.bad_pairs = self._draw(folder)

    def watch(self, folder: Path, trust: bool = False, interval: float = 0.5) -> None:
        """Follow the folder: its problems as they change, then the live viewer (which goes on
        watching) when the model loads."""
        from cad2sim.mechanism import Mechanism
        from cad2sim.validation import load_model

        folder = Path(folder)

        def changed() -> bool:
            try:
                mech = Mechanism(load_model(folder, trust))
            except ModelError as error:
                self.server.scene.reset()
                self.server.gui.reset()
                self._show(folder, error)
                return False
            self.server.scene.reset()
            self.server.gui.reset()
            self.viewer = Viewer(mech, served=(self.server, self.url))
            self.viewer.play(np.zeros((1, mech.dof)))
            self.viewer.watch(folder, trust, interval)
            return True  # the live viewer watches from now on

        _follow(folder, self._closed, interval, changed, self)

    def _draw(self, folder: Path) -> list[str]:
        """Draw what can be read; returns the joints whose frames disagree ('i-j')."""
        import trimesh

        from cad2sim.io.cad.source import read_cad
        from cad2sim.io.frames_csv import FrameRow, read_frames
        from cad2sim.io.meshes import find_meshes
        from cad2sim.io.spec.parse import parse_spec
        from cad2sim.io.spec.yaml_file import read_yaml

        raw, _ = read_yaml(folder / "mechanism.yaml", "mechanism.yaml")
        spec, _ = parse_spec(raw, "mechanism.yaml") if raw is not None else (None, [])
        if spec is None:
            return []
        rows: list[FrameRow] = []
        cad_meshes: dict[int, Path] = {}
        if (folder / "frames.csv").is_file():
            rows, _ = read_frames(folder / "frames.csv", "frames.csv", spec.units)
        if spec.cad is not None:  # frames and shapes from the CAD: what of them can be read
            shapes, _ = read_cad(folder, spec, "mechanism.yaml")
            rows, cad_meshes = [*rows, *shapes.rows], shapes.meshes
        if not rows:
            return []
        poses = {row.name: row.pose for row in rows}
        origins = np.array([T[:3, 3] for T in poses.values()]) if poses else np.zeros((1, 3))
        scale = float(max(np.ptp(origins, axis=0).max(), 0.05))
        _aim(self.server, origins, scale)
        bad = []
        for joint in spec.joints:
            a, b = (joint.frame(k) for k in joint.key)
            if a not in poses or b not in poses:
                continue
            deviation = pair_deviation(joint.key, poses[a], poses[b])
            if (
                deviation.distance <= spec.tolerances.position
                and deviation.axis_angle <= spec.tolerances.angle
            ):
                continue
            bad.append(f"{joint.key[0]}-{joint.key[1]}")
            gap = np.array([[poses[a][:3, 3], poses[b][:3, 3]]])
            self.server.scene.add_line_segments(
                f"/problems/{a}_{b}", gap, (220, 0, 0), thickness=scale / 100
            )
            self.server.scene.add_label(
                f"/problems/{a}_{b}/text",
                f"joint {joint.label}: origins {deviation.distance * 1e3:.3g} mm apart, z axes "
                f"{np.degrees(deviation.axis_angle):.3g} deg apart",
                position=tuple(gap[0].mean(axis=0)),
            )
        meshes, _ = find_meshes(folder / "meshes", "meshes", spec.links)
        # as the CAD placed them (the zero configuration)
        for index, path in (meshes | cad_meshes).items():
            try:
                mesh = cast("trimesh.Trimesh", trimesh.load(path, force="mesh"))
            except Exception:  # an unreadable mesh is one of the problems listed
                continue
            mesh.apply_scale(spec.units.to_m)
            mesh.visual = trimesh.visual.ColorVisuals(
                mesh, face_colors=PALETTE[(index - 1) % len(PALETTE)]
            )
            self.server.scene.add_mesh_trimesh(f"/meshes/{index}", mesh)
            self.meshes.append(index)
        for name, T in poses.items():
            self.server.scene.add_frame(
                f"/frames/{name}",
                axes_length=scale / 12,
                axes_radius=scale / 400,
                position=T[:3, 3],
                wxyz=matrix_to_quat(T[:3, :3]),
            )
            self.server.scene.add_label(f"/frames/{name}/name", name, font_screen_scale=0.6)
        return bad

    def close(self) -> None:
        self._closed.set()
        if self.viewer is not None:
            self.viewer.close()
        else:
            self.server.stop()
