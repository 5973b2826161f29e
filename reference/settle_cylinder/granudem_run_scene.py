#!/usr/bin/env python3
"""Writes the settle-cylinder scene as a `granudem run` scene file: the
peers' scene.json with the particles of a positions CSV (x,y,z,r, as
gen_positions.py writes them), the fall's duration, and the scene's own
default outputs (rows, energy ledger, orientations, interior samples).

    python3 granudem_run_scene.py positions_N4893_seed1.csv 40000 OUT.json [--no-ledger]

The overlap limit is raised to 20 % of the radius: grains fall up to the
column's height onto the bed (the default 5 % is for gentle scenes; `bench`
sets it from the fall's fastest impact in the same way).
"""
import csv
import json
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
positions, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
scene = json.load(open(os.path.join(here, "scene.json")))
with open(positions) as f:
    rows = list(csv.DictReader(f))
particles = [{"position": [float(r["x"]), float(r["y"]), float(r["z"])], "radius": float(r["r"])} for r in rows]
scene["particles"] = [
    {"material": "grain", "source": {"kind": "explicit", "particles": particles, "allow_overlap": True}}
]
scene["time"]["duration"] = steps * scene["time"]["dt"]
scene.setdefault("limits", {})["max_overlap_fraction"] = 0.2
output = scene.setdefault("output", {})
for key in ("ledger", "orientation"):
    output.pop(key, None)
if "--no-ledger" in sys.argv[4:]:
    output["ledger"] = False
with open(out, "w") as f:
    json.dump(scene, f)
print(f"{out}: {len(particles)} particles, {steps} steps, outputs {output}")
