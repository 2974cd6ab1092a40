"""The OR layout drawn in the 3D scene: its obstacles translucent and named (viser primitives;
the picked one in its own colour)."""

from __future__ import annotations

from app.web import geometry as geo

COLOUR = (120, 170, 200)
PICKED = (250, 170, 60)
OPACITY = 0.35
HIDDEN = ("floor",)
"""Obstacles of a layout not drawn or listed (the floor is the grid)."""
ROOT = "/layout"


def draw_layout(scene, layout, picked: str | None = None, root: str = ROOT, *,
                names: bool = True, opacity: float = OPACITY):
    """The layout's obstacles as translucent primitives under ``root`` (a frame, returned),
    each at its pose in the base frame, named (unless ``names`` is False); a capsule as a
    cylinder and two spheres."""
    frame = scene.add_frame(root, show_axes=False)
    for i, o in enumerate(layout.obstacles):
        if o.name in HIDDEN:
            continue
        style = {"color": PICKED if o.name == picked else COLOUR, "opacity": opacity}
        T = o.T_base_obstacle
        node = scene.add_frame(f"{root}/{i}", show_axes=False,
                               wxyz=geo.wxyz_from_matrix(T[:3, :3]), position=T[:3, 3])
        if o.kind == "box":
            scene.add_box(f"{node.name}/shape", dimensions=o.size, **style)
        elif o.kind == "sphere":
            scene.add_icosphere(f"{node.name}/shape", radius=o.size[0], **style)
        else:
            r, length = o.size
            scene.add_cylinder(f"{node.name}/shape", radius=r, height=length, **style)
            if o.kind == "capsule":
                for end in (-0.5, 0.5):
                    scene.add_icosphere(f"{node.name}/end{end:+}", radius=r,
                                        position=(0.0, 0.0, end * length), **style)
        if names:
            scene.add_label(f"{node.name}/name", o.name, font_screen_scale=0.7)
    return frame
