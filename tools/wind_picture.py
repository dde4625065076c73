"""The picture of docs/wind.md: tracer particles in each wind field.

Four panels (x-y plane, z = 0): a Rankine vortex, a pulsing gust box, frozen
turbulence and a grid field (a shear flow sampled on a lattice). In each, tracers
(k/m = 20 /s: they follow the wind closely) start on a lattice at rest; every other
step their positions are kept, so each tracer draws its own path line, coloured by its
speed. Rendered with libparticle.render; written to docs/img/wind_fields.png.

    python tools/wind_picture.py [OUT.png]
"""
import os
import sys

import numpy as np

import libparticle as lp
from libparticle import render

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def panel(field, title, steps=180, dt=1 / 60, n=13, half=2.0):
    w = lp.World(integrator="rk4")
    w.add(lp.Wind(field=field, k=20.0))
    g = np.linspace(-half * 0.9, half * 0.9, n)
    X, Y = np.meshgrid(g, g)
    w.spawn(np.stack([X.ravel(), Y.ravel(), 0 * X.ravel()], axis=1), mass=1.0)
    pos, speed = [], []
    for s in range(steps):
        w.step(dt)
        if s % 2 == 0:
            pos.append(np.array(w.pos))
            speed.append(np.linalg.norm(w.vel, axis=1))
    frame = render.Frame(np.concatenate(pos), np.concatenate(speed))
    img = render.render_frames([frame], size=(360, 360), bounds=(-half, -half, half, half),
                               radius=1, camera=render.Camera("xy"), colorbar=False)[0]
    return img.convert("RGB"), title


def main(out):
    from PIL import Image, ImageDraw

    L = 2.0
    vals = np.zeros((9, 9, 1, 3))
    ys = np.linspace(-L, L, 9)
    vals[:, :, 0, 0] = (0.6 * ys)[None, :]            # shear: u = 0.6 y
    vals[:, :, 0, 1] = 0.3 * np.sin(np.linspace(0, np.pi, 9))[:, None]
    panels = [
        panel(lp.fields.Vortex(axis=(0, 0, 1), circulation=4.0, core_radius=0.6),
              "Vortex (Rankine, core 0.6 m)"),
        panel(lp.fields.Gust(velocity=(1.5, 0, 0), lo=(-1.2, -0.8, -1), hi=(1.2, 0.8, 1),
                             period=1.0, duty=0.5, edge=0.3), "Gust (on half of each 1 s)"),
        panel(lp.fields.Turbulence(amplitude=0.8, length_scale=0.5, seed=4), "Turbulence (L 0.5 m)"),
        panel(lp.fields.Grid((-L, -L, 0), (L, L, 0), vals), "Grid (9 x 9 lattice, shear)"),
    ]
    W = Image.new("RGB", (2 * 360 + 12, 2 * 380 + 12), (255, 255, 255))
    d = ImageDraw.Draw(W)
    for i, (img, title) in enumerate(panels):
        x, y = 4 + (i % 2) * 364, 4 + (i // 2) * 384
        W.paste(img, (x, y + 20))
        d.text((x + 6, y + 4), title, fill=(0, 0, 0))
    W.convert("P", palette=Image.ADAPTIVE, colors=64).save(out, optimize=True)
    return out


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "docs", "img",
                                                                   "wind_fields.png")))
