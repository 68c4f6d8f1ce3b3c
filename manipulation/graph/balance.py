"""The balance constraints of the standing robots of a scene, as symbols common to every
state of the graph (HPP's static stability, see :class:`~manipulation.graph.symbols.Balance`)."""

from __future__ import annotations

from manipulation.graph.symbols import Balance


def balance_constraints(scene) -> tuple[Balance, ...]:
    """Per standing robot: its feet (fixed poses, or flat on the ground with fixed relative
    poses), then its centre of mass (relative to the first foot, or in the support polygon)."""
    out: list[Balance] = []
    for rname, info in scene.balance.items():
        first = info.feet[0]
        if info.mode == "fixed_feet":
            out += [Balance(rname, "foot-pose", (f,), 6) for f in info.feet]
        else:
            out += [Balance(rname, "foot-on-ground", (f,), 3) for f in info.feet]
            out += [Balance(rname, "feet-relative", (first, f), 3) for f in info.feet[1:]]
        if info.com == "relative":
            out.append(Balance(rname, "relative-com", (first,), 3))
        else:
            out.append(Balance(rname, "com-in-support", (first,), len(info.offsets)))
    return tuple(out)
