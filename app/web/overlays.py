"""The elbow-circle overlay drawn in the 3D scene (viser nodes fed by app.web.geometry).

Bands, from the circle outwards: joint-limit feasibility on the circle itself (feasible green,
infeasible red), the predefined ROM (blue, 1.10 r), the current ROM' (orange, 1.20 r); the
continuity bounds ns_i, ns̄_i as red ticks; the elbow indicator (a line from the centre and a
marker coloured by the stiffness K) and a ghost marker at ns_des. Labels are in degrees.
Assigning unchanged values sends nothing (viser deduplicates), so ``update`` runs every frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.web import geometry as geo

FEASIBLE = (40, 190, 80)
INFEASIBLE = (220, 40, 40)
ROM = (60, 120, 240)
ROM_PRIME = (255, 150, 30)
TICK = (220, 40, 40)
INDICATOR = (240, 240, 240)
GHOST = (160, 160, 255)

ROM_SCALE = 1.10
ROM_PRIME_SCALE = 1.20
_EMPTY = np.zeros((1, 2, 3))


@dataclass(frozen=True)
class OverlayData:
    """What the overlay shows in one frame (angles in [rad], unwrapped where noted)."""

    circle: geo.ElbowCircle | None
    """The elbow circle; None hides the overlay (ns undefined)."""
    ns: float
    """Current elbow angle."""
    feasible: Sequence[geo.Arc] = ()
    """Joint-limit feasible arcs (feasible_ns)."""
    continuity: tuple[float, float] | None = None
    """Continuity interval around ns; (-inf, inf) when unbounded; None when ns is infeasible."""
    rom: tuple[float, float] | None = None
    """Predefined ROM (lo, hi) or None to hide it."""
    rom_prime: tuple[float, float] | None = None
    """Current ROM' (lo, hi) or None to hide it."""
    ns_des: float | None = None
    """Desired elbow angle (ghost marker) or None."""
    marker_colour: tuple[int, int, int] = INDICATOR
    """Colour of the elbow marker (the stiffness gauge colour in the simulator)."""


class ElbowOverlay:
    """Scene nodes under ``prefix`` on a ViserServer or ClientHandle's scene."""

    def __init__(self, scene, prefix: str = "/overlay", thickness: float = 0.006) -> None:
        self._scene = scene
        p = prefix.rstrip("/")
        add = scene.add_line_segments
        self.root = scene.add_frame(p, show_axes=False)
        self.circle = add(f"{p}/circle", _EMPTY, (150, 150, 150), thickness=thickness * 0.4)
        self.feasible = add(f"{p}/feasible", _EMPTY, FEASIBLE, thickness=thickness)
        self.infeasible = add(f"{p}/infeasible", _EMPTY, INFEASIBLE, thickness=thickness)
        self.rom = add(f"{p}/rom", _EMPTY, ROM, thickness=thickness)
        self.rom_prime = add(f"{p}/rom_prime", _EMPTY, ROM_PRIME, thickness=thickness)
        self.ticks = add(f"{p}/ticks", _EMPTY, TICK, thickness=thickness * 1.2)
        self.indicator = add(f"{p}/indicator", _EMPTY, INDICATOR, thickness=thickness * 0.6)
        self.marker = scene.add_icosphere(f"{p}/elbow", radius=0.035, color=INDICATOR)
        self.ghost = scene.add_icosphere(f"{p}/ns_des", radius=0.02, color=GHOST, opacity=0.45)
        lab = {"font_screen_scale": 0.75}
        self.ns_label = scene.add_label(f"{p}/ns_label", "", anchor="bottom-center", **lab)
        # Lower bounds hang below their point, upper bounds stand above it: no overlap when
        # the two bounds of an interval nearly meet (an almost full circle).
        anchors = ("top-center", "bottom-center")
        self.cont_labels = [scene.add_label(f"{p}/cont_{i}", "", anchor=a, **lab)
                            for i, a in enumerate(anchors)]
        self.rom_labels = [scene.add_label(f"{p}/rom_{i}", "", anchor=a, **lab)
                           for i, a in enumerate(anchors)]
        self.romp_labels = [scene.add_label(f"{p}/romp_{i}", "", anchor=a, **lab)
                            for i, a in enumerate(anchors)]
        for h in (*self.rom_labels, *self.romp_labels, self.ghost):
            h.visible = False

    def update(self, d: OverlayData) -> None:
        """Redraw from ``d`` (call inside ``atomic()``)."""
        c = d.circle
        self.root.visible = c is not None
        if c is None:
            return
        full = [(-math.pi, math.pi)]
        _set(self.circle, geo.arcs_segments(c, full, 1.0, math.radians(6.0)))
        _set(self.feasible, geo.arcs_segments(c, list(d.feasible)))
        _set(self.infeasible, geo.arcs_segments(c, geo.complement_arcs(list(d.feasible))))
        elbow = geo.circle_point(c, d.ns)
        self.indicator.points = np.array([[c.centre, elbow]])
        self.marker.position = elbow
        self.marker.color = d.marker_colour
        self.ns_label.position = geo.circle_point(c, d.ns, 1.35)
        self.ns_label.text = f"ns {geo.deg(d.ns)}"

        bounds = [] if d.continuity is None else list(d.continuity)
        if not all(map(math.isfinite, bounds)):
            bounds = []
        _set(self.ticks, geo.tick_segments(c, bounds))
        for i, lab in enumerate(self.cont_labels):
            if i < len(bounds):
                name = "ns_i" if i == 0 else "ns̄_i"
                lab.position = geo.circle_point(c, bounds[i], 1.45 + 0.25 * i)
                lab.text = f"{name} {geo.deg(bounds[i])}"
            lab.visible = i < len(bounds)

        for handle, labels, arc, scale, name in (
                (self.rom, self.rom_labels, d.rom, ROM_SCALE, "ROM"),
                (self.rom_prime, self.romp_labels, d.rom_prime, ROM_PRIME_SCALE, "ROM'")):
            ok = arc is not None and all(map(math.isfinite, arc)) and arc[1] >= arc[0]
            if ok:
                _set(handle, geo.arcs_segments(c, [arc], scale))
                for lab, value in zip(labels, arc, strict=True):
                    lab.position = geo.circle_point(c, value, scale + 0.1)
                    lab.text = f"{name} {geo.deg(value)}"
            else:
                handle.visible = False
            for lab in labels:
                lab.visible = ok
        if d.ns_des is not None and math.isfinite(d.ns_des):
            self.ghost.position = geo.circle_point(c, d.ns_des)
        self.ghost.visible = d.ns_des is not None and math.isfinite(d.ns_des)

    def remove(self) -> None:
        self.root.remove()


def _set(handle, segments: np.ndarray) -> None:
    """Show ``segments`` on a line-segments handle, or hide it when there are none."""
    if len(segments) == 0:
        handle.visible = False
        return
    handle.points = segments.astype(np.float32)
    handle.visible = True
