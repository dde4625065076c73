"""Writes the bundled scenes for the WebAssembly page (make wasm): each as the snapshot
of its built world (OUT/scenes/NAME.bin) and a list (OUT/scenes.json) with the title,
description, dt and substeps of each. The page loads a snapshot into the C core
(lpw_load) and steps it: the scene's [world] settings are in the snapshot. Mouse
scripts are not played in the page (the user's mouse is)."""
import json
import os
import sys

from libparticle.scene import Scene, bundled


def main(out):
    os.makedirs(os.path.join(out, "scenes"), exist_ok=True)
    index = []
    for name in bundled():
        sim = Scene.load(name).build()
        data = sim.world.snapshot()
        with open(os.path.join(out, "scenes", name + ".bin"), "wb") as f:
            f.write(data)
        index.append({"name": name, "title": sim.scene.title or name,
                      "description": sim.scene.description, "dt": sim.dt,
                      "substeps": sim.substeps, "file": "scenes/%s.bin" % name,
                      "count": len(sim.world)})
    with open(os.path.join(out, "scenes.json"), "w") as f:
        json.dump(index, f, indent=1)
    print("wasm: %d scenes in %s" % (len(index), out))


if __name__ == "__main__":
    main(sys.argv[1])
