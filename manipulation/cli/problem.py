"""``manip validate``, ``manip info`` and ``manip schema``: what a problem file says."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from manipulation import api
from manipulation.cli import app
from manipulation.errors import ProblemError
from manipulation.spec.schema import problem_json_schema_text

FILE = typer.Argument(..., help="problem file (YAML)", show_default=False)


@app.command()
def validate(files: list[Path] = typer.Argument(..., help="problem files (YAML)")) -> None:
    """Check problem files: schema, model files, frames, joint limits; warn on init/goal collisions."""
    failed = 0
    for path in files:
        try:
            summary = api.load(path).summary()
        except ProblemError as e:
            typer.echo(f"error: {e}", err=True)
            failed += 1
            continue
        counts = (f"{len(summary['robots'])} robot(s), {len(summary['objects'])} object(s), "
                  f"{len(summary['grippers'])} gripper(s), {len(summary['handles'])} handle(s), "
                  f"{len(summary['contact_surfaces'])} contact surface(s), nq={summary['nq']}")
        typer.echo(f"{path}: ok ({counts})")
        for which, pairs in summary["collisions"].items():
            if pairs:
                typer.echo(f"warning: {path}: {which} configuration is in collision: "
                           + "; ".join(f"{a} <-> {b}" for a, b in pairs)
                           + f". Planning will refuse it: move the bodies apart in '{which}'.", err=True)
    if failed:
        raise typer.Exit(2)


@app.command()
def info(file: Path = FILE, as_json: bool = typer.Option(False, "--json", help="machine-readable output")) -> None:
    """What the compiler understood: robots, objects, grippers, handles, surfaces, layout, collisions."""
    summary = api.load(file).summary()
    if as_json:
        typer.echo(json.dumps(summary, indent=1))
        return
    typer.echo(_info_text(summary))


@app.command()
def schema(output: Path | None = typer.Option(None, "-o", "--output", help="write to this file instead of stdout")) -> None:
    """Print the JSON Schema of the problem language."""
    text = problem_json_schema_text()
    if output is None:
        typer.echo(text, nl=False)
    else:
        from manipulation.io import write_atomic

        write_atomic(output, text)


def _info_text(s: dict) -> str:
    out = [f"problem {s['problem']}" + (f" ({s['name']})" if s["name"] else ""), ""]
    out.append(f"configuration: nq={s['nq']} nv={s['nv']}")
    for e in s["layout"]:
        lo, hi = e["q"]
        label = " ".join(v.rsplit("/", 1)[-1] for v in e["variables"]) if e["kind"] in ("object", "root") else ""
        kind = "free-flyer" if e["kind"] == "object" or e["nq"] == 7 else "planar"
        out.append(f"  q[{lo}:{hi}]  {e['name']}" + (f"  ({kind}: {label})" if label else ""))
    out.append("")
    for r, d in s["robots"].items():
        out.append(f"robot {r}: {len(d['joints'])} joints")
        if "root" in d:
            root = d["root"]
            out.append(f"  {root['name']}  {root['kind']} root, position in {root['lower']} .. {root['upper']}")
        if "balance" in d:
            b = d["balance"]
            out.append(f"  balance: {b['mode']}, CoM {b['com']}; feet {', '.join(b['feet'])} on {', '.join(b['on'])}")
        for j in d["joints"]:
            out.append(f"  {j['name']}  [{j['lower']:.4g}, {j['upper']:.4g}]")
        for j, v in d["locked"].items():
            out.append(f"  {j}  locked at {v:g}")
    for n, o in s["objects"].items():
        fixed = "" if o["movable"] else ", fixed in place (movable: false)"
        out.append(f"object {n}: mass {o['mass']:g} kg{fixed}")
    if s["environment"]:
        out.append(f"environment: {', '.join(s['environment'])}")
    out.append("")
    for n, g in s["grippers"].items():
        hold = g["hold"] if isinstance(g["hold"], str) else "fingers " + ", ".join(g["hold"]["fingers"])
        out.append(f"gripper {n}: on {g['link']}, clearance {g['clearance']:g}, holds by {hold}")
    for n, h in s["handles"].items():
        free = [ax for ax, on in zip("xyz", h["mask"][3:]) if not on]
        sym = f", rotation about {' '.join(free)} free" if free else ""
        out.append(f"handle {n}: clearance {h['clearance']:g}{sym}")
    for n, c in s["contact_surfaces"].items():
        out.append(f"contact surface {n}: {c['vertices']} vertices, normal {c['normal']}")
    for n, mk in s["markers"].items():
        out.append(f"marker {n}: {mk['dictionary']} id {mk['id']}, {mk['size']:g} m")
    for n, c in s["cameras"].items():
        out.append(f"camera {n}: on {c['parent']}, {c['resolution'][0]}x{c['resolution'][1]}, fovy {c['fovy']:.3g} rad, {c['rate']:g} Hz")
    out.append("")
    out.append(f"collision pairs: {s['collision_pairs']}")
    for which, pairs in s["collisions"].items():
        status = "collision-free" if not pairs else "IN COLLISION: " + "; ".join(f"{a} <-> {b}" for a, b in pairs)
        out.append(f"{which}: {status}")
    return "\n".join(out)
