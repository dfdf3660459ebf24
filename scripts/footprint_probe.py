"""Which property of the TurtleBot3 Burger costs `buildings12` its cells: its speed or its shape.

`buildings12` was trained with the paper's robot, a disc of r = 0.105 m at 0.3 m/s. The burger
is a 0.138 x 0.178 m rectangle at 0.22 m/s. This script makes robot profiles that change one
of those at a time (the paper robot's lidar, mass and turn rate kept), evaluates each on a few
floor x object cells with `tsd eval` at the defaults, and prints the table of
docs/results.md ("part 6"):

    cargo build --release -p tsd-cli
    python3 scripts/footprint_probe.py --trials 50

The profiles are written to a temporary folder (`--keep DIR` keeps them there).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CELLS = [
    ("maps/buildings/pillar_lane.yaml", "box:0.4"),
    ("maps/floors/office_corridor.yaml", "box:0.4"),
    ("maps/buildings/door080.yaml", "box:0.55"),
]
#: name -> (footprint TOML lines, action speed m/s); None: the built-in profile of that name.
PROFILES: dict[str, tuple[str, float] | None] = {
    "paper": None,
    "disc r 0.105 m at 0.22 m/s (the burger's speed)": ('kind = "disc"\nradius_m = 0.105', 0.22),
    "disc r 0.069 m at 0.3 m/s (the burger's half-length)": (
        'kind = "disc"\nradius_m = 0.069',
        0.3,
    ),
    "rect 0.138 x 0.178 m at 0.3 m/s (the burger's shape)": (
        'kind = "rect"\nlength_m = 0.138\nwidth_m = 0.178',
        0.3,
    ),
    "square 0.21 m at 0.3 m/s (the disc's width, flat)": (
        'kind = "rect"\nlength_m = 0.21\nwidth_m = 0.21',
        0.3,
    ),
    "tb3_burger": None,
}


def profile_toml(paper: dict, name: str, footprint: str, v: float) -> str:
    lines = [
        f'name = "probe_{name}"',
        f"mass_kg = {paper['mass_kg']}",
        f"max_v_mps = {v}",
        f"max_omega_radps = {paper['max_omega_radps']}",
        f"action_v_mps = {v}",
        f"action_omega_radps = {paper['action_omega_radps']}",
        f"control_period_s = {paper['control_period_s']}",
        "",
        "[footprint]",
        footprint,
        "",
        "[lidar]",
    ]
    lines += [f"{k} = {json.dumps(val)}" for k, val in paper["lidar"].items()]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--tsd", default=str(ROOT / "target" / "release" / "tsd"))
    ap.add_argument("--keep", help="write the profiles to this folder and keep them")
    args = ap.parse_args()
    out = subprocess.run([args.tsd, "robots", "--json"], check=True, capture_output=True, text=True)
    robots = {r["name"]: r for r in map(json.loads, out.stdout.splitlines())}
    paper = robots["paper"]
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="tsd_probe_"))
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, (label, spec) in enumerate(PROFILES.items()):
        if spec is None:
            robot = label
        else:
            path = folder / f"probe_{k}.toml"
            path.write_text(profile_toml(paper, str(k), *spec))
            robot = str(path)
        rates = []
        for floor, obj in CELLS:
            cmd = [args.tsd, "eval", "--map", str(ROOT / floor), "--object", obj, "--robot", robot]
            cmd += ["--trials", str(args.trials), "--json", "--no-picture"]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                print(r.stderr, file=sys.stderr)
                return 1
            rates.append(json.loads(r.stdout)["success_rate"])
            print(f"{label} | {Path(floor).stem} {obj}: {rates[-1]:.2f}", file=sys.stderr)
        rows.append((label, rates))
    head = " | ".join(f"{Path(f).stem} {o}" for f, o in CELLS)
    print(f"| robot ({args.trials} trials a cell, buildings12) | {head} |")
    print("|---|" + "---|" * len(CELLS))
    for label, rates in rows:
        print(f"| {label} | " + " | ".join(f"{r:.2f}" for r in rates) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
