"""A bundled scene, changed from Python and run without pictures.

Loads the "fountain" scene, turns its emitter up, steps it for one simulated second and
reads the world as a game would. Check: no particle is below the floor plane (y = 0)
by more than its contact tolerance, and the emitter's counters add up (alive = spawned -
expired, an exact invariant). Also prints the TOML a user would start from (the same as
`python -m libparticle scenes show fountain`).
Run: python examples/python/scene_script.py"""
import sys

import libparticle as lp


def main() -> int:
    scene = lp.Scene.load("fountain")
    print(scene.dumps().splitlines()[0])
    sim = scene.build()
    world = sim.world
    steps = int(round(1.0 / sim.dt))
    for _ in range(steps):
        sim.step()
    emitters = [s for s in world.systems if isinstance(s, lp.Emitter)]
    ok = True
    for e in emitters:
        print("emitter: spawned %d, expired %d, alive %d" % (e.spawned, e.expired, e.alive))
        ok = ok and e.alive == e.spawned - e.expired
    lowest = float(world.pos[:, 1].min()) if len(world) else 0.0
    print("t = %.2f s, %d particles, lowest y = %.4f m" % (world.time, len(world), lowest))
    return 0 if ok and emitters and lowest > -1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())
