"""The viewer's display of the first walk's time, step, locked joints and events, frame by frame.

One content (``HudFrames``), two renderers: an HTML page draws it as text over the scene (a page
script reads meshcat's animation clock); a live meshcat server, whose page pinbiped cannot add to,
gets it as textured planes in the scene, facing the camera, shown and hidden by the animation.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass

import meshcat.geometry as g
import numpy as np

from ..robot import Biped
from ..trajectory import Trajectory
from .stick import sample_rows

EVENT_SHOWN = 0.25  # an event's name stays on screen this long after it [s of walk time]
TEXT_COLOR = 0x222222
LOCK_COLOR = 0x00A0C0  # locked joints: their marker in the scene and their names in the display
EVENT_COLOR = 0xC000A0  # the name of an event just past
NODE = "pinbiped_hud"  # the live display's node: beside the scene root, so the follow camera leaves it in place


@dataclass(frozen=True)
class HudFrames:
    """What the viewer shows at each animation frame of the first walk.

    label: robot name; fps: frames per second of the animation [1/s]; t: walk time of each frame
    [s]; step: step under way (1-based); steps: the walk's step count; joints: the spec's lockable
    joints (bit k of ``locked`` is joints[k]); locked: per frame, the mask of joints held at their
    stops; phases, phase: the phase names of a robot with lockable knees ('unlocked swing',
    'locked swing': whether a swing knee is held) and each frame's index in them (-1: none);
    events: the event names; event: per frame, the index in ``events`` of the latest event at most
    ``EVENT_SHOWN`` s before it, or -1.
    """

    label: str
    fps: float
    t: np.ndarray
    step: np.ndarray
    steps: int
    joints: tuple[str, ...]
    locked: np.ndarray
    phases: tuple[str, ...]
    phase: np.ndarray
    events: tuple[str, ...]
    event: np.ndarray

    def lines(self, k: int) -> list[str]:
        """The display's text at frame k: time and step; the phase; the locked joints; the event just past."""
        held = [f"{name} locked" for i, name in enumerate(self.joints) if int(self.locked[k]) >> i & 1]
        return [
            f"{self.label}  t = {self.t[k]:.2f} s  step {self.step[k]} of {self.steps}",
            self.phases[self.phase[k]] if self.phase[k] >= 0 else "",
            "  ".join(held),
            self.events[self.event[k]] if self.event[k] >= 0 else "",
        ]

    def to_json(self) -> dict:
        return {
            "label": self.label,
            "fps": self.fps,
            "t": [round(float(t), 4) for t in self.t],
            "step": [int(s) for s in self.step],
            "steps": self.steps,
            "joints": list(self.joints),
            "locked": [int(m) for m in self.locked],
            "phases": list(self.phases),
            "phase": [int(p) for p in self.phase],
            "events": list(self.events),
            "event": [int(e) for e in self.event],
        }


def event_name(biped: Biped, joint_event) -> str | None:
    """The display's name of a joint event ('knee strike (right_knee)', ...); None for an unlock
    (the locked-joints line shows it)."""
    if joint_event.kind == "unlock":
        return None
    if joint_event.kind == "release":
        return f"stop released ({joint_event.joint})"
    locks = biped.locks
    kind = locks.kinds[locks.names.index(joint_event.joint)] if locks is not None and joint_event.joint in locks.names else "limit"
    return f"{'knee strike' if kind == 'knee' else 'joint stop'} ({joint_event.joint})"


def locked_at(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """The locked-joint mask of the sample each frame is drawn from (zeros for a walk without)."""
    if traj.locked is None:
        return np.zeros(len(times), dtype=np.int64)
    return np.asarray(traj.locked, dtype=np.int64)[sample_rows(traj, times)]


PHASES = ("unlocked swing", "locked swing")


def phase_at(biped: Biped, traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """Per frame, the index in ``PHASES`` of the kneed gait's phase (a swing-leg knee held at its
    stop or not), from the stance contact and locked mask of the sample the frame is drawn from;
    -1 throughout for a robot without lockable knees."""
    L = biped.locks
    if L is None or "knee" not in L.kinds or traj.locked is None:
        return np.full(len(times), -1, dtype=np.int64)
    rows = sample_rows(traj, times)
    swing = np.array([L.swinging(int(c)) for c in traj.contact[rows]], dtype=np.int64)
    return (np.asarray(traj.locked, dtype=np.int64)[rows] & swing != 0).astype(np.int64)


def hud_frames(biped: Biped, traj: Trajectory, times: np.ndarray, steps: np.ndarray, fps: float) -> HudFrames:
    """The display of walk ``traj`` at animation frames of walk times ``times`` (``steps``: the
    step under way at each)."""
    timed = [(e.t, "heel strike") for e in traj.events]
    timed += [(e.t, name) for e in traj.joint_events if (name := event_name(biped, e)) is not None]
    timed.sort(key=lambda x: x[0])
    names = tuple(dict.fromkeys(name for _, name in timed))
    shown = max(EVENT_SHOWN, 1.01 * float(np.max(np.diff(times), initial=0.0)))  # every event on one frame at least
    event = np.full(len(times), -1, dtype=np.int64)
    for te, name in timed:  # in time order: a later event overwrites an earlier one
        event[(times >= te) & (times < te + shown)] = names.index(name)
    last = traj.n_steps if traj.n_steps else 1
    return HudFrames(
        label=biped.name,
        fps=float(fps),
        t=np.asarray(times, dtype=float),
        step=np.asarray(steps, dtype=np.int64),
        steps=int(max(last, int(np.max(steps)))),
        joints=tuple(biped.locks.names) if biped.locks is not None else (),
        locked=locked_at(traj, times),
        phases=PHASES if biped.locks is not None and "knee" in biped.locks.kinds else (),
        phase=phase_at(biped, traj, times),
        events=names,
        event=event,
    )


# ---------------------------------------------------------------------- the HTML page's text
HUD_DIV = '<div id="pinbiped-hud"></div>'
HUD_STYLE = (
    " #pinbiped-hud {position: absolute; left: 12px; bottom: 12px; font: 16px/1.3 monospace; color: #222;"
    " background: rgba(255, 255, 255, 0.8); padding: 4px 8px; pointer-events: none; white-space: pre;}"
    f" #pinbiped-hud .locked {{color: #{LOCK_COLOR:06x};}} #pinbiped-hud .event {{color: #{EVENT_COLOR:06x};}}"
)


def script_json(obj) -> str:
    """JSON of ``obj`` safe inside a page's <script>: '<', '>' and '&' as JSON escapes, so text from
    the robot (its name, joint names) can neither close the script nor open a tag, and reads the same."""
    return json.dumps(obj).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def hud_script(hud: HudFrames) -> str:
    """Page script: each animation frame, ``HudFrames.lines`` of the frame meshcat's clock is at
    (the robot's text written into the page with ``textContent``: shown as text, never as markup)."""
    return (
        f"\nvar pinbipedHud = {script_json(hud.to_json())};\n"
        "(function () {\n"
        "  var el = document.getElementById('pinbiped-hud'), h = pinbipedHud;\n"
        "  function line(text, cls) { var d = document.createElement('div'); d.textContent = text;"
        " if (cls) d.className = cls; return d; }\n"
        "  function show() {\n"
        "    var a = viewer.animator, n = h.t.length;\n"
        "    var k = Math.min(n - 1, Math.max(0, Math.round((a ? a.time : 0) * h.fps)));\n"
        "    var held = h.joints.filter(function (j, i) { return (h.locked[k] >> i) & 1; });\n"
        "    var rows = [line(h.label + '  t = ' + h.t[k].toFixed(2) + ' s  step ' + h.step[k] + ' of ' + h.steps)];\n"
        "    if (h.phase[k] >= 0) rows.push(line(h.phases[h.phase[k]]));\n"
        "    if (held.length) rows.push(line(held.map(function (j) { return j + ' locked'; }).join('  '), 'locked'));\n"
        "    if (h.event[k] >= 0) rows.push(line(h.events[h.event[k]], 'event'));\n"
        "    el.replaceChildren.apply(el, rows);\n"
        "    window.requestAnimationFrame(show);\n"
        "  }\n"
        "  show();\n"
        "})();\n"
    )


# ---------------------------------------------------------------------- the live scene's text
class _Plane(g.Geometry):
    """three.js's PlaneGeometry (width along x, height along y, facing +z) [m]."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}


PX = 48  # text texture line height [pixels]


def _font():
    from PIL import ImageFont

    return ImageFont.load_default(size=int(PX * 0.75))


def _texture(text: str, color: int, width_px: int | None = None) -> tuple[bytes, int]:
    """PNG of ``text`` (transparent background), PX high; ``width_px``: a fixed width, text centred."""
    from PIL import Image, ImageDraw

    font = _font()
    w = int(np.ceil(font.getlength(text)))
    W = max(1, w if width_px is None else width_px)
    im = Image.new("RGBA", (W, PX), (255, 255, 255, 0))
    rgb = ((color >> 16) & 255, (color >> 8) & 255, color & 255, 255)
    ImageDraw.Draw(im).text(((W - w) // 2, PX // 2), text, font=font, fill=rgb, anchor="lm")
    buf = io.BytesIO()
    im.save(buf, "PNG")
    return buf.getvalue(), W


def animate_visible(vis, anim, path: str, on: np.ndarray) -> None:
    """Show node ``path`` on the frames where ``on`` (one boolean per frame) holds: its first
    value as the static one, and animation keys at every change and at the first and last frames
    (meshcat loops each node's clip over its own keys: every clip must span the whole walk)."""
    on = np.asarray(on, dtype=bool)
    vis[path].set_property("visible", bool(on[0]))
    changes = [int(i) for i in np.flatnonzero(on[1:] != on[:-1]) + 1]
    for k in sorted({0, *changes, len(on) - 1}):
        with anim.at_frame(vis, k) as frame:
            frame[path].set_property("visible", "boolean", bool(on[k]))


def _facing_camera(x: float, z: float) -> np.ndarray:
    """Pose of a plane at world (x, -0.4, z) facing the camera, which looks along +y (text up = +z)."""
    T = np.array([[1.0, 0, 0, x], [0, 0, -1, -0.4], [0, 1, 0, z], [0, 0, 0, 1]])
    return T


def draw_live_hud(vis, anim, hud: HudFrames, distance: float) -> list[str]:
    """The display as textured planes at the top of the view of a camera ``distance`` [m] in front
    of the scene's centre (meshcat's 75° field of view), each shown only on its frames: a plane per
    digit value and digit place of the time and the step, per locked joint and per event.
    Returns the planes' node paths."""
    half = 0.767 * (distance - 0.4)  # half the view's height at the planes [m]
    scale = 0.11 * half / PX  # [m/pixel]: a line is 5.5 % of the view's height
    n = len(hud.t)
    paths: list[str] = []

    def plane(name: str, text: str, color: int, x_px: float, line: int, on: np.ndarray, width_px: int | None = None) -> None:
        png, w = _texture(text, color, width_px)
        path = f"{NODE}/{name}"
        mat = g.MeshBasicMaterial(map=g.ImageTexture(image=g.PngImage(png)), transparent=True)
        vis[path].set_object(_Plane(w * scale, PX * scale), mat)
        vis[path].set_transform(_facing_camera((x_px + w / 2) * scale, (0.80 - 0.13 * line) * half))
        animate_visible(vis, anim, path, on)
        paths.append(path)

    font = _font()
    digit = int(np.ceil(max(font.getlength(c) for c in "0123456789")))
    times = [f"{t:.2f}" for t in hud.t]
    n_int = max(len(s) for s in times) - 3
    steps = [str(int(s)) for s in hud.step]
    n_step = max(len(str(hud.steps)), max(len(s) for s in steps))
    pieces = [f"{hud.label}  t = ", None, " s  step ", None, f" of {hud.steps}"]
    widths = [font.getlength(p) if p else 0 for p in pieces]
    widths[1], widths[3] = digit * (n_int + 2) + font.getlength("."), digit * n_step
    x = -sum(widths) / 2  # the line centred [pixels]
    always = np.ones(n, dtype=bool)
    plane("label", pieces[0], TEXT_COLOR, x, 0, always)
    x += widths[0]
    padded = [s.rjust(n_int + 3) for s in times]
    for place in range(n_int + 3):
        if place == n_int:
            plane("time_point", ".", TEXT_COLOR, x, 0, always)
            x += font.getlength(".")
            continue
        chars = np.array([s[place] for s in padded])
        for d in sorted(set(chars) - {" "}):
            plane(f"time_{place}_{d}", d, TEXT_COLOR, x, 0, chars == d, digit)
        x += digit
    plane("unit", pieces[2], TEXT_COLOR, x, 0, always)
    x += widths[2]
    padded = [s.rjust(n_step) for s in steps]
    for place in range(n_step):
        chars = np.array([s[place] for s in padded])
        for d in sorted(set(chars) - {" "}):
            plane(f"step_{place}_{d}", d, TEXT_COLOR, x, 0, chars == d, digit)
        x += digit
    plane("of", pieces[4], TEXT_COLOR, x, 0, always)
    # the phase on the second line; the locked joints, each in its place, on the third; the event just past on the fourth
    for i, text in enumerate(hud.phases):
        plane(f"phase_{i}", text, TEXT_COLOR, -font.getlength(text) / 2, 1, hud.phase == i)
    texts = [f"{name} locked" for name in hud.joints]
    gap = font.getlength("  ")
    x = -(sum(font.getlength(s) for s in texts) + gap * max(0, len(texts) - 1)) / 2
    for i, text in enumerate(texts):
        plane(f"locked_{i}", text, LOCK_COLOR, x, 2, (hud.locked >> i & 1).astype(bool))
        x += font.getlength(text) + gap
    for i, text in enumerate(hud.events):
        plane(f"event_{i}", text, EVENT_COLOR, -font.getlength(text) / 2, 3, hud.event == i)
    return paths
