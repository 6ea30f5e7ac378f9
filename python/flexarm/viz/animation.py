"""Animation of the deformed arm: ``flexarm.animate(result, "arm.gif")``.

Both links are drawn from the deflection field of the plant's own model, computed in
Rust for every frame at once (:func:`flexarm.kinematics.arm_kinematics`, SPEC 1.3):
``points_per_element`` points per finite element of the cubic Hermite field, with the
foreshortened axial coordinate when the plant has geometric stiffening, so the
animation shows exactly the arm that was simulated.

Rendering blits: the static part of the figure (axes, set-point, legend, title) is
drawn once, each frame restores it and draws only the moving artists, and the frames
are mapped onto one 64-colour palette and written as one GIF by Pillow.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..model.kinematics import arm_kinematics, arm_model, rigid_joint_positions

__all__ = ["animate", "arm_shape", "draw_frame"]


def _kinematics(result, index, scale: float, points_per_element: int, model=None) -> dict:
    """Kinematics of the samples ``index`` with the flexible coordinates magnified
    ``scale`` times (the drawn deflection; 1 = true scale)."""
    q = np.array(result.q[index], dtype=float)
    q[..., 2:] *= scale
    return arm_kinematics(model or arm_model(result.scenario), q, points_per_element)


def arm_shape(result, index: int, scale: float = 1.0, model=None, points_per_element: int = 6):
    """``(link1_xy, link2_xy, rigid_xy)`` in world coordinates [m] at sample ``index``,
    shapes (2, P1), (2, P2), (2, 3). ``scale`` magnifies the flexible coordinates."""
    k = _kinematics(result, index, scale, points_per_element, model)
    return k["link1"].T, k["link2"].T, k["rigid"].T


def _setup(ax, L, result):
    R = 1.12 * (L[0] + L[1])
    ax.set_xlim(-R, R)
    ax.set_ylim(-R, R)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    sp = rigid_joint_positions(tuple(L), result.theta_ref[-1])
    ax.plot(sp[:, 0], sp[:, 1], color="0.6", ls=":", lw=1.2, label="set-point (rigid)")


def draw_frame(result, index: int, path=None, scale: float = 1.0, title: Optional[str] = None, ax=None):
    """One frame of the animation, drawn into ``ax`` (a new Figure when None; saved to
    ``path`` if given). Returns the Axes' Figure."""
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=(5.2, 5.2), layout="constrained")
        ax = fig.subplots()
    fig = ax.figure
    L = tuple(result.scenario.plant.link_lengths)
    _setup(ax, L, result)
    p1, p2, rg = arm_shape(result, index, scale=scale)
    ax.plot(rg[0], rg[1], color="0.5", ls="--", lw=1.0, label="undeformed links")
    ax.plot(p1[0], p1[1], color="tab:blue", lw=3, label="link 1")
    ax.plot(p2[0], p2[1], color="tab:orange", lw=3, label="link 2")
    ax.plot([0], [0], "ks", ms=8)
    ax.plot(p1[0, -1], p1[1, -1], "ko", ms=6)
    ax.plot(p2[0, -1], p2[1, -1], "o", color="tab:red", ms=4 + 6 * float(result.payload[index]) ** 0.5,
            label="payload")
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(title or f"{result.scenario.name}: t = {result.t[index]:.2f} s"
                 + (f" (deflection ×{scale:g})" if scale != 1 else ""))
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


def frame_indices(n_samples: int, every: int = 50, max_frames: Optional[int] = None) -> np.ndarray:
    """Sample indices of the frames: every ``every``-th sample, spread evenly over the
    record when that gives more than ``max_frames``."""
    idx = np.arange(0, n_samples, max(1, int(every)))
    if max_frames is not None and idx.size > max_frames:
        idx = np.unique(np.linspace(0, n_samples - 1, int(max_frames)).round().astype(int))
    return idx


def animate(result, path, fps: int = 15, every: int = 50, scale: float = 1.0, dpi: int = 80,
            title: Optional[str] = None, max_frames: Optional[int] = 150, points_per_element: int = 4):
    """Writes a GIF of the deformed arm moving.

    ``every``: use every ``every``-th output sample as a frame; ``max_frames`` caps the
    frame count (samples are then spread evenly; None: no cap); ``fps`` frames per second
    of the GIF; ``scale`` magnifies the deflections (1 = true scale); ``dpi`` of the
    frames (5 × 5 inch figure); ``points_per_element`` sample points per finite element
    of the drawn links. Returns the path. A run outside the small-deflection envelope
    (SPEC 1.7) is labelled so.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    idx = frame_indices(result.t.size, every, max_frames)
    if idx.size == 0:
        raise ValueError("result: the run has no samples to animate")
    kin = _kinematics(result, idx, scale, points_per_element)
    p1, p2, rigid = kin["link1"], kin["link2"], kin["rigid"]
    tips = p2[:, -1, :]

    fig = Figure(figsize=(5.0, 5.0), dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.subplots()
    _setup(ax, tuple(result.scenario.plant.link_lengths), result)
    moving = dict(
        rigid=ax.plot([], [], color="0.5", ls="--", lw=1.0, label="undeformed links")[0],
        l1=ax.plot([], [], color="tab:blue", lw=3, label="link 1")[0],
        l2=ax.plot([], [], color="tab:orange", lw=3, label="link 2")[0],
        tip=ax.plot([], [], "o", color="tab:red", ms=6, label="payload")[0],
        trace=ax.plot([], [], color="tab:red", lw=0.6, alpha=0.5)[0],
        label=ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9),
    )
    ax.plot([0], [0], "ks", ms=8)
    ax.legend(loc="lower left", fontsize=7)
    base = title or result.scenario.name
    if scale != 1:
        base += f" (deflection ×{scale:g})"
    ax.set_title(base, fontsize=10)
    if not result.within_envelope:
        ax.text(0.98, 0.02, "outside small-deflection\nenvelope (SPEC 1.7)", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=7, color="tab:red")
    for a in moving.values():
        a.set_animated(True)
    canvas.draw()  # the layout is fixed from here on; the static background is cached
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)

    frames = []
    for k, i in enumerate(idx):
        moving["rigid"].set_data(rigid[k, :, 0], rigid[k, :, 1])
        moving["l1"].set_data(p1[k, :, 0], p1[k, :, 1])
        moving["l2"].set_data(p2[k, :, 0], p2[k, :, 1])
        moving["tip"].set_data(tips[k:k + 1, 0], tips[k:k + 1, 1])
        moving["trace"].set_data(tips[:k + 1, 0], tips[:k + 1, 1])
        moving["label"].set_text(f"t = {result.t[i]:5.2f} s   m₂ = {result.payload[i]:.2f} kg   "
                                 f"σ = {result.sigma[i]:.3g}")
        canvas.restore_region(background)
        for a in moving.values():
            ax.draw_artist(a)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
        if not frames:  # one palette for the whole GIF, from the first frame (every artist is in it)
            palette = rgb.quantize(colors=64, method=Image.Quantize.FASTOCTREE)
        frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    frames[0].save(str(path), save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0)
    return path
