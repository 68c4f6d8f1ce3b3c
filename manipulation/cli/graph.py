"""``manip graph``: the constraint graph compiled from a problem, without planning."""

from __future__ import annotations

from pathlib import Path

import typer

from manipulation import api
from manipulation.cli import app
from manipulation.errors import ManipError

EXIT_CHECK_ERRORS = 2  # as a problem error: the problem file must change
EXIT_STRICT_WARNINGS = 1


@app.command("graph")
def graph_command(
    file: Path = typer.Argument(..., help="problem file (YAML)", show_default=False),
    dot: bool = typer.Option(False, "--dot", help="write the graph in Graphviz DOT"),
    as_json: bool = typer.Option(False, "--json", help="write the graph as JSON (states, transitions, constraints)"),
    svg: bool = typer.Option(False, "--svg", help="render the graph to SVG with Graphviz's dot"),
    png: bool = typer.Option(False, "--png", help="render the graph to PNG with Graphviz's dot (needs -o)"),
    output: Path | None = typer.Option(None, "-o", "--output", help="write to this file (format from its suffix if no flag)"),
    main_only: bool = typer.Option(False, "--main-only", help="DOT/SVG/PNG: leave out waypoint states and sub-transitions"),
    strict: bool = typer.Option(False, "--strict", help="exit with 1 when a check warns"),
) -> None:
    """Compile the constraint graph (states, waypoints, transitions) and check it; print a summary or export it."""
    fmt = _format(dot, as_json, svg, png, output)
    graph = api.load(file).graph()
    if fmt is None:
        typer.echo(summary(graph, str(file)))
    else:
        for f in graph.findings:
            if f.level != "info":
                typer.echo(f.line(), err=True)
        if output is not None:
            graph.save(output, fmt, main_only)  # type: ignore[arg-type]
        else:
            _echo(graph.export(fmt, main_only))  # type: ignore[arg-type]
    if graph.errors:
        raise typer.Exit(EXIT_CHECK_ERRORS)
    if strict and graph.warnings:
        raise typer.Exit(EXIT_STRICT_WARNINGS)


def _format(dot: bool, as_json: bool, svg: bool, png: bool, output: Path | None) -> str | None:
    chosen = [name for name, on in (("dot", dot), ("json", as_json), ("svg", svg), ("png", png)) if on]
    if len(chosen) > 1:
        raise typer.BadParameter(f"give one output format, not {' and '.join('--' + c for c in chosen)}.")
    if not chosen and output is not None:
        try:
            return api.graph_format_of(output)
        except ManipError as e:
            raise typer.BadParameter(str(e)) from None
    if chosen == ["png"] and output is None:
        raise typer.BadParameter("--png writes binary data: give the file to write with -o FILE.")
    return chosen[0] if chosen else None


def _echo(data: str | bytes) -> None:
    if isinstance(data, bytes):
        typer.echo(data.decode(), nl=False)
    else:
        typer.echo(data, nl=False)


def summary(compiled: api.Graph, source: str) -> str:
    """What ``manip graph FILE`` prints: main states, the transitions a planner selects, the checks."""
    graph, findings = compiled.graph, compiled.findings
    init, goal = compiled.state_at("init"), compiled.state_at("goal")
    out = [f"constraint graph of {source}",
           f"  init state: {init.name if init else '(none)'}; goal state: {goal.name if goal else '(none)'}", "",
           f"main states ({len(graph.main_states)}; {len(graph.waypoint_states)} waypoint states in --json/--dot):"]
    for s in graph.main_states:
        out.append(f"  {s.name}")
        out.append(f"      {', '.join(c.describe() for c in s.constraints) or 'no constraint'}")
    selectable = [t for t in graph.transitions if not t.is_sub_transition]
    out += ["", f"transitions a planner selects ({len(selectable)}; "
                f"{len(graph.transitions) - len(selectable)} sub-transitions in --json/--dot):"]
    for t in selectable:
        out.append(f"  {t.name}   [weight {t.weight}]")
        via = graph.waypoint_states_of(t.name)
        kinds = ", ".join(graph.state(w).waypoint or "" for w in via)
        detail = f"via {kinds}" if via else f"leaf: {', '.join(c.name for c in t.leaf) or 'none (the whole state)'}"
        out.append(f"      {t.source} -> {t.target}; {detail}")
    out += ["", "checks:"] + [f"  {f.line()}" for f in findings]
    return "\n".join(out)
