#!/usr/bin/env python3
"""Evaluate models on objects x robots x floors (or sensing conditions x floors) with `tsd eval`.

The tables of docs/results.md ("Today's models under other objects and robots" and "Sensing
conditions") are made by this script; rerun it to check them:

    cargo build --release -p tsd-cli
    python3 scripts/pair_table.py pairs --trials 200 --out docs/pair_wise.json

(docs/pair_wise.json and docs/pair_waffle_wise2.json were measured before the buildings
runner's entry turn radius, docs/results.md "part 10"; the three floors it changes, today:

    python3 scripts/pair_table.py pairs --trials 200 --floor maps/floors/office_corridor.yaml \
      --floor maze --floor maps/buildings/door080.yaml --out docs/pair_entry_turn.json
)
    python3 scripts/pair_table.py pairs --trials 50 --robot tb3_burger --perturb realistic --out docs/pair_wise_perturb.json

and with the box filter in `realistic` (docs/results.md, "part 8"; every other `--perturb`
file here and the sensing matrix were measured before it; the clean cells as above):

    for r in paper tb3_burger tb3_waffle_pi; do
      python3 scripts/pair_table.py pairs --trials 50 --robot $r --perturb realistic --out F_$r.json
    done   # docs/pair_filter_perturb.json is the three together (the Waffle Pi's model before
           # its second stage; today's: docs/pair_waffle_wise2.json, pair_waffle_wise2_perturb.json)
    python3 scripts/pair_table.py conditions --trials 100 --runner-config examples/runner_no_bursts.toml --out docs/sensing_matrix_filter.json

measured before the burger's own model (docs/results.md, "part 7"; the burger's rows differ,
the others do not):

    python3 scripts/pair_table.py pairs --trials 200 --out docs/pair_passages.json
    python3 scripts/pair_table.py pairs --trials 50 --perturb realistic --out docs/pair_passages_perturb.json

measured before the planner's passage hysteresis (docs/results.md, "part 6"):

    python3 scripts/pair_table.py pairs --trials 200 --out docs/pair_rect.json
    python3 scripts/pair_table.py pairs --trials 50 --perturb realistic --out docs/pair_rect_perturb.json

and before the TurtleBot3s' rectangle mask (docs/results.md, "part 5"; the Waffle Pi's
rows differ, the burger's and the paper robot's do not):

    python3 scripts/pair_table.py pairs --trials 200 --out docs/pair_bursts.json
    python3 scripts/pair_table.py pairs --trials 50 --perturb realistic --out docs/pair_bursts_perturb.json
    python3 scripts/pair_table.py pairs --trials 50 --substeps 4 --perturb realistic --out docs/pair_substeps4.json

and, measured before the recovery bursts (the runner file turns them off):

    R=examples/runner_no_bursts.toml
    python3 scripts/pair_table.py pairs --trials 200 --model buildings12 --runner-config $R --out docs/pair_baseline.json
    python3 scripts/pair_table.py pairs --trials 200 --robot tb3_waffle_pi --runner-config $R --out docs/pair_waffle.json
    python3 scripts/pair_table.py conditions --trials 100 --runner-config $R --out docs/sensing_matrix.json

Each cell is one `tsd eval --map FLOOR --object OBJ --robot ROBOT [--perturb P] --trials N --json`
at the defaults (L = 12 m, d_max = 4 m, the buildings runner; `--runner-config FILE` lays a
runner file over it, e.g. examples/runner_no_bursts.toml for the tables measured before the
recovery bursts; `--substeps N` runs every model at N physics steps a period) with the model `tsd eval` picks
(the shipped `buildings12`, or a robot's own `buildings_<robot>12` where one is shipped), or
the family `--models` names (`--models any`: the
`any_<robot>12` models in `$TSD_MODELS_DIR`, not shipped), or `--model M` (a
path or a name; `{robot}` in it is replaced by the cell's robot). In `pairs` mode,
`--perturb P` evaluates every pair under the sensing conditions P as well. A
floor the planner refuses for an object is recorded with the refusal's message. Results are
written to --out as they arrive; a rerun with the same --out skips the cells already there
(--fresh starts over). The markdown table is printed at the end (and with `table`).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import glob
import json
import os
import platform
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OBJECTS = ["box:0.3", "box:0.4", "box:0.55", "rect:0.6x0.3", "cylinder:0.4", "box:0.5,mass=2.0"]
ROBOTS = ["paper", "tb3_burger", "tb3_waffle_pi"]
CONDITIONS_DIR = ROOT / "examples" / "sensing"


def floors() -> list[str]:
    out = sorted(glob.glob(str(ROOT / "maps" / "buildings" / "*.yaml")))
    out.append(str(ROOT / "maps" / "ros" / "turtlebot3_world.yaml"))
    out += sorted(
        f for f in glob.glob(str(ROOT / "maps" / "floors" / "*.yaml")) if "many_legs" not in f
    )
    out.append("maze")
    return [os.path.relpath(f, ROOT) if os.path.isabs(f) else f for f in out]


def conditions() -> list[str]:
    named = ["none", "realistic"]
    files = sorted(os.path.relpath(p, ROOT) for p in glob.glob(str(CONDITIONS_DIR / "*.toml")))
    return named + files


def cpu_name() -> str:
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def key(cell: dict) -> str:
    return "|".join([cell["floor"], cell["object"], cell["robot"], cell["perturb"]])


def run_cell(
    tsd: str,
    cell: dict,
    trials: int,
    models: str | None,
    model: str | None,
    runner_config: str | None = None,
    substeps: int | None = None,
) -> dict:
    cmd = [tsd, "eval", "--map", cell["floor"], "--trials", str(trials), "--json", "--no-picture"]
    cmd += ["--object", cell["object"], "--robot", cell["robot"]]
    if runner_config:
        cmd += ["--runner-config", runner_config]
    if substeps is not None:
        cmd += ["--substeps", str(substeps)]
    if model:
        cmd += ["--model", model.replace("{robot}", cell["robot"])]
    elif models:
        cmd += ["--models", models]
    if cell["perturb"] != "none":
        cmd += ["--perturb", cell["perturb"]]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    out = dict(cell, trials=trials, command=" ".join(cmd[1:]))
    if p.returncode == 0:
        r = json.loads(p.stdout)
        out.update(
            successes=r["successes"],
            success_rate=r["success_rate"],
            mean_steps=r["mean_steps"],
            wall_time_s=r["wall_time_s"],
            failures=r.get("failures"),
            warning=r.get("warning"),
            model=r.get("model"),
        )
    else:
        msg = p.stderr.strip().splitlines()
        out["error"] = msg[-1] if msg else f"exit {p.returncode}"
    return out


def cells_for(mode: str, args: argparse.Namespace) -> list[dict]:
    fl = args.floor or floors()
    if mode == "pairs":
        perturbs = ["none"] + [p for p in (args.perturb or []) if p != "none"]
        return [
            {"floor": f, "object": o, "robot": r, "perturb": c}
            for c in perturbs
            for r in (args.robot or ROBOTS)
            for o in (args.object or OBJECTS)
            for f in fl
        ]
    return [
        {"floor": f, "object": "box:0.4", "robot": "paper", "perturb": c}
        for c in (args.perturb or conditions())
        for f in fl
    ]


def short_floor(f: str) -> str:
    return Path(f).stem if "/" in f else f


def _cell(r: dict | None) -> str:
    if r is None:
        return "not run"
    if "error" in r:
        return "refused" if "no path" in r["error"] else "error"
    return f"{r['success_rate']:.2f}"


def table(results: list[dict], mode: str) -> str:
    """Markdown: for `pairs` one table per robot (floors x objects), for `conditions` one
    table (floors x conditions); a cell not in `results` reads `not run`."""
    by = {key(r): r for r in results}
    fl = list(dict.fromkeys(r["floor"] for r in results))
    if mode == "pairs":
        robots = list(dict.fromkeys(r["robot"] for r in results))
        objects = list(dict.fromkeys(r["object"] for r in results))
        perturbs = list(dict.fromkeys(r["perturb"] for r in results))
        out = []
        for pt in perturbs:
            for rb in robots:
                title = f"**{rb}**" if pt == "none" else f"**{rb}, --perturb {pt}**"
                lines = [title, "", "| floor | " + " | ".join(objects) + " |"]
                lines.append("|---" * (len(objects) + 1) + "|")
                for f in fl:
                    row = [short_floor(f)]
                    for ob in objects:
                        cell = {"floor": f, "object": ob, "robot": rb, "perturb": pt}
                        row.append(_cell(by.get(key(cell))))
                    lines.append("| " + " | ".join(row) + " |")
                out.append("\n".join(lines))
        return "\n\n".join(out)
    cols = list(dict.fromkeys(r["perturb"] for r in results))
    head = [Path(c).stem if c.endswith(".toml") else c for c in cols]
    lines = ["| floor | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for f in fl:
        row = [short_floor(f)]
        for c in cols:
            row.append(
                _cell(
                    by.get(key({"floor": f, "object": "box:0.4", "robot": "paper", "perturb": c}))
                )
            )
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("mode", choices=["pairs", "conditions", "table"])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--out", type=Path, required=True, help="JSON file of the results (resumed)")
    ap.add_argument("--tsd", default=str(ROOT / "target" / "release" / "tsd"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--floor", action="append", help="only this floor (repeatable)")
    ap.add_argument("--object", action="append", help="only this object (repeatable)")
    ap.add_argument("--robot", action="append", help="only this robot (repeatable)")
    ap.add_argument("--perturb", action="append", help="only this condition (repeatable)")
    ap.add_argument("--fresh", action="store_true", help="ignore the results already in --out")
    ap.add_argument("--models", help="the shipped family tsd eval picks from (any, buildings)")
    ap.add_argument("--model", help="a model path or name for every cell ({robot} replaced)")
    ap.add_argument(
        "--runner-config",
        help="tsd eval's --runner-config for every cell (e.g. examples/runner_no_bursts.toml)",
    )
    ap.add_argument(
        "--substeps",
        type=int,
        help="tsd eval's --substeps for every cell (default: each model's own)",
    )
    args = ap.parse_args()

    doc = {"cpu": cpu_name(), "mode": args.mode, "results": []}
    if args.out.exists() and not args.fresh:
        doc = json.loads(args.out.read_text())
    if args.mode == "table":
        print(table(doc["results"], doc["mode"]))
        return 0
    # A results file is resumed only with the settings it was made with.
    for field in ("runner_config", "substeps"):
        given = getattr(args, field)
        if doc["results"] and doc.get(field) != given:
            flag = "--" + field.replace("_", "-")
            print(
                f"{args.out} was made with {flag} {doc.get(field)}, not {given}: "
                "give another --out or --fresh",
                file=sys.stderr,
            )
            return 2
        if given is not None:
            doc[field] = given
    doc["mode"] = args.mode
    doc["models"] = args.model or args.models or "tsd eval's default for the robot"
    done = {key(r) for r in doc["results"] if r.get("trials") == args.trials}
    todo = [c for c in cells_for(args.mode, args) if key(c) not in done]
    lock = threading.Lock()
    print(f"{len(todo)} cells to run ({len(done)} done), {args.jobs} at a time", file=sys.stderr)
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futs = [
            pool.submit(
                run_cell,
                args.tsd,
                c,
                args.trials,
                args.models,
                args.model,
                args.runner_config,
                args.substeps,
            )
            for c in todo
        ]
        for fut in cf.as_completed(futs):
            r = fut.result()
            with lock:
                doc["results"] = [x for x in doc["results"] if key(x) != key(r)] + [r]
                tmp = args.out.with_suffix(".tmp")
                tmp.write_text(json.dumps(doc, indent=1) + "\n")
                tmp.replace(args.out)
            status = r.get("error", f"{r.get('success_rate', 0):.2f}")
            print(
                f"{short_floor(r['floor'])} {r['robot']} {r['object']} {r['perturb']}: {status}",
                file=sys.stderr,
            )
    order = {key(c): i for i, c in enumerate(cells_for(args.mode, args))}
    doc["results"].sort(key=lambda r: order.get(key(r), len(order)))
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(table(doc["results"], args.mode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
